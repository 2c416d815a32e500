#!/usr/bin/env python3
"""Merge the Cortex-M4 benchmark (lines "BENCH <key> <value>" from bench_m4 in QEMU) into
out/bench.json, keeping every other key. Adds m4_step_instructions: the worst single pcw_ctrl_step
with MIFDC and limits on, over a nominal run and a run whose error ramps through every regime of the
limits (a control loop is budgeted by its worst step); m4_step_instructions_nominal is the mean of
the nominal run (limits on, not binding) and the estimated time at
168 MHz under the stated assumption.

usage: bench_merge.py BENCH_OUTPUT.txt PROFILE.json out/bench.json
"""
import json
import os
import sys

# Conversion to time: QEMU counts instructions, not cycles. The cycles per instruction come from
# profile_m4.py: the executed instruction mix priced with the Cortex-M4 TRM timings, as a range from
# zero wait states ("low") to flash at 5 wait states with every taken branch missing the ART
# accelerator ("high"). An estimate, not a measurement on hardware.
F_CPU_HZ = 168e6
TARGET = 20000


def main(argv):
    if len(argv) != 4:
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
    with open(argv[2], encoding="utf-8") as f:
        prof = json.load(f)
    out_path = argv[3]
    if os.path.exists(out_path):
        with open(out_path, encoding="utf-8") as f:
            data = json.load(f)
    cpi_lo, cpi_hi = prof["cpi_low"], prof["cpi_high"]
    us_lo = step * cpi_lo / F_CPU_HZ * 1e6
    us_hi = step * cpi_hi / F_CPU_HZ * 1e6
    data["m4_step_instructions"] = step
    data["m4_step_instructions_nominal"] = nominal
    data["m4_step_instructions_detail"] = {k: int(v) if float(v).is_integer() else v
                                           for k, v in sorted(vals.items())}
    if "alloc_default_cold_max" in vals:
        # The exact allocation alone (pcw_dist_exact): measured over 2 x 256 limited cases, and the
        # stated bound: two homotopy passes (back-off) of at most PCW_DIST_EXACT_MAX_ITER = 24
        # active-set changes at the most expensive change seen.
        cold = max(vals["alloc_default_cold_max"], vals["alloc_box2_cold_max"])
        per = max(vals["alloc_default_per_change_max"], vals["alloc_box2_per_change_max"])
        data["m4_alloc_instructions_max"] = int(cold)
        data["m4_alloc_instructions_warm_max"] = int(max(vals["alloc_default_warm_max"], vals["alloc_box2_warm_max"]))
        data["m4_alloc_instructions_mean"] = int(max(vals["alloc_default_cold_mean"], vals["alloc_box2_cold_mean"]))
        data["m4_alloc_changes_max"] = int(max(vals["alloc_default_max_changes"], vals["alloc_box2_max_changes"]))
        data["m4_alloc_instructions_bound"] = int(2 * 24 * per)
    if "app_step_max" in vals:
        # The whole pcw_app_step() of the firmware (frames in, control, planner, frames out).
        data["m4_app_step_instructions_max"] = int(vals["app_step_max"])
        data["m4_app_step_instructions_mean"] = int(vals["app_step_mean"])
        data["m4_app_step_us_at_168mhz_est_max"] = [
            round(vals["app_step_max"] * c / F_CPU_HZ * 1e6, 1) for c in (cpi_lo, cpi_hi)]
    data["m4_cycles_per_instruction_est"] = [cpi_lo, cpi_hi]
    data["m4_step_us_at_168mhz_est"] = [round(us_lo, 1), round(us_hi, 1)]
    data["m4_step_time_assumption"] = (
        "QEMU -icount shift=0 instruction count (not cycles); time = instructions x cycles per "
        "instruction / 168 MHz, the CPI range from the executed instruction mix priced with the "
        "Cortex-M4 TRM timings: zero wait states .. flash 5 WS with every taken branch missing "
        "the ART accelerator; not measured on hardware")
    os.makedirs(os.path.dirname(out_path) or ".", exist_ok=True)
    with open(out_path, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2, sort_keys=True)
        f.write("\n")
    if "app_step_max" in vals:
        a = vals["app_step_max"]
        print(f"m4_app_step_instructions_max = {int(a)} (planner running), est. "
              f"{a * cpi_lo / F_CPU_HZ * 1e6:.0f}..{a * cpi_hi / F_CPU_HZ * 1e6:.0f} us")
    if "m4_alloc_instructions_max" in data:
        print(f"m4_alloc_instructions (pcw_dist_exact alone): max {data['m4_alloc_instructions_max']} cold, "
              f"{data['m4_alloc_instructions_warm_max']} warm, mean {data['m4_alloc_instructions_mean']}; "
              f"at most {data['m4_alloc_changes_max']} active-set changes seen; stated bound "
              f"{data['m4_alloc_instructions_bound']} (2 passes x 24 changes x the costliest change)")
    verdict = "within" if step <= TARGET else "ABOVE"
    print(f"m4_step_instructions = {step} worst case, {nominal} nominal "
          f"({verdict} the {TARGET} target), "
          f"est. {us_lo:.0f}..{us_hi:.0f} us at 168 MHz ({cpi_lo:.2f}..{cpi_hi:.2f} cycles per "
          f"instruction), {100 * us_hi / 2000:.1f} % of the 2 ms cycle at most")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
