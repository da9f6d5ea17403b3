"""Motion backends of the emulated servos. The bus turns each servo's control table into
a MotionCommand (SI units, servo frame: angle 0 rad at tick 2048), asks the backend to
advance all servos by dt together, and writes the returned MotionState back into the
Present registers. FirstOrderServo is the kinematic model for tests; the simulation
backs servos with MuJoCo by implementing MotionBackend (one step() for the whole bus,
so a physics engine can step the robot once per call)."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass

from ..servo_data import ServoSpec


@dataclass
class MotionCommand:
    torque_on: bool
    mode: int                      # Operating Mode register value
    goal_position: float           # rad, servo frame
    goal_velocity: float = 0.0     # rad/s
    goal_current: float = 0.0      # A
    goal_pwm: float = 0.0          # -1..1
    profile_velocity: float = 0.0  # rad/s, 0 = unlimited (velocity-based profile)
    profile_acceleration: float = 0.0  # rad/s^2, 0 = unlimited
    velocity_limit: float = math.inf   # rad/s
    current_limit: float = math.inf    # A


@dataclass
class MotionState:
    position: float = 0.0          # rad, servo frame (multi-turn)
    velocity: float = 0.0          # rad/s
    current: float = 0.0           # A (or load share for servos without current sensing)
    pwm: float = 0.0               # -1..1


class MotionBackend(ABC):
    """What moves the emulated servos. attach() is called once per servo; step() advances
    every attached servo by dt seconds under the given commands and returns their state.
    Commands are read-only: a servo whose registers did not change hands over the same
    MotionCommand object again. step() is called for every packet, with dt 0 when the
    clock did not move (a backend may refresh its state from outside then)."""

    @abstractmethod
    def attach(self, servo_id: int, spec: ServoSpec, initial: MotionState) -> None: ...

    @abstractmethod
    def detach(self, servo_id: int) -> None: ...

    @abstractmethod
    def step(self, commands: Mapping[int, MotionCommand], dt: float) -> Mapping[int, MotionState]: ...

    def rename(self, old_id: int, new_id: int) -> None:
        """A servo's ID changed (WRITE to ID): keep its state under the new key."""
        raise NotImplementedError


class ArrayMotion(ABC):
    """Optional second face of a MotionBackend that models position servos only (it reads
    nothing of a command but torque_on and goal_position): the bus then moves all servos
    as arrays, in array_ids() order, instead of building a MotionCommand per servo and
    copying a MotionState back per servo (bus._ArrayAdvance). step_arrays must give what
    step() gives for the same commands; a backend that offers it keeps the servos' own
    MotionState objects as its states (attach's `initial`), so there is nothing to copy."""

    @abstractmethod
    def array_ids(self) -> tuple[int, ...]: ...

    @abstractmethod
    def step_arrays(self, torque_on, goal_position, dt: float) -> tuple | None:
        """torque_on (bool array), goal_position (rad, float array) -> position, velocity,
        current, pwm (the rows of one array, or a tuple of four arrays), as step() with
        those commands would set the states; None when
        step() would leave the states as they are (dt 0, nothing moved; the inputs are
        None then)."""


class FirstOrderServo(MotionBackend):
    """A first-order position loop (time constant tau) with the servo's velocity limit
    (the smaller of no-load speed, Velocity Limit and Profile Velocity) and an
    acceleration limit from its torque (stall torque over a reflected inertia) or Profile
    Acceleration. Current follows from the torque the motion needs plus a viscous term."""

    MAX_SUBSTEP = 0.002

    def __init__(self, tau: float = 0.03, inertia: float = 0.01, damping: float = 0.05) -> None:
        self.tau = tau
        self.inertia = inertia   # kg m^2 reflected to the output (horn with a light load)
        self.damping = damping   # N m s/rad
        self.specs: dict[int, ServoSpec] = {}
        self.states: dict[int, MotionState] = {}

    def attach(self, servo_id: int, spec: ServoSpec, initial: MotionState) -> None:
        self.specs[servo_id] = spec
        self.states[servo_id] = MotionState(initial.position, initial.velocity, 0.0, 0.0)

    def detach(self, servo_id: int) -> None:
        self.specs.pop(servo_id, None)
        self.states.pop(servo_id, None)

    def rename(self, old_id: int, new_id: int) -> None:
        self.specs[new_id] = self.specs.pop(old_id)
        self.states[new_id] = self.states.pop(old_id)

    def step(self, commands: Mapping[int, MotionCommand], dt: float) -> Mapping[int, MotionState]:
        if dt <= 0:
            return self.states
        n = max(1, math.ceil(dt / self.MAX_SUBSTEP))
        h = dt / n
        for sid, cmd in commands.items():
            st = self.states.get(sid)
            if st is None:
                continue
            spec = self.specs[sid]
            for _ in range(n):
                self._substep(st, spec, cmd, h)
        return self.states

    def _substep(self, st: MotionState, spec: ServoSpec, cmd: MotionCommand, h: float) -> None:
        kt = spec.torque_per_amp if spec.torque_per_amp > 0 else spec.stall_torque / 1.0
        torque_max = spec.stall_torque
        if cmd.current_limit < math.inf and spec.has_current_sensing:
            torque_max = min(torque_max, kt * cmd.current_limit)
        acc_max = torque_max / self.inertia
        if cmd.profile_acceleration > 0:
            acc_max = min(acc_max, cmd.profile_acceleration)
        vmax = min(spec.noload_speed, cmd.velocity_limit if cmd.velocity_limit > 0 else math.inf)
        if not cmd.torque_on:
            v_des = 0.0
            acc_max = self.damping / self.inertia * max(abs(st.velocity), 1e-3) / max(h, 1e-6)
        elif cmd.mode in (3, 4, 5):
            if cmd.profile_velocity > 0:
                vmax = min(vmax, cmd.profile_velocity)
            v_des = (cmd.goal_position - st.position) / self.tau
            # do not overshoot the goal within one substep
            v_des = max(-abs(cmd.goal_position - st.position) / h, min(abs(cmd.goal_position - st.position) / h, v_des))
        elif cmd.mode == 1:
            v_des = cmd.goal_velocity
        elif cmd.mode == 16:
            v_des = cmd.goal_pwm * spec.noload_speed
        else:  # current mode: torque from the goal current, speed limited by no-load speed
            torque = kt * cmd.goal_current
            v_des = math.copysign(spec.noload_speed, torque) * min(1.0, abs(torque) / max(torque_max, 1e-9))
        v_des = max(-vmax, min(vmax, v_des))
        acc = (v_des - st.velocity) / h
        acc = max(-acc_max, min(acc_max, acc))
        st.velocity += acc * h
        st.position += st.velocity * h
        torque = self.inertia * acc + self.damping * st.velocity if cmd.torque_on else 0.0
        if spec.has_current_sensing:
            st.current = torque / kt if kt > 0 else 0.0
        else:
            st.current = torque / spec.stall_torque  # load share, -1..1
        st.pwm = max(-1.0, min(1.0, st.velocity / spec.noload_speed + torque / spec.stall_torque)) if cmd.torque_on else 0.0
