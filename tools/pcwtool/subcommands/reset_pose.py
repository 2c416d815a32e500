"""pcwtool reset-pose: RESET_POSE, the odometry pose back to zero (IDLE only)."""
from __future__ import annotations

import argparse

from pcwtool.args import add_session_args


def _run(args: argparse.Namespace) -> int:
    from pcwtool.common import run_command

    return run_command(args, "RESET_POSE", ("IDLE",))


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "reset-pose", help="set the odometry pose to zero (RESET_POSE, controller IDLE)",
        description="Send RESET_POSE: the controller's odometry pose (and integral state) go to "
        "zero. Accepted only in IDLE; otherwise rejected and this exits 1.")
    add_session_args(p)
    p.set_defaults(func=_run)
