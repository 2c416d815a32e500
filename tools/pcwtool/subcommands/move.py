"""pcwtool move X Y THETA [--duration S]: a point-to-point move planned on board, with progress."""
from __future__ import annotations

import argparse

from pcwtool.args import add_session_args
from pcwtool.subcommands.enable import SCHEMES

REJECTED = ("REJECTED_UNSAFE", "REJECTED_STATE")


def _run(args: argparse.Namespace) -> int:
    import time

    from tqdm import tqdm

    from pcwtool.common import Session, choice_name, open_bus
    from pcwtool.errors import CommandFailed, NoResponse

    goal = {"X": args.x, "Y": args.y, "Theta": args.theta, "Duration": args.duration}
    with open_bus(args) as bus, Session(bus) as session:
        session.check_version(args.info_timeout)
        st = session.status(args.timeout)
        enabled_here = False
        if choice_name(st["State"]) == "IDLE" and not args.no_enable:
            st = session.command("ENABLE", ("ENABLED",), args.timeout,
                                 {"Scheme": args.scheme, "Compensation": int(args.compensation),
                                  "TorqueLimits": int(args.torque_limits)})
            enabled_here = True
        if choice_name(st["State"]) != "ENABLED":
            raise CommandFailed(f"move needs the controller ENABLED; it is {choice_name(st['State'])}"
                                f" (fault {choice_name(st['FaultCode'])})")
        # The goal's counter must differ from the one GoalCounter still names (the previous
        # goal's), so that its status cannot be mistaken for this goal's.
        rejects_before = int(st["RxRejects"])
        counter = session.send("HostMoveGoal", goal, avoid_counter=int(st["GoalCounter"]))

        def ours():
            s = session.latest.get("CtrlStatus")
            if s is None:
                return None
            if int(s["GoalCounter"]) == counter and choice_name(s["GoalStatus"]) != "NONE":
                return s
            if int(s["RxRejects"]) != rejects_before:
                raise CommandFailed(f"HostMoveGoal rejected by the controller "
                                    f"(state {choice_name(s['State'])})")
            return None

        st = session.wait_for(ours, args.timeout)
        if st is None:
            raise NoResponse(f"no answer to the goal within {args.timeout:g} s")
        status = choice_name(st["GoalStatus"])
        if status in REJECTED:
            raise CommandFailed(f"goal rejected: {status}"
                                + (" (the planner found no motion within the non-slip limits)"
                                   if status == "REJECTED_UNSAFE" else ""))
        if status == "STRETCHED":
            print("note: the planner stretched the duration to stay within the non-slip limits")
        deadline = time.monotonic() + args.move_timeout
        failed = None
        with tqdm(total=100.0, unit="%", disable=args.quiet,
                  bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} % [{elapsed}]") as bar:
            while True:
                st = session.wait_new("CtrlStatus", max(1.0, args.timeout))
                if st is None:
                    raise NoResponse(f"no CtrlStatus for {max(1.0, args.timeout):g} s during the move "
                                     "(--timeout sets how long to wait)")
                bar.update(float(st["MoveProgress"]) - bar.n)
                status, state = choice_name(st["GoalStatus"]), choice_name(st["State"])
                if status == "DONE":
                    bar.update(100.0 - bar.n)
                    break
                if status == "ABORTED" or state in ("FAULT", "ESTOP"):
                    failed = f"move failed: goal {status}, state {state}, fault " \
                             f"{choice_name(st['FaultCode'])}"
                    break
                if time.monotonic() > deadline:
                    failed = f"move not done after {args.move_timeout:g} s (progress " \
                             f"{float(st['MoveProgress']):.0f} %)"
                    break
        if failed:
            raise CommandFailed(failed)
        pose = session.get("CtrlPose")
        if pose is not None:
            print(f"done: X {pose['X']:+.4f} m  Y {pose['Y']:+.4f} m  theta {pose['Theta']:+.4f} rad")
        else:
            print("done")
        if enabled_here and not args.stay_enabled:
            session.command("DISABLE", ("IDLE",), args.timeout)
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "move", help="move to X Y THETA (odometry frame), with progress until done or failed",
        description="Send HostMoveGoal and follow CtrlStatus (GoalStatus, MoveProgress) until the "
        "move is DONE; exits non-zero (2) with the reason when the planner rejects the goal, the "
        "move is aborted or the controller faults. An IDLE controller is enabled first (and "
        "disabled after the move). The heartbeat runs the whole time.")
    p.add_argument("x", type=float, metavar="X", help="goal X in m")
    p.add_argument("y", type=float, metavar="Y", help="goal Y in m")
    p.add_argument("theta", type=float, metavar="THETA", help="goal heading in rad")
    p.add_argument("--duration", type=float, default=0.0,
                   help="duration in s; 0 (default) = the shortest the planner finds safe")
    p.add_argument("--move-timeout", type=float, default=120.0,
                   help="give up after this many seconds of moving (default: 120)")
    p.add_argument("--no-enable", action="store_true", help="fail instead of enabling an IDLE controller")
    p.add_argument("--stay-enabled", action="store_true",
                   help="do not DISABLE after the move (the host watchdog acts when pcwtool exits)")
    p.add_argument("--scheme", choices=SCHEMES, default="MIFDC", help="scheme when enabling (default: MIFDC)")
    p.add_argument("--no-compensation", dest="compensation", action="store_false",
                   help="when enabling: no wheel-ground compensation")
    p.add_argument("--no-torque-limits", dest="torque_limits", action="store_false",
                   help="when enabling: no torque-limit redistribution")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    add_session_args(p)
    p.set_defaults(func=_run)
