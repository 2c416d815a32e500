#!/usr/bin/env python3
"""The allocation-at-the-limits study of issue 8: measured the same way before and after.

Two parts, each printing a table and writing JSON:

  sil      SIL runs of the Fig. 5 move (4.3 s, compensation on, no payload) with runtime torque
           limits 30 % below each scheme's own unconstrained peak. The peaks come from the
           unlimited runs of the same firmware (MTN-1, MIF-1: max |Gamma| of the roll and of the
           steer joints over the move window). The move is planned with the default limits; the
           lower limits are SET over the parameter service once the goal is accepted (the actuator
           limits are live parameters; pcwsim.scenario, MoveSpec.live_params). Runs: MTN-lim
           (MTN, MTN's limits), MIF-lim (MIFDC, MIFDC's), MTN-limC (MTN under MIFDC's limits),
           MIF28-lim (Eq. 28 under MIFDC's). Metrics: pcwsim.paper.limit_metrics().
  offline  The C core's allocation (the code `pcwtool alloc --scheme mifdc --limits` runs) at
           random steering angles (uniform) and wrenches (a normal direction, scaled so that the
           unconstrained MIFDC torques use 1 to 2 times the default limits); each case is classified with scipy's LP (HiGHS) as feasible (some
           Gamma within the limits gives the wrench) or not, with the largest achievable fraction
           of the wrench in its own direction, and compared with what the core delivers.

The firmware variant is chosen by the library (--lib, the SIL library; --core-lib, the core
library) and by firmware parameters (--set NAME=VALUE, set in IDLE, e.g. redistribution=1), so the
same script measures main and a branch:

  python bench/limit_study.py sil --label exact --out out/limits/sil-exact.json
  python bench/limit_study.py sil --label paper --set redistribution=1 --out out/limits/sil-paper.json
  python bench/limit_study.py offline --out out/limits/offline.json [--redistribution exact]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np

DURATION_S = 4.3
GOAL = (2.0, 1.0, 0.0)
MARGIN = 0.7          # runtime limits = 70 % of the scheme's own unconstrained peak
RUNS = ("MTN-lim", "MIF-lim", "MTN-limC", "MIF28-lim")


def _specs_unlimited(fw: dict):
    from pcwsim.scenario import MoveSpec
    return [MoveSpec(name=n, scheme=s, compensation=True, torque_limits=False, goal=GOAL,
                     duration=DURATION_S, settle_s=1.0, fw_params=dict(fw))
            for n, s in (("MTN-1", "MTN"), ("MIF-1", "MIFDC"))]


def peaks(run) -> tuple[float, float]:
    """max |Gamma| of the roll joints and of the steer joints over the move window."""
    from pcwsim.paper import window
    g = np.abs(run.arrays["alloc_gamma"][window(run)])
    return float(g[:, 0::2].max()), float(g[:, 1::2].max())


def limited_specs(lims: dict, fw: dict):
    from pcwsim.scenario import MoveSpec
    table = {"MTN-lim": ("MTN", "MTN"), "MIF-lim": ("MIFDC", "MIF"),
             "MTN-limC": ("MTN", "MIF"), "MIF28-lim": ("MIFDC_EQ28", "MIF")}
    out = []
    for name in RUNS:
        scheme, lim_of = table[name]
        roll, steer = lims[lim_of]
        out.append(MoveSpec(name=name, scheme=scheme, compensation=True, torque_limits=True,
                            goal=GOAL, duration=DURATION_S, settle_s=1.0, fw_params=dict(fw),
                            live_params={"tau_roll_max": round(roll, 3),
                                         "tau_steer_max": round(steer, 3)}))
    return out


def cmd_sil(args) -> int:
    if args.lib:
        os.environ["PCW_SIL_LIB"] = str(Path(args.lib).resolve())
    from pcwsim.paper import limit_metrics, run_all
    fw = dict(kv.split("=", 1) for kv in args.set)
    fw = {k: float(v) for k, v in fw.items()}
    base = run_all(_specs_unlimited(fw), args.jobs, "unlimited")
    lims = {"MTN": tuple(MARGIN * v for v in peaks(base["MTN-1"][0])),
            "MIF": tuple(MARGIN * v for v in peaks(base["MIF-1"][0]))}
    print("unconstrained peaks (roll, steer) N m: "
          + ", ".join(f"{k} {peaks(base[n][0])[0]:.3f} / {peaks(base[n][0])[1]:.3f}"
                      for k, n in (("MTN", "MTN-1"), ("MIF", "MIF-1"))))
    print("runtime limits (70 %): " + ", ".join(f"{k} {v[0]:.3f} / {v[1]:.3f}" for k, v in lims.items()))
    runs = run_all(limited_specs(lims, fw), args.jobs, "limited")
    res = {name: limit_metrics(runs[name][0]) for name in RUNS}
    for name in RUNS:
        res[name]["t_live_after_start_s"] = float(runs[name][0].t_live - runs[name][0].t_start)
    doc = {"label": args.label, "fw_params": fw, "lib": os.environ.get("PCW_SIL_LIB"),
           "limits": {k: list(v) for k, v in lims.items()}, "runs": res}
    _print_sil(doc)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(doc, indent=2) + "\n")
    return 0


SIL_COLS = (("violations", "viol", "{:d}"), ("max_ratio", "max|G|/T", "{:.3f}"),
            ("reversals", "rev", "{:d}"), ("scaled_cycles", "scaled", "{:d}"),
            ("min_delivered", "min dl", "{:.3f}"), ("force_error_max_n", "|dF| N", "{:.1f}"),
            ("dir_error_max_n", "dir N", "{:.1f}"), ("guard_clamps", "clamps", "{:d}"),
            ("rms_pos_mm", "rms mm", "{:.2f}"), ("max_pos_mm", "max mm", "{:.2f}"),
            ("final_pos_mm", "final mm", "{:.2f}"), ("cycles", "cyc", "{:d}"))


def _print_sil(doc: dict) -> None:
    print(f"\n{doc['label']}:")
    head = f"{'run':10s} " + " ".join(f"{h:>9s}" for _, h, _ in SIL_COLS) + "  aborted"
    print(head)
    for name, r in doc["runs"].items():
        print(f"{name:10s} " + " ".join(f"{fmt.format(r[k]):>9s}" for k, _, fmt in SIL_COLS)
              + f"  {r['aborted']} ({r['goal_status']}, {r['fault']})")


# ----- offline ---------------------------------------------------------------------------------

def achievable(J_I: np.ndarray, F: np.ndarray, T: np.ndarray) -> float:
    """Largest alpha in [0, 1] with J_I^T G = alpha F, |G| <= T: an LP, solved by HiGHS."""
    from scipy.optimize import linprog
    # variables [G (8), alpha]; maximise alpha
    c = np.zeros(9)
    c[8] = -1.0
    A_eq = np.hstack([J_I.T, -F[:, None]])
    bounds = [(-t, t) for t in T] + [(0.0, 1.0)]
    r = linprog(c, A_eq=A_eq, b_eq=np.zeros(3), bounds=bounds, method="highs")
    if r.status != 0:
        raise RuntimeError(f"linprog: {r.message}")
    return float(r.x[8])


def cmd_offline(args) -> int:
    if args.core_lib:
        os.environ["PCW_CORE_LIB"] = str(Path(args.core_lib).resolve())
    from pcwffi import core as native
    rng = np.random.default_rng(args.seed)
    T = native.torque_limits()
    kw = {}
    if args.redistribution:
        kw["redistribution"] = args.redistribution
    if native.FFI_VERSION >= 2:
        # the branch's core uses per-wheel loads at the contacts; the study compares with the LP on
        # the box of the static Q, which is exactly what main's core uses: pass it explicitly
        kw["t_lim"] = T
    cases = []
    while len(cases) < args.n:
        phi = rng.uniform(-np.pi, np.pi, 4)
        # a direction (force and moment scaled by fmax, mmax), then a magnitude at which the
        # unconstrained torques use 1..ratio_max times the limits
        d = rng.normal(size=3) * np.array([args.fmax, args.fmax, args.mmax])
        g1 = native.alloc(phi, d, "mifdc", limits=False).gamma
        F = d * rng.uniform(1.0, args.ratio_max) / float(np.max(np.abs(g1) / T))
        a = native.alloc(phi, F, "mifdc", limits=True, **kw)
        J = native.kin(phi).J_I
        best = achievable(J, F, T)
        cases.append({"phi": phi.tolist(), "F": F.tolist(), "achievable": best,
                      "delivered": float(a.delivered), "status": a.status,
                      "max_ratio": float(np.max(np.abs(a.gamma) / T)),
                      "wrench_error": float(np.linalg.norm(a.achieved - a.delivered * F))})
    feas = [c for c in cases if c["achievable"] >= 1.0 - 1e-6]
    infe = [c for c in cases if c["achievable"] < 1.0 - 1e-6]
    scaled_feas = [c for c in feas if c["delivered"] < 1.0 - 1e-4]
    summary = {
        "cases": len(cases), "feasible": len(feas), "infeasible": len(infe),
        "feasible_scaled": len(scaled_feas),
        "feasible_scaled_median_delivered": float(np.median([c["delivered"] for c in scaled_feas]))
        if scaled_feas else None,
        "infeasible_median_delivered": float(np.median([c["delivered"] for c in infe])) if infe else None,
        "infeasible_median_achievable": float(np.median([c["achievable"] for c in infe])) if infe else None,
        "infeasible_below_achievable": int(sum(c["delivered"] < c["achievable"] - 1e-3 for c in infe)),
        "max_ratio": float(max(c["max_ratio"] for c in cases)),
        "max_wrench_error_beyond_delivered": float(max(c["wrench_error"] for c in cases)),
    }
    doc = {"label": args.label, "seed": args.seed, "fmax_n": args.fmax, "mmax_nm": args.mmax,
           "ratio_max": args.ratio_max,
           "T_lim": T.tolist(), "summary": summary, "cases": cases}
    print(json.dumps({"label": args.label, **summary}, indent=2))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(doc, indent=2) + "\n")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("sil", help="SIL runs with runtime limits below the move's need")
    s.add_argument("--lib", help="SIL library (default: $PCW_SIL_LIB or build/host/libpcw_sil.so)")
    s.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="firmware parameter set in IDLE before every run (repeatable)")
    s.add_argument("--label", default="run")
    s.add_argument("--jobs", type=int, default=2)
    s.add_argument("--out")
    s.set_defaults(func=cmd_sil)
    o = sub.add_parser("offline", help="the C core's allocation against an LP at random cases")
    o.add_argument("--core-lib", help="core library (default: $PCW_CORE_LIB or build/host/libpcw_core.so)")
    o.add_argument("--n", type=int, default=86, help="cases (default: %(default)s)")
    o.add_argument("--seed", type=int, default=8)
    o.add_argument("--fmax", type=float, default=100.0, help="scale of Fx, Fy in the direction, N")
    o.add_argument("--mmax", type=float, default=10.0, help="scale of Mz in the direction, N m")
    o.add_argument("--ratio-max", type=float, default=2.0,
                   help="unconstrained max |Gamma_j| / T_j drawn uniformly in [1, this]")
    o.add_argument("--redistribution", choices=("exact", "paper"),
                   help="passed to the core (only where it has the option)")
    o.add_argument("--label", default="run")
    o.add_argument("--out")
    o.set_defaults(func=cmd_offline)
    args = ap.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
