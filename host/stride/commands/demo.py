"""`stride demo` (run by `make demo`): the kinematic demo of the reference robot through
the firmware's own C code: a standing pose solved by leg IK, its centre of mass over the
support polygon, and a sweep of sole targets showing reach and limits. The MuJoCo walking
demo replaces it when the simulation lands."""

from __future__ import annotations

import argparse

import numpy as np

from ..cli import UserError
from ..core import CoreModel
from ..model import ModelError, load_robot
from ..model.compiler import pack
from ..native import REPO_ROOT


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="kinematic demo of a model (standing pose, leg IK sweep)")
    p.add_argument("--model", default=str(REPO_ROOT / "models" / "ref_biped"))
    p.set_defaults(func=run)


def standing_pose(robot, core: CoreModel, pelvis_height: float) -> tuple[np.ndarray, list]:
    """Joint angles with both soles flat, side by side at the nominal width, under a level
    pelvis at the given height (pelvis frame: soles at z = -height)."""
    q = np.array([j.q_rest * 0.0 for j in robot.joints])
    rows = []
    for side, name in ((0, "left"), (1, "right")):
        R0, p0 = core.leg_fk(side, np.zeros(6))
        target = np.array([p0[0], p0[1], -pelvis_height])
        status, q6 = core.leg_ik(side, np.eye(3), target)
        if status != "ok":
            raise UserError(f"{name} leg cannot stand at pelvis height {pelvis_height:.3f} m: {status}")
        q[core.legs[side]] = q6
        rows.append((name, target, q6))
    return q, rows


def run(args: argparse.Namespace) -> int:
    try:
        robot = load_robot(args.model)
        core = CoreModel(pack(robot))
    except ModelError as exc:
        raise UserError(str(exc)) from None
    h = robot.gait["pelvis_height"]
    print(f"Stride kinematic demo: {robot.name}, {len(robot.joints)} joints, {robot.total_mass:.2f} kg "
          f"(firmware/core via libstride.so)\n")
    q, rows = standing_pose(robot, core, h)
    print(f"Standing pose, pelvis {h * 1000:.0f} mm above the soles:")
    names = [robot.joints[j].name for j in core.legs[0]] + [robot.joints[j].name for j in core.legs[1]]
    for name, qi in zip(names, np.concatenate([r[2] for r in rows])):
        print(f"  {name:<16s} {np.degrees(qi):+7.2f} deg")
    bodies, com, soles = core.fk(np.eye(3), np.array([0.0, 0.0, h]), q)
    half_len = robot.soles["left"].length / 2
    xs = [s[1][0] for s in soles]
    ys = [s[1][1] for s in soles]
    w = robot.soles["left"].width / 2
    inside = (min(xs) - half_len <= com[0] <= max(xs) + half_len) and (min(ys) - w <= com[1] <= max(ys) + w)
    print(f"  centre of mass ({com[0] * 1000:+.1f}, {com[1] * 1000:+.1f}, {com[2] * 1000:.1f}) mm, "
          f"{'inside' if inside else 'OUTSIDE'} the support polygon "
          f"x [{(min(xs) - half_len) * 1000:+.0f}, {(max(xs) + half_len) * 1000:+.0f}] "
          f"y [{(min(ys) - w) * 1000:+.0f}, {(max(ys) + w) * 1000:+.0f}] mm")
    print(f"  soles at z = {soles[0][1][2] * 1000:.2f} / {soles[1][1][2] * 1000:.2f} mm (target 0)\n")

    print("Left leg IK sweep (sole target relative to the standing one; FK(IK) error):")
    print(f"  {'dx mm':>6s} {'dz mm':>6s}  {'result':<14s} {'hip_pitch':>9s} {'knee':>7s} {'ankle_p':>7s}  err um")
    base = rows[0][1]
    for dz in (0.0, 0.04, 0.08):
        for dx in (-0.12, -0.06, 0.0, 0.06, 0.12):
            t = base + np.array([dx, 0.0, dz])
            status, q6 = core.leg_ik(0, np.eye(3), t)
            if status == "ok":
                _, p = core.leg_fk(0, q6)
                err = np.linalg.norm(p - t) * 1e6
                print(f"  {dx * 1000:+6.0f} {dz * 1000:+6.0f}  {status:<14s} {np.degrees(q6[2]):+9.1f} "
                      f"{np.degrees(q6[3]):+7.1f} {np.degrees(q6[4]):+7.1f}  {err:6.2f}")
            else:
                print(f"  {dx * 1000:+6.0f} {dz * 1000:+6.0f}  {status:<14s}")
    return 0
