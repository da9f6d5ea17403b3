"""The mock servo bus backed by MuJoCo: the emulated Dynamixel servos' goal positions drive
the simulated joints, and their Present Position / Velocity / Current come from the physics
(current from the actuator torque through the servo's torque constant). A servo held at
its torque limit for too long reports an overload hardware error, as a real one would."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .. import servo_data
from ..dxl.motion import MotionBackend, MotionCommand, MotionState
from ..model.spec import RobotDescription
from ..servo_data import ServoSpec
from .world import SimWorld

OVERLOAD_SHARE = 0.95     # of the speed-dependent torque limit
OVERLOAD_TIME = 2.0       # s at the limit before the servo trips (Dynamixel: overload shutdown)


class MujocoServos(MotionBackend):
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
        self.world.set_torque(self.torque_on)

    def servo_angle(self, j: int, q: float) -> float:
        return float(self.direction[j] * q + self.offset[j])

    def attach(self, servo_id: int, spec: ServoSpec, initial: MotionState) -> None:
        if servo_id not in self.joint_of:
            raise ValueError(f"servo ID {servo_id} is not a joint of the simulated robot")
        j = self.joint_of[servo_id]
        self.states[servo_id] = MotionState(self.servo_angle(j, self.world.joint_positions()[j]), 0.0, 0.0, 0.0)

    def detach(self, servo_id: int) -> None:
        self.states.pop(servo_id, None)

    def step(self, commands: Mapping[int, MotionCommand], dt: float) -> Mapping[int, MotionState]:
        w = self.world
        if dt > 0:
            for sid, cmd in commands.items():
                j = self.joint_of.get(sid)
                if j is None:
                    continue
                self.torque_on[j] = cmd.torque_on
                if cmd.torque_on:
                    self.goal[j] = (cmd.goal_position - self.offset[j]) / self.direction[j]
            w.set_torque(self.torque_on)
            w.set_targets(self.goal)
            w.step(dt)
            tau = np.abs(w.joint_torques())
            speed = np.abs(w.joint_velocities())
            limit = w.stall * np.clip(1.0 - speed / w.noload, 0.05, 1.0)
            hot = self.torque_on & (tau >= OVERLOAD_SHARE * limit)
            self.at_limit = np.where(hot, self.at_limit + dt, 0.0)
            for sid, j in self.joint_of.items():
                if self.at_limit[j] >= OVERLOAD_TIME:
                    self.overloaded.add(sid)
        if dt <= 0 and self._fresh:
            return self.states   # nothing moved since the last report
        q, qd, tau = w.joint_positions(), w.joint_velocities(), w.joint_torques()
        pos = (self.direction * q + self.offset).tolist()
        vel = (self.direction * qd).tolist()
        t = self.direction * tau
        # servos without current sensing report load as a share of the maximum
        cur = np.where(self.sensing & (self.kt > 0), t / np.where(self.kt > 0, self.kt, 1.0), t / self.stall).tolist()
        for sid, st in self.states.items():
            j = self.joint_of[sid]
            st.position, st.velocity, st.current = pos[j], vel[j], cur[j]
        self._fresh = True
        return self.states
