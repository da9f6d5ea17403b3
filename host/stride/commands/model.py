"""`stride model compile|info`: turn a robot description (URDF + YAML) into the firmware's
model table, or summarise one."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..cli import UserError
from ..model import ModelError, load_robot
from ..model import compiler
from ..model.stance import stance_warnings
from ..native import REPO_ROOT


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("model", help="compile or inspect a robot description")
    msub = p.add_subparsers(dest="model_command", metavar="ACTION", required=True)
    c = msub.add_parser("compile", help="URDF + robot.yaml -> firmware model table (C source) and model file")
    c.add_argument("path", help="model folder (models/NAME) or its robot.yaml")
    c.add_argument("--c-out", type=Path, help="C source to write (default firmware/models/NAME.c)")
    c.add_argument("--blob-out", type=Path, help="model file for `stride_fw --model` (default build/models/NAME.stridemodel)")
    c.add_argument("--no-c", action="store_true", help="write only the model file")
    c.set_defaults(func=run_compile)
    i = msub.add_parser("info", help="print the joints, bodies and gait defaults of a description")
    i.add_argument("path")
    i.set_defaults(func=run_info)


def compile_robot(path: str | Path) -> tuple:
    """Load, pack and validate with the firmware's own loader. Returns (robot, blob)."""
    robot = load_robot(path)
    blob = compiler.pack(robot)
    try:
        from ..core import CoreModel
        CoreModel(blob)
    except ModelError as exc:
        # name the element the firmware's loader pointed at (a body for mass errors)
        elem, status = getattr(exc, "element", -1), getattr(exc, "status", 0)
        what = ""
        if status == 9 and 0 <= elem < len(robot.bodies):
            what = f"link '{robot.bodies[elem].name}': "
        elif 0 <= elem < len(robot.joints):
            what = f"joint '{robot.joints[elem].name}': "
        raise ModelError(f"{what}{exc}") from None
    except FileNotFoundError:
        print("stride model: note: libstride.so not built yet; firmware-side checks skipped", file=sys.stderr)
    return robot, blob


def _warn_stance(robot) -> None:
    """The one-foot stiffness check (model.stance), on the firmware's own kinematics."""
    try:
        warnings = stance_warnings(robot)
    except FileNotFoundError:
        return   # libstride.so not built yet: compile_robot has said so
    for w in warnings:
        print(f"stride model: warning: {w}", file=sys.stderr)


def run_compile(args: argparse.Namespace) -> int:
    try:
        robot, blob = compile_robot(args.path)
    except ModelError as exc:
        raise UserError(str(exc)) from None
    c_out = None if args.no_c else (args.c_out or compiler.default_c_path(REPO_ROOT, robot))
    blob_out = args.blob_out or compiler.default_blob_path(REPO_ROOT, robot)
    compiler.write_outputs(robot, blob, c_out, blob_out)
    print(f"model {robot.name}: {len(robot.joints)} joints, {len(robot.bodies)} bodies, "
          f"{robot.total_mass:.3f} kg, {len(blob)} bytes")
    if c_out:
        print(f"  C table: {c_out}")
    print(f"  model file: {blob_out}")
    _warn_stance(robot)
    return 0


def run_info(args: argparse.Namespace) -> int:
    try:
        robot = load_robot(args.path)
    except ModelError as exc:
        raise UserError(str(exc)) from None
    print(f"{robot.name}: {len(robot.joints)} joints, total mass {robot.total_mass:.3f} kg")
    for j in robot.joints:
        jt = j.body.joint
        print(f"  {j.index:2d} {j.name:<18s} id {j.servo.id:3d} {j.servo.model:<11s} "
              f"[{jt.lower:+.2f}, {jt.upper:+.2f}] rad  strength +{j.strength_pos.c[0]:.2f}/-{j.strength_neg.c[0]:.2f} N.m")
    for k, v in robot.gait.items():
        print(f"  gait.{k} = {v:g}")
    _warn_stance(robot)
    return 0
