"""Monte-Carlo and grid sweeps of SIL moves: robustness over floors, payloads, sensors, faults.

    python -m pcwsim.sweep --samples 200 --out out/sweep/mc.json            # local processes
    python -m pcwsim.sweep --spec my_sweep.json --dask tcp://scheduler:8786  # a Dask cluster
    python -m pcwsim.sweep --grid --vary scheme=MTN,MIFDC --vary mu=0.2,0.4,0.6 --repeat 3

Every sample is one point-to-point move of ``pcwsim.scenario.run_move``: the firmware library
(the board's sources) against the plant, commanded over CAN only, with the inputs of that
sample applied to the plant, the drives and the firmware parameters. The metrics are those of
the paper's runs (``pcwsim.paper.metrics``: tracking errors against the plant's true pose,
torque ratios, slip time), plus the outcome: ``DONE`` or the failure's kind (``ABORTED:TRACKING``,
``REJECTED_UNSAFE``, ``TIMEOUT``, ``ERROR:<exception>``, ...).

Inputs (``PARAMS`` documents each): floor ``mu`` and an icy strip across the path (``ice_mu``,
``ice_x0``, ``ice_width``: a floor patch), an undeclared ``payload_kg`` at ``payload_x/_y``,
encoder noise (``noise_angle``, ``noise_vel``) and bias (``bias_angle``, ``bias_vel``, one per
wheel), a drive fault (``fault_wheel`` from ``fault_t`` after the goal), firmware torque limits
(``tau_roll_max``, ``tau_steer_max``: set over CAN with the redistribution on), the ``scheme``
and ``compensation``.

A spec (JSON) has ``base`` (the move: ``goal``, ``duration``, ``settle_s``, ``timeout_s``, or a
``preset``) and ``vary``: per input a constant, ``{"uniform": [lo, hi]}``, ``{"normal": [mean,
sd]}``, ``{"choice": [a, b, ...], "p": [...]}`` or ``{"values": [...]}`` (grid axes with
``--grid``; drawn like a choice otherwise). Sample i draws from ``SeedSequence(seed).spawn``'s
child i, so a sample's inputs depend only on the spec, the seed and i: the same on one process,
a pool or a cluster, and a subset can be re-run alone (``--only 17,42``).

Engines: a local process pool (default, ``--jobs``), or Dask ``distributed`` with ``--dask
ADDRESS`` (a running scheduler; its workers need this project installed and built) or ``--dask
local`` (a LocalCluster on this machine). The output is one JSON with ``samples`` (inputs and
metrics per run) and ``summary`` (percentiles, failures by kind, timing), and a PNG figure.
"""

from __future__ import annotations

import os

# One BLAS thread per process: samples run in parallel processes (before numpy is imported).
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse
import concurrent.futures as cf
import copy
import itertools
import json
import math
import multiprocessing as mp
import sys
import time
import traceback
from pathlib import Path

import numpy as np

# The moves a sweep can run (base), overridable field by field in a spec.
PRESETS = {
    # a short move: 0.4 m x 0.2 m and 0.1 rad in 1.2 s (sweeps of thousands of runs)
    "short": {"goal": [0.4, 0.2, 0.1], "duration": 1.2, "settle_s": 0.3, "timeout_s": 6.0},
    # the paper's Fig. 5 move, duration from the firmware's planner
    "fig5": {"goal": [2.0, 1.0, 0.0], "duration": 0.0, "settle_s": 1.0, "timeout_s": 30.0},
}

# Every input a sample can have: (default, unit, what it does). A spec may vary any of them.
PARAMS = {
    "scheme": ("MIFDC", "", "torque distribution: MTN, MIFDC, MIFDC_EQ28"),
    "compensation": (True, "", "wheel-ground compensation in the firmware"),
    "mu": (0.6, "", "floor friction coefficient (plant)"),
    "ice_mu": (0.1, "", "friction coefficient of an icy strip across the path"),
    "ice_x0": (0.15, "m", "world x where the strip starts"),
    "ice_width": (0.0, "m", "its width in x (0 = no strip)"),
    "payload_kg": (0.0, "kg", "payload on the plant, undeclared to the firmware"),
    "payload_x": (0.0, "m", "its centre of mass in B, x"),
    "payload_y": (0.0, "m", "its centre of mass in B, y"),
    "noise_angle": (0.0, "rad", "steer-angle encoder noise, sigma"),
    "noise_vel": (0.0, "rad/s", "roll- and steer-rate encoder noise, sigma"),
    "bias_angle": (0.0, "rad", "steer-angle encoder bias, per wheel"),
    "bias_vel": (0.0, "rad/s", "roll-rate encoder bias, per wheel"),
    "fault_wheel": (-1, "", "drive (0..3) that faults during the move; -1 = none"),
    "fault_t": (0.5, "s", "when, after the goal is sent"),
    "tau_roll_max": (None, "N m", "firmware roll torque limit (None = default, limits off)"),
    "tau_steer_max": (None, "N m", "firmware steer torque limit (None = default)"),
}
PER_WHEEL = {"bias_angle", "bias_vel"}

# The default Monte-Carlo: the robustness study a user of this robot runs first.
DEFAULT_VARY = {
    "scheme": {"choice": ["MTN", "MIFDC"]},
    "mu": {"uniform": [0.15, 0.8]},
    "ice_width": {"choice": [0.0, 0.1], "p": [0.7, 0.3]},
    "ice_mu": {"uniform": [0.05, 0.2]},
    "payload_kg": {"uniform": [0.0, 60.0]},
    "payload_x": {"uniform": [-0.08, 0.08]},
    "payload_y": {"uniform": [-0.08, 0.08]},
    "noise_angle": {"uniform": [0.0, 1e-3]},
    "noise_vel": {"uniform": [0.0, 0.03]},
    "bias_angle": {"normal": [0.0, 5e-4]},
    "fault_wheel": {"choice": [-1, 0, 1, 2, 3], "p": [0.9, 0.025, 0.025, 0.025, 0.025]},
    "fault_t": {"uniform": [0.2, 1.0]},
    "tau_roll_max": {"choice": [None, 6.0], "p": [0.8, 0.2]},
}

SUMMARY_METRICS = ("final_pos_err_m", "rms_pos_err_m", "max_pos_err_m", "slip_time_s",
                   "max_torque_ratio", "rms_theta_err_rad")
PERCENTILES = (5, 25, 50, 75, 95)


class SpecError(ValueError):
    """A sweep spec that cannot be run (unknown input, bad distribution)."""


# ----- the spec and the samples --------------------------------------------------------------

def load_spec(path: str | None, preset: str | None, bare: bool = False) -> dict:
    """The spec file's (or the default Monte-Carlo's, or with ``bare`` nothing varied) inputs and
    its move: the preset's fields with the spec's ``base`` on top."""
    spec = {"base": {}, "vary": {} if bare else copy.deepcopy(DEFAULT_VARY)}
    if path:
        spec = json.loads(Path(path).read_text())
        if not isinstance(spec, dict):
            raise SpecError(f"{path}: a spec is a JSON object with 'base' and 'vary'")
        spec.setdefault("base", {})
        spec.setdefault("vary", {})
    name = preset or spec["base"].get("preset", "short")
    if name not in PRESETS:
        raise SpecError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}")
    base = dict(PRESETS[name])
    base.update({k: v for k, v in spec["base"].items() if k != "preset"})
    spec["base"] = base
    return spec


def _parse_value(text: str):
    text = text.strip()
    if text.lower() in ("none", "null"):
        return None
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    try:
        v = float(text)
        return int(v) if v.is_integer() and "." not in text and "e" not in text.lower() else v
    except ValueError:
        return text


def apply_flags(spec: dict, vary: list[str], fix: list[str]) -> None:
    """``--vary KEY=LO:HI`` (uniform) or ``KEY=A,B,C`` (values), ``--fix KEY=V``."""
    for item in vary:
        key, sep, rhs = item.partition("=")
        if not sep:
            raise SpecError(f"--vary needs KEY=LO:HI or KEY=A,B,...: {item!r}")
        if ":" in rhs and "," not in rhs:
            lo, hi = rhs.split(":")
            spec["vary"][key] = {"uniform": [float(lo), float(hi)]}
        else:
            spec["vary"][key] = {"values": [_parse_value(v) for v in rhs.split(",")]}
    for item in fix:
        key, sep, rhs = item.partition("=")
        if not sep:
            raise SpecError(f"--fix needs KEY=VALUE: {item!r}")
        spec["vary"][key] = _parse_value(rhs)


def _check_spec(spec: dict) -> None:
    for key, dist in spec["vary"].items():
        if key not in PARAMS:
            raise SpecError(f"unknown input {key!r}; known: {', '.join(PARAMS)}")
        if isinstance(dist, dict):
            kinds = set(dist) - {"p"}
            if len(kinds) != 1 or not kinds <= {"uniform", "normal", "choice", "values"}:
                raise SpecError(f"{key}: a distribution is one of uniform, normal, choice, "
                                f"values; got {dist}")
            kind = kinds.pop()
            args = dist[kind]
            if kind in ("uniform", "normal") and len(args) != 2:
                raise SpecError(f"{key}: {kind} needs [a, b]")
            if kind in ("choice", "values") and not args:
                raise SpecError(f"{key}: {kind} needs at least one value")
            if "p" in dist and (len(dist["p"]) != len(args) or
                                not math.isclose(sum(dist["p"]), 1.0, abs_tol=1e-9)):
                raise SpecError(f"{key}: p must have one probability per value, summing to 1")


def _draw(rng: np.random.Generator, dist, n: int | None):
    """One draw (n None) or n draws (per-wheel inputs) of a distribution or a constant."""
    if not isinstance(dist, dict):
        return dist if n is None else [dist] * n
    kind = next(k for k in dist if k != "p")
    args = dist[kind]
    size = n
    if kind == "uniform":
        v = rng.uniform(args[0], args[1], size)
    elif kind == "normal":
        v = rng.normal(args[0], args[1], size)
    else:
        idx = rng.choice(len(args), size=size, p=dist.get("p"))
        v = [args[int(i)] for i in np.atleast_1d(idx)]
        return v[0] if n is None else v
    return float(v) if n is None else [float(x) for x in v]


def make_samples(spec: dict, n: int, seed: int, grid: bool = False, repeat: int = 1) -> list:
    """The samples' inputs: n Monte-Carlo draws, or the grid of ``values`` axes x repeat."""
    _check_spec(spec)
    vary = spec["vary"]
    if grid:
        axes = [k for k, d in vary.items() if isinstance(d, dict) and "values" in d]
        if not axes:
            raise SpecError("--grid needs at least one {'values': [...]} input")
        points = list(itertools.product(*(vary[k]["values"] for k in axes)))
        points = [dict(zip(axes, pt)) for pt in points for _ in range(repeat)]
    else:
        points = [{} for _ in range(n)]
    children = np.random.SeedSequence(seed).spawn(len(points))
    out = []
    for i, (fixed, child) in enumerate(zip(points, children)):
        rng = np.random.default_rng(child)
        inputs = {}
        for key, (default, _, _) in PARAMS.items():
            per = 4 if key in PER_WHEEL else None
            if key in fixed:
                inputs[key] = fixed[key] if per is None else [fixed[key]] * 4
            elif key in vary:
                inputs[key] = _draw(rng, vary[key], per)
            else:
                inputs[key] = default if per is None else [default] * 4
        noise_seed = int(rng.integers(0, 2 ** 63))
        out.append({"index": i, "inputs": inputs, "noise_seed": noise_seed})
    return out


# ----- one run (executed in a worker process) --------------------------------------------------

def _failure(run) -> str | None:
    if run.goal_status == "DONE" and run.fault == "NONE":
        return None
    if run.goal_status in ("NONE", "ACCEPTED", "STRETCHED") and run.fault == "NONE":
        return "TIMEOUT"
    kind = run.goal_status if run.goal_status not in ("NONE", "ACCEPTED", "STRETCHED") else "FAULT"
    return f"{kind}:{run.fault}" if run.fault != "NONE" else kind


def run_sample(task: dict) -> dict:
    """One sample: build the move, the plant, drives and firmware parameters, run, measure."""
    from .paper import metrics
    from .plant.floor import Floor, Patch
    from .scenario import MoveSpec, make_runner, run_move

    t_cpu = time.process_time()
    inp = task["inputs"]
    base = task["base"]
    plant = {"mu": float(inp["mu"])}
    if inp["payload_kg"] > 0.0:
        m = float(inp["payload_kg"])
        # a 0.4 m x 0.4 m box: its own yaw inertia
        plant.update(m_payload=m, i_payload=m * (0.4 ** 2 + 0.4 ** 2) / 12.0,
                     p_payload=(float(inp["payload_x"]), float(inp["payload_y"])))
    fw = {}
    limits = False
    for key in ("tau_roll_max", "tau_steer_max"):
        if inp[key] is not None:
            fw[key] = float(inp[key])
            limits = True
    drive = {"noise_angle": float(inp["noise_angle"]), "noise_roll_vel": float(inp["noise_vel"]),
             "noise_steer_vel": float(inp["noise_vel"]), "seed": task["noise_seed"]}
    if any(inp["bias_angle"]):
        drive["bias_angle"] = [float(v) for v in inp["bias_angle"]]
    if any(inp["bias_vel"]):
        drive["bias_roll_vel"] = [float(v) for v in inp["bias_vel"]]
    spec = MoveSpec(name=f"sample-{task['index']}", scheme=str(inp["scheme"]),
                    compensation=bool(inp["compensation"]), torque_limits=limits,
                    goal=tuple(base["goal"]), duration=float(base["duration"]),
                    settle_s=float(base["settle_s"]), timeout_s=float(base["timeout_s"]),
                    fw_params=fw, plant_params=plant, plant_backend=task.get("plant_backend"))
    out = {"index": task["index"], "inputs": inp, "noise_seed": task["noise_seed"],
           "metrics": None, "outcome": None}
    try:
        r = make_runner(spec, keep_frames=False, drive_options=drive)
        if inp["ice_width"] > 0.0:
            x0 = float(inp["ice_x0"])
            r.plant.set_floor(Floor([Patch(x0, -50.0, x0 + float(inp["ice_width"]), 50.0,
                                           float(inp["ice_mu"]))]))
        fault_at = [None]

        def during_move(_n: int) -> None:      # called once per cycle from the goal on
            if fault_at[0] is None:
                fault_at[0] = r.t + float(inp["fault_t"])
            if inp["fault_wheel"] >= 0 and r.t >= fault_at[0]:
                r.drives.drives.fault[int(inp["fault_wheel"])] = True

        run = run_move(spec, progress=during_move, runner=r)
        out["sim_s"] = run.sim_time_s
        out["outcome"] = _failure(run) or "DONE"
        try:
            out["metrics"] = metrics(run)
        except RuntimeError as exc:             # the move never ran (rejected, faulted at once)
            out["metrics"] = None
            out["note"] = str(exc)
    except Exception as exc:                    # noqa: BLE001 - a sweep records, never stops
        out["outcome"] = f"ERROR:{type(exc).__name__}"
        out["note"] = "".join(traceback.format_exception_only(type(exc), exc)).strip()
    out["cpu_s"] = time.process_time() - t_cpu
    return out


# ----- engines ------------------------------------------------------------------------------

def _bar(total: int):
    from tqdm import tqdm
    return tqdm(total=total, unit="run", desc="sweep", dynamic_ncols=True,
                disable=not sys.stderr.isatty())


def run_pool(tasks: list, jobs: int) -> list:
    ctx = mp.get_context("spawn")
    out = []
    with _bar(len(tasks)) as bar, cf.ProcessPoolExecutor(jobs, mp_context=ctx) as ex:
        for res in ex.map(run_sample, tasks, chunksize=1):
            out.append(res)
            bar.update(1)
    return out


def run_dask(tasks: list, address: str, jobs: int) -> tuple[list, dict]:
    """On a Dask cluster: ``address`` of a scheduler, or ``local`` for a LocalCluster."""
    import logging

    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.WARNING)
        client = Client(cluster)
    else:
        client = Client(address)
    try:
        info = {"scheduler": client.scheduler.address,
                "workers": len(client.scheduler_info()["workers"])}
        futures = client.map(run_sample, tasks, pure=False)
        out = []
        with _bar(len(tasks)) as bar:
            for fut in as_completed(futures):
                out.append(fut.result())
                bar.update(1)
        out.sort(key=lambda s: s["index"])
        return out, info
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ----- summary and figure --------------------------------------------------------------------

def summarise(samples: list) -> dict:
    outcomes: dict[str, int] = {}
    for s in samples:
        outcomes[s["outcome"]] = outcomes.get(s["outcome"], 0) + 1
    summary = {"n": len(samples), "done": outcomes.get("DONE", 0),
               "failures": {k: v for k, v in sorted(outcomes.items()) if k != "DONE"},
               "metrics_of": "runs with metrics (moves that ran), failed ones included"}
    for key in SUMMARY_METRICS:
        vals = np.array([s["metrics"][key] for s in samples if s["metrics"]], dtype=float)
        if vals.size == 0:
            summary[key] = None
            continue
        summary[key] = {f"p{q}": float(np.percentile(vals, q)) for q in PERCENTILES}
        summary[key].update(max=float(vals.max()), mean=float(vals.mean()), n=int(vals.size))
    return summary


SCHEME_MARKERS = {"MTN": ("o", "tab:orange"), "MIFDC": ("^", "tab:green"),
                  "MIFDC_EQ28": ("s", "tab:purple")}


def fig_sweep(samples: list, title: str):
    """Final error (log: it spans 0.1 to 400 mm) and slip time against the floor's friction,
    torque use against the payload (a marker per scheme, failed runs crossed), the outcomes.
    Legends above their axes."""
    import matplotlib.pyplot as plt
    from pcwplot import legend_outside

    ran = [s for s in samples if s["metrics"]]
    fig, ax = plt.subplots(2, 2, figsize=(12, 9.5), layout="constrained")
    fig.suptitle(title)
    mu = np.array([s["inputs"]["mu"] for s in ran])
    pay = np.array([s["inputs"]["payload_kg"] for s in ran])
    ok = np.array([s["outcome"] == "DONE" for s in ran], dtype=bool)
    ice = np.array([s["inputs"]["ice_width"] > 0 for s in ran], dtype=bool)
    fin = np.array([s["metrics"]["final_pos_err_m"] for s in ran]) * 1e3
    slip = np.array([s["metrics"]["slip_time_s"] for s in ran])
    tr = np.array([s["metrics"]["max_torque_ratio"] for s in ran])
    scheme = np.array([s["inputs"]["scheme"] for s in ran])
    if ran:
        cmap = dict(cmap="viridis", vmin=0, vmax=max(1.0, pay.max()))
        sc = ax[0, 0].scatter(mu[ok & ~ice], fin[ok & ~ice], c=pay[ok & ~ice], s=18,
                              label="done", **cmap)
        ax[0, 0].scatter(mu[ok & ice], fin[ok & ice], c=pay[ok & ice], s=30, marker="^",
                         edgecolors="k", linewidths=0.5, label="done, icy strip", **cmap)
        ax[0, 0].scatter(mu[~ok], fin[~ok], color="red", marker="x", s=30, label="failed")
        fig.colorbar(sc, ax=ax[0, 0], label="payload [kg]")
        ax[0, 0].set_yscale("log")
        ax[0, 1].scatter(mu[ok & ~ice], slip[ok & ~ice], s=14, color="tab:blue", label="done")
        ax[0, 1].scatter(mu[ok & ice], slip[ok & ice], s=30, marker="^", facecolors="none",
                         edgecolors="tab:blue", label="done, icy strip")
        ax[0, 1].scatter(mu[~ok], slip[~ok], s=30, color="red", marker="x", label="failed")
        for name, (marker, colour) in SCHEME_MARKERS.items():
            m = scheme == name
            if m.any():
                ax[1, 0].scatter(pay[m & ok], tr[m & ok], s=16, marker=marker, facecolors="none",
                                 edgecolors=colour, linewidths=1.0, label=name)
        if (~ok).any():
            ax[1, 0].scatter(pay[~ok], tr[~ok], s=30, color="red", marker="x", label="failed")
        ax[1, 0].axhline(1.0, color="k", lw=0.8, ls="--", label="T_lim")
        for a_ in (ax[0, 0], ax[0, 1], ax[1, 0]):
            legend_outside(a_, "top", ncol=4)
    ax[0, 0].set(xlabel="floor mu [-]", ylabel="final position error [mm]")
    ax[0, 0].set_title("final error vs floor friction", pad=24)
    ax[0, 1].set(xlabel="floor mu [-]", ylabel="time with a wheel slipping [s]")
    ax[0, 1].set_title("slip time vs floor friction", pad=24)
    ax[1, 0].set(xlabel="undeclared payload [kg]", ylabel="max |Gamma| / T_lim [-]")
    ax[1, 0].set_title("torque use vs payload", pad=24)
    counts: dict[str, int] = {}
    for s in samples:
        counts[s["outcome"]] = counts.get(s["outcome"], 0) + 1
    names = sorted(counts, key=lambda k: (k != "DONE", k))
    ax[1, 1].barh(range(len(names)), [counts[k] for k in names],
                  color=["tab:blue" if k == "DONE" else "tab:red" for k in names])
    ax[1, 1].set_yticks(range(len(names)), names, fontsize=8)
    ax[1, 1].invert_yaxis()
    ax[1, 1].set_xlim(0, max(counts.values(), default=1) * 1.15)   # room for the counts
    for i, k in enumerate(names):
        ax[1, 1].text(counts[k], i, f" {counts[k]}", va="center", fontsize=8)
    ax[1, 1].set(xlabel="runs [-]", ylabel="outcome", title=f"outcomes of {len(samples)} runs")
    for a_ in ax.ravel():
        a_.grid(True, alpha=0.3)
    return fig


def figure(samples: list, path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = fig_sweep(samples, title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ----- CLI --------------------------------------------------------------------------------

def _inputs_help() -> str:
    rows = [f"  {k:14s} {str(d):>6s} {u:6s} {w}" for k, (d, u, w) in PARAMS.items()]
    return "inputs (name, default, unit, meaning):\n" + "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m pcwsim.sweep", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Monte-Carlo or grid sweep of SIL moves (firmware library + plant, over "
                    "CAN): one JSON with every sample's inputs and metrics and a summary, and "
                    "a figure.",
        epilog=_inputs_help() + "\n\nexample spec: {\"base\": {\"preset\": \"short\"}, "
               "\"vary\": {\"mu\": {\"uniform\": [0.2, 0.8]}, \"scheme\": {\"values\": "
               "[\"MTN\", \"MIFDC\"]}}}")
    ap.add_argument("--spec", help="JSON spec (base + vary); default: the built-in Monte-Carlo")
    ap.add_argument("--preset", choices=sorted(PRESETS),
                    help="the move: short (0.4 m in 1.2 s) or fig5 (the paper's 2 m x 1 m, "
                         "planned); default: the spec's, else short")
    ap.add_argument("--goal", metavar="X,Y,THETA", help="the move's goal (overrides the preset)")
    ap.add_argument("--duration", type=float, help="the move's duration [s], 0 = planned")
    ap.add_argument("--settle", type=float, help="settle time after the move [s]")
    ap.add_argument("--bare", action="store_true",
                    help="without --spec: vary only what --vary says (not the built-in "
                         "Monte-Carlo)")
    ap.add_argument("--samples", type=int, default=100, help="Monte-Carlo samples (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=1, help="master seed (default: %(default)s)")
    ap.add_argument("--grid", action="store_true",
                    help="the product of the 'values' inputs instead of random samples")
    ap.add_argument("--repeat", type=int, default=1, help="samples per grid point (default: %(default)s)")
    ap.add_argument("--vary", action="append", default=[], metavar="KEY=LO:HI|A,B,..",
                    help="vary an input: uniform LO:HI, or values A,B,.. (repeatable)")
    ap.add_argument("--fix", action="append", default=[], metavar="KEY=VALUE",
                    help="fix an input (repeatable)")
    ap.add_argument("--only", help="run only these sample indices (comma separated)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                    help="worker processes (default: %(default)s)")
    ap.add_argument("--dask", metavar="ADDRESS",
                    help="run on a Dask cluster: a scheduler address, or 'local' for a LocalCluster")
    ap.add_argument("--plant", choices=("c", "python"), default=None,
                    help="plant backend (default: $PCW_PLANT_BACKEND or c)")
    ap.add_argument("--out", default="out/sweep/sweep.json", help="JSON output (default: %(default)s)")
    ap.add_argument("--figure", help="PNG output (default: the JSON's name with .png)")
    args = ap.parse_args(argv)
    if args.samples < 1 or args.jobs < 1 or args.repeat < 1:
        ap.error("--samples, --jobs and --repeat must be >= 1")
    try:
        spec = load_spec(args.spec, args.preset, args.bare)
        if args.goal:
            spec["base"]["goal"] = [float(v) for v in args.goal.split(",")]
            if len(spec["base"]["goal"]) != 3:
                raise SpecError("--goal needs X,Y,THETA")
        if args.duration is not None:
            spec["base"]["duration"] = args.duration
        if args.settle is not None:
            spec["base"]["settle_s"] = args.settle
        apply_flags(spec, args.vary, args.fix)
        samples = make_samples(spec, args.samples, args.seed, args.grid, args.repeat)
    except (SpecError, OSError, ValueError) as exc:
        ap.error(str(exc))
    if args.only:
        keep = {int(v) for v in args.only.split(",")}
        samples = [s for s in samples if s["index"] in keep]
    tasks = [dict(s, base=spec["base"], plant_backend=args.plant) for s in samples]
    t0, c0 = time.perf_counter(), time.process_time()
    engine = {"kind": "dask" if args.dask else "process_pool", "jobs": args.jobs}
    if args.dask:
        results, info = run_dask(tasks, args.dask, args.jobs)
        engine.update(address=args.dask, **info)
    else:
        results = run_pool(tasks, args.jobs)
    wall = time.perf_counter() - t0
    cpu_runs = sum(r["cpu_s"] for r in results)
    sim = sum(r.get("sim_s", 0.0) for r in results)
    summary = summarise(results)
    summary["timing"] = {"wall_s": wall, "cpu_s_runs": cpu_runs,
                         "cpu_s_main": time.process_time() - c0, "sim_s": sim,
                         "runs_per_wall_s": len(results) / wall if wall > 0 else None,
                         "sim_realtime_factor_per_cpu": sim / cpu_runs if cpu_runs > 0 else None}
    doc = {"command": " ".join(["python -m pcwsim.sweep", *(argv if argv is not None else sys.argv[1:])]),
           "spec": spec, "seed": args.seed, "grid": args.grid, "engine": engine,
           "plant_backend": args.plant, "summary": summary, "samples": results}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1, default=float) + "\n")
    fig = Path(args.figure) if args.figure else out.with_suffix(".png")
    figure(results, fig, f"pcw SIL sweep: {len(results)} runs, seed {args.seed} "
                         f"({engine['kind']}, {wall:.0f} s wall)")
    fe = summary["final_pos_err_m"]
    print(f"{len(results)} runs in {wall:.1f} s wall ({engine['kind']}, {args.jobs} workers): "
          f"{summary['done']} done, failures {summary['failures'] or 'none'}")
    if fe:
        print(f"final position error [mm]: p50 {1e3 * fe['p50']:.2f}, p95 {1e3 * fe['p95']:.2f}, "
              f"max {1e3 * fe['max']:.2f}")
    print(f"wrote {out} and {fig}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
