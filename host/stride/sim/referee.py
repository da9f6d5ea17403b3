"""The simulation's independent judge: from MuJoCo's contacts alone (never from what the
firmware reports) it records where each foot landed, how long each foot supported the
robot, whether the measured ZMP stayed inside the stance sole, and whether the robot fell.

The measured ZMP is the centre of pressure of the stance sole's contact forces. Physics
keeps that inside the sole whatever the motion asks for: when the motion needs a ZMP
beyond the sole, the foot rotates about its edge and the centre of pressure sits on that
edge (the foot-rotation criterion). So the ZMP counts as inside only when it lies more than
EDGE_BAND inside the border; MuJoCo's soft contact spreads a rotating foot's centre of
pressure over a fraction of a millimetre there."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .world import SimWorld

LIFT_FORCE = 0.5          # N: below this a foot counts as airborne
SETTLE_TIME = 0.03        # s: foot loaded and still for this long = landed
SETTLE_SPEED = 0.02       # m/s
EDGE_BAND = 0.001         # m: a centre of pressure this close to the sole's border = foot on its edge


@dataclass
class Landing:
    side: int            # 0 left, 1 right
    t: float
    x: float
    y: float
    yaw: float


def polygon_margin(p, poly) -> float:
    """Signed distance from p to the border of a convex polygon (corners in order, either
    way round): positive inside, negative outside (then the distance to the farthest
    edge line, enough to tell inside from outside)."""
    n = len(poly)
    area2 = 0.0
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        area2 += a[0] * b[1] - b[0] * a[1]
    orient = 1.0 if area2 >= 0.0 else -1.0
    margin = math.inf
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        ex, ey = b[0] - a[0], b[1] - a[1]
        length = math.hypot(ex, ey)
        if length < 1e-12:
            continue
        d = orient * (ex * (p[1] - a[1]) - ey * (p[0] - a[0])) / length
        if d < margin:
            margin = d
    return margin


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
    _last_pos: list[tuple[float, float, float] | None] = field(default_factory=lambda: [None, None])

    def observe(self, dt: float) -> None:
        """Call once per control tick after the physics advanced. Works in plain floats (the
        world's foot_loads, sole_xy_yaw, sole_corners): numpy on arrays of three costs more
        per tick than the physics step it judges."""
        w = self.world
        fz, cops = w.foot_loads()
        loaded = (fz[0] > LIFT_FORCE, fz[1] > LIFT_FORCE)
        for side in (0, 1):
            x, y, z, yaw = w.sole_xy_yaw(side)
            last = self._last_pos[side]
            speed = 0.0 if last is None else math.sqrt((x - last[0]) ** 2 + (y - last[1]) ** 2 + (z - last[2]) ** 2) / dt
            self._last_pos[side] = (x, y, z)
            if not loaded[side]:
                self._airborne[side] = True
                self._settle[side] = 0.0
            elif self._airborne[side]:
                self._settle[side] = self._settle[side] + dt if speed < SETTLE_SPEED else 0.0
                if self._settle[side] >= SETTLE_TIME:
                    self._airborne[side] = False
                    self.landings.append(Landing(side, w.time, x, y, yaw))
        if loaded[0] != loaded[1]:
            stance = 0 if loaded[0] else 1
            self.single_support_ticks += 1
            cop = cops[stance]
            if cop is not None and polygon_margin(cop, w.sole_corners(stance)) > EDGE_BAND:
                self.zmp_inside_ticks += 1
        h = w.pelvis_height()
        if h < self.min_pelvis_height:
            self.min_pelvis_height = h
        if not self.fell and w.fallen():
            self.fell = True
            self.fell_at = w.time

    @property
    def zmp_inside_ratio(self) -> float:
        return self.zmp_inside_ticks / self.single_support_ticks if self.single_support_ticks else 1.0
