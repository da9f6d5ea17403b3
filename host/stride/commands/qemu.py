"""`stride qemu`: the STM32F4 image (build/stm32f4/stride_fw.elf) running in
`qemu-system-arm -M netduinoplus2` in real time, as a board would: its servo bus on
`stride mock-servos` (started here, or --bus to one already running), its host link on a
loopback TCP port announced as `LINK tcp:HOST:PORT` for `stride console --link` (or any
other host command), the board's own console (boot, model, stack, crash lines) after it,
until interrupted or --duration."""

from __future__ import annotations

import argparse
import select
import sys
import time

from ..cli import UserError
from ..model import ModelError, load_robot
from ..native import REPO_ROOT


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("qemu", help="run the STM32F4 image in QEMU against mock servos, for `stride console`",
                       description=__doc__)
    p.add_argument("--model", default=str(REPO_ROOT / "models" / "ref_biped"),
                   help="robot model folder: its servos on the mock bus, its compiled model in the image's flash slot")
    p.add_argument("--bus", metavar="HOST:PORT",
                   help="the servo bus of a `stride mock-servos --tcp HOST:PORT` already running (default: start one)")
    p.add_argument("--image", help="the image to run (default $STRIDE_IMAGE or build/stm32f4/stride_fw.elf)")
    p.add_argument("--icount", action="store_true",
                   help="virtual time counts instructions (-icount shift=0): the board's clock then runs at the "
                        "emulator's pace, not the wall clock's")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..dxl.testing import MockServos
    from ..model.compiler import pack
    from ..qemu import QemuBoard, QemuError

    try:
        robot = load_robot(args.model)
    except ModelError as exc:
        raise UserError(str(exc)) from None
    if args.duration is not None and not args.duration > 0:
        raise UserError(f"--duration {args.duration}: must be a positive number of seconds")
    mock = None
    board = None
    try:
        if args.bus:
            bus = args.bus[4:] if args.bus.startswith("tcp:") else args.bus
            if not bus.rpartition(":")[2].isdigit():
                raise UserError(f"--bus '{args.bus}': give HOST:PORT of `stride mock-servos --tcp`")
        else:
            mock = MockServos("--model", str(robot.path), "--tcp", "127.0.0.1:0").__enter__()
            bus = mock.path
        try:
            board = QemuBoard(bus, model_blob=pack(robot), icount=args.icount, image=args.image)
            # the link's port listens before the machine starts; READY once the servos are up
            board.read_until("READY", timeout=60.0)
        except QemuError as exc:
            raise UserError(str(exc)) from None
        for line in board.lines:
            print(line)
        print(f"LINK {board.link}", flush=True)
        return _relay(board, args.duration)
    except KeyboardInterrupt:
        return 0
    finally:
        if board is not None:
            board.close()
        if mock is not None:
            mock.close()


def _relay(board, duration: float | None) -> int:
    """The board's console to stdout until the emulator exits (1) or the time is up (0)."""
    out = board.proc.stdout
    end = None if duration is None else time.monotonic() + duration
    while end is None or time.monotonic() < end:
        wait = 1.0 if end is None else max(0.0, min(1.0, end - time.monotonic()))
        if not select.select([out], [], [], wait)[0]:
            continue
        line = out.readline()
        if not line:
            err = board.proc.stderr.read().strip() if board.proc.stderr else ""
            print(f"stride qemu: the emulator exited{': ' + err if err else ''}", file=sys.stderr)
            return 1
        print(line.rstrip("\r\n"), flush=True)
    return 0
