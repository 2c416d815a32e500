"""pcwtool status: one snapshot (or a watch) of the controller's state, pose and diagnostics."""
from __future__ import annotations

import argparse

from pcwtool.args import add_interface_args, add_json_arg


def _bits(mask: int, n: int, names: list[str]) -> str:
    on = [names[i] for i in range(n) if mask >> i & 1]
    return ",".join(on) if on else "-"


JOINTS = ["rho1", "phi1", "rho2", "phi2", "rho3", "phi3", "rho4", "phi4"]
WHEELS = ["1", "2", "3", "4"]


def render(session) -> list[str]:
    from pcwtool.common import REJECT_SIGNALS, choice_name

    lines = []
    st = session.get("CtrlStatus")
    lines.append(
        f"state      {choice_name(st['State'])}   fault {choice_name(st['FaultCode'])}   "
        f"scheme {choice_name(st['Scheme'])}  compensation {choice_name(st['Compensation'])}  "
        f"torque limits {choice_name(st['TorqueLimits'])}")
    lines.append(f"goal       {choice_name(st['GoalStatus'])} (counter {int(st['GoalCounter'])}), "
                 f"progress {float(st['MoveProgress']):.1f} %")
    lines.append(f"limited    {_bits(int(st['LimitedJoints']), 8, JOINTS)}   "
                 f"slipping wheels {_bits(int(st['SlipWheels']), 4, WHEELS)}   "
                 f"rx rejects {int(st['RxRejects'])}")
    pose = session.get("CtrlPose")
    if pose is not None:
        lines.append(f"pose       X {pose['X']:+.4f} m  Y {pose['Y']:+.4f} m  "
                     f"theta {pose['Theta']:+.4f} rad")
    info = session.get("CtrlInfo")
    if info is not None:
        lines.append(f"firmware   {int(info['FwMajor'])}.{int(info['FwMinor'])}.{int(info['FwPatch'])}"
                     f"  protocol {int(info['ProtocolVersion'])}  control period "
                     f"{int(info['ControlPeriod'])} us  lockstep {choice_name(info['Lockstep'])}")
    rejects = session.reject_counts()
    if rejects:
        lines.append("rejects    " + "  ".join(f"{r} {n}" for r, n in rejects.items()
                                               if r in REJECT_SIGNALS.values()))
    can_page = session.get("CtrlDiag.CAN")
    if can_page is not None:
        lines.append(f"can        {choice_name(can_page['CanState'])}  TEC {int(can_page['TxErrCount'])}"
                     f"  REC {int(can_page['RxErrCount'])}  bus-off {int(can_page['BusOffCount'])}"
                     f"  tx dropped {int(can_page['TxDropped'])}")
    timing = session.get("CtrlDiag.TIMING")
    if timing is not None:
        lines.append(f"timing     cycle {int(timing['CycleTimeLast'])} us (max "
                     f"{int(timing['CycleTimeMax'])} us), overruns {int(timing['CycleOverruns'])}")
    return lines


def snapshot(session) -> dict:
    """The latest of each controller message as JSON-ready signals, by DBC name (CtrlDiag by
    page); enum values by name, without Counter and CRC."""
    from pcwtool.common import choice_name

    def signals(frame) -> dict:
        out = {}
        for key, value in frame.signals.items():
            if key in ("Counter", "CRC", "Page"):
                continue
            out[key] = choice_name(value) if hasattr(value, "name") else value
        return out

    doc: dict = {}
    latest = session.wait_for(lambda: dict(session.latest), 0.0) or {}  # copied under its lock
    for key, frame in sorted(latest.items()):
        if key.startswith("CtrlDiag."):
            doc.setdefault("CtrlDiag", {})[key.split(".", 1)[1]] = signals(frame)
        elif key.startswith("Ctrl"):
            doc[key] = signals(frame)
    return doc


def _run(args: argparse.Namespace) -> int:
    import json
    import sys
    import time

    from pcwtool.common import Session, choice_name, open_bus

    redraw = args.watch and sys.stdout.isatty()
    with open_bus(args) as bus, Session(bus, heartbeat=False) as session:
        session.status(args.timeout)
        # Let the slower messages (CtrlInfo once a second, the diagnostic pages) come in.
        session.wait_for(lambda: "CtrlInfo" in session.latest, args.info_timeout)
        session.wait_for(lambda: sum(k.startswith("CtrlDiag.") for k in session.latest) >= 7, 0.3)
        try:
            while True:
                if args.json:
                    print(json.dumps(snapshot(session)), flush=True)
                else:
                    lines = render(session)
                    if redraw:
                        print("\x1b[H\x1b[J", end="")   # redraw in place on a terminal only
                    elif args.watch:
                        lines.append("")                 # snapshots apart in a pipe or file
                    print("\n".join(lines), flush=True)
                if not args.watch:
                    break
                time.sleep(args.watch)
        except KeyboardInterrupt:
            if not args.watch:
                raise
            # --watch runs until Ctrl-C: that is its normal end
        state = choice_name(session.get("CtrlStatus")["State"])
    return 1 if state in ("FAULT", "ESTOP") else 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "status", help="show the controller's state, pose, firmware and diagnostics",
        description="Listen (no heartbeat, no commands) and print CtrlStatus, CtrlPose, CtrlInfo "
        "and CtrlDiag. Exit status 0, or 1 when the controller is in FAULT or ESTOP or does not "
        "answer.")
    p.add_argument("--watch", type=float, nargs="?", const=0.5, default=0.0, metavar="S",
                   help="refresh every S seconds (default 0.5) until Ctrl-C; redrawn in place on "
                   "a terminal, one snapshot after the other into a pipe or a file")
    p.add_argument("--timeout", type=float, default=1.0,
                   help="seconds to wait for CtrlStatus (default: 1)")
    p.add_argument("--info-timeout", type=float, default=1.2,
                   help="seconds to wait for CtrlInfo, sent once a second (default: 1.2)")
    add_json_arg(p, "the latest frame of each controller message (signals by DBC name; "
                 "CtrlDiag by page)")
    add_interface_args(p)
    p.set_defaults(func=_run)
