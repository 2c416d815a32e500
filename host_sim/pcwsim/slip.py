"""Slip scenario: a slippery floor the firmware was not told about, and how well it notices.

    python -m pcwsim.slip --out out/paper

The plant's floor has mu = 0.2; the firmware keeps its configured mu = 0.6 (the user set it up
for the nominal floor), so its planner picks a move that needs far more grip than there is and
wheels really slip. The firmware's detector is the model-free residual of MATH.md §2,
`e = B qa_dot - A J_F qa_dot`, per wheel |e_i| against `slip_threshold`; it reports the
residuals in CtrlSlip (20 ms) and the flags in CtrlStatus.SlipWheels (50 ms). Ground truth is
the plant's contact slip speed per wheel.

Scoring, per wheel, on the frames the host receives:
- truth: wheel i slips at time t if its contact slip speed exceeds `truth_threshold`
  (default: the firmware's own slip_threshold, so both sides judge the same speed);
- an episode is a maximal stretch of truth slip; episodes shorter than `min_episode_s` are
  ignored (the regularised contact has sub-millisecond micro-slip at reversals);
- tolerance: one telemetry period, at least MIN_GRACE_S = 10 ms;
- detected: a flag for that wheel while the episode lasts or within the tolerance after it
  ends; delay = first flag time - episode onset;
- false alarm: a flagged sample with no truth slip on any wheel within the tolerance;
  misattributed: flagged while that wheel does not slip but another does (the least-squares
  residual spreads one wheel's inconsistency over all four);
- time coverage (sample_detection_rate): of the telemetry samples at which a wheel truly slips,
  the share that carries its flag. This is the number that shows the residual's blind spot.
A second run on the nominal floor (mu = 0.6, same move) counts false alarms where nothing slips.
Note what the residual cannot see: if all four wheels slip consistently with one rigid motion,
`e` stays zero (it measures disagreement between wheels, not motion against the ground).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .scenario import MoveRun, MoveSpec, run_move

SLIP_MU = 0.2
NOMINAL_MU = 0.6
MIN_EPISODE_S = 0.010
# Tolerance between a flag and the truth: one telemetry period, at least 10 ms (the slip speed of
# a wheel in the 250 Hz limit cycle crosses the threshold every 2 ms; a flag between two such
# crossings is not a false alarm).
MIN_GRACE_S = 0.010
SOURCES = (("SlipWheels", "CtrlStatus.SlipWheels (50 ms)"),
           ("CtrlSlip", "CtrlSlip residual > slip_threshold (20 ms)"),
           ("mask", "slip mask every cycle (SIL status, 2 ms)"))


def slip_spec(mu: float = SLIP_MU, goal=(2.0, 1.0, 0.0), scheme: str = "MIFDC",
              settle_s: float = 1.0) -> MoveSpec:
    return MoveSpec(name=f"slip-mu{mu:g}", scheme=scheme, compensation=True,
                    torque_limits=False, goal=tuple(goal), duration=0.0, settle_s=settle_s,
                    plant_params={"mu": mu})


def _episodes(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index pairs of the True runs of a 1-D mask."""
    m = np.concatenate([[False], mask.astype(bool), [False]])
    d = np.flatnonzero(np.diff(m.astype(int)))
    return list(zip(d[0::2], d[1::2]))


def flags_from_telemetry(run: MoveRun, source: str, threshold: float):
    """(t, flags[n, 4]) of one source: a telemetry message, or the firmware's own per-cycle mask
    (read from the SIL status after each step; not on the bus, but free of the telemetry's
    sampling, which matters when the slip oscillates at 250 Hz and a 20 ms sample always lands
    on the same phase)."""
    if source == "mask":
        t = run.arrays["t"] - (run.arrays["t"][1] - run.arrays["t"][0])   # the cycle's start
        bits = run.arrays["slip_mask"].astype(int)
        return t, np.stack([(bits >> i) & 1 for i in range(4)], axis=1).astype(bool)
    if source == "SlipWheels":
        rows = run.telemetry.get("CtrlStatus", [])
        t = np.array([r[0] for r in rows])
        bits = np.array([int(r[1]["SlipWheels"]) for r in rows], dtype=int)
        return t, np.stack([(bits >> i) & 1 for i in range(4)], axis=1).astype(bool)
    rows = run.telemetry.get("CtrlSlip", [])
    t = np.array([r[0] for r in rows])
    res = np.array([[float(r[1][f"Slip{i + 1}"]) for i in range(4)] for r in rows])
    return t, res > threshold


def analyse(run: MoveRun, truth_threshold: float | None = None,
            min_episode_s: float = MIN_EPISODE_S) -> dict:
    a = run.arrays
    thr_fw = float(run.fw_params["slip_threshold"])
    thr = thr_fw if truth_threshold is None else float(truth_threshold)
    t = a["t"]
    dt = float(t[1] - t[0])
    truth = a["slip_speed"] > thr              # (n, 4)
    out = {"truth_threshold_m_s": thr, "fw_slip_threshold_m_s": thr_fw,
           "min_episode_s": min_episode_s, "plant_mu": run.spec.plant_params.get("mu", NOMINAL_MU),
           "fw_mu": float(run.fw_params["mu"]), "move_duration_s": run.move_duration,
           "goal_status": run.goal_status,
           "final_pos_err_m": float(np.hypot(*(np.asarray(run.spec.goal[:2]) - a["pose"][-1, :2]))),
           "truth_slip_time_s": [float(truth[:, i].sum() * dt) for i in range(4)],
           "max_slip_speed_m_s": [float(a["slip_speed"][:, i].max()) for i in range(4)],
           "sources": {}}
    for src, label in SOURCES:
        tf, flags = flags_from_telemetry(run, src, thr_fw)
        period = float(np.median(np.diff(tf))) if tf.size > 1 else dt
        grace = max(period, MIN_GRACE_S)
        n_ep = n_det = 0
        delays = []
        fa = 0
        misattr = 0
        any_truth = truth.any(axis=1)
        flagged = 0
        for i in range(4):
            for s, e in _episodes(truth[:, i]):
                if (e - s) * dt < min_episode_s:
                    continue
                n_ep += 1
                t0, t1 = t[s] - dt, t[e - 1]
                hit = np.flatnonzero((tf >= t0) & (tf <= t1 + grace) & flags[:, i])
                if hit.size:
                    n_det += 1
                    delays.append(float(tf[hit[0]] - t0))
            # false alarms: flagged samples with no truth slip of that wheel within +-grace
            for k in np.flatnonzero(flags[:, i]):
                flagged += 1
                near = (t >= tf[k] - grace) & (t <= tf[k] + grace)
                if not truth[near, i].any():
                    # another wheel slipping: the least-squares residual spreads one wheel's
                    # inconsistency over the others, so this is a wrong wheel, not a false alarm
                    if any_truth[near].any():
                        misattr += 1
                    else:
                        fa += 1
        # time coverage: of the telemetry samples at which a wheel truly slips, the flagged share
        idx = np.clip(np.searchsorted(t, tf - 1e-9), 0, len(t) - 1)
        tr_s = truth[idx]                              # (n_samples, 4)
        n_truth = int(tr_s.sum())
        n_hit = int((tr_s & flags).sum())
        dur = float(t[-1] - t[0] + dt)
        out["sources"][src] = {
            "label": label,
            "period_s": period,
            "episodes": n_ep,
            "detected": n_det,
            "detection_rate": (n_det / n_ep) if n_ep else None,
            "delay_mean_s": float(np.mean(delays)) if delays else None,
            "delay_median_s": float(np.median(delays)) if delays else None,
            "delay_max_s": float(np.max(delays)) if delays else None,
            "truth_slip_samples": n_truth,
            "sample_detection_rate": (n_hit / n_truth) if n_truth else None,
            "flagged_samples": flagged,
            "false_alarm_samples": fa,
            "misattributed_samples": misattr,
            "false_alarms_per_s": fa / dur,
        }
    return out


def specs(goal=(2.0, 1.0, 0.0)) -> dict[str, MoveSpec]:
    """The two runs: the slippery floor, and the nominal floor for false alarms."""
    return {"slippery": slip_spec(SLIP_MU, goal), "nominal": slip_spec(NOMINAL_MU, goal)}


def analyse_pair(runs: dict[str, MoveRun]) -> dict:
    res = {key: analyse(runs[key]) for key in ("slippery", "nominal")}
    res["params"] = {key: runs[key].spec.as_dict() for key in ("slippery", "nominal")}
    res["params"]["min_episode_s"] = MIN_EPISODE_S
    res["params"]["min_tolerance_s"] = MIN_GRACE_S
    res["params"]["scoring"] = "pcwsim/slip.py module docstring"
    res["sim_s"] = sum(r.sim_time_s for r in runs.values())
    return res


def run_and_analyse(progress_desc: str | None = "slip scenario", goal=(2.0, 1.0, 0.0)):
    """Both runs in this process: (result, the slippery run, CPU seconds)."""
    from tqdm import tqdm
    t0 = time.process_time()
    runs = {}
    with tqdm(total=2 * 2000, desc=progress_desc, unit="cyc", dynamic_ncols=True,
              disable=True if progress_desc is None else None) as bar:  # None: no bar into a pipe
        for key, spec in specs(goal).items():
            runs[key] = run_move(spec, progress=bar.update)
        bar.total = bar.n
        bar.refresh()
    return analyse_pair(runs), runs["slippery"], time.process_time() - t0


def table(res: dict) -> str:
    lines = ["slip detection (firmware residual vs plant ground truth)",
             f"{'floor':10s} {'source':44s} {'episodes':>8s} {'detected':>8s} {'rate':>6s} "
             f"{'delay mean/max [ms]':>20s} {'coverage':>8s} {'false alarms':>12s} "
             f"{'wrong wheel':>11s}"]
    for key in ("slippery", "nominal"):
        r = res[key]
        for src, s in r["sources"].items():
            rate = "-" if s["detection_rate"] is None else f"{s['detection_rate']:.2f}"
            dl = "-" if s["delay_mean_s"] is None else \
                f"{s['delay_mean_s'] * 1e3:.0f} / {s['delay_max_s'] * 1e3:.0f}"
            cov = "-" if s["sample_detection_rate"] is None else f"{s['sample_detection_rate']:.2f}"
            lines.append(f"{key + ' mu=' + format(r['plant_mu'], 'g'):10s} {s['label']:44s} "
                         f"{s['episodes']:8d} {s['detected']:8d} {rate:>6s} {dl:>20s} "
                         f"{cov:>8s} {s['false_alarm_samples']:12d} "
                         f"{s['misattributed_samples']:11d}")
    return "\n".join(lines)


def _envelope(y: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Running min and max over n samples (centred): a signal that chatters from cycle to cycle
    drawn as the band it fills, so that what is drawn over it stays visible."""
    from numpy.lib.stride_tricks import sliding_window_view
    pad = np.pad(y, (n // 2, n - 1 - n // 2), mode="edge")
    win = sliding_window_view(pad, n)
    return win.min(axis=1), win.max(axis=1)


FLAG_LANE = (0.90, 0.98)   # the SlipWheels lane, in axes fraction, above the curves


def fig_slip(run: MoveRun):
    """Per wheel: the plant's contact slip speed (band: it chatters at the control rate), the
    firmware's residual |e_i| (CtrlSlip), slip_threshold, and the SlipWheels flag as a lane above
    the curves; log speed axis (the threshold is 0.02 m/s, the slip reaches m/s)."""
    import matplotlib.pyplot as plt
    from pcwplot import figure_legend
    a = run.arrays
    t = a["t"] - run.t_start
    tf, res = None, None
    rows = run.telemetry.get("CtrlSlip", [])
    if rows:
        tf = np.array([r[0] for r in rows]) - run.t_start
        res = np.array([[float(r[1][f"Slip{i + 1}"]) for i in range(4)] for r in rows])
    ts, flags = flags_from_telemetry(run, "SlipWheels", 0.0)
    ts = ts - run.t_start
    thr = float(run.fw_params["slip_threshold"])
    floor = thr / 20.0                      # the axis' bottom: below it is "no slip"
    top = max(float(a["slip_speed"].max()), float(res.max()) if res is not None else 0.0, thr)
    lo_log, hi_log = np.log10(floor), np.log10(top)
    # keep the curves below the flag lane
    ylim = (floor, 10 ** (lo_log + (hi_log - lo_log) / (FLAG_LANE[0] - 0.02)))
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True, layout="constrained")
    period = float(np.median(np.diff(a["t"]))) if len(a["t"]) > 1 else 0.002
    n = max(3, int(round(0.010 / period)))  # 10 ms band
    for i, ax in enumerate(axes):
        lo, hi = _envelope(np.maximum(a["slip_speed"][:, i], floor), n)
        ax.fill_between(t, lo, hi, color="tab:blue", alpha=0.30, lw=0, zorder=1,
                        label="plant: contact slip speed (10 ms min-max band)")
        if res is not None:
            ax.step(tf, np.maximum(res[:, i], floor), where="post", lw=1.4, color="tab:red",
                    zorder=4, label="firmware: residual |e_i| (CtrlSlip)")
        ax.axhline(thr, color="k", ls="--", lw=1.0, zorder=3, label="slip_threshold")
        # each flagged CtrlStatus sample holds until the next sample (one sample is 50 ms)
        nxt = np.append(ts[1:], ts[-1] + (ts[-1] - ts[-2] if len(ts) > 1 else 0.05))
        spans = [(t0, t1 - t0) for t0, t1, on in zip(ts, nxt, flags[:, i]) if on]
        ax.broken_barh(spans, (FLAG_LANE[0], FLAG_LANE[1] - FLAG_LANE[0]), color="tab:orange",
                       lw=0, transform=ax.get_xaxis_transform(), zorder=2,
                       label="SlipWheels flag (CtrlStatus), lane at the top")
        ax.set_yscale("log")
        ax.set_ylim(*ylim)
        ax.set_ylabel(f"wheel {i + 1} slip [m/s]")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t since move start [s]")
    fig.suptitle(f"Slip on a mu = {run.spec.plant_params.get('mu')} floor "
                 f"(firmware configured for mu = {run.fw_params['mu']:g})")
    figure_legend(fig, axes[:1], ncol=2)
    return fig


def figure(out: Path, run: MoveRun) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = fig_slip(run)
    fig.savefig(out / "slip.png", dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pcwsim.slip",
                                 description="Slip scenario in SIL: detection rate, false alarms "
                                             "and delay of the firmware's slip flags.")
    ap.add_argument("--out", default="out/paper", help="output folder (default: %(default)s)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res, run, wall = run_and_analyse()
    (out / "slip.json").write_text(json.dumps(res, indent=2) + "\n")
    figure(out, run)
    print(table(res))
    print(f"simulated {res['sim_s']:.1f} s in {wall:.1f} s; wrote {out}/slip.json, {out}/slip.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
