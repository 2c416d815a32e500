"""pcwtool clear: CLEAR_FAULT; wait until the controller is IDLE again."""
from __future__ import annotations

import argparse

from pcwtool.args import add_session_args


def _run(args: argparse.Namespace) -> int:
    from pcwtool.common import run_command

    return run_command(args, "CLEAR_FAULT", ("IDLE",))


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "clear", help="clear a fault or an emergency stop (CLEAR_FAULT), wait for IDLE",
        description="Send CLEAR_FAULT and wait until CtrlStatus says IDLE. The controller refuses "
        "while the cause persists (e.g. a drive still in FAULT): then this exits 1.")
    add_session_args(p)
    p.set_defaults(func=_run)
