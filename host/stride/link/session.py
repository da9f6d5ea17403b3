"""Opening a link for a command line tool: parse LINK, connect, check the protocol version,
and map link failures to exit codes (1 refused, 3 no answer or link failure, 4 version
mismatch; 2 is the CLI's user error)."""

from __future__ import annotations

import sys

from .client import LinkClient, LinkError, LinkTimeout, Refused, VersionMismatch
from .transports import LinkSpecError

EXIT_REFUSED = 1
EXIT_TIMEOUT = 3
EXIT_VERSION = 4

LINK_HELP = ("serial:/dev/ttyACM0[@BAUD] | tcp:HOST:PORT | can:INTERFACE:CHANNEL (python-can, e.g. "
             "can:socketcan:can0, can:slcan:/dev/ttyACM0) | sim; append :node=N for board N (default 1)")


def add_link_args(p) -> None:
    p.add_argument("--link", required=True, help=LINK_HELP)
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for each answer (default 2)")


def connect(link: str, timeout: float, check_version: bool = True) -> LinkClient:
    from ..cli import UserError

    try:
        client = LinkClient.open(link, ack_timeout=timeout)
    except LinkSpecError as exc:
        raise UserError(str(exc)) from None
    if check_version:
        try:
            client.check_version(timeout)
        except LinkError:
            client.close()
            raise
    return client


def exit_code(exc: LinkError) -> int:
    if isinstance(exc, Refused):
        return EXIT_REFUSED
    if isinstance(exc, VersionMismatch):
        return EXIT_VERSION
    return EXIT_TIMEOUT


def report(prog: str, exc: LinkError) -> int:
    kind = "refused" if isinstance(exc, Refused) else ("no answer" if isinstance(exc, LinkTimeout) else "error")
    print(f"{prog}: {kind}: {exc}", file=sys.stderr)
    return exit_code(exc)
