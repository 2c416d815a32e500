#!/usr/bin/env python3
"""Benchmark one full control step: the numpy reference against the C core, in one run.

The step is odometry, dynamics (Lambda*, mu* body by body), compensation, the operational-space
law and the distribution with torque limits (MIFDC, the paper's MIF-1), from measured joint
angles and rates. The numpy side runs pcwsim.reference.control.Workspace.step (preallocated
buffers); the C side is build/host/bench_core, which prints one JSON object with c_step_ns.
Both numbers and their ratio are printed and merged into out/bench.json (other keys are kept).

    python bench/bench_step.py --c-bench build/host/bench_core --out out/bench.json
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from pcwsim.reference import control as ctrl, distribution as dist, kinematics as kin
from pcwsim.reference.params import Params
from pcwsim.reference.trajectory import Trajectory

TARGET_RATIO = 100.0


def numpy_step_ns(steps: int, repeat: int) -> tuple[float, float]:
    """(median, min) nanoseconds per step over `repeat` runs of `steps` steps along the Fig. 5
    move, the joint state from the reference kinematics (no slip)."""
    p = Params()
    traj = Trajectory((0.0, 0.0, 0.0), (2.0, 1.0, 0.0), 3.0)
    rng = np.random.default_rng(1)
    dt = 0.002
    states = []
    for k in range(steps):
        t = (k % 1500) * dt
        phi = rng.uniform(-np.pi, np.pi, 4)
        pose, vel, acc = traj.eval(t)
        xb = ctrl.world_to_base_vel(pose[2], vel)
        states.append((phi, kin.J_I(p, phi) @ xb, pose, vel, acc))
    ws = ctrl.Workspace(p)
    per_run = []
    for _ in range(repeat):
        s = ctrl.CtrlState()
        t0 = time.perf_counter_ns()
        for phi, qd, pose, vel, acc in states:
            ws.step(s, phi, qd, dt, pose, vel, acc, dist.Scheme.MIFDC, True, True)
        per_run.append((time.perf_counter_ns() - t0) / steps)
    return float(np.median(per_run)), float(np.min(per_run))


def c_step(binary: Path) -> dict:
    out = subprocess.run([str(binary)], check=True, capture_output=True, text=True, timeout=300).stdout
    for line in out.splitlines()[::-1]:
        line = line.strip()
        if line.startswith("{"):
            return json.loads(line)
    raise RuntimeError(f"{binary}: no JSON object on stdout:\n{out}")


def merge(path: Path, new: dict) -> dict:
    data = {}
    if path.exists():
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError:
            print(f"warning: {path} was not valid JSON; rewriting it", file=sys.stderr)
    data.update(new)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    tmp.replace(path)
    return data


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="The C binary is built by `make build/host/bench_core`; "
                                        "`make bench` runs this script as bench-core.")
    ap.add_argument("--c-bench", type=Path, default=Path("build/host/bench_core"),
                    help="C benchmark binary printing {\"c_step_ns\": N} (default: %(default)s)")
    ap.add_argument("--out", type=Path, default=Path("out/bench.json"),
                    help="JSON file to merge c_step_ns, numpy_step_ns and ratio into (default: %(default)s)")
    ap.add_argument("--steps", type=int, default=1500, help="numpy steps per run (default: %(default)s)")
    ap.add_argument("--repeat", type=int, default=5, help="numpy runs; the median is reported (default: %(default)s)")
    args = ap.parse_args(argv)
    if not args.c_bench.exists():
        ap.error(f"{args.c_bench} not found: run `make build/host/bench_core`")

    c = c_step(args.c_bench)
    np_med, np_min = numpy_step_ns(args.steps, args.repeat)
    c_ns = float(c["c_step_ns"])
    ratio = np_med / c_ns
    print(f"control step (MIFDC, compensation, torque limits):")
    print(f"  C core      {c_ns / 1e3:10.2f} us   ({args.c_bench})")
    print(f"  numpy ref   {np_med / 1e3:10.2f} us   (median of {args.repeat} x {args.steps} steps; min {np_min / 1e3:.2f} us)")
    print(f"  ratio       {ratio:10.1f} x   (target >= {TARGET_RATIO:.0f})")
    merge(args.out, {"c_step_ns": c_ns, "numpy_step_ns": round(np_med, 1), "ratio": round(ratio, 2)})
    print(f"  written to {args.out}")
    if ratio < TARGET_RATIO:
        print(f"warning: ratio {ratio:.1f} is below the target {TARGET_RATIO:.0f}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
