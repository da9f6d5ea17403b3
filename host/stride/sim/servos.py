"""The mock servo bus backed by MuJoCo: the emulated Dynamixel servos' goal positions drive
the simulated joints, and their Present Position / Velocity / Current come from the physics
(current from the actuator torque through the servo's torque constant). A servo held at
its torque limit for too long reports an overload hardware error, as a real one would."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .. import servo_data
from ..dxl.motion import ArrayMotion, MotionBackend, MotionCommand, MotionState
from ..model.spec import RobotDescription
from ..servo_data import ServoSpec
from .world import SimWorld

OVERLOAD_SHARE = 0.95     # of the speed-dependent torque limit
OVERLOAD_TIME = 2.0       # s at the limit before the servo trips (Dynamixel: overload shutdown)


class MujocoServos(MotionBackend, ArrayMotion):
    def __init__(self, world: SimWorld, robot: RobotDescription) -> None:
        self.world = world
        self.joint_of = {j.servo.id: j.index for j in robot.joints}
        self.direction = np.array([j.servo.direction for j in robot.joints], dtype=float)
        self.offset = np.array([j.servo.offset for j in robot.joints], dtype=float)
        self.kt = np.array([servo_data.servo(j.servo.model).torque_per_amp for j in robot.joints])
        self.sensing = np.array([servo_data.servo(j.servo.model).has_current_sensing for j in robot.joints])
        self.stall = np.array([servo_data.servo(j.servo.model).stall_torque for j in robot.joints])
        n = len(robot.joints)
        self.goal = world.joint_positions()
        self.torque_on = np.zeros(n, dtype=bool)
        self.at_limit = np.zeros(n)
        self.overloaded: set[int] = set()     # servo IDs that tripped (the runner raises them)
        self.states: dict[int, MotionState] = {}
        self._fresh = False      # states match the world (cleared when the world may have moved)
        self._present: np.ndarray | None = None   # rows position, velocity, current, pwm of the last report
        self._moved: tuple | None = None     # (velocity, torque) of the joints right after a step
        self._current_divisor = np.where(self.sensing & (self.kt > 0), np.where(self.kt > 0, self.kt, 1.0), self.stall)
        self._ids = tuple(sorted(self.joint_of, key=self.joint_of.get))
        if sorted(self.joint_of.values()) != list(range(n)):
            raise ValueError("joint indices are not 0..n-1")
        self.world.set_torque(self.torque_on)

    def servo_angle(self, j: int, q: float) -> float:
        return float(self.direction[j] * q + self.offset[j])

    def attach(self, servo_id: int, spec: ServoSpec, initial: MotionState) -> None:
        if servo_id not in self.joint_of:
            raise ValueError(f"servo ID {servo_id} is not a joint of the simulated robot")
        j = self.joint_of[servo_id]
        # the servo's own state object is the backend's (ArrayMotion): at rest where the joint is
        initial.position = self.servo_angle(j, self.world.joint_positions()[j])
        initial.velocity = initial.current = initial.pwm = 0.0
        self.states[servo_id] = initial
        self._fresh = False

    def detach(self, servo_id: int) -> None:
        self.states.pop(servo_id, None)

    def _advance(self, dt: float) -> None:
        """The physics one period on: targets, torque, then the overload timers."""
        w = self.world
        w.set_torque(self.torque_on)
        w.set_targets(self.goal)
        w.step(dt)
        qd, tau = w.joint_velocities(), w.joint_torques()
        limit = w.stall * np.minimum(np.maximum(1.0 - np.abs(qd) / w.noload, 0.05), 1.0)   # np.clip
        hot = self.torque_on & (np.abs(tau) >= OVERLOAD_SHARE * limit)
        self.at_limit = np.where(hot, self.at_limit + dt, 0.0)
        if self.at_limit.max() >= OVERLOAD_TIME:   # one reduction (.any() of a comparison is two calls)
            for sid, j in self.joint_of.items():
                if self.at_limit[j] >= OVERLOAD_TIME:
                    self.overloaded.add(sid)
        self._fresh = False
        self._moved = (qd, tau)   # the report that follows reads the same

    def _report(self) -> np.ndarray:
        """Position, velocity, current (or load share) and PWM per joint, servo frame."""
        if self._fresh and self._present is not None:
            return self._present   # nothing moved since the last report
        w = self.world
        q = w.joint_positions()
        qd, tau = self._moved if self._moved is not None else (w.joint_velocities(), w.joint_torques())
        self._moved = None
        d = self.direction
        # rows: position, velocity, current, pwm (0: the model has no PWM); servos without
        # current sensing report load as a share of the maximum (t / stall)
        p = np.empty((4, len(q)))
        np.add(d * q, self.offset, out=p[0])
        np.multiply(d, qd, out=p[1])
        np.divide(d * tau, self._current_divisor, out=p[2])
        p[3] = 0.0
        self._present = p
        self._fresh = True
        return p

    def step(self, commands: Mapping[int, MotionCommand], dt: float) -> Mapping[int, MotionState]:
        if dt > 0:
            for sid, cmd in commands.items():
                j = self.joint_of.get(sid)
                if j is None:
                    continue
                self.torque_on[j] = cmd.torque_on
                if cmd.torque_on:
                    self.goal[j] = (cmd.goal_position - self.offset[j]) / self.direction[j]
            self._advance(dt)
        elif self._fresh:
            return self.states
        pos, vel, cur, _ = self._report().tolist()
        for sid, st in self.states.items():
            j = self.joint_of[sid]
            st.position, st.velocity, st.current = pos[j], vel[j], cur[j]
        return self.states

    # --- ArrayMotion: every servo at once, in joint order ----------------------------------
    def array_ids(self) -> tuple[int, ...]:
        return self._ids

    def step_arrays(self, torque_on, goal_position, dt: float) -> np.ndarray | None:
        if dt > 0:
            self.torque_on = np.array(torque_on, dtype=bool)
            self.goal = np.where(self.torque_on, (goal_position - self.offset) / self.direction, self.goal)
            self._advance(dt)
        elif self._fresh:
            return None   # as step(): the states stand
        return self._report()
