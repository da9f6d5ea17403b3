"""`stride mock-servos`: a spec-true emulated Dynamixel Protocol 2.0 bus on a
pseudo-terminal (first stdout line `PTY <path>`) or TCP (`TCP <host>:<port>`), one servo
per ID from a robot model's YAML or an ID range. Faults can be set with flags and
changed at run time with control lines on stdin (see stride.dxl.bus.Bus.control)."""

from __future__ import annotations

import argparse
import sys

from ..cli import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mock-servos", help="serve an emulated Dynamixel bus on a PTY or TCP",
                       description=__doc__)
    p.add_argument("--model", help="robot model folder or robot.yaml (its servos: section)")
    p.add_argument("--ids", help="ID list without a model, e.g. 1-20 or 1,3,5-7")
    p.add_argument("--servo", default="xm430-w350", help="servo model for --ids (default xm430-w350)")
    p.add_argument("--tcp", metavar="HOST:PORT", help="serve on TCP instead of a pseudo-terminal (port 0: any)")
    p.add_argument("--drop", type=float, default=0.0, help="share of replies dropped (0..1)")
    p.add_argument("--corrupt", type=float, default=0.0, help="share of replies with a corrupted byte (0..1)")
    p.add_argument("--latency-ms", type=float, default=0.0, help="latency added before every reply")
    p.add_argument("--silent", default="", help="IDs that never answer, e.g. 3,7")
    p.add_argument("--hw-error", action="append", default=[], metavar="ID:KIND",
                   help="raise a hardware error at start (KIND: overload, overheat, voltage, encoder, shock)")
    p.add_argument("--seed", type=int, default=0, help="seed of the fault injection")
    p.add_argument("--return-delay", type=int, default=None,
                   help="Return Delay Time register of every servo at power-up (2 us units; e-manual default 250)")
    p.add_argument("--backend", default=None, metavar="MODULE:NAME",
                   help="motion backend: a MotionBackend class or factory to import (default: "
                        "stride.dxl.motion:FirstOrderServo, a first-order position loop)")
    p.add_argument("--pace-baud", type=int, default=0, metavar="BAUD",
                   help="emulate the wire at this rate (delay replies by their transmission time; benchmarks)")
    p.add_argument("--cycle-clock", type=float, default=None, metavar="SECONDS",
                   help="servo time moves on SECONDS at each control cycle's goal write instead of with the "
                        "wall clock (a board in lockstep under an emulator: the same commands give the same "
                        "motion every run; benchmarks)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.add_argument("--no-stdin", action="store_true", help="do not read control lines from stdin")
    p.set_defaults(func=run)


def build_bus(args: argparse.Namespace):
    from ..dxl.bus import Bus
    from ..dxl.config import load_servo_map, parse_ids
    from ..dxl.control_table import table
    from ..dxl.faults import Faults
    from ..dxl.servo import EmulatedServo

    if bool(args.model) == bool(args.ids):
        raise UserError("give either --model PATH or --ids RANGE (with --servo MODEL)")
    try:
        if args.model:
            entries = [(e.id, e.model) for e in load_servo_map(args.model)]
        else:
            entries = [(i, args.servo) for i in parse_ids(args.ids)]
        servos = [EmulatedServo(i, table(m)) for i, m in entries]
        faults = Faults(drop=args.drop, corrupt=args.corrupt, latency=args.latency_ms / 1000.0, seed=args.seed,
                        silent=set(parse_ids(args.silent)) if args.silent else set())
        if args.return_delay is not None:
            if not 0 <= args.return_delay <= 254:
                raise ValueError(f"--return-delay {args.return_delay} is outside 0..254")
            for s in servos:
                s.set("Return Delay Time", args.return_delay)
        clock = {}
        if args.cycle_clock is not None:
            from ..dxl.bus import CycleClock

            if not args.cycle_clock > 0.0:
                raise ValueError(f"--cycle-clock {args.cycle_clock} must be a positive number of seconds")
            clock = {"clock": CycleClock(args.cycle_clock)}
        bus = Bus(servos, backend=load_backend(args.backend) if args.backend else None, faults=faults, **clock)
        for item in args.hw_error:
            sid, _, kind = item.partition(":")
            if not kind:
                raise ValueError(f"--hw-error '{item}' must be ID:KIND")
            bus.raise_hardware_error(int(sid), kind)
    except (ValueError, KeyError, FileNotFoundError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        raise UserError(str(msg)) from exc
    return bus


def load_backend(spec: str):
    """Import MODULE:NAME and call it (no arguments) for the motion backend."""
    import importlib

    from ..dxl.motion import MotionBackend

    module, _, name = spec.partition(":")
    if not module or not name:
        raise ValueError(f"--backend '{spec}' must be MODULE:NAME")
    try:
        factory = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"--backend '{spec}': {exc}") from None
    backend = factory()
    if not isinstance(backend, MotionBackend):
        raise ValueError(f"--backend '{spec}' did not give a stride.dxl.motion.MotionBackend")
    return backend


def run(args: argparse.Namespace) -> int:
    from ..dxl.server import PtyTransport, TcpTransport, serve

    bus = build_bus(args)
    if args.tcp:
        host, _, port = args.tcp.rpartition(":")
        if not host or not port.isdigit():
            raise UserError(f"--tcp '{args.tcp}' must be HOST:PORT")
        transport: PtyTransport | TcpTransport = TcpTransport(host, int(port))
    else:
        transport = PtyTransport()
    if args.pace_baud < 0:
        raise UserError(f"--pace-baud {args.pace_baud} must not be negative")
    serve(bus, transport, control=None if args.no_stdin else sys.stdin, max_seconds=args.duration,
          pace_baud=args.pace_baud)
    return 0
