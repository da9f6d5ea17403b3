"""`stride demo` (run by `make demo`): the reference robot carries a box along a curved
path in MuJoCo, driven by the unchanged POSIX firmware through the mock servo bus; prints
one row per step (requested vs landed footprint, peak torque ratio, balance vector,
violations) and writes the telemetry log and summary under out/. `--kinematic` prints the
firmware's standing pose and a leg IK sweep instead (no simulation)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from ..cli import UserError
from ..core import CoreModel
from ..model import ModelError, load_robot
from ..model.compiler import pack
from ..native import REPO_ROOT
from ..sim.landings import match_landings


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="the main demo: a simulated walk with a box along a curve")
    p.add_argument("--model", default=str(REPO_ROOT / "models" / "ref_biped"))
    p.add_argument("--scenario", default="carry-arc", help="scenario to walk (default carry-arc)")
    p.add_argument("--out", type=Path, default=REPO_ROOT / "out", help="folder for the log and summary")
    p.add_argument("--kinematic", action="store_true", help="only the kinematic demo (standing pose, IK sweep)")
    p.set_defaults(func=run)


def standing_pose(robot, core: CoreModel, pelvis_height: float) -> tuple[np.ndarray, list]:
    """Joint angles with both soles flat under a level pelvis at the given height."""
    q = np.zeros(len(robot.joints))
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


def kinematic(robot, core: CoreModel) -> None:
    h = robot.gait["pelvis_height"]
    q, rows = standing_pose(robot, core, h)
    print(f"Standing pose, pelvis {h * 1000:.0f} mm above the soles:")
    names = [robot.joints[j].name for j in core.legs[0]] + [robot.joints[j].name for j in core.legs[1]]
    for name, qi in zip(names, np.concatenate([r[2] for r in rows])):
        print(f"  {name:<16s} {np.degrees(qi):+7.2f} deg")
    _, com, soles = core.fk(np.eye(3), np.array([0.0, 0.0, h]), q)
    print(f"  centre of mass ({com[0] * 1000:+.1f}, {com[1] * 1000:+.1f}, {com[2] * 1000:.1f}) mm; soles at "
          f"z = {soles[0][1][2] * 1000:.2f} / {soles[1][1][2] * 1000:.2f} mm\n")
    print("Left leg IK sweep (sole target relative to the standing one; FK(IK) error):")
    print(f"  {'dx mm':>6s} {'dz mm':>6s}  {'result':<14s} {'hip_pitch':>9s} {'knee':>7s} {'ankle_p':>7s}  err um")
    base = rows[0][1]
    for dz in (0.0, 0.04, 0.08):
        for dx in (-0.12, -0.06, 0.0, 0.06, 0.12):
            t = base + np.array([dx, 0.0, dz])
            status, q6 = core.leg_ik(0, np.eye(3), t)
            if status == "ok":
                _, p = core.leg_fk(0, q6)
                print(f"  {dx * 1000:+6.0f} {dz * 1000:+6.0f}  {status:<14s} {np.degrees(q6[2]):+9.1f} "
                      f"{np.degrees(q6[3]):+7.1f} {np.degrees(q6[4]):+7.1f}  {np.linalg.norm(p - t) * 1e6:6.2f}")
            else:
                print(f"  {dx * 1000:+6.0f} {dz * 1000:+6.0f}  {status:<14s}")


def step_table(sess) -> list[dict]:
    """One row per completed step: requested and landed footprint, and what the firmware
    reported while that step was under way."""
    rows = sess.telemetry.rows
    done = sess.steps_done_timed()
    landings = sess.runner.referee.landings
    match = match_landings([(t, int(s["foot"])) for t, s in done], [(l.t, l.side) for l in landings])
    viol = {}
    for _, name, s in rows:
        if name == "StrengthViolation":
            viol.setdefault(int(s["step"]), set()).add(int(s["joint"]))
    out, t_prev = [], 0.0
    for k, ((t, s), i) in enumerate(zip(done, match), start=1):
        side = int(s["foot"])
        land = None if i is None else landings[i]
        window = [(n, v) for tt, n, v in rows if t_prev <= tt <= t]
        ratio = max([v["worst_ratio"] for n, v in window if n == "Heartbeat"] or [0.0])
        bal = [math.hypot(v["bx"], v["by"]) for n, v in window if n == "Balance" and "bx" in v]
        out.append({"step": k, "foot": "left" if side == 0 else "right", "x": s["x"], "y": s["y"],
                    "yaw": s["heading"], "landed": None if land is None else (land.x, land.y, land.yaw),
                    "peak_torque_ratio": ratio, "balance_Nm": max(bal) if bal else None,
                    "violations": sorted(viol.get(k, []))})
        t_prev = t
    return out


def run(args: argparse.Namespace) -> int:
    try:
        robot = load_robot(args.model)
        core = CoreModel(pack(robot))
    except ModelError as exc:
        raise UserError(str(exc)) from None
    print(f"Stride demo: {robot.name}, {len(robot.joints)} joints, {robot.total_mass:.2f} kg\n")
    if args.kinematic:
        kinematic(robot, core)
        return 0
    from ..sim.session import scenario_session

    print(f"Scenario {args.scenario}: the POSIX firmware walks the MuJoCo robot through the mock servo bus "
          f"(lockstep)\n")
    with scenario_session(args.scenario, robot) as sess:
        summary = sess.run()
        table = step_table(sess)
        args.out.mkdir(parents=True, exist_ok=True)
        sess.write_log(args.out / "demo-telemetry.jsonl")
    print(f"{'step':>4s} {'foot':<5s} {'requested x,y mm  yaw deg':>27s} {'landed x,y mm  yaw deg':>27s} "
          f"{'err mm':>6s} {'torque/strength':>15s} {'|balance| N.m':>13s}  violations")
    for r in table:
        req = f"{r['x'] * 1000:+7.1f},{r['y'] * 1000:+7.1f} {math.degrees(r['yaw']):+6.1f}"
        if r["landed"]:
            lx, ly, lyaw = r["landed"]
            land = f"{lx * 1000:+7.1f},{ly * 1000:+7.1f} {math.degrees(lyaw):+6.1f}"
            err = f"{math.hypot(lx - r['x'], ly - r['y']) * 1000:6.1f}"
        else:
            land, err = f"{'-':>22s}", f"{'-':>6s}"
        bal = f"{r['balance_Nm']:13.3f}" if r["balance_Nm"] is not None else f"{'-':>13s}"
        names = ", ".join(robot.joints[j].name for j in r["violations"]) or "-"
        print(f"{r['step']:4d} {r['foot']:<5s} {req:>27s} {land:>27s} {err} {r['peak_torque_ratio']:15.2f} {bal}  {names}")
    print()
    for k, v in summary.items():
        if k == "comfort_steps":   # per step, in the summary file (the table above has the steps)
            continue
        print(f"{k:>20s}: {v}")
    (args.out / "demo-summary.json").write_text(json.dumps({"summary": summary, "steps": table}, indent=1))
    print(f"\nlog: {args.out / 'demo-telemetry.jsonl'}, summary: {args.out / 'demo-summary.json'}")
    from . import plot

    print(f"plots ({args.out / 'plots'}):")
    plot.run(argparse.Namespace(logs=[args.out / "demo-telemetry.jsonl"], out=args.out / "plots", model=args.model))
    print(f"replayed live: stride dashboard --replay {args.out / 'demo-telemetry.jsonl'}")
    return 1 if summary["fell"] else 0
