"""`stride log --link LINK --out FILE`: records every telemetry frame from the board as
JSON lines ({"t": unix time s, "msg": name, "node": N, <signals in SI units>}), until
Ctrl-C or --duration. --rate GROUP=HZ sets telemetry rates first (groups: heartbeat,
balance, torque, servo, stats). The file is written to FILE.part and renamed at the end,
so an interrupted run leaves a complete file."""

from __future__ import annotations

import argparse
import json
import os
import threading
import time

from ..link.client import LinkError
from ..link.session import add_link_args, connect, report

GROUPS = ("heartbeat", "balance", "torque", "servo", "stats")


def _rate(text: str) -> tuple[str, float]:
    group, _, hz = text.partition("=")
    if group not in GROUPS:
        raise argparse.ArgumentTypeError(f"unknown telemetry group '{group}' (one of {', '.join(GROUPS)})")
    try:
        return group, float(hz)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{hz}' is not a rate in Hz") from None


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("log", help="record all telemetry from a board to a JSON lines file")
    add_link_args(p)
    p.add_argument("--out", required=True, help="output file (JSON lines)")
    p.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--rate", type=_rate, action="append", default=[], metavar="GROUP=HZ",
                   help="set a telemetry rate before recording (repeatable)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        client = connect(args.link, args.timeout)
    except LinkError as exc:
        return report("stride log", exc)
    tmp = args.out + ".part"
    lock = threading.Lock()
    count = 0
    try:
        for group, hz in args.rate:
            client.param_set(f"rate_{group}", hz)
        with open(tmp, "w") as f:
            def write(msg, t):
                nonlocal count
                row = {"t": round(t, 6), "msg": msg.name, "node": msg.node}
                row.update({k: (float(v) if isinstance(v, float) else int(v)) for k, v in msg.signals.items()})
                with lock:
                    f.write(json.dumps(row) + "\n")
                    count += 1

            client.subscribe(write)
            try:
                end = None if args.duration is None else time.monotonic() + args.duration
                while end is None or time.monotonic() < end:
                    time.sleep(0.05)
            except KeyboardInterrupt:
                pass
            client.unsubscribe(write)
        os.replace(tmp, args.out)
        print(f"stride log: {count} frames to {args.out}")
        return 0
    except LinkError as exc:
        return report("stride log", exc)
    finally:
        client.close()
        if os.path.exists(tmp):
            os.unlink(tmp)
