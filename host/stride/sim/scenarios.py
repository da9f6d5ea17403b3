"""The shipped simulation scenarios and the script language they are written in.

A script is a list of console commands (the `stride console` syntax, run through the same
operations) plus a few lines the simulator itself understands:
    wait SECONDS                   let simulated time pass
    wait-idle [TIMEOUT]            until the board stands with nothing queued (default 60 s)
    world-load LINK MASS X Y Z     a real mass in the physics, fixed to LINK at (X, Y, Z) m
    world-force LINK FX FY FZ      a steady force (N, world axes) on LINK in the physics
    world-push LINK FX FY FZ SEC   the same for SEC seconds
World lines change only the physics; a user declares loads and forces to the firmware
with `load` and `force`, exactly as on hardware. Scenarios are generated from the model's
gait defaults (step length, width), so they scale to any robot of the class."""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..model.spec import RobotDescription
from ..model.urdf import parse_floats, parse_origin

SCENARIOS = ("straight", "arc", "s-curve", "turn-in-place", "lateral", "backward", "mixed",
             "load-15", "load-30", "load-45", "load-60", "wind", "carry", "carry-arc")


def _steps(robot: RobotDescription, n: int, direction: float = 1.0) -> list[str]:
    L = robot.gait["step_length"] * direction
    w = robot.gait["step_width"] / 2.0
    lines = []
    for i in range(1, n + 1):
        left = i % 2 == 1
        lines.append(f"step {i * L:.4f} {w if left else -w:.4f} 0 --foot {'left' if left else 'right'}")
    return lines


BACKPACK_BEHIND = 0.05   # m: the backpack's centre behind the torso's back


def _torso_box_back(robot: RobotDescription) -> tuple[float, float] | None:
    """The torso link's box geometry (collision first, else visual): the x of its backmost
    corner and the height of its centre, torso frame; None without a box."""
    link = robot.urdf.links.get(robot.bodies[robot.torso_body].links[0])
    if link is None:
        return None
    for tag in ("collision", "visual"):
        backs, heights = [], []
        for el in link.findall(tag):
            box = el.find("geometry/box")
            if box is None or box.get("size") is None:
                continue
            where = f"link '{link.get('name')}' {tag} box"
            size = parse_floats(box.get("size"), 3, where)
            R, xyz = parse_origin(el.find("origin"), where)
            corners = [xyz + R @ (size / 2 * np.array(c)) for c in itertools.product((-1, 1), repeat=3)]
            backs.append(min(c[0] for c in corners))
            heights.append(xyz[2])
        if backs:
            i = int(np.argmin(backs))
            return backs[i], heights[i]
    return None


def backpack_position(robot: RobotDescription) -> tuple[float, float, float]:
    """Where the load-N scenarios' backpack sits on the torso (torso frame, m): its centre
    BACKPACK_BEHIND behind the back of the torso's box, at the box's mid height. A torso
    without box geometry: that far behind the torso's centre of mass, at its height."""
    back = _torso_box_back(robot)
    if back is not None:
        return (float(back[0]) - BACKPACK_BEHIND, 0.0, float(back[1]))
    c = robot.bodies[robot.torso_body].inertial.com
    return (float(c[0]) - BACKPACK_BEHIND, 0.0, float(c[2]))


def script(name: str, robot: RobotDescription) -> list[str]:
    if name not in SCENARIOS:
        raise KeyError(f"unknown scenario '{name}' (known: {', '.join(SCENARIOS)})")
    torso = robot.bodies[robot.torso_body].name
    L = robot.gait["step_length"]
    head = ["torque on", "stand", "wait-idle 10", "wait 0.5"]
    tail = ["wait-idle 90"]
    if name == "straight":
        body = _steps(robot, 12)
    elif name == "backward":
        body = _steps(robot, 6, -0.6)   # backward steps are shorter than forward ones
    elif name in ("arc", "carry-arc"):
        R = 16 * L / math.pi * 2 / 2   # a quarter circle about 8 strides long
        pts = [(R * math.sin(a), R - R * math.cos(a)) for a in [i * math.pi / 2 / 7 for i in range(8)]]
        body = ["path " + " ".join(f"{x:.4f},{y:.4f}" for x, y in pts) + f" --yaw {math.pi / 2:.4f}"]
        if name == "carry-arc":   # a box held in front of the torso, 10 % of body mass
            m = 0.1 * robot.total_mass
            body = [f"world-load {torso} {m:.4f} 0.08 0 0.05",
                    f"load 0 {robot.torso_body} {m:.4f} --offset 0.08 0 0.05"] + body
    elif name == "s-curve":
        D = 12 * L
        pts = [(D * i / 7, 0.15 * D * math.sin(2 * math.pi * i / 7)) for i in range(8)]
        body = ["path " + " ".join(f"{x:.4f},{y:.4f}" for x, y in pts)]
    elif name == "turn-in-place":
        body = [f"walk-to 0 0 {math.pi:.4f}"]
    elif name == "lateral":
        d = 3 * robot.gait["step_width"]
        body = [f"walk-to 0 {d:.4f} 0", "wait-idle 60", "walk-to 0 0 0"]
    elif name == "mixed":
        body = [f"walk-to {4 * L:.4f} 0 0", f"walk-to {4 * L:.4f} {robot.gait['step_width']:.4f} 0",
                f"walk-to {4 * L:.4f} {robot.gait['step_width']:.4f} {math.pi / 2:.4f}",
                f"walk-to {2 * L:.4f} {robot.gait['step_width']:.4f} {math.pi / 2:.4f}"]
    elif name.startswith("load-"):
        share = int(name.split("-")[1]) / 100.0
        m = share * robot.total_mass
        # a backpack 5 cm behind the torso's back, declared to the firmware as a user would
        pos = backpack_position(robot)
        # walked to a goal 12 default steps ahead, so comfort control may shorten the steps
        # (explicit footprints are always reached as given)
        body = [f"world-load {torso} {m:.4f} {pos[0]:.4f} {pos[1]:.4f} {pos[2]:.4f}",
                f"load 0 {robot.torso_body} {m:.4f} --offset {pos[0]:.4f} {pos[1]:.4f} {pos[2]:.4f}",
                f"walk-to {12 * L:.4f} 0 0"]
    elif name == "wind":
        f = 0.03 * robot.total_mass * 9.81
        body = [f"world-force {torso} 0 {f:.3f} 0", f"force 0 {robot.torso_body} 0 {f:.3f} 0"] + _steps(robot, 12)
    else:  # carry: a box held in front of the torso, in a lighter wind
        m = 0.1 * robot.total_mass
        f = 0.02 * robot.total_mass * 9.81
        body = [f"world-load {torso} {m:.4f} 0.08 0 0.05", f"load 0 {robot.torso_body} {m:.4f} --offset 0.08 0 0.05",
                f"world-force {torso} 0 {f:.3f} 0", f"force 1 {robot.torso_body} 0 {f:.3f} 0"] + _steps(robot, 12)
    return head + body + tail


def world_loads(lines: list[str]) -> list[dict]:
    """Load carriers the world must have before it is compiled (from world-load lines)."""
    out = []
    for line in lines:
        parts = line.split()
        if parts and parts[0] == "world-load":
            link, mass, x, y, z = parts[1], float(parts[2]), *map(float, parts[3:6])
            out.append({"link": link, "mass": mass, "offset": [x, y, z]})
    return out
