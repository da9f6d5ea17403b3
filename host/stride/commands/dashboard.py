"""`stride dashboard --link LINK`: the paper's live displays in the terminal (balance and
reaction per leg, torque over strength per DOF, the robot figure and the footprints),
redrawn at --hz (default 10) from the board's telemetry; `--replay LOG` plays a log
through the same view instead. Loads and forces declared from another program are not on
the link (the board does not echo them): give them with --load / --force to draw them;
a replayed simulation log carries its own."""

from __future__ import annotations

import argparse
import threading
import time

from ..cli import UserError
from ..link.client import LinkError
from ..link.session import add_link_args, connect, report
from ..model import ModelError, load_robot
from ..native import REPO_ROOT
from .log import _rate


def _floats(text: str, n: int, what: str) -> list[float]:
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} '{text}' is not {n} comma-separated numbers") from None
    if len(v) != n:
        raise argparse.ArgumentTypeError(f"{what} '{text}' needs {n} numbers")
    return v


def _load(text: str) -> dict:
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"--load '{text}': LINK:MASS[:X,Y,Z]")
    try:
        link, mass = int(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"--load '{text}': LINK is a body index, MASS in kg") from None
    return {"link": link, "mass": mass, "offset": tuple(_floats(parts[2], 3, "offset")) if len(parts) == 3 else
            (0.0, 0.0, 0.0)}


def _force(text: str) -> dict:
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"--force '{text}': LINK:FX,FY,FZ[:PX,PY,PZ]")
    try:
        link = int(parts[0])
    except ValueError:
        raise argparse.ArgumentTypeError(f"--force '{text}': LINK is a body index") from None
    return {"link": link, "force": tuple(_floats(parts[1], 3, "force")),
            "point": tuple(_floats(parts[2], 3, "point")) if len(parts) == 3 else (0.0, 0.0, 0.0)}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("dashboard", help="live terminal displays: balance, reaction, torque/strength, robot figure")
    add_link_args(p)
    p._option_string_actions["--link"].required = False   # --link or --replay
    p.add_argument("--model", default=str(REPO_ROOT / "models" / "ref_biped"), help="model folder")
    p.add_argument("--replay", help="play a telemetry log instead of a link")
    p.add_argument("--speed", type=float, default=1.0, help="replay speed (default 1 = as recorded)")
    p.add_argument("--hz", type=float, default=10.0, help="redraws per second (default 10)")
    p.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--once", action="store_true",
                   help="print one frame and exit: after the replay, or after --duration (default 2 s) on a link")
    p.add_argument("--width", type=int, help="terminal width to draw for (default: the terminal's)")
    p.add_argument("--friction", type=float, default=0.9, help="floor friction coefficient for the reaction limits")
    p.add_argument("--rate", type=_rate, action="append", default=[], metavar="GROUP=HZ",
                   help="set a telemetry rate first, e.g. servo=10 for a smoother robot figure (repeatable)")
    p.add_argument("--load", type=_load, action="append", default=[], metavar="LINK:MASS[:X,Y,Z]",
                   help="a load declared elsewhere, to draw (repeatable)")
    p.add_argument("--force", type=_force, action="append", default=[], metavar="LINK:FX,FY,FZ[:PX,PY,PZ]",
                   help="an external force declared elsewhere, to draw (repeatable)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    from ..core import CoreModel
    from ..model.compiler import pack
    from ..viz.dashboard import Dashboard, LiveState, RobotView
    from ..viz.log import LogError, read_log

    if bool(args.link) == bool(args.replay):
        raise UserError("give --link LINK or --replay LOG (one of them)")
    if args.hz <= 0 or args.speed <= 0:
        raise UserError("--hz and --speed must be positive")
    try:
        robot = load_robot(args.model)
        view = RobotView(robot, CoreModel(pack(robot)))
    except ModelError as exc:
        raise UserError(str(exc)) from None
    state = LiveState()
    for k, load in enumerate(args.load):
        state.payload.loads[100 + k] = load
    for k, force in enumerate(args.force):
        state.payload.forces[100 + k] = force
    console = Console(width=args.width) if args.width else Console()
    dash = Dashboard(state, robot, view, args.friction, args.hz)
    if args.once and args.link and args.duration is None:
        args.duration = 2.0   # one frame of what two seconds of telemetry brought
    end = None if args.duration is None else time.monotonic() + args.duration
    client = None
    done = threading.Event()
    if args.replay:
        try:
            log = read_log(args.replay)
        except LogError as exc:
            raise UserError(str(exc)) from None

        def play() -> None:
            t0, w0 = log.rows[0]["t"], time.monotonic()
            for r in log.rows:
                if done.is_set():
                    return
                delay = (r["t"] - t0) / args.speed - (time.monotonic() - w0)
                if delay > 0 and not args.once:
                    time.sleep(delay)
                state.on_row(r)
            done.set()
        player = threading.Thread(target=play, name="stride-replay", daemon=True)
        player.start()
    else:
        try:
            client = connect(args.link, args.timeout)
            for group, hz in args.rate:
                client.param_set(f"rate_{group}", hz)
        except LinkError as exc:
            if client is not None:
                client.close()
            return report("stride dashboard", exc)
        client.subscribe(state)

    def until() -> bool:
        return (end is not None and time.monotonic() >= end) or (args.replay is not None and done.is_set()
                                                                  and args.once)
    try:
        if args.once:
            while not until():
                time.sleep(0.02)
            console.print(dash.frame())
        else:
            dash.run(console, until)
    except KeyboardInterrupt:
        pass
    finally:
        done.set()
        if client is not None:
            client.unsubscribe(state)
            client.close()
    return 0
