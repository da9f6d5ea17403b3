"""`stride plan`: run the firmware's gait generator offline (through the Python binding) on
a walking request and write the generated motion in the motion CSV format `stride analyze`
reads, plus the footprints taken. File formats: docs/gait.md."""

from __future__ import annotations

import argparse
import csv
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..fileio import atomic_write
from ..cli import UserError

if TYPE_CHECKING:
    from ..core import CoreModel

MAX_TIME_S = 3600.0


@dataclass
class FootprintRow:
    line: int
    seq: int
    foot: str
    x: float
    y: float
    yaw: float
    duration: float = 0.0
    clearance: float = 0.0


@dataclass
class Refusal:
    where: str      # "footprint file line 4 (seq 3)", "planned step seq 7", ...
    reason: str     # status name
    text: str       # human explanation


@dataclass
class PlanResult:
    columns: list[str]
    rows: np.ndarray
    steps: list[tuple[int, str, float, float, float, str]]
    refusals: list[Refusal] = field(default_factory=list)
    events: list = field(default_factory=list)


def _num(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise UserError(f"{what}: '{text}' is not a number") from None
    if not math.isfinite(v):
        raise UserError(f"{what}: '{text}' is not a finite number")
    return v


def _csv_rows(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header (lower-case) and data rows with their line numbers; '#' lines and blank lines skipped."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise UserError(f"{path}: {exc.strerror}") from None
    header: list[str] | None = None
    rows: list[tuple[int, list[str]]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        cells = [c.strip() for c in next(csv.reader([raw]))]
        if header is None:
            header = [c.lower() for c in cells]
            continue
        if len(cells) != len(header):
            raise UserError(f"{path}:{lineno}: {len(cells)} values, the header has {len(header)} columns")
        rows.append((lineno, cells))
    if header is None:
        raise UserError(f"{path}: empty file (expected a header line)")
    return header, rows


def read_footprints(path: Path) -> list[FootprintRow]:
    """Footprints file: CSV with columns foot,x,y,yaw and optional seq,duration,clearance."""
    header, rows = _csv_rows(path)
    need = ("foot", "x", "y", "yaw")
    known = set(need) | {"seq", "duration", "clearance"}
    for c in header:
        if c not in known:
            raise UserError(f"{path}: unknown column '{c}' (columns: foot, x, y, yaw, optional seq, duration, clearance)")
    for c in need:
        if c not in header:
            raise UserError(f"{path}: missing column '{c}'")
    out = []
    for i, (lineno, cells) in enumerate(rows):
        d = dict(zip(header, cells))
        foot = d["foot"].lower()
        if foot not in ("left", "right", "auto", "l", "r"):
            raise UserError(f"{path}:{lineno}: column foot: '{d['foot']}' is not left, right or auto")
        foot = {"l": "left", "r": "right"}.get(foot, foot)
        seq = int(_num(d["seq"], f"{path}:{lineno}: column seq")) if "seq" in d else i
        if seq < 0 or seq >= 0xFFFFFFFF:
            raise UserError(f"{path}:{lineno}: column seq: {seq} outside 0..4294967294")
        out.append(FootprintRow(lineno, seq, foot, *(_num(d[k], f"{path}:{lineno}: column {k}") for k in ("x", "y", "yaw")),
                                duration=_num(d.get("duration", "0") or "0", f"{path}:{lineno}: column duration"),
                                clearance=_num(d.get("clearance", "0") or "0", f"{path}:{lineno}: column clearance")))
    if not out:
        raise UserError(f"{path}: no footprints")
    return out


def read_path(path: Path, max_points: int) -> np.ndarray:
    """Path file: CSV with columns x,y: the spline's control points in order (world, m)."""
    header, rows = _csv_rows(path)
    if header != ["x", "y"]:
        raise UserError(f"{path}: the header must be 'x,y' (got '{','.join(header)}')")
    pts = [[_num(c[0], f"{path}:{ln}: column x"), _num(c[1], f"{path}:{ln}: column y")] for ln, c in rows]
    if len(pts) < 2:
        raise UserError(f"{path}: a path needs at least 2 control points, got {len(pts)}")
    if len(pts) > max_points:
        raise UserError(f"{path}: {len(pts)} control points, more than the firmware's {max_points}")
    return np.array(pts, dtype=np.float64)


def quat_from_R(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix."""
    R = np.asarray(R, dtype=np.float64)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


def load_model(path: str | Path) -> tuple["CoreModel", list[str]]:
    """(CoreModel, joint names) from a model folder (compiled here) or a .stridemodel file."""
    from ..core import CoreModel
    from ..model import ModelError, compiler, load_robot
    p = Path(path)
    try:
        robot = load_robot(p)
        model = CoreModel(compiler.pack(robot))
    except ModelError as exc:
        raise UserError(str(exc)) from None
    return model, robot.joint_names


def plan(model: "CoreModel", joint_names: list[str], *, walk_to: tuple[float, float, float] | None = None,
         footprints: list[FootprintRow] | None = None, path: np.ndarray | None = None,
         velocity: tuple[float, float, float] | None = None, duration: float = 0.0,
         params: dict[str, float] | None = None, from_rest: bool = False, max_time: float = MAX_TIME_S) -> PlanResult:
    """Run the generator on one request; return the motion rows, steps and any refusals."""
    from ..gait import Gait, status_text
    g = Gait(model, standing=not from_rest)
    for k, v in (params or {}).items():
        try:
            g.set_param(k, v)
        except (KeyError, ValueError) as exc:
            raise UserError(str(exc.args[0])) from None
    chunks = []
    refusals: list[Refusal] = []
    max_ticks = int(max_time * g.rate)
    ticks = 0

    def run(n: int, until_idle: int = 0):
        nonlocal ticks
        r = g.run(n, until_idle=until_idle)
        chunks.append(r)
        ticks += len(r)
        return r

    if from_rest:
        if not g.stand_up():
            raise UserError("--from-rest: the standing pose is out of the legs' reach with these parameters")
        while g.mode != "standing" and ticks < max_ticks:
            run(int(g.rate))
    if walk_to is not None:
        st = g.walk_to(*walk_to)
        if st != "ok":
            raise UserError(f"--walk-to: {status_text(g.lib, st)}")
    elif path is not None:
        st = g.follow_path(path)
        if st != "ok":
            raise UserError(f"--path: {status_text(g.lib, st)} (repeated or non-finite points?)")
    elif velocity is not None:
        st = g.walk_velocity(*velocity)
        if st != "ok":
            raise UserError(f"--velocity: {status_text(g.lib, st)}")
        run(max(1, int(round(duration * g.rate))))
        g.stop()
    elif footprints is not None:
        pending = list(footprints)
        while pending and ticks < max_ticks:
            fp = pending[0]
            st = g.push(fp.x, fp.y, fp.yaw, fp.foot, fp.seq, fp.duration, fp.clearance)
            if st == "queue_full":
                run(int(g.rate) // 4 or 1)
                continue
            pending.pop(0)
            if st != "ok":
                refusals.append(Refusal(f"footprint file line {fp.line} (seq {fp.seq})", st, status_text(g.lib, st)))
    while ticks < max_ticks:
        r = run(min(int(10 * g.rate), max_ticks - ticks), until_idle=1)
        if g.idle and len(r) and r.mode[-1] == 2:
            break
    if from_rest and g.sit_down():
        while g.mode != "rest" and ticks < max_ticks:
            run(int(g.rate))
    events = g.events()
    steps = []
    for e in events:
        seq = -1 if e.seq == 0xFFFFFFFF else e.seq
        if e.kind == "step_done":
            steps.append((seq, e.foot, *e.requested, e.primitive))
        elif e.kind == "rejected":
            refusals.append(Refusal(f"step seq {seq} (refused when it was due)", e.status, status_text(g.lib, e.status)))
        elif e.kind == "plan_failed":
            refusals.append(Refusal(f"planned step seq {seq} ({e.foot} foot to {e.requested[0]:.3f}, {e.requested[1]:.3f})",
                                    e.status, "no feasible step found: " + status_text(g.lib, e.status)))
        elif e.kind == "ik_hold":
            refusals.append(Refusal(f"tick {e.tick}", e.status, "no reachable pose: targets held"))
    if ticks >= max_ticks and not g.idle:
        refusals.append(Refusal("request", "timeout", f"not finished after {max_time:g} s of walking"))
    # motion rows
    columns = ["t", "base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz", *joint_names,
               "contact_left", "contact_right"]
    n = len(joint_names)
    out = []
    for r in chunks:
        for i in range(len(r)):
            R = r.base[i, :9].reshape(3, 3)
            out.append([r.t[i], *r.base[i, 9:12], *quat_from_R(R), *r.q[i, :n],
                        float(r.support[i] & 1 != 0), float(r.support[i] & 2 != 0)])
    return PlanResult(columns, np.array(out, dtype=np.float64).reshape(-1, len(columns)), steps, refusals, events)


def write_motion(path: Path, res: PlanResult) -> None:
    def w(fh):
        wr = csv.writer(fh)
        wr.writerow(res.columns)
        for row in res.rows:
            wr.writerow([f"{row[0]:.6f}"] + [f"{v:.7g}" for v in row[1:-2]] + [int(row[-2]), int(row[-1])])
    atomic_write(path, w)


def write_steps(path: Path, res: PlanResult) -> None:
    def w(fh):
        wr = csv.writer(fh)
        wr.writerow(["sequence", "foot", "x", "y", "yaw", "primitive"])
        for seq, foot, x, y, yaw, prim in res.steps:
            wr.writerow([seq, foot, f"{x:.6f}", f"{y:.6f}", f"{yaw:.6f}", prim])
    atomic_write(path, w)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="generate a walk offline with the firmware's gait generator",
                       description="Run the firmware gait generator on a request and write the motion CSV "
                                   "(see docs/gait.md for the file formats).")
    p.add_argument("--model", required=True, metavar="models/NAME", help="model folder (URDF + robot.yaml)")
    req = p.add_mutually_exclusive_group(required=True)
    req.add_argument("--walk-to", nargs=3, type=float, metavar=("X", "Y", "YAW"), help="goal mid-feet pose, m and rad")
    req.add_argument("--footprints", type=Path, metavar="FILE", help="CSV: foot,x,y,yaw[,seq,duration,clearance]")
    req.add_argument("--path", type=Path, metavar="FILE", help="CSV: x,y spline control points")
    req.add_argument("--velocity", nargs=3, type=float, metavar=("VX", "VY", "WZ"), help="m/s, m/s, rad/s")
    p.add_argument("--duration", type=float, metavar="S", help="seconds to walk at --velocity before stopping")
    p.add_argument("--out", type=Path, required=True, metavar="motion.csv", help="motion CSV to write")
    p.add_argument("--footprints-out", type=Path, metavar="steps.csv", help="CSV of the footprints taken")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="gait parameter (repeatable)")
    p.add_argument("--from-rest", action="store_true", help="stand up from the rest pose first and sit down at the end")
    p.set_defaults(func=run_plan)


def run_plan(args: argparse.Namespace) -> int:
    if args.velocity is not None and (args.duration is None or not math.isfinite(args.duration) or args.duration <= 0):
        raise UserError("--velocity needs --duration S (seconds, > 0)")
    if args.velocity is None and args.duration is not None:
        raise UserError("--duration goes with --velocity")
    params = {}
    for s in args.set:
        if "=" not in s:
            raise UserError(f"--set {s}: expected NAME=VALUE")
        k, v = s.split("=", 1)
        params[k.strip()] = _num(v, f"--set {k}")
    model, names = load_model(args.model)
    from ..gait import Gait  # noqa: F401  (binding set-up errors surface here)
    fps = read_footprints(args.footprints) if args.footprints else None
    pts = read_path(args.path, model.lib.stride_bind_path_max_points()) if args.path else None
    res = plan(model, names, walk_to=args.walk_to, footprints=fps, path=pts, velocity=args.velocity,
               duration=args.duration or 0.0, params=params, from_rest=args.from_rest)
    if res.refusals:
        for r in res.refusals:
            print(f"stride plan: refused: {r.where}: {r.reason}: {r.text}", file=sys.stderr)
        print(f"stride plan: {len(res.refusals)} refused; nothing written", file=sys.stderr)
        return 1
    write_motion(args.out, res)
    if args.footprints_out:
        write_steps(args.footprints_out, res)
    dt = res.rows[1, 0] - res.rows[0, 0] if len(res.rows) > 1 else 0.0
    print(f"planned {len(res.steps)} steps, {len(res.rows) * dt:.2f} s ({len(res.rows)} ticks) -> {args.out}")
    return 0
