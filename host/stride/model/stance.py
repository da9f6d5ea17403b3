"""Whether a robot's position servos can hold it up on one foot: the ankle roll servo's
position-loop stiffness against the robot's toppling stiffness about that axis.

A position servo gives torque only through its position error, K (N.m/rad, from its P gain).
Standing on one foot, the robot is an inverted pendulum about the ankle roll axis whose
gravity torque grows as m g h per radian of lean (h: the centre of mass above the axis). With
K barely above m g h the robot sags sideways on every stance and the lean does not come back
within a step; the reference robot walks with K / (m g h) = 2.1 and a test robot with 1.2
fell in turns and side steps. `stride model compile` and `info` print a warning below 2."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import CoreModel
from .compiler import pack
from .spec import RobotDescription

G = 9.81
RATIO_WARN = 2.0


@dataclass(frozen=True)
class RollStiffness:
    joint: str
    stiffness: float      # N.m/rad, the ankle roll servo's position loop
    toppling: float       # N.m/rad, m g h about that axis at the zero pose
    p_gain: int

    @property
    def ratio(self) -> float:
        return self.stiffness / self.toppling if self.toppling > 0 else float("inf")

    def warning(self) -> str | None:
        if self.ratio >= RATIO_WARN:
            return None
        want = int(min(16383, round(self.p_gain * RATIO_WARN / self.ratio)))
        return (f"{self.joint}: the servo's position loop ({self.stiffness:.1f} N.m/rad at P gain {self.p_gain}) is only "
                f"{self.ratio:.2f} x the robot's toppling stiffness on that foot (m g h = {self.toppling:.1f} N.m/rad): "
                f"it will sag sideways on every stance and may fall; raise servos.{self.joint}.p_gain "
                f"(about {want} for {RATIO_WARN:.0f} x)")


def ankle_roll_stiffness(robot: RobotDescription, core: CoreModel | None = None) -> list[RollStiffness]:
    """Both ankle rolls, at the zero pose (legs straight), from the firmware's own forward
    kinematics of the compiled model (`core`, compiled here when not given)."""
    core = core or CoreModel(pack(robot))
    n = len(robot.joints)
    bodies, com, _ = core.fk(np.eye(3), np.zeros(3), np.zeros(n))
    mass = core.total_mass
    out = []
    for side in ("left", "right"):
        j = robot.joints[robot.legs[side][5]]
        h = float(com[2] - bodies[j.index + 1][1][2])
        out.append(RollStiffness(j.name, j.stiffness, mass * G * max(h, 0.0), j.p_gain))
    return out


def stance_warnings(robot: RobotDescription, core: CoreModel | None = None) -> list[str]:
    return [w for s in ankle_roll_stiffness(robot, core) if (w := s.warning())]
