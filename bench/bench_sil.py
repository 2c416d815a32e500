#!/usr/bin/env python3
"""Where the CPU time of a Python SIL cycle goes, and what one plant step costs.

The figures of issue 13, measured the same way before and after a change:

- ``cycle``: CPU time (``time.process_time``) per SIL control cycle of the Fig. 5 move (MIFDC,
  compensation on, 4.3 s), 0.2 s into the move, median of ``--repeat`` runs of ``--cycles``
  cycles, each run on a fresh runner; ``sil_realtime_factor_cpu`` = robot seconds per CPU second.
- ``shares``: the same cycles under cProfile, split into plant (``Drives.advance``: the
  watchdog and the 10 steps of the cycle), plant kernel (``Kernel.step`` inside it), codec (pcwproto encode/decode, with cantools inside it), recording (truth rows, frames),
  firmware (the ctypes calls into libpcw_sil.so) and the rest (the runner's own loop, drive
  watchdog, host). Each part is the inclusive time of its functions when entered from outside
  the part, so the parts do not overlap. cProfile adds its own overhead to every Python call,
  which inflates the Python-heavy parts; the shares are for where to look, the CPU time above is
  the number.
- ``step``: CPU time of one 5 kHz plant step on its own, rolling (a gentle torque, 1-2 IRLS
  iterations) and sliding (mu = 0.2, torques far beyond the friction circle), median of
  ``--repeat`` runs of ``--steps`` steps: inside one ``Plant.advance`` (for the C plant one call
  for all steps, as ``Drives.advance`` does in the SIL) and per ``Plant.step()`` call from Python.

``--plant`` selects the plant backend(s) (``python``, ``c``, or ``both`` side by side in one
run; ``c`` needs ``build/host/libpcw_plant.so``).

    python bench/bench_sil.py                      # the table on the terminal
    python bench/bench_sil.py --plant both --json out/bench.json
"""
from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from pcwsim import sil as silmod
from pcwsim.plant import PlantParams


def _runner(plant: str) -> silmod.SilRunner:
    """A runner 0.2 s into the Fig. 5 move (MIFDC, compensation on), as ``pcwsim.sil.bench``."""
    try:
        r = silmod.SilRunner(keep_frames=False, plant_backend=plant)
    except TypeError:       # a tree from before the C plant (the "before" figures of issue 13)
        if plant != "python":
            raise
        r = silmod.SilRunner(keep_frames=False)
    r.wait_for(lambda s: s.state() == "IDLE", 1.0, "IDLE")
    r.command("ENABLE", "MIFDC", True, False)
    r.wait_for(lambda s: s.state() == "ENABLED", 1.0, "ENABLED")
    r.move_goal(2.0, 1.0, 0.0, 4.3)
    r.run(0.2)
    return r


def cycle_cpu(plant: str, cycles: int, repeat: int) -> dict:
    per = []
    for _ in range(repeat):
        r = _runner(plant)
        c0 = time.process_time()
        for _ in range(cycles):
            r.cycle()
        per.append((time.process_time() - c0) / cycles)
    med = statistics.median(per)
    return {"cycle_cpu_us": 1e6 * med, "cycle_cpu_us_runs": [1e6 * v for v in per],
            "sil_realtime_factor_cpu": silmod.CTRL_PERIOD_S / med}


def _key(fn) -> tuple:
    code = fn.__code__
    return (code.co_filename, code.co_firstlineno, code.co_name)


def _inclusive(stats: dict, inside) -> float:
    """Inclusive time of the functions ``inside(key)`` when called from outside that set."""
    total = 0.0
    for key, (_cc, _nc, _tt, _ct, callers) in stats.items():
        if not inside(key):
            continue
        for caller, edge in callers.items():
            if not inside(caller):
                total += edge[3]
    return total


def shares(plant: str, cycles: int, repeat: int) -> dict:
    """Median over ``repeat`` profiled runs of each part's share of the cycle."""
    runs = []
    for _ in range(repeat):
        r = _runner(plant)
        prof = cProfile.Profile()      # perf_counter: a CPU-time clock costs a system call per event
        prof.enable()
        for _ in range(cycles):
            r.cycle()
        prof.disable()
        st = pstats.Stats(prof).stats
        total = sum(v[2] for v in st.values())
        plant_adv = {_key(type(r.drives.drives).advance)}
        kernel = set()
        kn = getattr(r.plant, "kernel", None)
        if kn is not None and hasattr(type(kn), "step"):
            kernel = {_key(type(kn).step)}
        fw = {_key(getattr(silmod.Firmware, n)) for n in ("step", "rx", "tx", "status")}
        rec = {_key(silmod.SilRunner._record_truth), _key(silmod.Recording.frame)}
        parts = {
            "plant": _inclusive(st, lambda k: k in plant_adv),
            "plant_kernel": _inclusive(st, lambda k: k in kernel) if kernel else float("nan"),
            "codec": _inclusive(st, lambda k: "pcwproto" in k[0] or "cantools" in k[0]),
            "cantools": _inclusive(st, lambda k: "cantools" in k[0]),
            "recording": _inclusive(st, lambda k: k in rec),
            "firmware": _inclusive(st, lambda k: k in fw),
        }
        # the disjoint parts: plant, codec, recording, firmware; the rest is the loop
        parts["other"] = total - (parts["plant"] + parts["codec"] + parts["recording"]
                                  + parts["firmware"])
        runs.append({"profiled_cycle_us": 1e6 * total / cycles,
                     **{k: v / total for k, v in parts.items()}})
    return {k: statistics.median(run[k] for run in runs) for k in runs[0]}


def step_cpu(plant: str, steps: int, repeat: int) -> dict:
    """CPU time of one plant step, rolling and sliding."""
    from pcwsim.plant import Plant
    kw = {"backend": plant} if plant != "python" else {}
    out = {}
    cases = {
        "rolling": (PlantParams(), (0.4, 0.0, 0.1), np.tile([1.5, 0.3], 4)),
        "sliding": (PlantParams(mu=0.2), (0.4, 0.0, 0.0), np.tile([15.0, 2.0], 4)),
    }
    for name, (params, twist, gamma) in cases.items():
        per, per_call, iters = [], [], []
        for _ in range(repeat):
            p = Plant(params, **kw)
            p.reset(phi=(0.1, -0.2, 0.3, 0.0), twist=twist)
            g = list(gamma)
            p.step(g)
            n0 = p.n_steps
            c0 = time.process_time()
            p.advance(g, steps * p.dt)
            per.append((time.process_time() - c0) / (p.n_steps - n0))
            n_it = 0
            c0 = time.process_time()
            for _ in range(steps):
                p.step(g)
                n_it += p.n_iter
            per_call.append((time.process_time() - c0) / steps)
            iters.append(n_it / steps)
        out[f"step_{name}_us"] = 1e6 * statistics.median(per)
        out[f"step_call_{name}_us"] = 1e6 * statistics.median(per_call)
        out[f"step_{name}_iterations"] = statistics.median(iters)
    return out


def measure(plant: str, args) -> dict:
    res = {"plant": plant}
    res.update(step_cpu(plant, args.steps, args.repeat))
    res.update(cycle_cpu(plant, args.cycles, args.repeat))
    if not args.no_profile:
        res["shares"] = shares(plant, args.cycles, args.repeat)
    return res


def report(res: dict) -> None:
    p = res["plant"]
    print(f"--- plant backend: {p}")
    for case in ("rolling", "sliding"):
        print(f"  plant step, {case:8s}   {res[f'step_{case}_us']:9.2f} us CPU in advance(),"
              f" {res[f'step_call_{case}_us']:.2f} us per step() call"
              f"   ({res[f'step_{case}_iterations']:.2f} IRLS iterations per step)")
    runs = ", ".join(f"{v:.0f}" for v in res["cycle_cpu_us_runs"])
    print(f"  SIL cycle (2 ms robot)  {res['cycle_cpu_us']:9.1f} us CPU   (runs: {runs})")
    print(f"  sil_realtime_factor_cpu {res['sil_realtime_factor_cpu']:9.3f}")
    sh = res.get("shares")
    if sh:
        print(f"  under cProfile: {sh['profiled_cycle_us']:.0f} us per cycle, of which")
        for k in ("plant", "plant_kernel", "codec", "cantools", "recording", "firmware",
                  "other"):
            v = sh[k]
            note = {"plant_kernel": "  (inside plant)",
                    "cantools": "  (inside codec)"}.get(k, "")
            print(f"    {k:14s} {100 * v:6.1f} %{note}" if v == v else f"    {k:14s}    n/a")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Run inside the project's venv with the SIL library built "
                                        "(make build/host/libpcw_sil.so).")
    ap.add_argument("--plant", choices=("python", "c", "both"), default="python",
                    help="plant backend(s) to measure (default: %(default)s)")
    ap.add_argument("--cycles", type=int, default=500, help="SIL cycles per run (default: %(default)s)")
    ap.add_argument("--steps", type=int, default=2000,
                    help="plant steps per run of the step cost (default: %(default)s)")
    ap.add_argument("--repeat", type=int, default=3, help="runs; medians reported (default: %(default)s)")
    ap.add_argument("--no-profile", action="store_true", help="skip the cProfile split")
    ap.add_argument("--json", type=Path, help="merge the numbers into this JSON file")
    args = ap.parse_args(argv)
    plants = ("python", "c") if args.plant == "both" else (args.plant,)
    results = {}
    for p in plants:
        results[p] = measure(p, args)
        report(results[p])
    flat = {}
    for p, res in results.items():
        flat[f"plant_step_rolling_us_{p}"] = round(res["step_rolling_us"], 3)
        flat[f"plant_step_sliding_us_{p}"] = round(res["step_sliding_us"], 3)
        flat[f"sil_cycle_cpu_us_{p}"] = round(res["cycle_cpu_us"], 1)
        flat[f"sil_realtime_factor_cpu_{p}"] = round(res["sil_realtime_factor_cpu"], 3)
    if len(results) == 2:
        py, c = results["python"], results["c"]
        flat["plant_step_ratio_python_over_c"] = round(py["step_rolling_us"] / c["step_rolling_us"], 1)
        flat["sil_realtime_factor_cpu_ratio_c_over_python"] = round(
            c["sil_realtime_factor_cpu"] / py["sil_realtime_factor_cpu"], 2)
        print(f"--- side by side: plant step {flat['plant_step_ratio_python_over_c']}x faster in C; "
              f"Python SIL {flat['sil_realtime_factor_cpu_ratio_c_over_python']}x faster with it")
    if args.json:
        doc = json.loads(args.json.read_text()) if args.json.exists() else {}
        doc.update(flat)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
        print(f"merged into {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
