"""`stride link codegen`: regenerate the firmware's message codec
(firmware/drivers/stride_link_msgs.{h,c}) from firmware/protocol/stride.dbc; --check only
reports whether the committed files are current (exit 1 if not)."""

from __future__ import annotations

import argparse

from ..link import codegen


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("link", help="host link tools (codec generation)")
    lsub = p.add_subparsers(dest="link_command", metavar="LINK_COMMAND", required=True)
    g = lsub.add_parser("codegen", help="regenerate firmware/drivers/stride_link_msgs.{h,c} from the DBC")
    g.add_argument("--check", action="store_true", help="only check that the committed files are current")
    g.set_defaults(func=run_codegen)


def run_codegen(args: argparse.Namespace) -> int:
    if args.check:
        stale = [n for n, text in codegen.generate().items() if (codegen.OUT_DIR / n).read_text() != text]
        for n in stale:
            print(f"stale: firmware/drivers/{n} (run `make link-codegen`)")
        return 1 if stale else 0
    written = codegen.write()
    for path in written:
        print(f"wrote {path}")
    if not written:
        print("codec already current")
    return 0
