#!/usr/bin/env python3
"""Merge the Cortex-M4 benchmark (lines "BENCH <key> <value>" from bench_m4 in QEMU) into
out/bench.json, keeping every other key, and print the summary `make bench` shows.

Keys: m4_step_instructions (the worst single pcw_ctrl_step with MIFDC and limits on, over a
nominal run and a run whose error ramps through every regime of the limits: a control loop is
budgeted by its worst step), m4_step_instructions_nominal (the mean of the nominal run, limits on
and not binding), their estimated time at 168 MHz, the image size and the core's share of it; and
the same for the core built at the other optimisation level (m4_core_opt_compare), the evidence
for the level the firmware uses.

usage: bench_merge.py BENCH.txt PROFILE.json out/bench.json --core-opt=-O2 --elf FW.elf
         [--alt-opt=-O3 --alt-bench B.txt --alt-profile P.json --alt-elf FW2.elf] [--size SIZE]
"""
import argparse
import json
import os
import re
import subprocess
import sys

# Conversion to time: QEMU counts instructions, not cycles. The cycles per instruction come from
# profile_m4.py: the control step's executed instruction mix priced with the Cortex-M4 TRM timings,
# as a range from zero wait states ("low") to flash at 5 wait states with every taken branch
# missing the ART accelerator ("high"). An estimate, not a measurement on hardware: the board's
# DWT cycle counter (make bench-board, tests/target/bench_board.c) is the real figure.
F_CPU_HZ = 168e6
TARGET_NOMINAL = 5000  # issue 12
TARGET_WORST = 8000
TARGET_PLAN = 4_000_000
CORE_OBJ_RE = re.compile(r"/(firmware/core/src|core-O[0-3s])/[^/]+\.o$|/core-O[0-3s]/")


def read_bench(path):
    vals = {}
    with open(path, encoding="utf-8") as f:
        for line in f:
            parts = line.split()
            if len(parts) == 3 and parts[0] == "BENCH":
                vals[parts[1]] = float(parts[2])
    need = ("mifdc_nominal_mean", "mifdc_nominal_max", "mifdc_limited_max", "mtn_nominal_mean")
    missing = [k for k in need if k not in vals]
    if missing:
        raise SystemExit(f"bench_merge: missing {missing} in {path}")
    return vals


def image_text(size_tool, elf):
    out = subprocess.run([size_tool, elf], capture_output=True, text=True, check=True).stdout
    return int(out.splitlines()[1].split()[0])


def core_text(map_path):
    """Bytes of code the core's objects put into the image (the linker map's memory map part)."""
    total, in_map, pending = 0, False, None
    with open(map_path, encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("Linker script and memory map"):
                in_map = True
                continue
            if not in_map:
                continue
            m = re.match(r"^ (\.text\S*)(?:\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+))?\s*$", line)
            if m and m.group(2) is None:
                pending = m.group(1)
                continue
            if m:
                size, obj = int(m.group(3), 16), m.group(4)
            elif pending:
                m2 = re.match(r"^\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+)\s*$", line)
                pending = None
                if not m2:
                    continue
                size, obj = int(m2.group(2), 16), m2.group(3)
            else:
                continue
            if CORE_OBJ_RE.search(obj):
                total += size
    return total


def summary(vals, prof, elf, size_tool):
    step = int(round(max(vals["mifdc_nominal_max"], vals["mifdc_limited_max"])))
    nominal = int(round(vals["mifdc_nominal_mean"]))
    cpi = (prof["cpi_low"], prof["cpi_high"])
    out = {
        "step_instructions_worst": step,
        "step_instructions_nominal": nominal,
        "step_instructions_mtn_nominal": int(round(vals["mtn_nominal_mean"])),
        "cycles_per_instruction_est": list(cpi),
        "step_us_at_168mhz_est_nominal": [round(nominal * c / F_CPU_HZ * 1e6, 1) for c in cpi],
        "step_us_at_168mhz_est_worst": [round(step * c / F_CPU_HZ * 1e6, 1) for c in cpi],
        "image_text_bytes": image_text(size_tool, elf),
    }
    map_path = os.path.splitext(elf)[0] + ".map"
    if os.path.exists(map_path):
        out["core_text_bytes"] = core_text(map_path)
    if "app_step_max" in vals:
        out["app_step_instructions_max"] = int(vals["app_step_max"])
    return out


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bench")
    ap.add_argument("profile")
    ap.add_argument("out")
    ap.add_argument("--core-opt", required=True, help="optimisation level of the core, e.g. -O2")
    ap.add_argument("--elf", required=True, help="the firmware image built with it")
    ap.add_argument("--alt-opt", help="the other level the benchmark was also run with")
    ap.add_argument("--alt-bench", help="its BENCH lines")
    ap.add_argument("--alt-profile", help="its profile (cycle estimate)")
    ap.add_argument("--alt-elf", help="the firmware image with the core at that level")
    ap.add_argument("--size", default="arm-none-eabi-size")
    a = ap.parse_args(argv[1:])
    vals = read_bench(a.bench)
    with open(a.profile, encoding="utf-8") as f:
        prof = json.load(f)
    opt, elf = a.core_opt, a.elf
    main_sum = summary(vals, prof, elf, a.size)
    data = {}
    if os.path.exists(a.out):
        with open(a.out, encoding="utf-8") as f:
            data = json.load(f)
    step, nominal = main_sum["step_instructions_worst"], main_sum["step_instructions_nominal"]
    cpi_lo, cpi_hi = main_sum["cycles_per_instruction_est"]
    data["m4_step_instructions"] = step
    data["m4_step_instructions_nominal"] = nominal
    data["m4_step_instructions_detail"] = {k: int(v) if float(v).is_integer() else v
                                           for k, v in sorted(vals.items())}
    data["m4_core_opt"] = opt
    data["m4_image_text_bytes"] = main_sum["image_text_bytes"]
    if "core_text_bytes" in main_sum:
        data["m4_core_text_bytes"] = main_sum["core_text_bytes"]
    if "plan_fig5_instructions" in vals:
        # issue 12: the time-optimal plan of the Fig. 5 move, all of it (<= 4 M), and per call
        data["m4_plan_instructions_fig5"] = int(vals["plan_fig5_instructions"])
        data["m4_plan_fig5_detail"] = {k[len("plan_"):]: int(v) for k, v in sorted(vals.items())
                                       if k.startswith("plan_")}
    if "alloc_default_cold_max" in vals:
        # The exact allocation alone (pcw_dist_exact, box limits: facets + dual Newton): measured
        # over 2 x 256 limited cases, and a bound: PCW_DIST_EXACT_MAX_ITER = 24 Newton steps at the
        # most expensive step's share seen (cold / steps, which includes the facets; a step's
        # line search may take more trials than seen, so it is an estimate, not a proof).
        cold = max(vals["alloc_default_cold_max"], vals["alloc_box2_cold_max"])
        per = max(vals["alloc_default_per_change_max"], vals["alloc_box2_per_change_max"])
        data["m4_alloc_instructions_max"] = int(cold)
        data["m4_alloc_instructions_warm_max"] = int(max(vals["alloc_default_warm_max"], vals["alloc_box2_warm_max"]))
        data["m4_alloc_instructions_mean"] = int(max(vals["alloc_default_cold_mean"], vals["alloc_box2_cold_mean"]))
        data["m4_alloc_changes_max"] = int(max(vals["alloc_default_max_changes"], vals["alloc_box2_max_changes"]))
        data["m4_alloc_instructions_bound"] = int(24 * per)
    if "app_step_max" in vals:
        # The whole pcw_app_step() of the firmware (frames in, control, planner, frames out).
        data["m4_app_step_instructions_max"] = int(vals["app_step_max"])
        data["m4_app_step_instructions_mean"] = int(vals["app_step_mean"])
        data["m4_app_step_us_at_168mhz_est_max"] = [
            round(vals["app_step_max"] * c / F_CPU_HZ * 1e6, 1) for c in (cpi_lo, cpi_hi)]
    data["m4_cycles_per_instruction_est"] = [cpi_lo, cpi_hi]
    data["m4_step_us_at_168mhz_est"] = main_sum["step_us_at_168mhz_est_worst"]
    data["m4_step_us_at_168mhz_est_nominal"] = main_sum["step_us_at_168mhz_est_nominal"]
    data["m4_step_time_assumption"] = (
        "QEMU -icount shift=0 instruction count (not cycles); time = instructions x cycles per "
        "instruction / 168 MHz, the CPI range from the control step's executed instruction mix "
        "priced with the Cortex-M4 TRM timings: zero wait states .. flash 5 WS with every taken "
        "branch missing the ART accelerator; not measured on hardware (the board's DWT cycle "
        "counter, make bench-board, is the real figure)")
    compare = {opt: main_sum}
    if a.alt_opt:
        with open(a.alt_profile, encoding="utf-8") as f:
            aprof = json.load(f)
        compare[a.alt_opt] = summary(read_bench(a.alt_bench), aprof, a.alt_elf, a.size)
    data["m4_core_opt_compare"] = compare
    os.makedirs(os.path.dirname(a.out) or ".", exist_ok=True)
    with open(a.out, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2, sort_keys=True)
        f.write("\n")
    if "app_step_max" in vals:
        s = vals["app_step_max"]
        print(f"m4_app_step_instructions_max = {int(s)} (planner running), est. "
              f"{s * cpi_lo / F_CPU_HZ * 1e6:.0f}..{s * cpi_hi / F_CPU_HZ * 1e6:.0f} us")
    if "m4_alloc_instructions_max" in data:
        print(f"m4_alloc_instructions (pcw_dist_exact alone): max {data['m4_alloc_instructions_max']} cold, "
              f"{data['m4_alloc_instructions_warm_max']} warm, mean {data['m4_alloc_instructions_mean']}; "
              f"at most {data['m4_alloc_changes_max']} Newton steps seen; estimated bound "
              f"{data['m4_alloc_instructions_bound']} (24 steps x the costliest step's share)")
    if "m4_plan_instructions_fig5" in data:
        d = data["m4_plan_fig5_detail"]
        tot = data["m4_plan_instructions_fig5"]
        print(f"m4_plan_instructions_fig5 = {tot} ({'within' if tot <= TARGET_PLAN else 'ABOVE'} "
              f"{TARGET_PLAN}): {d['fig5_calls']} planner calls (one per cycle), at most "
              f"{d['fig5_call_max']} per call; {d['fig5_grid_points']} grid points, "
              f"{d['fig5_lp_iterations']} LP iterations; planned {d['fig5_duration_us'] / 1e6:.3f} s; "
              f"planner state {d['planner_bytes']} B, trajectory {d['traj_bytes']} B")
    ok_n = "within" if nominal <= TARGET_NOMINAL else "ABOVE"
    ok_w = "within" if step <= TARGET_WORST else "ABOVE"
    lo_n, hi_n = main_sum["step_us_at_168mhz_est_nominal"]
    lo_w, hi_w = main_sum["step_us_at_168mhz_est_worst"]
    print(f"m4_step_instructions = {nominal} nominal ({ok_n} {TARGET_NOMINAL}), {step} worst case "
          f"({ok_w} {TARGET_WORST}); est. {lo_n:.0f}..{hi_n:.0f} us nominal, {lo_w:.0f}..{hi_w:.0f} us "
          f"worst at 168 MHz ({cpi_lo:.2f}..{cpi_hi:.2f} cycles per instruction), "
          f"{100 * hi_w / 2000:.1f} % of the 2 ms cycle at most")
    print("core optimisation  step nominal  step worst  MTN nominal  CPI est.    image text  core text")
    for o, sm in sorted(compare.items()):
        mark = " (used)" if o == opt else ""
        c0, c1 = sm["cycles_per_instruction_est"]
        print(f"{o + mark:<18} {sm['step_instructions_nominal']:>12} {sm['step_instructions_worst']:>11} "
              f"{sm['step_instructions_mtn_nominal']:>12}  {c0:.2f}..{c1:.2f}  {sm['image_text_bytes']:>10} "
              f"{sm.get('core_text_bytes', 0):>10}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
