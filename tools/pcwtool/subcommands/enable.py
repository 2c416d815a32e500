"""pcwtool enable: ENABLE with a scheme and options; wait until the controller is ENABLED."""
from __future__ import annotations

import argparse

from pcwtool.args import add_session_args

SCHEMES = ("MTN", "MIFDC", "MIFDC_EQ28")


def _run(args: argparse.Namespace) -> int:
    import time

    from pcwtool.common import Session, choice_name, open_bus
    from pcwtool.errors import CommandFailed
    from pcwtool.safety import stops_robot

    extra = {"Scheme": args.scheme, "Compensation": int(args.compensation),
             "TorqueLimits": int(args.torque_limits)}
    with open_bus(args) as bus, Session(bus) as session:
        session.check_version(args.info_timeout)
        # Interrupted while enabling or holding: DISABLE, then exit 130 (143 on SIGTERM).
        with stops_robot(session, args.timeout):
            st = session.command("ENABLE", ("ENABLED", "MOVING"), args.timeout, extra)
            print(f"ENABLE: state {choice_name(st['State'])}, scheme {choice_name(st['Scheme'])}, "
                  f"compensation {choice_name(st['Compensation'])}, "
                  f"torque limits {choice_name(st['TorqueLimits'])}", flush=True)
            if not args.hold:
                return 0
            print("holding: heartbeat on, Ctrl-C (or SIGTERM) disables and exits", flush=True)
            while True:
                time.sleep(0.2)
                st = session.status()
                state = choice_name(st["State"])
                if state not in ("ENABLED", "MOVING"):
                    raise CommandFailed(f"the controller left ENABLED: state {state}, "
                                        f"fault {choice_name(st['FaultCode'])}")


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "enable", help="enable the controller (ENABLE) and wait for ENABLED",
        description="Send ENABLE with the torque distribution scheme and options, keep the "
        "heartbeat going and wait until CtrlStatus says ENABLED. Exits 1 when the controller "
        "rejects it or faults. The controller's host watchdog stops the robot when the heartbeat "
        "ends, so use --hold (or `pcwtool move`) to keep it enabled; --hold ends with Ctrl-C or "
        "SIGTERM, which send DISABLE first (exit status 130 or 143).")
    p.add_argument("--scheme", choices=SCHEMES, default="MIFDC",
                   help="torque distribution scheme (default: MIFDC)")
    p.add_argument("--no-compensation", dest="compensation", action="store_false",
                   help="do not compensate the wheel-ground resistances (MTN-2/MIF-2)")
    p.add_argument("--no-torque-limits", dest="torque_limits", action="store_false",
                   help="no null-space torque-limit redistribution")
    p.add_argument("--hold", action="store_true",
                   help="stay, with the heartbeat on, until Ctrl-C or SIGTERM; then DISABLE")
    add_session_args(p)
    p.set_defaults(func=_run)
