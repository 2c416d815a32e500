"""pcwtool move X Y THETA [--duration S]: a point-to-point move planned on board, followed to the
end of the goal.

The firmware answers a goal with GoalStatus ACCEPTED while its planner runs (state ENABLED), then
ACCEPTED or STRETCHED and state MOVING, or REJECTED_UNSAFE; the move ends DONE, or ABORTED with
a fault. Every status of the goal is acted on, not only the first.
"""
from __future__ import annotations

import argparse
import sys

from pcwtool.args import add_session_args, dbc_value, log_path
from pcwtool.subcommands.enable import SCHEMES

REJECTED = ("REJECTED_UNSAFE", "REJECTED_STATE")
WHY_REJECTED = {
    "REJECTED_UNSAFE": "the planner found no motion within the non-slip and torque limits",
    "REJECTED_STATE": "the controller was not ENABLED (or still planning another goal)",
}


class _Progress:
    """A tqdm bar on a terminal; nothing on a pipe or a file (no carriage returns in logs)."""

    def __init__(self, quiet: bool) -> None:
        self.bar = None
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=100.0, unit="%", leave=True, file=sys.stderr,
                            bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} % [{elapsed}]")

    def set(self, percent: float, what: str | None = None) -> None:
        if self.bar is not None:
            if what is not None:
                self.bar.set_description_str(what, refresh=False)
            self.bar.update(percent - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _follow(session, args, counter: int, rejects_before: int) -> float:
    """Follow the goal with Counter ``counter`` to its end; returns the seconds it moved."""
    import time

    from pcwtool.common import choice_name
    from pcwtool.errors import CommandFailed, NoResponse

    def acknowledged():
        s = session.latest.get("CtrlStatus")
        if s is None:
            return None
        if int(s["GoalCounter"]) == counter and choice_name(s["GoalStatus"]) != "NONE":
            return s
        if int(s["RxRejects"]) != rejects_before:
            raise CommandFailed(f"HostMoveGoal rejected by the controller "
                                f"(state {choice_name(s['State'])})")
        return None

    st = session.wait_for(acknowledged, args.timeout)
    if st is None:
        raise NoResponse(f"no answer to the goal within {args.timeout:g} s")
    deadline = time.monotonic() + args.move_timeout
    wait = max(1.0, args.timeout)
    noted_stretch = False
    started = None
    progress = _Progress(args.quiet)
    try:
        while True:
            status, state = choice_name(st["GoalStatus"]), choice_name(st["State"])
            if status == "STRETCHED" and not noted_stretch:
                noted_stretch = True
                asked = f"the requested {args.duration:g} s" if args.duration else "the duration"
                progress.set(float(st["MoveProgress"]))
                message = (f"note: the planner stretched the move beyond {asked} to stay within "
                           "the non-slip limits")
                if progress.bar is not None:
                    progress.bar.write(message, file=sys.stdout)
                else:
                    print(message, flush=True)
            if status in REJECTED:
                raise CommandFailed(f"goal rejected: {status} ({WHY_REJECTED[status]})")
            if status == "ABORTED" or state in ("FAULT", "ESTOP"):
                raise CommandFailed(f"move failed: goal {status}, state {state}, fault "
                                    f"{choice_name(st['FaultCode'])}")
            if status == "DONE":
                progress.set(100.0)
                return 0.0 if started is None else time.monotonic() - started
            if state == "MOVING":
                if started is None:
                    started = time.monotonic()
                progress.set(float(st["MoveProgress"]), "moving")
            elif state == "ENABLED" and started is None:
                progress.set(0.0, "planning")
            else:  # IDLE or STOPPING without DONE: someone else disabled it
                raise CommandFailed(f"move failed: the controller left the move (state {state}, "
                                    f"goal {status})")
            if time.monotonic() > deadline:
                raise CommandFailed(f"move not done after {args.move_timeout:g} s (goal {status}, "
                                    f"progress {float(st['MoveProgress']):.0f} %)")
            st = session.wait_new("CtrlStatus", wait)
            if st is None:
                raise NoResponse(f"no CtrlStatus for {wait:g} s during the move "
                                 "(--timeout sets how long to wait)")
            if int(st["GoalCounter"]) != counter:
                raise CommandFailed(f"another goal (counter {int(st['GoalCounter'])}) replaced "
                                    "this one: is a second host commanding the robot?")
    finally:
        progress.close()


def _run(args: argparse.Namespace) -> int:
    from pcwtool.common import Session, choice_name, open_bus
    from pcwtool.errors import CommandFailed, ToolError
    from pcwtool.recording import recorded
    from pcwtool.safety import STOP_TIMEOUT_S, disable, stops_robot

    goal = {"X": args.x, "Y": args.y, "Theta": args.theta, "Duration": args.duration}
    with open_bus(args) as bus, recorded(bus, args.log) as tap, Session(bus) as session:
        session.check_version(args.info_timeout)
        with stops_robot(session, args.timeout):
            st = session.status(args.timeout)
            enabled_here = False
            if choice_name(st["State"]) == "IDLE" and not args.no_enable:
                st = session.command("ENABLE", ("ENABLED",), args.timeout,
                                     {"Scheme": args.scheme, "Compensation": int(args.compensation),
                                      "TorqueLimits": int(args.torque_limits)})
                enabled_here = True
            if choice_name(st["State"]) != "ENABLED":
                raise CommandFailed(f"move needs the controller ENABLED; it is "
                                    f"{choice_name(st['State'])} (fault {choice_name(st['FaultCode'])})")
            # Continue the controller's goal counter so this goal is in sequence and GoalCounter
            # cannot be mistaken for the previous goal's.
            session.seed_counter("HostMoveGoal", int(st["GoalCounter"]) + 1)
            counter = session.send("HostMoveGoal", goal)
            try:
                moved = _follow(session, args, counter, int(st["RxRejects"]))
            except ToolError:
                if enabled_here:  # do not leave it to the host watchdog when this command exits
                    disable(session, "the move failed", max(args.timeout, STOP_TIMEOUT_S))
                raise
            pose = session.get("CtrlPose")
            took = f"  (moved {moved:.1f} s)" if moved else ""
            if pose is not None:
                print(f"done: X {pose['X']:+.4f} m  Y {pose['Y']:+.4f} m  "
                      f"theta {pose['Theta']:+.4f} rad{took}")
            else:
                print(f"done{took}")
            if enabled_here and not args.stay_enabled:
                session.command("DISABLE", ("IDLE",), args.timeout)
    if tap is not None:
        print(f"recorded {tap.frames} frames to {args.log}")
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "move", help="move to X Y THETA (odometry frame), with progress until done or failed",
        description="Send HostMoveGoal and follow CtrlStatus (GoalStatus, MoveProgress) to the end "
        "of the goal: planning, a duration the planner stretched, the move, DONE. Exits 1 with "
        "the reason when the planner rejects the goal, the move is aborted or the controller "
        "faults. An IDLE controller is enabled first, and disabled after the move or when it "
        "fails. Ctrl-C or SIGTERM sends DISABLE (a controlled stop) before exiting (130/143). "
        "A progress bar on a terminal; none into a pipe or a file.")
    p.add_argument("x", type=dbc_value("HostMoveGoal", "X"), metavar="X", help="goal X in m")
    p.add_argument("y", type=dbc_value("HostMoveGoal", "Y"), metavar="Y", help="goal Y in m")
    p.add_argument("theta", type=dbc_value("HostMoveGoal", "Theta"), metavar="THETA",
                   help="goal heading in rad")
    p.add_argument("--duration", type=dbc_value("HostMoveGoal", "Duration"), default=0.0,
                   help="duration in s; 0 (default) = the shortest the planner finds safe")
    p.add_argument("--move-timeout", type=float, default=120.0,
                   help="give up after this many seconds (default: 120)")
    p.add_argument("--no-enable", action="store_true", help="fail instead of enabling an IDLE controller")
    p.add_argument("--stay-enabled", action="store_true",
                   help="do not DISABLE after the move (the host watchdog acts when pcwtool exits)")
    p.add_argument("--scheme", choices=SCHEMES, default="MIFDC", help="scheme when enabling (default: MIFDC)")
    p.add_argument("--no-compensation", dest="compensation", action="store_false",
                   help="when enabling: no wheel-ground compensation")
    p.add_argument("--no-torque-limits", dest="torque_limits", action="store_false",
                   help="when enabling: no torque-limit redistribution")
    p.add_argument("--log", metavar="FILE", type=log_path,
                   help="record the frames this command sent and received to FILE (python-can "
                   "writer by suffix: .asc .blf .log .csv ...); `pcwtool plot FILE` draws it")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    add_session_args(p)
    p.set_defaults(func=_run)
