"""The simulation's independent judge: from MuJoCo's contacts alone (never from what the
firmware reports) it records where each foot landed, how long each foot supported the
robot, whether the measured ZMP stayed inside the stance sole, and whether the robot fell."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .world import SimWorld

LIFT_FORCE = 0.5          # N: below this a foot counts as airborne
SETTLE_TIME = 0.03        # s: foot loaded and still for this long = landed
SETTLE_SPEED = 0.02       # m/s


@dataclass
class Landing:
    side: int            # 0 left, 1 right
    t: float
    x: float
    y: float
    yaw: float


def point_in_polygon(p: np.ndarray, poly: np.ndarray) -> bool:
    """Convex polygon (corners in order) contains p, border included."""
    sign = 0.0
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
        if abs(cross) < 1e-12:
            continue
        if sign == 0.0:
            sign = math.copysign(1.0, cross)
        elif math.copysign(1.0, cross) != sign:
            return False
    return True


@dataclass
class Referee:
    world: SimWorld
    landings: list[Landing] = field(default_factory=list)
    single_support_ticks: int = 0
    zmp_inside_ticks: int = 0
    fell: bool = False
    fell_at: float | None = None
    min_pelvis_height: float = math.inf
    _airborne: list[bool] = field(default_factory=lambda: [False, False])
    _settle: list[float] = field(default_factory=lambda: [0.0, 0.0])
    _last_pos: list[np.ndarray | None] = field(default_factory=lambda: [None, None])

    def observe(self, dt: float) -> None:
        """Call once per control tick after the physics advanced."""
        w = self.world
        feet = w.foot_contacts()
        loaded = [f.force[2] > LIFT_FORCE for f in feet]
        for side in (0, 1):
            pos, yaw = w.sole_pose(side)
            last = self._last_pos[side]
            speed = 0.0 if last is None else float(np.linalg.norm(pos - last)) / dt
            self._last_pos[side] = pos
            if not loaded[side]:
                self._airborne[side] = True
                self._settle[side] = 0.0
            elif self._airborne[side]:
                self._settle[side] = self._settle[side] + dt if speed < SETTLE_SPEED else 0.0
                if self._settle[side] >= SETTLE_TIME:
                    self._airborne[side] = False
                    self.landings.append(Landing(side, w.time, float(pos[0]), float(pos[1]), yaw))
        if loaded[0] != loaded[1]:
            stance = 0 if loaded[0] else 1
            self.single_support_ticks += 1
            cop = feet[stance].cop
            if cop is not None and point_in_polygon(cop, w.sole_rectangle(stance)):
                self.zmp_inside_ticks += 1
        self.min_pelvis_height = min(self.min_pelvis_height, w.pelvis_height())
        if not self.fell and w.fallen():
            self.fell = True
            self.fell_at = w.time

    @property
    def zmp_inside_ratio(self) -> float:
        return self.zmp_inside_ticks / self.single_support_ticks if self.single_support_ticks else 1.0
