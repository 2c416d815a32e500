#!/usr/bin/env python3
"""Merge the Cortex-M4 benchmark (lines "BENCH <key> <value>" from bench_m4 in QEMU) into
out/bench.json, keeping every other key. Adds m4_step_instructions: the worst single pcw_ctrl_step
with MIFDC and limits on, over a nominal run and a run whose error ramps through every regime of the
limits (a control loop is budgeted by its worst step); m4_step_instructions_nominal is the mean of
the nominal run (limits on, not binding) and the estimated time at
168 MHz under the stated assumption.

usage: bench_merge.py BENCH_OUTPUT.txt out/bench.json
"""
import json
import os
import sys

# Conversion to time (QEMU counts instructions, not cycles): FPU-heavy single-precision code on
# the Cortex-M4F retires about 1.3 instructions' worth of cycles each (VDIV/VSQRT 14 cycles,
# loads/stores 2, multiply-accumulate chains 3), with flash at 5 wait states hidden by the ART
# accelerator's prefetch and 64-line instruction cache for a loop this size. Stated, not measured.
CYCLES_PER_INSTRUCTION = 1.3
F_CPU_HZ = 168e6
TARGET = 20000


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    vals = {}
    with open(argv[1], encoding="utf-8") as f:
        for line in f:
            parts = line.split()
            if len(parts) == 3 and parts[0] == "BENCH":
                vals[parts[1]] = float(parts[2])
    need = ("mifdc_nominal_mean", "mifdc_nominal_max", "mifdc_limited_max", "mtn_nominal_mean")
    missing = [k for k in need if k not in vals]
    if missing:
        print(f"bench_merge: missing {missing} in {argv[1]}")
        return 1
    step = int(round(max(vals["mifdc_nominal_max"], vals["mifdc_limited_max"])))
    nominal = int(round(vals["mifdc_nominal_mean"]))
    data = {}
    if os.path.exists(argv[2]):
        with open(argv[2], encoding="utf-8") as f:
            data = json.load(f)
    us = step * CYCLES_PER_INSTRUCTION / F_CPU_HZ * 1e6
    data["m4_step_instructions"] = step
    data["m4_step_instructions_nominal"] = nominal
    data["m4_step_instructions_detail"] = {k: int(v) if float(v).is_integer() else v
                                           for k, v in sorted(vals.items())}
    data["m4_step_us_at_168mhz_est"] = round(us, 1)
    data["m4_step_time_assumption"] = (
        f"QEMU -icount shift=0 instruction count (not cycles); time = instructions x "
        f"{CYCLES_PER_INSTRUCTION} cycles/instruction / 168 MHz (FPU-heavy code, flash 5 wait "
        f"states behind the ART accelerator); not measured on hardware")
    os.makedirs(os.path.dirname(argv[2]) or ".", exist_ok=True)
    with open(argv[2], "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2, sort_keys=True)
        f.write("\n")
    verdict = "within" if step <= TARGET else "ABOVE"
    print(f"m4_step_instructions = {step} worst case, {nominal} nominal "
          f"({verdict} the {TARGET} target), "
          f"~{us:.0f} us at 168 MHz (assumed {CYCLES_PER_INSTRUCTION} cycles/instruction), "
          f"{100 * us / 2000:.1f} % of the 2 ms cycle")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
