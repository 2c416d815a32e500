"""pcwtool disable: DISABLE; wait until the controller is IDLE."""
from __future__ import annotations

import argparse

from pcwtool.args import add_session_args


def _run(args: argparse.Namespace) -> int:
    from pcwtool.common import run_command

    return run_command(args, "DISABLE", ("IDLE",))


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "disable", help="disable the controller (DISABLE) and wait for IDLE",
        description="Send DISABLE (a moving robot stops within its non-slip limits first) and wait "
        "until CtrlStatus says IDLE. Exits 1 on rejection or fault.")
    add_session_args(p)
    p.set_defaults(func=_run)
