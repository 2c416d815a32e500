"""pcwtool plot LOG: decode a python-can log and plot path, state, torques against limits, slip, twist."""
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


STATE_COLORS = {"BOOT": "tab:gray", "IDLE": "tab:blue", "ENABLED": "tab:green",
                "MOVING": "tab:orange", "STOPPING": "tab:olive", "FAULT": "tab:red",
                "ESTOP": "black"}


def _spans(t, on):
    """(start, width) of each run of True in on, a sample holding until the next one."""
    import numpy as np

    t = np.asarray(t, dtype=float)
    if len(t) == 0:
        return []
    nxt = np.append(t[1:], t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.05))
    out, start = [], None
    for k, flag in enumerate(on):
        if flag and start is None:
            start = t[k]
        if start is not None and (not flag or k == len(on) - 1):
            end = nxt[k] if flag else t[k]
            out.append((start, end - start))
            start = None
    return out


def build_figure(series: dict, log: str, roll_limit: float, steer_limit: float,
                 invalid: dict | None = None):
    """The figure of one log: path; state and torque-limited joints; roll and steer torques
    against their limits; slip residuals with the slip flags; the base twist."""
    import matplotlib.pyplot as plt
    import numpy as np

    from pcwplot import WHEEL_STYLES, figure_legend, legend_outside

    t0 = min(v[0][0] for v in series.values())
    fig = plt.figure(figsize=(14, 11), layout="constrained")
    grid = fig.add_gridspec(3, 2)
    a_path = fig.add_subplot(grid[0, 0])
    a_state = fig.add_subplot(grid[0, 1])
    a_roll = fig.add_subplot(grid[1, 0], sharex=a_state)
    a_steer = fig.add_subplot(grid[1, 1], sharex=a_state)
    a_slip = fig.add_subplot(grid[2, 0], sharex=a_state)
    a_twist = fig.add_subplot(grid[2, 1], sharex=a_state)

    pose = series.get("CtrlPose", [])
    if pose:
        x = np.array([s["X"] for _, s in pose])
        y = np.array([s["Y"] for _, s in pose])
        a_path.plot(x, y, "-", lw=1.5, color="tab:blue", label="odometry path")
        a_path.plot(x[:1], y[:1], "o", color="tab:green", label="start")
        a_path.plot(x[-1:], y[-1:], "s", color="tab:red", label="end")
        a_path.set_aspect("equal", adjustable="datalim")
        legend_outside(a_path)
    a_path.set(title="pose (CtrlPose)", xlabel="X [m]", ylabel="Y [m]")
    a_path.grid(True, alpha=0.3)

    status = series.get("CtrlStatus", [])
    names = ["rho1", "phi1", "rho2", "phi2", "rho3", "phi3", "rho4", "phi4"]
    if status:
        t = np.array([ts - t0 for ts, _ in status])
        limited = np.array([int(s["LimitedJoints"]) for _, s in status])
        for j in range(8):
            a_state.broken_barh(_spans(t, (limited >> j) & 1), (j + 0.15, 0.7),
                                color=WHEEL_STYLES[j // 2]["color"])
        state = [str(getattr(s["State"], "name", s["State"])) for _, s in status]
        for name in dict.fromkeys(state):
            a_state.broken_barh(_spans(t, [v == name for v in state]), (8.3, 0.9),
                                color=STATE_COLORS.get(name, "tab:purple"), label=name)
        legend_outside(a_state, title="state")
    a_state.set_yticks([k + 0.5 for k in range(8)] + [8.75], names + ["state"])
    a_state.set_ylim(0, 9.4)
    a_state.set(title="torque-limited joints (CtrlStatus.LimitedJoints) and state",
                xlabel="t [s]", ylabel="joint / state")
    a_state.grid(True, axis="x", alpha=0.3)

    for ax, kind, lim in ((a_roll, "Roll", roll_limit), (a_steer, "Steer", steer_limit)):
        for msg_name, sigs in TORQUE_SIGNALS:
            rows = series.get(msg_name, [])
            if not rows:
                continue
            t = np.array([ts - t0 for ts, _ in rows])
            for sig in sigs:
                if sig.startswith(f"Torque{kind}"):
                    i = int(sig[-1]) - 1
                    ax.plot(t, [float(s[sig]) for _, s in rows], lw=1, **WHEEL_STYLES[i],
                            label=f"wheel {i + 1}")
        ax.axhline(lim, color="r", ls=(0, (6, 3)), lw=1.2, label="+-limit")
        ax.axhline(-lim, color="r", ls=(0, (6, 3)), lw=1.2)
        ax.set_ylim(-1.3 * lim, 1.3 * lim)
        ax.set(title=f"commanded {kind.lower()} torques (CtrlTorque12/34) against the limit",
               xlabel="t [s]", ylabel=f"{kind.lower()} torque [N m]")
        ax.grid(True, alpha=0.3)

    slip = series.get("CtrlSlip", [])
    if slip:
        t = np.array([ts - t0 for ts, _ in slip])
        for i in range(4):
            a_slip.plot(t, [float(s[f"Slip{i + 1}"]) for _, s in slip], lw=1, **WHEEL_STYLES[i])
    if status:
        t = np.array([ts - t0 for ts, _ in status])
        flags = np.array([int(s["SlipWheels"]) for _, s in status])
        for i in range(4):
            # one lane per wheel above the curves (axes fraction 0.86..0.98)
            a_slip.broken_barh(_spans(t, (flags >> i) & 1), (0.86 + 0.03 * i, 0.025),
                               color=WHEEL_STYLES[i]["color"], transform=a_slip.get_xaxis_transform())
    a_slip.set_yscale("symlog", linthresh=1e-3)
    top = max([float(s[f"Slip{i}"]) for _, s in slip for i in range(1, 5)] or [0.0])
    a_slip.set_ylim(0, max(top, 1e-3) * 30)        # room for the flag lanes at the top
    a_slip.set(title="slip residual (CtrlSlip); lanes at the top: SlipWheels flags",
               xlabel="t [s]", ylabel="residual [m/s]")
    a_slip.grid(True, alpha=0.3)

    twist = series.get("CtrlTwist", [])
    if twist:
        t = np.array([ts - t0 for ts, _ in twist])
        a_twist.plot(t, [s["Vx"] for _, s in twist], "-", color="tab:blue", lw=1, label="Vx")
        a_twist.plot(t, [s["Vy"] for _, s in twist], "--", color="tab:orange", lw=1, label="Vy")
        a_w = a_twist.twinx()
        a_w.plot(t, [s["W"] for _, s in twist], ":", color="tab:purple", lw=1.5, label="W")
        a_w.set_ylabel("W [rad/s]", color="tab:purple")
        a_twist.legend(*[sum(z, []) for z in zip(a_twist.get_legend_handles_labels(),
                                                 a_w.get_legend_handles_labels())],
                       loc="upper left", bbox_to_anchor=(1.12, 1.0), fontsize=8,
                       borderaxespad=0.0)
    a_twist.set(title="base twist (CtrlTwist)", xlabel="t [s]", ylabel="Vx, Vy [m/s]")
    a_twist.grid(True, alpha=0.3)

    figure_legend(fig, [a_roll], ncol=5)
    note = f"{log}: " + ", ".join(f"{k} {len(v)}" for k, v in sorted(series.items()))
    if invalid:
        note += "; invalid " + ", ".join(f"{k} {v}" for k, v in sorted(invalid.items()))
    fig.suptitle(note, fontsize=8)
    return fig


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from pcwtool.errors import ToolError

    if not Path(args.log).exists():
        raise ToolError(f"no such log: {args.log}")
    series, invalid = read_log(args.log)
    if not series:
        raise ToolError(f"{args.log}: no valid pcw frames")
    out = args.output or str(Path(args.log).with_suffix(".png"))
    fig = build_figure(series, args.log, args.roll_limit, args.steer_limit, invalid)
    fig.savefig(out, dpi=args.dpi)
    plt.close(fig)
    print(f"wrote {out}")
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "plot", help="plot a log (path, state, torques against limits, slip, twist) to PNG",
        description="Read a python-can log (.asc, .blf, .log, .csv, ...), decode it with pcwproto "
        "and plot the odometry path, the state and the torque-limited joints, the commanded roll "
        "and steer torques against their limits, the slip residuals with the slip flags, and the "
        "base twist.")
    p.add_argument("log", metavar="LOG", help="the log file")
    p.add_argument("-o", "--output", help="PNG file (default: LOG with .png)")
    p.add_argument("--roll-limit", type=float, default=ROLL_LIMIT_NM,
                   help=f"roll torque limit in N·m (default: {ROLL_LIMIT_NM}, mu Q r)")
    p.add_argument("--steer-limit", type=float, default=STEER_LIMIT_NM,
                   help=f"steer torque limit in N·m (default: {STEER_LIMIT_NM}, mu Q b)")
    p.add_argument("--dpi", type=int, default=110, help="resolution (default: 110)")
    p.set_defaults(func=_run)
