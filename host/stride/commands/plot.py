"""`stride plot LOG [LOG...] --out DIR`: PNG figures from telemetry logs (`stride log`,
`stride sim --log`, `stride demo`): per log footprints (table and plan view, requested vs
landed), balance vector, ZMP in the support polygon, torque over strength per joint, the
robot at step ends; the
comfort adaptation over steps when the logs hold Comfort telemetry; the load comparison
when given several logs."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..cli import UserError
from ..model import ModelError, load_robot
from ..native import REPO_ROOT


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="PNG figures (footprints, balance, ZMP, torque/strength, comfort, loads) from logs")
    p.add_argument("logs", nargs="+", type=Path, metavar="LOG", help="telemetry log(s), JSON lines")
    p.add_argument("--out", type=Path, required=True, help="folder for the PNG files")
    p.add_argument("--model", default=str(REPO_ROOT / "models" / "ref_biped"),
                   help="model folder (joint names, sole size, stance width)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..viz import plots
    from ..viz.log import LogError, read_log

    from ..core import CoreModel
    from ..model.compiler import pack
    from ..viz.dashboard import RobotView

    try:
        robot = load_robot(args.model)
        info = plots.RobotInfo.from_robot(robot)
        view = RobotView(robot, CoreModel(pack(robot)))
    except ModelError as exc:
        raise UserError(str(exc)) from None
    try:
        logs = [read_log(p) for p in args.logs]
    except LogError as exc:
        raise UserError(str(exc)) from None
    args.out.mkdir(parents=True, exist_ok=True)
    names = [lg.name for lg in logs]
    written = []
    for lg in logs:
        prefix = f"{lg.name}-" if len(logs) > 1 or len(set(names)) < len(names) else ""
        if len(set(names)) < len(names):
            prefix = f"{logs.index(lg)}-{lg.name}-"
        for kind, fig in (("footprints", plots.footprints(lg, info)), ("balance", plots.balance(lg)),
                          ("zmp", plots.zmp(lg, info)), ("torque", plots.torque(lg, info)),
                          ("robot", plots.robot(lg, view))):
            written.append(plots.save(fig, args.out / f"{prefix}{kind}.png"))
    fig = plots.comfort(logs)
    if fig is not None:
        written.append(plots.save(fig, args.out / "comfort.png"))
    else:
        print("stride plot: no Comfort telemetry in the log(s): comfort.png not written")
    if len(logs) > 1:
        written.append(plots.save(plots.loads(logs), args.out / "loads.png"))
    for w in written:
        print(w)
    return 0
