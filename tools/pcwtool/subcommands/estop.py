"""pcwtool estop: emergency stop, sent at once, then confirmed."""
from __future__ import annotations

import argparse

from pcwtool.args import add_interface_args


def _run(args: argparse.Namespace) -> int:
    from pcwtool.common import Session, choice_name, open_bus
    from pcwtool.errors import CommandFailed, NoResponse

    with open_bus(args) as bus, Session(bus) as session:
        # No version check, no session and no wait before sending: an emergency stop goes out
        # first, with the plain CRC every controller takes an ESTOP with.
        session.send_estop(args.repeat)
        st = session.wait_for(
            lambda: (s := session.latest.get("CtrlStatus")) is not None
            and choice_name(s["State"]) == "ESTOP" and s, args.timeout)
        if st is None:
            last = session.get("CtrlStatus")
            if last is None:
                raise NoResponse(f"ESTOP sent; no CtrlStatus within {args.timeout:g} s to confirm it")
            raise CommandFailed(f"ESTOP sent but the controller reports {choice_name(last['State'])}")
        print(f"ESTOP: state ESTOP, fault {choice_name(st['FaultCode'])}")
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "estop", help="emergency stop (ESTOP), then confirm from CtrlStatus",
        description="Send ESTOP immediately (no protocol-version check first), then wait for "
        "CtrlStatus to say ESTOP. `pcwtool clear` leaves the emergency stop.")
    p.add_argument("--repeat", type=int, default=2,
                   help="send ESTOP this many times, each with its own counter (default: 2)")
    p.add_argument("--timeout", type=float, default=1.0,
                   help="seconds to wait for the confirmation (default: 1)")
    add_interface_args(p)
    p.set_defaults(func=_run)
