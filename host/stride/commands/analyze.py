"""`stride analyze`: offline inverse-dynamics analysis of a motion (CSV of root pose and
joint angles over time) with the firmware's own dynamics code (through libstride.so):
per row dynamic and static joint torque, required ground wrench, ZMP, support state and
strength violations; optionally a JSON summary. Shows excess torque, imbalance and steps
that are too long before the robot tries them."""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..fileio import atomic_write
from ..cli import UserError

BASE_COLS = ("base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz")
CONTACT_COLS = ("contact_left", "contact_right")
QUAT_TOL = 1e-2          # |q| may differ from 1 by this much (rounding in the file); then normalised
CONTACT_HEIGHT = 0.005   # m: a sole whose lowest corner is this close to the floor is in contact
GRF_COLS = ("grf_fx", "grf_fy", "grf_fz", "grf_nx", "grf_ny", "grf_nz")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("analyze", help="inverse dynamics of a motion: torques, ground wrench, ZMP, violations",
                       description="Analyse a motion CSV (t, base pose, one column per joint) with the firmware's "
                                   "inverse dynamics and write per-row torques, ground wrench, ZMP, support and "
                                   "strength violations.")
    p.add_argument("--model", required=True, help="model folder (models/NAME) or its robot.yaml")
    p.add_argument("--motion", required=True, type=Path, help="input CSV")
    p.add_argument("--out", required=True, type=Path, help="output CSV")
    p.add_argument("--derivatives", choices=("backward", "central"), default="backward",
                   help="velocity/acceleration stencil: backward = causal, as on the board (default); "
                        "central = offline, one sample of look-ahead")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.set_defaults(func=run)


@dataclass
class Motion:
    t: np.ndarray          # T
    base_p: np.ndarray     # T x 3
    base_R: np.ndarray     # T x 3 x 3
    q: np.ndarray          # T x n, in the model's joint order
    contact: np.ndarray | None  # T x 2 (0/1) or None


def quat_to_R(w: float, x: float, y: float, z: float) -> np.ndarray:
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def read_motion(path: Path, joint_names: list[str]) -> Motion:
    """Parse and check the motion CSV; any problem raises UserError naming row and column.
    Rows are counted from 1 for the first data row; the file line is given too."""
    try:
        f = path.open(newline="")
    except OSError as exc:
        raise UserError(f"{path}: cannot read: {exc.strerror}") from None
    with f:
        reader = csv.reader(f)
        header = next(reader, None)
        if not header:
            raise UserError(f"{path}: empty file (expected a header row)")
        header = [h.strip() for h in header]
        known = {"t", *BASE_COLS, *CONTACT_COLS, *joint_names}
        for c, name in enumerate(header):
            if name not in known:
                raise UserError(f"{path}: header, column {c + 1} '{name}': unknown column "
                                f"(expected t, {', '.join(BASE_COLS)}, the joint names, optionally "
                                f"{', '.join(CONTACT_COLS)})")
            if header.index(name) != c:
                raise UserError(f"{path}: header, column {c + 1} '{name}': appears twice")
        for name in ("t", *BASE_COLS, *joint_names):
            if name not in header:
                raise UserError(f"{path}: header: missing column '{name}'")
        has_contact = [c in header for c in CONTACT_COLS]
        if any(has_contact) and not all(has_contact):
            missing = CONTACT_COLS[has_contact.index(False)]
            raise UserError(f"{path}: header: '{missing}' missing (give both contact columns or neither)")
        col = {name: i for i, name in enumerate(header)}
        rows: list[list[float]] = []
        lines: list[int] = []
        for rec in reader:
            if not rec or all(not x.strip() for x in rec):
                continue
            r, ln = len(rows) + 1, reader.line_num
            if len(rec) != len(header):
                raise UserError(f"{path}: row {r} (line {ln}): {len(rec)} fields, the header has {len(header)}")
            vals = []
            for c, x in enumerate(rec):
                try:
                    v = float(x)
                except ValueError:
                    raise UserError(f"{path}: row {r} (line {ln}), column '{header[c]}': "
                                    f"'{x.strip()}' is not a number") from None
                if not math.isfinite(v):
                    raise UserError(f"{path}: row {r} (line {ln}), column '{header[c]}': "
                                    f"'{x.strip()}' is not a finite number")
                vals.append(v)
            rows.append(vals)
            lines.append(ln)
    if len(rows) < 3:
        raise UserError(f"{path}: {len(rows)} data rows; at least 3 are needed for velocities and accelerations")
    a = np.array(rows, dtype=np.float64)
    t = a[:, col["t"]]
    for r in range(1, len(t)):
        if not t[r] > t[r - 1]:
            raise UserError(f"{path}: row {r + 1} (line {lines[r]}), column 't': {t[r]:g} is not after the "
                            f"previous row's {t[r - 1]:g} (time must increase strictly)")
    quat = a[:, [col[c] for c in BASE_COLS[3:]]]
    norms = np.linalg.norm(quat, axis=1)
    for r, nq in enumerate(norms):
        if abs(nq - 1.0) > QUAT_TOL:
            raise UserError(f"{path}: row {r + 1} (line {lines[r]}), columns 'base_qw'..'base_qz': quaternion "
                            f"norm {nq:.4g} is not 1 (within {QUAT_TOL:g})")
    quat /= norms[:, None]
    R = np.array([quat_to_R(*qq) for qq in quat])
    contact = None
    if all(has_contact):
        contact = a[:, [col[c] for c in CONTACT_COLS]]
        for r, row in enumerate(contact):
            for s in range(2):
                if row[s] not in (0.0, 1.0):
                    raise UserError(f"{path}: row {r + 1} (line {lines[r]}), column '{CONTACT_COLS[s]}': "
                                    f"{row[s]:g} is not 0 or 1")
    q = a[:, [col[j] for j in joint_names]]
    return Motion(t, a[:, [col[c] for c in BASE_COLS[:3]]], R, q, contact)


def infer_contact(soles_z: np.ndarray) -> np.ndarray:
    """Contact from foot height: a foot touches when its lowest sole corner is within
    CONTACT_HEIGHT of the floor, the floor being the lowest any sole corner gets."""
    floor = float(soles_z.min())
    return (soles_z <= floor + CONTACT_HEIGHT).astype(np.float64)


def support_name(contact_row: np.ndarray) -> str:
    left, right = bool(contact_row[0] > 0.5), bool(contact_row[1] > 0.5)
    return "both" if left and right else ("left" if left else ("right" if right else "none"))


def _write_csv(path: Path, header: list[str], rows: list[list[str]]) -> None:
    def write(f) -> None:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    atomic_write(path, write)


def analyze(model_path: str, motion_path: Path, derivatives: str = "backward"):
    """Run the analysis; returns (header, rows as strings, summary dict)."""
    from ..core import CoreModel, pose_to12
    from ..dynamics import BaseMotion, Dynamics, derivatives_series
    from ..model import ModelError, compiler, load_robot

    try:
        robot = load_robot(model_path)
        core = CoreModel(compiler.pack(robot))
    except ModelError as exc:
        raise UserError(str(exc)) from None
    except FileNotFoundError as exc:
        raise UserError(str(exc)) from None
    names = robot.joint_names
    motion = read_motion(Path(motion_path), names)
    dyn = Dynamics(core)
    T = len(motion.t)
    base12 = np.array([pose_to12(motion.base_R[r], motion.base_p[r]) for r in range(T)])
    qd, qdd, base_motion = derivatives_series(motion.t, motion.q, base12, central=(derivatives == "central"))

    if motion.contact is None:
        soles_z = np.zeros((T, 2))
        for r in range(T):
            for s in range(2):
                soles_z[r, s] = corners_min_z(core, robot, motion.base_R[r], motion.base_p[r], motion.q[r], s)
        contact = infer_contact(soles_z)
    else:
        contact = motion.contact

    header = (["t"] + [f"tau:{j}" for j in names] + [f"tau_static:{j}" for j in names] + list(GRF_COLS)
              + ["zmp_x", "zmp_y", "support"] + [f"violation:{j}" for j in names])
    rows: list[list[str]] = []
    peak = np.zeros(len(names))
    peak_t = np.zeros(len(names))
    viol_frames = 0
    viol_per_joint = np.zeros(len(names), dtype=int)
    outside = 0
    outside_t: list[float] = []
    support_count = {"left": 0, "right": 0, "both": 0, "none": 0}
    max_excess = np.zeros(len(names))
    for r in range(T):
        sup = support_name(contact[r])
        support_count[sup] += 1
        res = dyn.tick(motion.base_R[r], motion.base_p[r], motion.q[r], qd[r], qdd[r],
                       base=BaseMotion.from12(base_motion[r]), support=sup)
        viol, excess = dyn.strength_check(motion.q[r], qd[r], res.tau, tau_static=res.tau_static)
        if viol.any():
            viol_frames += 1
            viol_per_joint += viol
            max_excess = np.maximum(max_excess, excess)
        better = np.abs(res.tau) > np.abs(peak)
        peak = np.where(better, res.tau, peak)
        peak_t = np.where(better, motion.t[r], peak_t)
        if sup != "none" and res.zmp_valid and res.zmp_margin < 0.0:
            outside += 1
            if len(outside_t) < 20:
                outside_t.append(float(motion.t[r]))
        zmp = res.zmp if res.zmp_valid else (math.nan, math.nan)
        rows.append([_fmt(motion.t[r])] + [_fmt(x) for x in res.tau] + [_fmt(x) for x in res.tau_static]
                    + [_fmt(x) for x in res.ground] + [_fmt(zmp[0]), _fmt(zmp[1]), sup]
                    + [str(int(v)) for v in viol])
    summary = {
        "model": robot.name,
        "motion": str(motion_path),
        "rows": T,
        "duration_s": float(motion.t[-1] - motion.t[0]),
        "derivatives": derivatives,
        "contact": "given" if motion.contact is not None else "inferred from foot height",
        "support_frames": support_count,
        "peak_torque": {j: {"tau": float(peak[k]), "t": float(peak_t[k])} for k, j in enumerate(names)},
        "violation_frames": viol_frames,
        "violations": {j: {"frames": int(viol_per_joint[k]), "max_excess": float(max_excess[k])}
                       for k, j in enumerate(names) if viol_per_joint[k] > 0},
        "zmp_outside_support_frames": outside,
        "zmp_outside_support_t": outside_t,
    }
    return header, rows, summary


def corners_min_z(core, robot, R, p, q, side: int) -> float:
    """Lowest sole corner of a foot in the world."""
    _, _, soles = core.fk(R, p, q)
    Rs, ps = soles[side]
    s = robot.soles["left" if side == 0 else "right"]
    hl, hw = 0.5 * s.length, 0.5 * s.width
    corners = [ps + Rs @ np.array([x, y, 0.0]) for x in (-hl, hl) for y in (-hw, hw)]
    return float(min(c[2] for c in corners))


def _fmt(x: float) -> str:
    return "nan" if isinstance(x, float) and math.isnan(x) else f"{float(x):.6g}"


def run(args: argparse.Namespace) -> int:
    header, rows, summary = analyze(args.model, args.motion, args.derivatives)
    _write_csv(args.out, header, rows)
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
    else:
        worst = max(summary["peak_torque"].items(), key=lambda kv: abs(kv[1]["tau"]))
        print(f"analyzed {summary['rows']} rows ({summary['duration_s']:.3f} s) of {args.motion} -> {args.out}: "
              f"peak |tau| {abs(worst[1]['tau']):.3f} N.m at {worst[0]}, "
              f"{summary['violation_frames']} frames with violations, "
              f"{summary['zmp_outside_support_frames']} with the ZMP outside the support polygon")
    return 0
