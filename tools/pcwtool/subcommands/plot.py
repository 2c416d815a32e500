"""pcwtool plot LOG: decode a python-can log and plot pose, torques against limits, slip flags."""
from __future__ import annotations

import argparse

# Eq. 12 non-slip limits with Table I (MATH.md §5): mu Q r and mu Q b.
ROLL_LIMIT_NM = 10.25
STEER_LIMIT_NM = 3.73
JOINTS = ["rho1", "phi1", "rho2", "phi2", "rho3", "phi3", "rho4", "phi4"]
TORQUE_SIGNALS = [("CtrlTorque12", ["TorqueRoll1", "TorqueSteer1", "TorqueRoll2", "TorqueSteer2"]),
                  ("CtrlTorque34", ["TorqueRoll3", "TorqueSteer3", "TorqueRoll4", "TorqueSteer4"])]


def read_log(path: str) -> tuple[dict[str, list[tuple[float, dict]]], dict[str, int]]:
    """Decoded frames by message name (timestamp, signals), and the invalid ones by reason."""
    import can

    import pcwproto

    series: dict[str, list[tuple[float, dict]]] = {}
    invalid: dict[str, int] = {}
    for msg in can.LogReader(path):
        if msg.is_error_frame:
            continue
        try:
            frame = pcwproto.decode(msg)
        except pcwproto.ProtocolError as exc:
            invalid[exc.reason] = invalid.get(exc.reason, 0) + 1
            continue
        series.setdefault(frame.name, []).append((float(msg.timestamp), frame.signals))
    return series, invalid


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from pcwtool.errors import ToolError

    if not Path(args.log).exists():
        raise ToolError(f"no such log: {args.log}")
    series, invalid = read_log(args.log)
    if not series:
        raise ToolError(f"{args.log}: no valid pcw frames")
    t0 = min(v[0][0] for v in series.values())
    out = args.output or str(Path(args.log).with_suffix(".png"))

    fig, ax = plt.subplots(2, 2, figsize=(13, 9))
    pose = series.get("CtrlPose", [])
    a = ax[0, 0]
    if pose:
        x = np.array([s["X"] for _, s in pose])
        y = np.array([s["Y"] for _, s in pose])
        a.plot(x, y, "-", lw=1.5, label="odometry path")
        a.plot(x[:1], y[:1], "go", label="start")
        a.plot(x[-1:], y[-1:], "rs", label="end")
        a.set_aspect("equal", adjustable="datalim")
        a.legend(loc="best")
    a.set(title="pose (CtrlPose)", xlabel="X [m]", ylabel="Y [m]")
    a.grid(True)

    a = ax[0, 1]
    for msg_name, sigs in TORQUE_SIGNALS:
        rows = series.get(msg_name, [])
        if not rows:
            continue
        t = np.array([ts - t0 for ts, _ in rows])
        for sig in sigs:
            a.plot(t, [float(s[sig]) for _, s in rows], lw=1, label=sig.replace("Torque", ""))
    for lim, style, name in ((args.roll_limit, "--", "roll limit"), (args.steer_limit, ":", "steer limit")):
        a.axhline(lim, color="k", ls=style, lw=1, label=name)
        a.axhline(-lim, color="k", ls=style, lw=1)
    a.set(title="commanded torques against the limits", xlabel="t [s]", ylabel="torque [N·m]")
    a.legend(loc="upper right", fontsize=7, ncol=2)
    a.grid(True)

    a = ax[1, 0]
    slip = series.get("CtrlSlip", [])
    if slip:
        t = np.array([ts - t0 for ts, _ in slip])
        for i in range(1, 5):
            a.plot(t, [float(s[f"Slip{i}"]) for _, s in slip], lw=1, label=f"wheel {i} residual")
    status = series.get("CtrlStatus", [])
    if status:
        t = np.array([ts - t0 for ts, _ in status])
        flags = np.array([int(s["SlipWheels"]) for _, s in status])
        top = max([float(s[f"Slip{i}"]) for _, s in slip for i in range(1, 5)] or [1.0]) or 1.0
        for i in range(4):
            on = (flags >> i) & 1
            a.fill_between(t, 0, top, where=on.astype(bool), step="post", alpha=0.15,
                           label=f"wheel {i + 1} slipping" if on.any() else None)
    a.set(title="slip residual (CtrlSlip) and slip flags (CtrlStatus.SlipWheels)", xlabel="t [s]",
          ylabel="residual [m/s]")
    a.legend(loc="upper right", fontsize=7)
    a.grid(True)

    a = ax[1, 1]
    if status:
        t = np.array([ts - t0 for ts, _ in status])
        limited = np.array([int(s["LimitedJoints"]) for _, s in status])
        for j, name in enumerate(JOINTS):
            on = (limited >> j) & 1
            if on.any():
                a.step(t, on * 0.8 + j, where="post", lw=1)
        a.set_yticks(range(8), JOINTS)
        state = [str(getattr(s["State"], "name", s["State"])) for _, s in status]
        changes = [0] + [k for k in range(1, len(state)) if state[k] != state[k - 1]]
        for k in changes:
            a.axvline(t[k], color="grey", lw=0.8)
            a.text(t[k], 8.1, state[k], fontsize=7, rotation=30)
        a.set_ylim(-0.2, 9.0)
    a.set(title="torque-limited joints (CtrlStatus.LimitedJoints) and state", xlabel="t [s]")
    a.grid(True)

    note = f"{args.log}: " + ", ".join(f"{k} {len(v)}" for k, v in sorted(series.items()))
    if invalid:
        note += "; invalid " + ", ".join(f"{k} {v}" for k, v in sorted(invalid.items()))
    fig.suptitle(note, fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=args.dpi)
    plt.close(fig)
    print(f"wrote {out}")
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "plot", help="plot a log (pose, torques against limits, slip flags) to PNG",
        description="Read a python-can log (.asc, .blf, .log, .csv, ...), decode it with pcwproto "
        "and plot the odometry path, the commanded torques against the torque limits, the slip "
        "residuals and flags, and the torque-limited joints with the state.")
    p.add_argument("log", metavar="LOG", help="the log file")
    p.add_argument("-o", "--output", help="PNG file (default: LOG with .png)")
    p.add_argument("--roll-limit", type=float, default=ROLL_LIMIT_NM,
                   help=f"roll torque limit in N·m (default: {ROLL_LIMIT_NM}, mu Q r)")
    p.add_argument("--steer-limit", type=float, default=STEER_LIMIT_NM,
                   help=f"steer torque limit in N·m (default: {STEER_LIMIT_NM}, mu Q b)")
    p.add_argument("--dpi", type=int, default=110, help="resolution (default: 110)")
    p.set_defaults(func=_run)
