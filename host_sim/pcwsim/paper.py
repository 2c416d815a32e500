"""The paper's simulations (Sec. V, Fig. 5-8) in SIL, as `make demo`.

    python -m pcwsim.paper --out out/paper

Runs, each the firmware (libpcw_sil.so) against the plant, commanded over CAN only:
- MTN-1, MTN-2, MIF-1, MIF-2 (Fig. 6): the Fig. 5 move (2 m in x, 1 m in y, theta held,
  7th-order polynomial). -1 = compensation of the wheel-ground resistances on, -2 = off; the
  plant always has them. All four run one trajectory: its duration is the firmware planner's
  shortest safe duration (HostMoveGoal Duration = 0) for each scheme, found in a planning pass,
  and the longer of the two (rounded up to the goal frame's 0.1 s) is then requested explicitly
  (the firmware checks it again and accepts it).
- MTN-lim, MIF-lim, MIF28-lim (Fig. 7-8): the torque-limit redistribution on, for MTN, MIFDC
  (consistent projector) and MIFDC with the paper's Eq. 28 projector; see `limit_setup()` for
  the limits and why.
- the low-friction slip scenario (pcwsim.slip).

Output in --out: results.json, slip.json, PNG figures, and the table on the terminal.
Metrics (all from the plant's ground truth and the frames; see `metrics()`).
"""

from __future__ import annotations

import os

# One BLAS thread per process: the runs are spread over processes, and the plant's small solves
# only lose from threads (must be set before numpy is imported).
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse
import concurrent.futures as cf
import json
import math
import multiprocessing as mp
import platform
import sys
import time
from pathlib import Path

import numpy as np

import pcwproto

from .scenario import MoveRun, MoveSpec

FIG5_GOAL = (2.0, 1.0, 0.0)
SETTLE_S = 1.0
# DriveCmd torques are quantised (0.005 N m, the DBC's scale): a sample counts as over its limit only beyond
# half a step, so rounding of an exactly-at-limit torque is not counted as a violation.
TORQUE_LSB = pcwproto.signal_scale("DriveCmd12", "TorqueRoll1")
RUN_ORDER = ("MTN-1", "MTN-2", "MIF-1", "MIF-2", "MTN-lim", "MIF-lim", "MIF28-lim")
SCHEME_OF = {"MTN": "MTN", "MIF": "MIFDC", "MIF28": "MIFDC_EQ28"}


# ----- metrics ---------------------------------------------------------------------------------

def wrap(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def window(run: MoveRun) -> np.ndarray:
    """Cycles from the start of the move to the end of the settle time (before DISABLE)."""
    t = run.arrays["t"]
    t1 = run.t_start + run.move_duration + run.spec.settle_s
    return (t > run.t_start) & (t <= t1 + 1e-9)


def metrics(run: MoveRun) -> dict:
    """The results.json entry of one run.

    Tracking error: the firmware's reference (its trajectory, read from its SIL status snapshot) vs
    the PLANT's true pose, not the odometry. Torques: what the drives received (DriveCmd).
    """
    a = run.arrays
    w = window(run)
    n = int(w.sum())
    if n < 2:
        raise RuntimeError(f"{run.spec.name}: the move never ran (goal {run.goal_status}, "
                           f"state {run.final_state})")
    dt = float(a["t"][1] - a["t"][0])
    ref, pose = a["ref"][w], a["pose"][w]
    e_pos = np.hypot(ref[:, 0] - pose[:, 0], ref[:, 1] - pose[:, 1])
    e_th = wrap(ref[:, 2] - pose[:, 2])
    goal = np.asarray(run.spec.goal, dtype=float)
    final = pose[-1]
    g = a["gamma"][w]
    ratio = np.abs(g) / run.t_lim
    over = np.abs(g) > run.t_lim + TORQUE_LSB / 2
    tv = float(np.abs(np.diff(g, axis=0)).sum()) / (dt * (n - 1))
    slipping = a["slipping"][w].any(axis=1)
    return {
        "rms_pos_err_m": float(np.sqrt(np.mean(e_pos ** 2))),
        "max_pos_err_m": float(e_pos.max()),
        "rms_theta_err_rad": float(np.sqrt(np.mean(e_th ** 2))),
        "final_pos_err_m": float(np.hypot(*(goal[:2] - final[:2]))),
        "final_theta_err_rad": float(abs(wrap(goal[2] - final[2]))),
        "max_torque_ratio": float(ratio.max()),
        "limit_violation_samples": int(over.sum()),
        "torque_tv_nm_per_s": tv,
        "min_delivered": float(a["delivered"][w].min()),
        "limited_cycles": int((a["limited"][w] != 0).sum()),
        "slip_time_s": float(slipping.sum() * dt),
        "duration_s": float(run.move_duration),
        "goal_status": run.goal_status,
        "fault": run.fault,
        "window_s": float(n * dt),
    }


# Chatter: a reversal is a tick-to-tick sign change of one joint's torque step where both steps
# exceed this (N m). Torque total variation alone is not a chatter measure: a quantised, sharply
# smoothed command raises it without any limit being involved.
REVERSAL_STEP_NM = 0.05


def reversals(gamma: np.ndarray, step: float = REVERSAL_STEP_NM) -> int:
    """Sign reversals of consecutive torque steps, both above `step`, summed over joints."""
    d = np.diff(np.asarray(gamma, dtype=float), axis=0)
    a, b = d[1:], d[:-1]
    return int(((a * b < 0.0) & (np.abs(a) > step) & (np.abs(b) > step)).sum())


def limit_metrics(run: MoveRun) -> dict:
    """The limit experiments' metrics of one run, on top of metrics().

    Limits: T_lim after the live parameters (what the allocation had to respect during the move).
    `violations` counts cycles in which the allocation's output (the control core's torques,
    before the application's actuator guard) exceeds T_lim on any joint by more than half a
    DriveCmd LSB; `violations_drive` the same on what the drives received (after the guard, which
    clips to the actuator limits). `reversals` on the drives' torques. Wrench errors from the
    core's own F* and J_I^T Gamma: `force_error_max_n` = max |(J_I^T Gamma - F*)_xy| (N),
    `moment_error_max_nm` the yaw part, `dir_error_max_n` the force error beyond the delivered
    fraction, max |(J_I^T Gamma - delivered F*)_xy| (zero for a direction-preserving allocation).
    """
    a = run.arrays
    w = window(run)
    t_lim = np.asarray(run.t_lim, dtype=float)
    ga, gd = a["alloc_gamma"][w], a["gamma"][w]
    tol = TORQUE_LSB / 2
    fs, ach, dl = a["f_star"][w], a["achieved"][w], a["delivered"][w]
    err = ach - fs
    derr = ach - dl[:, None] * fs
    clamps = a["torque_clamps"][w]
    m = metrics(run)
    return {
        "violations": int((np.abs(ga) > t_lim + tol).any(axis=1).sum()),
        "violations_drive": int((np.abs(gd) > t_lim + tol).any(axis=1).sum()),
        "reversals": reversals(gd),
        "max_ratio": float((np.abs(ga) / t_lim).max()),
        "max_ratio_drive": float((np.abs(gd) / t_lim).max()),
        "scaled_cycles": int((dl < 1.0 - 1e-6).sum()),
        "limited_cycles": int((a["limited"][w] != 0).sum()),
        "min_delivered": float(dl.min()),
        "force_error_max_n": float(np.hypot(err[:, 0], err[:, 1]).max()),
        "moment_error_max_nm": float(np.abs(err[:, 2]).max()),
        "dir_error_max_n": float(np.hypot(derr[:, 0], derr[:, 1]).max()),
        "guard_clamps": int(clamps[-1] - clamps[0]) if len(clamps) else 0,
        # exact allocation: cycles that fell back to a verified breakpoint / hit the cap
        "alloc_fallback_cycles": int(((a["alloc_flags"][w] & 0x10) != 0).sum()),
        "aborted": run.goal_status != "DONE",
        "goal_status": run.goal_status,
        "fault": run.fault,
        "rms_pos_mm": 1e3 * m["rms_pos_err_m"],
        "max_pos_mm": 1e3 * m["max_pos_err_m"],
        "rms_theta_mrad": 1e3 * m["rms_theta_err_rad"],
        "final_pos_mm": 1e3 * m["final_pos_err_m"],
        "payload_kg": float(run.spec.plant_params.get("m_payload", 0.0)),
        "t_lim": t_lim[:2].tolist(),
        "cycles": int(w.sum()),
    }


# ----- the runs --------------------------------------------------------------------------------

def limit_setup() -> dict:
    """The -lim runs: what is changed and why (also written to results.json's params)."""
    return LIMITS


# The -lim runs (stated in results.json and RESULTS.md). The firmware's planner never accepts
# a move whose feed-forward torques exceed plan_margin (0.8) * T_lim, so on a planned move the
# redistribution only ever sees what the model does not know. Two changes, both the way a user
# would meet them:
# - tau_roll_max = 4.5 N m (SET over the parameter service; default 20, T_lim roll was the
#   non-slip 10.25): the lowest half N m at which the planner still accepts the common Fig. 5
#   trajectory for MIFDC (it plans MIFDC at 4.16 s with 4.5 N m, 4.31 s with 4.4 N m, 4.57 s with
#   4.2 N m, against the common 4.3 s), so MIFDC's roll joints plan close to the 80 % of T_lim
#   that MTN's steer joints already reach at the default limits (MTN is what sets the common
#   duration). Both schemes then run the same trajectory from about the same distance to their
#   limits.
# - an undeclared payload of 60 kg (a 0.6 m x 0.6 m box, centred) on the plant; the firmware keeps
#   payload_mass = 0. The real robot is 47 % heavier than the model, the feedback asks for the
#   difference, and joints the planner kept at 80 % of T_lim are pushed past it along the move.
LIMITS = {
    "fw_params": {"tau_roll_max": 4.5},
    "plant_payload_kg": 60.0,
    "plant_payload_izz_kgm2": 60.0 * (0.6 ** 2 + 0.6 ** 2) / 12.0,
    "why": "tau_roll_max lowered so that the common trajectory plans at ~80 % of T_lim on the "
           "roll joints (MIFDC) as on the steer joints (MTN); undeclared payload so that the "
           "real torque need exceeds what the planner allowed for",
}


def fig6_specs(duration: float, goal=FIG5_GOAL, settle_s: float = SETTLE_S) -> list[MoveSpec]:
    out = []
    for name in ("MTN-1", "MTN-2", "MIF-1", "MIF-2"):
        fam, var = name.split("-")
        out.append(MoveSpec(name=name, scheme=SCHEME_OF[fam], compensation=(var == "1"),
                            torque_limits=False, goal=tuple(goal), duration=duration,
                            settle_s=settle_s))
    return out


def lim_specs(duration: float, goal=FIG5_GOAL, settle_s: float = SETTLE_S,
              limits: dict | None = None) -> list[MoveSpec]:
    lim = LIMITS if limits is None else limits
    plant = {"m_payload": lim["plant_payload_kg"], "i_payload": lim["plant_payload_izz_kgm2"]}
    out = []
    for name in ("MTN-lim", "MIF-lim", "MIF28-lim"):
        fam = name.split("-")[0]
        out.append(MoveSpec(name=name, scheme=SCHEME_OF[fam], compensation=True,
                            torque_limits=True, goal=tuple(goal), duration=duration,
                            settle_s=settle_s, fw_params=dict(lim["fw_params"]),
                            plant_params=plant))
    return out


_PROGRESS = None


def _init_worker(q):
    global _PROGRESS
    _PROGRESS = q


def _report(n: int) -> None:
    if _PROGRESS is not None:
        _PROGRESS.put(n)


def _run_one(spec: MoveSpec):
    from .scenario import run_move
    t0 = time.process_time()
    acc = [0]

    def prog(k):
        acc[0] += k
        if acc[0] >= 50:
            _report(acc[0])
            acc[0] = 0

    run = run_move(spec, progress=prog)
    _report(acc[0])
    run.frames = []  # the demo does not ship the frames back across processes
    return run, time.process_time() - t0


def _plan_one(scheme: str, goal) -> tuple[float, float, float]:
    """(planned duration, sim s, CPU s) of a planning pass."""
    from .scenario import plan_duration
    t0 = time.process_time()
    dur, sim_s = plan_duration(scheme, goal)
    return dur, sim_s, time.process_time() - t0


def run_all(specs: list[MoveSpec], jobs: int, desc: str) -> dict[str, tuple[MoveRun, float]]:
    """Run specs in `jobs` processes with one tqdm bar in sim-time cycles."""
    from tqdm import tqdm
    # bar in sim cycles; a planner-chosen duration is not known before the run: guess 3 s
    est = sum(int(((s.duration or 3.0) + s.settle_s + 0.7) / pcwproto.control_period_s())
              for s in specs)
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    q = ctx.Queue()
    out = {}
    with tqdm(total=est, desc=desc, unit="cyc", leave=True, dynamic_ncols=True,
              disable=None) as bar, \
            cf.ProcessPoolExecutor(jobs, mp_context=ctx, initializer=_init_worker,
                                   initargs=(q,)) as ex:
        futs = {ex.submit(_run_one, s): s.name for s in specs}
        pending = set(futs)
        while pending:
            done, pending = cf.wait(pending, timeout=0.2)
            while not q.empty():
                bar.update(q.get_nowait())
            for f in done:
                out[futs[f]] = f.result()
                bar.set_postfix_str(f"{futs[f]} done")
        while not q.empty():
            bar.update(q.get_nowait())
        bar.total = bar.n
        bar.refresh()
    return out


# ----- the table -------------------------------------------------------------------------------

COLUMNS = (("rms_pos_err_m", "rms e_p [mm]", 1e3, "{:8.2f}"),
           ("max_pos_err_m", "max e_p [mm]", 1e3, "{:8.2f}"),
           ("rms_theta_err_rad", "rms e_th [mrad]", 1e3, "{:8.2f}"),
           ("final_pos_err_m", "final e_p [mm]", 1e3, "{:8.2f}"),
           ("max_torque_ratio", "max |G|/Tlim", 1, "{:7.3f}"),
           ("limit_violation_samples", "viol.", 1, "{:6d}"),
           ("torque_tv_nm_per_s", "TV [Nm/s]", 1, "{:8.1f}"),
           ("min_delivered", "min deliv.", 1, "{:6.3f}"),
           ("slip_time_s", "slip [s]", 1, "{:6.3f}"),
           ("duration_s", "T [s]", 1, "{:5.2f}"))


def table(results: dict) -> str:
    head = f"{'run':10s} " + " ".join(f"{h:>{max(8, len(h))}s}" for _, h, _, _ in COLUMNS)
    lines = [head, "-" * len(head)]
    for name in RUN_ORDER:
        if name not in results:
            continue
        r = results[name]
        cells = []
        for key, h, scale, fmt in COLUMNS:
            v = r[key] * scale if scale != 1 else r[key]
            cells.append(f"{fmt.format(v):>{max(8, len(h))}s}")
        lines.append(f"{name:10s} " + " ".join(cells))
    return "\n".join(lines)


def markdown_table(results: dict) -> str:
    head = "| run | " + " | ".join(h.replace("|", "&#124;") for _, h, _, _ in COLUMNS) + " |"
    sep = "|---|" + "---:|" * len(COLUMNS)
    rows = [head, sep]
    for name in RUN_ORDER:
        if name in results:
            r = results[name]
            rows.append(f"| {name} | " + " | ".join(
                fmt.format(r[k] * s if s != 1 else r[k]).strip() for k, _, s, fmt in COLUMNS) + " |")
    return "\n".join(rows)


# ----- figures ---------------------------------------------------------------------------------

def _rel_t(run: MoveRun) -> np.ndarray:
    return run.arrays["t"] - run.t_start


def _fig_trajectory(out: Path, runs: dict) -> None:
    import matplotlib.pyplot as plt
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    ref_run = runs["MIF-1"]
    w = window(ref_run)
    ax.plot(ref_run.arrays["ref"][w, 0], ref_run.arrays["ref"][w, 1], "k--", lw=2,
            label="reference (firmware)")
    for name in ("MTN-1", "MTN-2", "MIF-1", "MIF-2"):
        r = runs[name]
        w = window(r)
        ax.plot(r.arrays["pose"][w, 0], r.arrays["pose"][w, 1], lw=1, label=f"{name} (plant truth)")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Fig. 5 move: path")
    t = _rel_t(ref_run)
    w = window(ref_run)
    for k, lab in enumerate(("X [m]", "Y [m]", "theta [rad]")):
        ax2.plot(t[w], ref_run.arrays["ref"][w, k], label=lab)
    ax2.set_xlabel("t since move start [s]")
    ax2.set_title(f"reference, T = {ref_run.move_duration:.2f} s (7th-order polynomial)")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "trajectory.png", dpi=120)
    plt.close(fig)


def _fig_tracking(out: Path, runs: dict) -> None:
    import matplotlib.pyplot as plt
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for name in ("MTN-1", "MTN-2", "MIF-1", "MIF-2", "MTN-lim", "MIF-lim", "MIF28-lim"):
        r = runs.get(name)
        if r is None:
            continue
        w = window(r)
        a = r.arrays
        e = np.hypot(a["ref"][w, 0] - a["pose"][w, 0], a["ref"][w, 1] - a["pose"][w, 1])
        eth = wrap(a["ref"][w, 2] - a["pose"][w, 2])
        style = "-" if not name.endswith("lim") else ":"
        ax.plot(_rel_t(r)[w], e * 1e3, style, lw=1, label=name)
        ax2.plot(_rel_t(r)[w], eth * 1e3, style, lw=1, label=name)
    ax.set_ylabel("position error [mm]")
    ax2.set_ylabel("orientation error [mrad]")
    ax2.set_xlabel("t since move start [s]")
    ax.set_title("Tracking errors, firmware reference vs plant truth (Fig. 6; -lim: Fig. 7-8 runs)")
    for a_ in (ax, ax2):
        a_.grid(True, alpha=0.3)
    ax.legend(fontsize=8, ncol=4)
    fig.tight_layout()
    fig.savefig(out / "tracking_errors.png", dpi=120)
    plt.close(fig)


def _fig_torques(out: Path, runs: dict, names, fname: str, title: str) -> None:
    import matplotlib.pyplot as plt
    names = [n for n in names if n in runs]
    fig, axes = plt.subplots(len(names), 2, figsize=(12, 2.6 * len(names)), sharex=True,
                             squeeze=False)
    for row, name in enumerate(names):
        r = runs[name]
        w = window(r)
        t = _rel_t(r)[w]
        g = r.arrays["gamma"][w]
        for col, (first, lab) in enumerate(((0, "roll"), (1, "steer"))):
            ax = axes[row, col]
            for i in range(4):
                ax.plot(t, g[:, first + 2 * i], lw=0.8, label=f"{lab} {i + 1}")
            lim = r.t_lim[first]
            ax.axhline(lim, color="r", ls="--", lw=1)
            ax.axhline(-lim, color="r", ls="--", lw=1, label="T_lim")
            ax.set_title(f"{name}: {lab} torques [N m]", fontsize=9)
            ax.grid(True, alpha=0.3)
            if row == 0:
                ax.legend(fontsize=7, ncol=5)
    for ax in axes[-1]:
        ax.set_xlabel("t since move start [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out / fname, dpi=110)
    plt.close(fig)


def _fig_limited(out: Path, runs: dict) -> None:
    import matplotlib.pyplot as plt
    names = [n for n in ("MTN-lim", "MIF-lim", "MIF28-lim") if n in runs]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names)), sharex=True,
                             squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        r = runs[name]
        w = window(r)
        t = _rel_t(r)[w]
        lim = r.arrays["limited"][w].astype(int)
        for j in range(8):
            on = (lim >> j) & 1
            ax.fill_between(t, j, j + 0.8 * on, step="post", lw=0)
        ax2 = ax.twinx()
        ax2.plot(t, r.arrays["delivered"][w], "k", lw=0.8)
        ax2.set_ylim(0, 1.05)
        ax2.set_ylabel("delivered")
        ax.set_yticks(np.arange(8) + 0.4)
        ax.set_yticklabels(["rho1", "phi1", "rho2", "phi2", "rho3", "phi3", "rho4", "phi4"],
                           fontsize=7)
        ax.set_title(f"{name}: joints regulated by the redistribution, delivered fraction", fontsize=9)
    axes[-1, 0].set_xlabel("t since move start [s]")
    fig.tight_layout()
    fig.savefig(out / "limited_joints.png", dpi=110)
    plt.close(fig)


def all_figures(out: Path, runs: dict, slip_run=None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    _fig_trajectory(out, runs)
    _fig_tracking(out, runs)
    _fig_torques(out, runs, ("MTN-1", "MIF-1"), "torques_unlimited.png",
                 "Joint torques without limits (Fig. 7a / 8a)")
    _fig_torques(out, runs, ("MTN-lim", "MIF-lim", "MIF28-lim"), "torques_limited.png",
                 "Joint torques with the torque-limit redistribution (Fig. 7b / 8b)")
    _fig_limited(out, runs)
    if slip_run is not None:
        from . import slip
        slip.figure(out, slip_run)


# ----- main ------------------------------------------------------------------------------------

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m pcwsim.paper",
        description="Reproduce the paper's simulations (Sec. V, Fig. 5-8) and the slip scenario "
                    "in SIL: the firmware library against the plant, over CAN frames.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="runs: MTN-1, MTN-2, MIF-1, MIF-2 (compensation on/off), MTN-lim, MIF-lim, "
               "MIF28-lim\n(redistribution on, tau_roll_max = 4.5 N m over CAN, 60 kg payload "
               "the firmware\ndoes not know), all on one planner-accepted trajectory; slip: "
               "mu = 0.2 floor.\nwrites OUT/results.json, OUT/slip.json and PNG figures; "
               "docs/RESULTS.md explains them.")
    ap.add_argument("--out", default="out/paper", help="output folder (default: %(default)s)")
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                    help="runs in parallel processes (default: %(default)s)")
    ap.add_argument("--goal", default="2,1,0", help="X,Y,THETA of the move (default: %(default)s)")
    ap.add_argument("--settle", type=float, default=SETTLE_S,
                    help="seconds after the move's end counted in the metrics (default: %(default)s)")
    ap.add_argument("--no-slip", action="store_true", help="skip the slip scenario")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    args = ap.parse_args(argv)
    goal = tuple(float(v) for v in args.goal.split(","))
    if len(goal) != 3:
        ap.error("--goal needs X,Y,THETA")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from .sil import find_library
    lib = find_library()
    wall0 = time.perf_counter()
    cpu0 = time.process_time()

    # 1. the planner's shortest safe durations for the two schemes (Duration = 0)
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    with cf.ProcessPoolExecutor(args.jobs, mp_context=ctx) as ex:
        plans = dict(zip(("MTN", "MIFDC"), ex.map(_plan_one, ("MTN", "MIFDC"), (goal, goal))))
    planned = {k: v[0] for k, v in plans.items()}
    common = math.ceil(max(planned.values()) * 10.0 - 1e-6) / 10.0
    print("firmware planner, shortest safe duration of the move: "
          + ", ".join(f"{k} {v:.3f} s" for k, v in planned.items())
          + f"; every run requests {common:.1f} s")

    # 2. every run, spread over the processes
    specs = fig6_specs(common, goal, args.settle) + lim_specs(common, goal, args.settle)
    slip_specs = {}
    if not args.no_slip:
        from . import slip
        slip_specs = slip.specs(goal)
    runs = run_all(specs + list(slip_specs.values()), args.jobs, "SIL runs")
    results = {name: metrics(runs[name][0]) for name in RUN_ORDER}
    sim_s = sum(v[1] for v in plans.values()) + sum(r.sim_time_s for r, _ in runs.values())
    cpu_s = sum(v[2] for v in plans.values()) + sum(c for _, c in runs.values())
    slip_res = slip_run = None
    if slip_specs:
        slip_runs = {k: runs[s.name][0] for k, s in slip_specs.items()}
        slip_res = slip.analyse_pair(slip_runs)
        slip_run = slip_runs["slippery"]
        (out / "slip.json").write_text(json.dumps(slip_res, indent=2) + "\n")
    not_accepted = {n: f"{r['goal_status']} (fault {r['fault']})" for n, r in results.items()
                    if r["goal_status"] != "DONE"}
    wall = time.perf_counter() - wall0
    params = {
        "goal": list(goal),
        "planned_duration_s": planned,
        "fig6_duration_s": common,
        "settle_s": args.settle,
        "limits": LIMITS,
        "specs": {s.name: s.as_dict() for s in specs},
        "fw_params": {name: runs[name][0].fw_params for name in RUN_ORDER},
        "t_lim": {name: runs[name][0].t_lim.tolist() for name in RUN_ORDER},
        "control_period_s": pcwproto.control_period_s(),
        "plant_substeps": 10,
        "plant_defaults": _plant_defaults(),
        "sil_library": str(lib),
        "repo": _repo_state(),
        "torque_lsb_nm": TORQUE_LSB,
        "metric_notes": {
            "window": "from the first MOVING cycle to the move's end plus settle_s",
            "pos_err": "firmware reference vs plant true pose (not odometry)",
            "limit_violation_samples": "(cycle, joint) samples with |Gamma| > T_lim + LSB/2",
            "torque_tv_nm_per_s": "sum over joints and cycles of |dGamma|, per second",
        },
    }
    timing = {"wall_s": wall, "sim_s": sim_s, "cpu_s_runs": cpu_s,
              "realtime_factor_per_process": sim_s / cpu_s if cpu_s > 0 else None,
              "realtime_factor_wall": sim_s / wall, "jobs": args.jobs,
              "machine": platform.machine(), "python": platform.python_version()}
    doc = dict(results)
    doc["params"] = params
    doc["timing"] = timing
    (out / "results.json").write_text(json.dumps(doc, indent=2) + "\n")
    if not args.no_plots:
        all_figures(out, {n: runs[n][0] for n in RUN_ORDER}, slip_run)
    print()
    print(table(results))
    if slip_res is not None:
        from . import slip
        print()
        print(slip.table(slip_res))
    for n, st in not_accepted.items():
        print(f"note: {n} ended with GoalStatus {st} (see results.json)")
    print()
    print(f"simulated {sim_s:.1f} s in {wall:.1f} s wall with {args.jobs} processes: real-time "
          f"factor {sim_s / wall:.2f} overall, {timing['realtime_factor_per_process']:.2f} per "
          f"process (sim s per CPU s)")
    print(f"wrote {out}/results.json" + (f", {out}/slip.json" if slip_res else "")
          + ("" if args.no_plots else f" and the figures in {out}/"))
    return 0


def _repo_state() -> dict:
    """The commit the run was made from, and whether the tree had local changes."""
    import subprocess
    from .sil import REPO
    try:
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--",
                                "firmware", "host_sim", "protocol"], capture_output=True,
                               text=True, timeout=10, check=True).stdout.strip() != ""
        return {"commit": head, "local_changes": dirty}
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "local_changes": None}


def _plant_defaults() -> dict:
    import dataclasses
    from .plant.params import PlantParams
    return {k: (list(v) if isinstance(v, tuple) else v)
            for k, v in dataclasses.asdict(PlantParams()).items()}


if __name__ == "__main__":
    sys.exit(main())
