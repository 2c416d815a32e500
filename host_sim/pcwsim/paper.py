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
- MIF-fast, MTN-fast (issue 12): the Fig. 5 displacement as fast as the time-optimal planner
  allows (plan_mode 1, pcw_topp.h) on the plant with load transfer, centre of mass 0.25 m up;
  see `fast_setup()`.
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
FIG6_RUNS = ("MTN-1", "MTN-2", "MIF-1", "MIF-2")
# The limit runs (issue 8): runtime limits 30 % below each scheme's own unconstrained peak,
# exact allocation and the paper's heuristic; then the model-error run of the earlier demo.
LIM_RUNS = ("MTN-lim", "MIF-lim", "MTN-limC", "MIF28-lim",
            "MTN-lim-paper", "MIF-lim-paper", "MTN-limC-paper", "MIF28-lim-paper")
MODEL_ERROR_RUN = "MIF-undeclared-payload"
FAST_RUNS = ("MIF-fast", "MTN-fast")
RUN_ORDER = FIG6_RUNS + LIM_RUNS + (MODEL_ERROR_RUN,) + FAST_RUNS
SCHEME_OF = {"MTN": "MTN", "MIF": "MIFDC", "MIF28": "MIFDC_EQ28"}
# runtime limits = LIMIT_FRACTION x the unconstrained run's peak |Gamma| (roll and steer apart)
LIMIT_FRACTION = 0.7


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
    clips to the actuator limits). `reversals` on the drives' torques. Wrench errors against the
    core's own F*, with the torques the drives received and J_I at the plant's steering angles:
    `force_error_max_n` = max |(J_I^T Gamma - F*)_xy| (N), `moment_error_max_nm` the yaw part,
    `dir_error_max_n` the force error beyond the delivered fraction, max
    |(J_I^T Gamma - delivered F*)_xy| (zero for a direction-preserving allocation, up to the
    drive commands' quantisation); `alloc_force_error_max_n` the same as the first with the
    allocation's own output (before the guard).
    """
    a = run.arrays
    w = window(run)
    t_lim = np.asarray(run.t_lim, dtype=float)
    ga, gd = a["alloc_gamma"][w], a["gamma"][w]
    tol = TORQUE_LSB / 2
    fs, dl = a["f_star"][w], a["delivered"][w]
    from .reference.kinematics import J_I
    from .reference.params import Params
    par = Params()
    ach = np.array([J_I(par, ph).T @ g for ph, g in zip(a["phi"][w], gd)])
    err = ach - fs
    derr = ach - dl[:, None] * fs
    aerr = a["achieved"][w] - fs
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
        "alloc_force_error_max_n": float(np.hypot(aerr[:, 0], aerr[:, 1]).max()),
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
    """The model-error run: what is changed and why (also written to results.json's params)."""
    return LIMITS


# The model-error run (MODEL_ERROR_RUN; until issue 8 the demo's only "-lim" runs): the planner
# never accepts a move whose feed-forward torques exceed plan_margin (0.8) * T_lim, so on a planned
# move the allocation only sees what the model does not know. Two changes:
# - tau_roll_max = 4.5 N m (SET over the parameter service; default 20): MIFDC's roll joints plan
#   close to the 80 % of T_lim that MTN's steer joints reach at the default limits;
# - an undeclared payload of 60 kg (a 0.6 m x 0.6 m box, centred) on the plant; the firmware keeps
#   payload_mass = 0. The real robot is 47 % heavier than the model, the feedback asks for the
#   difference, and joints the planner kept at 80 % of T_lim are pushed past it along the move.
LIMITS = {
    "fw_params": {"tau_roll_max": 4.5},
    "plant_payload_kg": 60.0,
    "plant_payload_izz_kgm2": 60.0 * (0.6 ** 2 + 0.6 ** 2) / 12.0,
    "why": "model error: the plant carries 60 kg the firmware does not know; tau_roll_max "
           "lowered so that the planned move sits near the roll limits",
}


def fig6_specs(duration: float, goal=FIG5_GOAL, settle_s: float = SETTLE_S) -> list[MoveSpec]:
    out = []
    for name in FIG6_RUNS:
        fam, var = name.split("-")
        out.append(MoveSpec(name=name, scheme=SCHEME_OF[fam], compensation=(var == "1"),
                            torque_limits=False, goal=tuple(goal), duration=duration,
                            settle_s=settle_s))
    return out


def model_error_spec(duration: float, goal=FIG5_GOAL, settle_s: float = SETTLE_S,
                     limits: dict | None = None) -> MoveSpec:
    lim = LIMITS if limits is None else limits
    plant = {"m_payload": lim["plant_payload_kg"], "i_payload": lim["plant_payload_izz_kgm2"]}
    return MoveSpec(name=MODEL_ERROR_RUN, scheme="MIFDC", compensation=True, torque_limits=True,
                    goal=tuple(goal), duration=duration, settle_s=settle_s,
                    fw_params=dict(lim["fw_params"]), plant_params=plant)


def peak_torques(run: MoveRun) -> tuple[float, float]:
    """max |Gamma| of the roll joints and of the steer joints over the run's window (what the
    allocation asked for)."""
    g = np.abs(run.arrays["alloc_gamma"][window(run)])
    return float(g[:, 0::2].max()), float(g[:, 1::2].max())


def runtime_limits(unlimited: dict) -> dict:
    """Per scheme (MTN, MIF) the runtime limits: LIMIT_FRACTION x the unconstrained peak."""
    out = {}
    for fam, name in (("MTN", "MTN-1"), ("MIF", "MIF-1")):
        roll, steer = peak_torques(unlimited[name])
        out[fam] = {"peak_roll_nm": roll, "peak_steer_nm": steer,
                    "tau_roll_max": round(LIMIT_FRACTION * roll, 3),
                    "tau_steer_max": round(LIMIT_FRACTION * steer, 3)}
    return out


def lim_specs(duration: float, rt_limits: dict, goal=FIG5_GOAL,
              settle_s: float = SETTLE_S) -> list[MoveSpec]:
    """The limit runs. Mechanism: the move is planned with the default limits (the planner would
    stretch it otherwise); once the planner has accepted the goal the host SETs tau_roll_max and
    tau_steer_max over the parameter service (live parameters: the actuator limits may change while
    the robot is enabled or moving, the plan keeps its own copy), so the whole move runs under
    limits 30 % below what it needs. -paper: redistribution = 1 (the paper's heuristic alone),
    set in IDLE before the move."""
    table_ = {"MTN-lim": ("MTN", "MTN"), "MIF-lim": ("MIFDC", "MIF"),
              "MTN-limC": ("MTN", "MIF"), "MIF28-lim": ("MIFDC_EQ28", "MIF")}
    out = []
    for name in LIM_RUNS:
        base = name.replace("-paper", "")
        scheme, lim_of = table_[base]
        lim = rt_limits[lim_of]
        fw = {"redistribution": 1.0} if name.endswith("-paper") else {}
        out.append(MoveSpec(name=name, scheme=scheme, compensation=True, torque_limits=True,
                            goal=tuple(goal), duration=duration, settle_s=settle_s, fw_params=fw,
                            live_params={"tau_roll_max": lim["tau_roll_max"],
                                         "tau_steer_max": lim["tau_steer_max"]}))
    return out


_PROGRESS = None


# ----- the time-optimal runs (issue 12) --------------------------------------------------------

FAST_COM_HEIGHT_M = 0.25
# The firmware's parameters of the fast runs:
# - plan_mode 1: the time-optimal time scaling of the straight path (pcw_topp.h), the septic stretch
#   as its fallback; plan_jerk 40 m/s^3 at the ends;
# - friction_circle 1: the exact allocation keeps each wheel inside its friction circle at its
#   load Q_i(a) (without it MIFDC's own torques load the unloaded wheel beyond its share: the
#   issue's 2.00 s bound);
# - mu 0.44, plan_margin 1: the friction the firmware may use, declared as 0.85 of the floor's
#   0.6 less f_o = 0.06. Why: the allocation's circle bounds Gamma / r, while a braking wheel's
#   contact force is |Gamma_rho| / r + f_o Q (the rolling resistance opposes the spin too), and
#   the allocation puts the unloaded wheel on its circle; so the floor sees at most
#   (0.44 + 0.06) / 0.6 = 0.83 of its friction from the allocation. The planner's own polygon
#   includes the resistance (pcw_topp.h), so its plan is feasible in that set.
# - com_height 0.25: the load transfer the firmware models; the plant's bodies are raised to the
#   same centre of mass (fast_plant_params()).
FAST_FW = {"plan_mode": 1.0, "plan_jerk": 40.0, "friction_circle": 1.0, "mu": 0.44,
           "plan_margin": 1.0, "com_height": FAST_COM_HEIGHT_M}
FAST_TARGETS = {"duration_s": 1.8, "slip_time_s": 0.0, "friction_use_max": 0.85, "final_pos_mm": 2.0}


def fast_plant_params(com_height: float = FAST_COM_HEIGHT_M) -> dict:
    """Plant overrides that put the robot's centre of mass at com_height (the base links raised;
    wheel centres at r and forks where they are)."""
    from .plant.params import PlantParams
    pp = PlantParams()
    m_mod = pp.m_wheel + pp.m_fork + pp.m_base
    z_base = (com_height * m_mod - pp.m_wheel * pp.r - pp.m_fork * pp.z_fork) / pp.m_base
    return {"z_base": z_base, "load_transfer": True}


def fast_specs(goal=FIG5_GOAL, settle_s: float = SETTLE_S) -> list[MoveSpec]:
    return [MoveSpec(name=name, scheme=SCHEME_OF[name.split("-")[0]], compensation=True,
                     torque_limits=True, goal=tuple(goal), duration=0.0, settle_s=settle_s,
                     fw_params=dict(FAST_FW), plant_params=fast_plant_params())
            for name in FAST_RUNS]


def fast_metrics(run: MoveRun) -> dict:
    """The issue's figures of a fast run, from the plant's ground truth."""
    m = metrics(run)
    w = window(run)
    fr = run.arrays["friction_ratio"][w]
    out = {
        "duration_s": m["duration_s"],
        "slip_time_s": m["slip_time_s"],
        "friction_use_max": float(fr.max()),
        "friction_use_max_wheel": int(np.argmax(fr.max(axis=0))) + 1,
        "final_pos_mm": m["final_pos_err_m"] * 1e3,
        "rms_pos_mm": m["rms_pos_err_m"] * 1e3,
        "max_pos_mm": m["max_pos_err_m"] * 1e3,
        "load_transfer": bool(run.spec.plant_params.get("load_transfer", True)),
        "com_height_m": FAST_COM_HEIGHT_M,
        "plan_mode": run.spec.fw_params.get("plan_mode", 0.0),
        "targets": FAST_TARGETS,
    }
    out["met"] = {"duration_s": out["duration_s"] <= FAST_TARGETS["duration_s"],
                  "no_slip": out["slip_time_s"] <= FAST_TARGETS["slip_time_s"],
                  "friction_use_max": out["friction_use_max"] <= FAST_TARGETS["friction_use_max"],
                  "final_pos_mm": out["final_pos_mm"] <= FAST_TARGETS["final_pos_mm"]}
    return out


FAST_COLUMNS = (("duration_s", "T [s]", 1, "{:.3f}"), ("slip_time_s", "slip [s]", 1, "{:.3f}"),
                ("friction_use_max", "friction use", 1, "{:.3f}"),
                ("final_pos_mm", "final e_p [mm]", 1, "{:.2f}"), ("rms_pos_mm", "rms e_p [mm]", 1, "{:.2f}"),
                ("max_pos_mm", "max e_p [mm]", 1, "{:.2f}"))


def fast_table(results: dict) -> str:
    return table(results, FAST_RUNS, FAST_COLUMNS)


def markdown_fast_table(results: dict) -> str:
    return markdown_table(results, FAST_RUNS, FAST_COLUMNS)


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


LIM_COLUMNS = (("violations", "viol", 1, "{:d}"), ("max_ratio", "max|G|/T", 1, "{:.3f}"),
               ("reversals", "rev", 1, "{:d}"), ("scaled_cycles", "scaled", 1, "{:d}"),
               ("min_delivered", "min dl", 1, "{:.3f}"), ("force_error_max_n", "|dF| [N]", 1, "{:.1f}"),
               ("dir_error_max_n", "dir [N]", 1, "{:.1f}"), ("guard_clamps", "clamps", 1, "{:d}"),
               ("rms_pos_mm", "rms e_p [mm]", 1, "{:.2f}"), ("max_pos_mm", "max e_p [mm]", 1, "{:.2f}"),
               ("rms_theta_mrad", "rms e_th [mrad]", 1, "{:.2f}"),
               ("final_pos_mm", "final e_p [mm]", 1, "{:.2f}"), ("aborted", "aborted", 1, "{}"),
               ("payload_kg", "payload [kg]", 1, "{:.0f}"))


def _rows(results: dict, names, columns):
    for name in names:
        if name in results:
            r = results[name]
            yield name, [fmt.format(r[k] * sc if sc != 1 else r[k]) for k, _, sc, fmt in columns]


def table(results: dict, names=FIG6_RUNS + (MODEL_ERROR_RUN,), columns=COLUMNS) -> str:
    w = [max(8, len(h)) for _, h, _, _ in columns]
    head = f"{'run':22s} " + " ".join(f"{h:>{wi}s}" for (_, h, _, _), wi in zip(columns, w))
    lines = [head, "-" * len(head)]
    for name, cells in _rows(results, names, columns):
        lines.append(f"{name:22s} " + " ".join(f"{c:>{wi}s}" for c, wi in zip(cells, w)))
    return "\n".join(lines)


def limit_table(results: dict) -> str:
    return table(results, LIM_RUNS + (MODEL_ERROR_RUN,), LIM_COLUMNS)


def markdown_table(results: dict, names=FIG6_RUNS + (MODEL_ERROR_RUN,), columns=COLUMNS) -> str:
    head = "| run | " + " | ".join(h.replace("|", "&#124;") for _, h, _, _ in columns) + " |"
    sep = "|---|" + "---:|" * len(columns)
    rows = [head, sep]
    for name, cells in _rows(results, names, columns):
        rows.append(f"| {name} | " + " | ".join(c.strip() for c in cells) + " |")
    return "\n".join(rows)


def markdown_limit_table(results: dict) -> str:
    return markdown_table(results, LIM_RUNS + (MODEL_ERROR_RUN,), LIM_COLUMNS)


# ----- figures ---------------------------------------------------------------------------------
# Each fig_* builds one matplotlib Figure from the runs (tests/python/test_figures.py checks them
# with pcwplot.check_figure); all_figures saves them. Helpers shared with pcwtool plot and the
# sweep: tools/pcwplot.

FIG6_PAIRS = (("MTN-1", "MIF-1"), ("MTN-2", "MIF-2"))   # these pairs overlap: paired styles
JOINT_NAMES = ("rho1", "phi1", "rho2", "phi2", "rho3", "phi3", "rho4", "phi4")
T_AXIS = "t since move start [s]"
# the limit runs in the tracking figure (all of them, with the paper's heuristic: limited_joints)
TRACKING_LIMIT_RUNS = ("MTN-lim", "MIF-lim", "MTN-limC", MODEL_ERROR_RUN)
POS_ERR_FLOOR_MM = 0.01   # the log axis' bottom: smaller errors are drawn on it


def _rel_t(run: MoveRun) -> np.ndarray:
    return run.arrays["t"] - run.t_start


def shown(run: MoveRun) -> np.ndarray:
    """The cycles a figure draws: the metrics' window, cut before the abort of a run that did not
    finish (from the aborting cycle on, FAULT: zero torques, then the reference reset to the pose,
    which would draw a drop to 0)."""
    from pcwplot import until
    t = run.arrays["t"]
    stop = None if run.ok else run.t_end - 0.5 * float(np.median(np.diff(t)))
    return window(run) & until(t, stop)


def _curve(ax, run: MoveRun, y: np.ndarray, style: dict, label: str) -> None:
    """y over the shown cycles; an aborted run's curve ends with an x at its abort."""
    from pcwplot import mark_abort
    w = shown(run)
    t = _rel_t(run)[w]
    ax.plot(t, y[w], label=label, gid=run.spec.name, **{"lw": 1.0, **style})   # gid: tests
    if not run.ok and len(t):
        mark_abort(ax, t[-1], y[w][-1], color=style.get("color"), label=None)


def _pos_err(run: MoveRun) -> np.ndarray:
    a = run.arrays
    return np.hypot(a["ref"][:, 0] - a["pose"][:, 0], a["ref"][:, 1] - a["pose"][:, 1])


def _theta_err(run: MoveRun) -> np.ndarray:
    return wrap(run.arrays["ref"][:, 2] - run.arrays["pose"][:, 2])


def _fig6_styles(runs: dict) -> dict:
    from pcwplot import paired_styles
    return paired_styles([p for p in FIG6_PAIRS if all(n in runs for n in p)])


def fig_trajectory(runs: dict):
    """Fig. 5: the path of the Fig. 6 runs, their deviation from the reference path (mm, where
    the runs differ; on the 2 m path they coincide), and the reference over time."""
    import matplotlib.pyplot as plt
    from pcwplot import figure_legend
    fig, (ax, axd, axr) = plt.subplots(1, 3, figsize=(15, 4.6), layout="constrained",
                                       gridspec_kw={"width_ratios": [1.1, 1.2, 1.0]})
    ref_run = runs["MIF-1"]
    w = shown(ref_run)
    ref = ref_run.arrays["ref"][w]
    start, end = ref[0, :2], ref[-1, :2]
    u = (end - start) / max(float(np.linalg.norm(end - start)), 1e-9)   # along the straight path
    ax.plot(ref[:, 0], ref[:, 1], "k--", lw=2, label="reference (firmware)", zorder=4)
    styles = _fig6_styles(runs)
    for name, st in styles.items():
        r = runs[name]
        wr = shown(r)
        pose = r.arrays["pose"][wr]
        ax.plot(pose[:, 0], pose[:, 1], label=f"{name} (plant truth)", **st)
        d = pose[:, :2] - start
        along = d @ u
        cross = d[:, 0] * u[1] - d[:, 1] * u[0]              # > 0: right of the direction of travel
        axd.plot(along, cross * 1e3, **st)
    ax.set(xlabel="X [m]", ylabel="Y [m]", title="Fig. 5 move: path")
    ax.set_aspect("equal", adjustable="datalim")
    axd.axhline(0.0, color="k", ls="--", lw=1)
    axd.set(xlabel="distance along the path [m]", ylabel="deviation across the path [mm]",
            title="deviation from the reference path (+: right of travel)")
    t = _rel_t(ref_run)[w]
    for k, lab, st in ((0, "X", "-"), (1, "Y", "--")):
        axr.plot(t, ref[:, k], st, color="k", lw=1.5, label=f"reference {lab}")
    axr.set(xlabel=T_AXIS, ylabel="X, Y [m]",
            title=f"reference, T = {ref_run.move_duration:.2f} s (7th-order polynomial)")
    axt = axr.twinx()
    axt.plot(t, ref[:, 2], ":", color="tab:purple", lw=1.5, label="reference theta")
    axt.set_ylabel("theta [rad]", color="tab:purple")
    span = max(float(np.ptp(ref[:, 2])), 0.05)
    axt.set_ylim(float(ref[:, 2].min()) - span, float(ref[:, 2].max()) + span)
    for a_ in (ax, axd, axr):
        a_.grid(True, alpha=0.3)
    figure_legend(fig, [ax, axr, axt])
    return fig


def _tracking_column(ax, ax2, runs: dict, names, styles: dict, title: str) -> None:
    for name in names:
        r = runs[name]
        st = styles[name]
        _curve(ax, r, np.maximum(_pos_err(r) * 1e3, POS_ERR_FLOOR_MM), st, name)
        _curve(ax2, r, _theta_err(r) * 1e3, st, name)
    ax.set_yscale("log")
    ax.set_ylim(bottom=POS_ERR_FLOOR_MM)
    ax.set_ylabel("position error [mm]")
    ax2.set_ylabel("orientation error [mrad]")
    ax2.set_xlabel(T_AXIS)
    ax.set_title(title, fontsize=10)
    for a_ in (ax, ax2):
        a_.grid(True, alpha=0.3, which="both" if a_ is ax else "major")
    aborted = [n for n in names if not runs[n].ok]
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.12), borderaxespad=0.0, fontsize=8,
              ncol=min(4, len(names)), title=("x: aborted (" + ", ".join(aborted) + ")")
              if aborted else None, title_fontsize=8)


def fig_tracking(runs: dict, limit_runs=None):
    """Fig. 6 (left) and the limit runs (right), position error on a log axis (the runs span
    0.01 to 300 mm); aborted runs end where they aborted."""
    import matplotlib.pyplot as plt
    from pcwplot import run_styles
    fig6 = [n for p in FIG6_PAIRS for n in p if n in runs]
    lim = [n for n in (limit_runs if limit_runs is not None else TRACKING_LIMIT_RUNS)
           if n in runs and n not in fig6]
    cols = 1 + bool(lim)
    fig, axes = plt.subplots(2, cols, figsize=(7.0 * cols, 7.0), sharex=True, squeeze=False,
                             layout="constrained")
    _tracking_column(axes[0, 0], axes[1, 0], runs, fig6, _fig6_styles(runs),
                     "Fig. 6 runs (-1: compensation on, -2: off)")
    if lim:
        _tracking_column(axes[0, 1], axes[1, 1], runs, lim, run_styles(lim),
                         "limit runs, exact allocation; the model-error run")
    fig.suptitle("Tracking errors, firmware reference vs plant truth")
    return fig


def fig_torques(runs: dict, names, title: str):
    """The eight joint torques of each run against T_lim, roll and steer apart."""
    import matplotlib.pyplot as plt
    from pcwplot import WHEEL_STYLES, figure_legend
    names = [n for n in names if n in runs]
    fig, axes = plt.subplots(len(names), 2, figsize=(12, 2.7 * len(names) + 0.8), sharex=True,
                             squeeze=False, layout="constrained")
    for row, name in enumerate(names):
        r = runs[name]
        g = r.arrays["gamma"]
        for col, (first, lab) in enumerate(((0, "roll"), (1, "steer"))):
            ax = axes[row, col]
            for i in range(4):
                _curve(ax, r, g[:, first + 2 * i], {"lw": 0.9, **WHEEL_STYLES[i]},
                       f"wheel {i + 1}" if row == 0 and col == 0 else "_")
            lim = r.t_lim[first]
            ax.axhline(lim, color="r", ls=(0, (6, 3)), lw=1.2, label="+-T_lim" if col else "_")
            ax.axhline(-lim, color="r", ls=(0, (6, 3)), lw=1.2)
            ax.set_ylim(-1.25 * lim, 1.25 * lim)
            state = "" if r.ok else f" ({r.goal_status}, fault {r.fault}: x)"
            ax.set_title(f"{name}: {lab} torques{state}", fontsize=9)
            ax.set_ylabel(f"{lab} torque [N m]")
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel(T_AXIS)
    fig.suptitle(title)
    figure_legend(fig, axes[0], ncol=5)
    return fig


def fig_limits_side_by_side(runs: dict):
    """Fig. 7b / 8b done fairly: per limit run the joint torques the drives received with the
    exact allocation (left) and with the paper's heuristic (right), roll and steer apart, against
    the runtime limits; the titles count the cycles in which the allocation asked for more than
    T_lim (the application's guard clips those to the actuator limit) and the reversals. An
    aborted run's torques end at its abort (x)."""
    import matplotlib.pyplot as plt
    from pcwplot import WHEEL_STYLES, figure_legend
    bases = [b for b in ("MTN-lim", "MIF-lim", "MTN-limC", "MIF28-lim") if b in runs]
    fig, axes = plt.subplots(len(bases), 4, figsize=(17, 2.7 * len(bases) + 1.0), sharex=True,
                             squeeze=False, layout="constrained")
    for row, base in enumerate(bases):
        for half, name in enumerate((base, base + "-paper")):
            r = runs.get(name)
            if r is None:
                continue
            g = r.arrays["gamma"]
            m = limit_metrics(r)
            for col, (first, lab) in enumerate(((0, "roll"), (1, "steer"))):
                ax = axes[row, 2 * half + col]
                for i in range(4):
                    _curve(ax, r, g[:, first + 2 * i], {"lw": 0.8, **WHEEL_STYLES[i]},
                           f"wheel {i + 1}" if row == 0 and half == 0 and col == 0 else "_")
                lim = r.t_lim[first]
                ax.axhline(lim, color="r", ls=(0, (6, 3)), lw=1.2,
                           label="+-T_lim (runtime)" if row == 0 and half == 0 and col == 0 else "_")
                ax.axhline(-lim, color="r", ls=(0, (6, 3)), lw=1.2)
                ax.set_ylim(-1.35 * lim, 1.35 * lim)
                kind = "exact" if half == 0 else "paper heuristic"
                ax.set_title(f"{base} {kind}: {lab}\nviol {m['violations']}, rev {m['reversals']}"
                             f"{', ABORTED (x)' if m['aborted'] else ''}", fontsize=8)
                ax.set_ylabel(f"{lab} torque [N m]", fontsize=8)
                ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel(T_AXIS)
    fig.suptitle("Joint torques under runtime limits 30 % below each scheme's unconstrained peak "
                 "(drive commands)")
    figure_legend(fig, axes[0, :1], ncol=5)
    return fig


def fig_delivered(runs: dict):
    """The limit runs, exact allocation (left) and the paper's heuristic (right): the delivered
    fraction of the requested wrench (the heuristic reports 1 and clips) and the position error
    (log: 0.01 to 300 mm). A colour per limit run, the same on both sides."""
    import matplotlib.pyplot as plt
    from pcwplot import run_styles
    bases = [b for b in ("MTN-lim", "MIF-lim", "MTN-limC", "MIF28-lim") if b in runs]
    left = bases + [MODEL_ERROR_RUN] if MODEL_ERROR_RUN in runs else bases
    styles = run_styles(left)
    fig, axes = plt.subplots(2, 2, figsize=(14, 7.5), sharex=True, sharey="row", squeeze=False,
                             layout="constrained")
    for col, (names, suffix, what) in enumerate(((left, "", "exact allocation"),
                                                 (bases, "-paper", "the paper's heuristic"))):
        ax, ax2 = axes[0, col], axes[1, col]
        for base in names:
            r = runs.get(base + suffix)
            if r is None:
                continue
            st = styles[base]
            _curve(ax, r, r.arrays["delivered"], st, base + suffix)
            _curve(ax2, r, np.maximum(_pos_err(r) * 1e3, POS_ERR_FLOOR_MM), st, base + suffix)
        ax.set_ylim(-0.05, 1.1)
        ax.set_ylabel("delivered fraction of F* [-]")
        ax.set_title(f"{what}", fontsize=10)
        ax2.set_yscale("log")
        ax2.set_ylim(bottom=POS_ERR_FLOOR_MM)
        ax2.set_ylabel("position error [mm]")
        ax2.set_xlabel(T_AXIS)
        for a_ in (ax, ax2):
            a_.grid(True, alpha=0.3)
        aborted = [n + suffix for n in names if (n + suffix) in runs and not runs[n + suffix].ok]
        ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.1), borderaxespad=0.0, fontsize=8,
                  ncol=3, title=("x: aborted (" + ", ".join(aborted) + ")") if aborted else None,
                  title_fontsize=8)
    fig.suptitle("Limit runs: delivered fraction (exact: alpha; the paper's heuristic reports 1 "
                 "and clips) and tracking error")
    return fig


def _save(fig, path: Path, dpi: int = 110) -> None:
    import matplotlib.pyplot as plt
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def fig_fast(runs: dict):
    """The time-optimal run against the septic plan: speed (reference and plant of a run share a
    colour: the reference a wide pale line, the plant a thin dashed one on top, so both show where
    they coincide), friction use per wheel, wheel loads. None without a MIF-fast run."""
    import matplotlib.pyplot as plt
    from pcwplot import WHEEL_STYLES, legend_outside
    fast, slow = runs.get("MIF-fast"), runs.get("MIF-1")
    if fast is None:
        return None
    fig, (ax, ax2, ax3) = plt.subplots(3, 1, figsize=(10, 9), sharex=True, layout="constrained")
    for r, lab, colour in ((slow, "MIF-1 (Fig. 6 run, septic, CoM 0.15 m)", "k"),
                           (fast, "MIF-fast (time-optimal)", "tab:blue")):
        if r is None:
            continue
        w = window(r)
        t = _rel_t(r)[w]
        dt = float(r.arrays["t"][1] - r.arrays["t"][0])
        v_ref = np.hypot(*np.gradient(r.arrays["ref"][w, :2], dt, axis=0).T)
        v_true = np.hypot(r.arrays["twist_world"][w, 0], r.arrays["twist_world"][w, 1])
        ax.plot(t, v_ref, color=colour, ls="-", lw=3.0, alpha=0.4,
                label=f"{lab}: reference, T = {r.move_duration:.2f} s")
        ax.plot(t, v_true, color=colour, ls=(0, (4, 2)), lw=1.2, label=f"{lab}: plant")
    ax.set_ylabel("speed [m/s]")
    ax.set_title("Fig. 5 move (2 m, 1 m, theta held), load transfer, centre of mass "
                 f"{FAST_COM_HEIGHT_M} m", fontsize=10)
    ax.grid(True, alpha=0.3)
    legend_outside(ax, "right")
    w = window(fast)
    t = _rel_t(fast)[w]
    for i in range(4):
        ax2.plot(t, fast.arrays["friction_ratio"][w, i], lw=1, **WHEEL_STYLES[i],
                 label=f"wheel {i + 1}")
        ax3.plot(t, fast.arrays["wheel_load"][w, i], lw=1, **WHEEL_STYLES[i])
    ax2.axhline(FAST_TARGETS["friction_use_max"], color="k", ls="-", lw=0.8,
                label=f"target {FAST_TARGETS['friction_use_max']}")
    ax2.set_ylabel("MIF-fast: |F_contact| / (mu Q_i) [-]")
    ax2.set_ylim(0.0, 1.05)
    ax2.grid(True, alpha=0.3)
    legend_outside(ax2, "right")
    ax3.set_ylabel("MIF-fast: wheel load Q_i [N]")
    ax3.set_xlabel("t since move start [s]")
    ax3.grid(True, alpha=0.3)
    return fig


def all_figures(out: Path, runs: dict, slip_run=None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    _save(fig_trajectory(runs), out / "trajectory.png", dpi=120)
    _save(fig_tracking(runs), out / "tracking_errors.png", dpi=120)
    _save(fig_torques(runs, ("MTN-1", "MIF-1"), "Joint torques without limits (Fig. 7a / 8a)"),
          out / "torques_unlimited.png")
    _save(fig_limits_side_by_side(runs), out / "torques_limited.png", dpi=100)
    _save(fig_delivered(runs), out / "limited_joints.png")
    fig = fig_fast(runs)
    if fig is not None:
        _save(fig, out / "fast.png", dpi=120)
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
        epilog="runs: MTN-1, MTN-2, MIF-1, MIF-2 (compensation on/off) on one planner-accepted\n"
               "trajectory; then MTN-lim, MIF-lim (limits 30 % below each scheme's own peak,\n"
               "applied once the move is planned), MTN-limC, MIF28-lim (MIFDC's limits), exact\n"
               "allocation and -paper (the paper's heuristic alone); MIF-undeclared-payload\n"
               "(60 kg the firmware does not know); slip: mu = 0.2 floor.\n"
               "writes OUT/results.json, OUT/slip.json and PNG figures; docs/RESULTS.md explains them.")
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

    # 2. the unconstrained runs, the model-error run and the slip scenario, spread over the processes
    specs = (fig6_specs(common, goal, args.settle) + [model_error_spec(common, goal, args.settle)]
             + fast_specs(goal, args.settle))
    slip_specs = {}
    if not args.no_slip:
        from . import slip
        slip_specs = slip.specs(goal)
    runs = run_all(specs + list(slip_specs.values()), args.jobs, "SIL runs")
    # 3. the limit runs: runtime limits from the unconstrained runs' own peaks
    rt = runtime_limits({n: runs[n][0] for n in ("MTN-1", "MIF-1")})
    print("runtime limits (0.7 x the unconstrained peak, roll / steer): "
          + ", ".join(f"{k} {v['tau_roll_max']:.3f} / {v['tau_steer_max']:.3f} N m" for k, v in rt.items()))
    lspecs = lim_specs(common, rt, goal, args.settle)
    runs.update(run_all(lspecs, args.jobs, "SIL limit runs"))
    specs += lspecs
    results = {name: metrics(runs[name][0]) for name in RUN_ORDER}
    for name in LIM_RUNS + (MODEL_ERROR_RUN,):
        results[name].update(limit_metrics(runs[name][0]))
    for name in FAST_RUNS:
        results[name].update(fast_metrics(runs[name][0]))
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
        "runtime_limits": rt,
        "runtime_limit_mechanism": "planned with the default limits; once the goal is accepted the "
                                   "host SETs tau_roll_max / tau_steer_max (live parameters) so the "
                                   "move runs under LIMIT_FRACTION x the unconstrained peak",
        "limit_fraction": LIMIT_FRACTION,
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
            "violations": "cycles in which the allocation's output exceeds T_lim (+ LSB/2) on any "
                          "joint (before the application's actuator guard)",
            "reversals": "tick-to-tick sign reversals of a joint's torque step, both steps above "
                         f"{REVERSAL_STEP_NM} N m (drive commands)",
            "force_error_max_n": "max |(J_I^T Gamma - F*)_xy|; dir_error_max_n the same against "
                                 "delivered * F*",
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
    print()
    print(limit_table(results))
    print()
    print("time-optimal plans (plan_mode 1, load transfer, centre of mass "
          f"{FAST_COM_HEIGHT_M} m; targets: T <= {FAST_TARGETS['duration_s']} s, no slip, "
          f"friction use <= {FAST_TARGETS['friction_use_max']}, final <= {FAST_TARGETS['final_pos_mm']} mm)")
    print(fast_table(results))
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
