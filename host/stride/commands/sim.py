"""`stride sim`: the unchanged POSIX firmware walking a MuJoCo robot through the mock
servo bus, in lockstep; scenarios or a script of console commands."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..cli import UserError
from ..link.client import LinkError
from ..model import ModelError, load_robot
from ..native import REPO_ROOT


def register(sub: argparse._SubParsersAction) -> None:
    from ..sim.scenarios import SCENARIOS

    p = sub.add_parser("sim", help="simulate the robot in MuJoCo with the real firmware (lockstep)")
    p.add_argument("--model", default=str(REPO_ROOT / "models" / "ref_biped"), help="model folder")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scenario", choices=SCENARIOS, help="a shipped scenario")
    g.add_argument("--script", help="a file of console commands (and wait / wait-idle / world-* lines)")
    g.add_argument("--compare", metavar="NAME,NAME,...",
                   help="run several scenarios and print them side by side (e.g. load-15,load-30,load-45,load-60)")
    p.add_argument("--json", action="store_true", help="print the run's summary as one JSON object")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="set a firmware parameter before the run starts (repeatable; `stride console`'s "
                        "`param` names, e.g. strength_scale=0.85)")
    p.add_argument("--no-balance", action="store_true", help="run with balance control off (alpha = beta = 0)")
    p.add_argument("--no-comfort", action="store_true", help="run with comfort control off (comfort_rate = 0)")
    p.add_argument("--record", type=Path, metavar="FILE.mp4", help="render the run to an MP4 video (off-screen)")
    p.add_argument("--snapshot", type=Path, metavar="DIR", help="a PNG per landed step into DIR")
    p.add_argument("--log", type=Path, metavar="FILE.jsonl",
                   help="write the run's telemetry, the commands sent and the measured landings (for `stride plot`); "
                        "with --compare a folder, one log per scenario")
    p.add_argument("--record-size", default="640x480", metavar="WxH", help="video and snapshot size (default 640x480)")
    p.add_argument("--target", choices=("posix", "qemu"), default="posix",
                   help="firmware to run: the POSIX build (default) or the STM32F4 image in QEMU (lockstep)")
    p.add_argument("--realtime", action="store_true",
                   help="run on the wall clock until stopped; prints LINK <spec> first for `stride console --link`")
    p.set_defaults(func=run)


def param_lines(args: argparse.Namespace) -> list[str]:
    """The `param` console lines --param, --no-balance and --no-comfort stand for, checked
    against the firmware's parameter table (name and range) before anything runs."""
    from ..link import params as ptable

    pairs: list[tuple[str, str]] = []
    if args.no_balance:
        pairs += [("alpha", "0"), ("beta", "0")]
    if args.no_comfort:
        pairs.append(("comfort_rate", "0"))
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise UserError(f"--param '{item}': expected NAME=VALUE, e.g. strength_scale=0.85")
        pairs.append((name.strip(), value.strip()))
    lines = []
    for name, value in pairs:
        try:
            p = ptable.lookup(name)
        except KeyError as exc:
            raise UserError(f"--param: {exc.args[0]}") from None
        try:
            v = float(value)
        except ValueError:
            raise UserError(f"--param {name}: '{value}' is not a number") from None
        if not (p.min <= v <= p.max):
            raise UserError(f"--param {name}: {v:g} is outside [{p.min:g}, {p.max:g}] {p.unit}")
        lines.append(f"param {p.name} {v:g}")
    return lines


def _with_params(sess, lines: list[str]):
    """Parameters first: the firmware takes them in any state, so they hold from the first
    command of a scenario or script on."""
    sess.lines = lines + sess.lines
    return sess


def _start_errors() -> tuple[type[Exception], ...]:
    """What starting a run raises when its firmware cannot run: no image, no emulator, a board
    that never came up (each says what is missing)."""
    from ..qemu import QemuError
    from ..sim.runner import SimError

    return (QemuError, SimError)


def run(args: argparse.Namespace) -> int:
    from ..sim.session import ScriptError, scenario_session, script_session

    extra = param_lines(args)
    if extra and args.realtime:
        raise UserError("--param, --no-balance and --no-comfort apply to lockstep runs; with --realtime set "
                        "parameters from `stride console`")
    if args.realtime and args.target != "posix":
        raise UserError("--realtime runs the POSIX build; for the image in QEMU in real time use `stride qemu` (mock servos, no physics)")
    if args.realtime and not args.scenario and not args.script:
        from ..sim.runner import run_realtime

        try:
            robot = load_robot(args.model)
        except ModelError as exc:
            raise UserError(str(exc)) from None
        run_realtime(robot, announce=lambda line: print(line, flush=True))
        return 0
    if args.realtime:
        raise UserError("--realtime runs interactively; scenarios and scripts run in lockstep (drop --realtime)")
    if args.compare:
        return compare(args, extra)
    if not args.scenario and not args.script:
        raise UserError("give --scenario NAME, --script FILE, --compare NAMES or --realtime")
    try:
        robot = load_robot(args.model)
        sess = (scenario_session(args.scenario, robot, target=args.target) if args.scenario
                else script_session(args.script, robot, target=args.target))
    except (ModelError, ScriptError, KeyError, *_start_errors()) as exc:
        raise UserError(str(exc)) from None
    _with_params(sess, extra)
    recorder = None
    if args.record or args.snapshot:
        from ..sim.record import Recorder

        try:
            w, h = (int(v) for v in args.record_size.lower().split("x"))
        except ValueError:
            raise UserError(f"--record-size '{args.record_size}' is not WIDTHxHEIGHT") from None
        recorder = Recorder(sess.world, args.record, args.snapshot, (w, h),
                            control_rate=robot.gait["control_rate_hz"], session=sess)
        sess.runner.on_tick.append(recorder)
    with sess:
        try:
            summary = sess.run()
        except ScriptError as exc:
            raise UserError(str(exc)) from None
        except LinkError as exc:   # a refusal the session could not turn into an outcome
            print("\n".join(sess.log), file=sys.stderr)
            raise UserError(f"the firmware refused a command: {exc}") from None
        finally:
            if recorder is not None:
                recorder.close()
            if args.log:
                sess.write_log(args.log)
    if args.json:
        print(json.dumps(summary))
    else:
        print("\n".join(sess.log))
        for k, v in summary.items():
            print(f"{k:>20s}: {v}")
    return 0


COLUMNS = (("scenario", "{}"), ("fell", "{}"), ("steps", "{}"), ("step length m", "{:.4f}"),
           ("lateral width m", "{:.4f}"), ("pelvis height m", "{:.4f}"), ("torso bend rad", "{:.3f}"),
           ("violation steps", "{}"), ("stopped", "{}"))


def compare(args: argparse.Namespace, extra: list[str] = ()) -> int:
    """The paper's figure 8 as a table: each scenario's outcome and the parameters comfort and
    balance control ended with, side by side."""
    from ..sim.scenarios import SCENARIOS
    from ..sim.session import scenario_session

    names = [n.strip() for n in args.compare.split(",") if n.strip()]
    bad = [n for n in names if n not in SCENARIOS]
    if bad or not names:
        raise UserError(f"--compare: unknown scenario(s) {', '.join(bad) or '(none given)'} (known: {', '.join(SCENARIOS)})")
    try:
        robot = load_robot(args.model)
    except ModelError as exc:
        raise UserError(str(exc)) from None
    rows = []
    for name in names:
        try:
            sess = scenario_session(name, robot, target=args.target)
        except _start_errors() as exc:
            raise UserError(str(exc)) from None
        with _with_params(sess, list(extra)):
            s = sess.run()
            if args.log:   # a folder here: one log per scenario, for `stride plot` (figures 7 and 8)
                sess.write_log(args.log / f"{name}.jsonl")
        rows.append(s)
    if args.json:
        print(json.dumps(rows))
        return 0
    table = []
    for s in rows:
        f = s["final"]
        stopped = s["refused"]["reason"] if s["refused"] else (", ".join(s["errors"]) or "-")
        v = s["violation_steps"]
        table.append([s["scenario"], s["fell"], f"{s['steps_completed']}/{s['steps_requested']}", f["step_length"],
                      f["lateral_width"], f["pelvis_height"], f["torso_bend"],
                      f"{len(v)} (last {v[-1]})" if v else "0", stopped])
    cells = [[fmt.format(v) for (_, fmt), v in zip(COLUMNS, row)] for row in table]
    widths = [max(len(h), *(len(r[i]) for r in cells)) for i, (h, _) in enumerate(COLUMNS)]
    print("  ".join(h.ljust(w) for (h, _), w in zip(COLUMNS, widths)))
    for r in cells:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)))
    return 0
