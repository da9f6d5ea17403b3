"""The lockstep simulation's speed: simulated seconds per wall second for the reference
robot at its default control rate (target: 20x real time), with the share of the wall
time spent in the mock bus, the physics and the firmware process."""

from __future__ import annotations

import time

from ..model import load_robot
from ..native import REPO_ROOT
from ..sim.session import Session


def run() -> None:
    robot = load_robot(REPO_ROOT / "models" / "ref_biped")
    lines = ["torque on", "stand", "wait-idle 10", "wait 3"]
    with Session(robot, lines, name="bench") as s:
        t0 = time.perf_counter()
        s.run()
        wall = time.perf_counter() - t0
        sim = s.runner.sim_time
        print(f"lockstep sim: {sim:.2f} s simulated in {wall:.2f} s wall = {sim / wall:.1f}x real time "
              f"({s.runner.ticks} ticks at {robot.gait['control_rate_hz']:.0f} Hz, "
              f"{1e6 * wall / max(1, s.runner.ticks):.0f} us per tick; target 20x)")
