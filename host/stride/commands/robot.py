"""One-shot robot commands for scripts: `stride walk-to`, `stride step`, `stride path`,
`stride velocity`, `stride stop`, `stride estop`, `stride stand`, `stride sit`, `stride
torque`, `stride clear-errors`, `stride load`, `stride force`, `stride param`, `stride
status`; each takes --link, waits for the board's answer and exits non-zero on a refusal
(1), no answer (3) or a protocol version mismatch (4)."""

from __future__ import annotations

import argparse

from ..link.client import LinkError
from ..link.operations import OPERATIONS, Operation
from ..link.session import add_link_args, connect, report


def register(sub: argparse._SubParsersAction) -> None:
    for op in OPERATIONS:
        p = sub.add_parser(op.name, help=op.help, description=op.help)
        op.add_args(p)
        add_link_args(p)
        p.set_defaults(func=lambda args, op=op: run(op, args))


def run(op: Operation, args: argparse.Namespace) -> int:
    from ..cli import UserError

    try:
        client = connect(args.link, args.timeout)
    except LinkError as exc:
        return report(f"stride {op.name}", exc)
    try:
        print(op.run(client, args))
        return 0
    except LinkError as exc:
        return report(f"stride {op.name}", exc)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    finally:
        client.close()
