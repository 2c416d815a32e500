#!/usr/bin/env python3
"""Sums gcovr's JSON report per area and writes out/coverage.json.

Areas: core (firmware/core/src), app (firmware/app/src), protocol (protocol/c, hand-written),
generated (build/gen/pcw_can.c, cantools: reported, not held to the target). Exit status 1 when
an area of --hold (default core and app) is below --min-lines percent of lines (the issue's
target: 95).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

AREAS = {
    "core": "firmware/core/src/",
    "app": "firmware/app/src/",
    "protocol": "protocol/c/",
    "generated": "build/gen/",
}


def summarise(report: dict) -> dict:
    areas = {a: {"lines": 0, "lines_hit": 0, "branches": 0, "branches_hit": 0, "files": {}}
             for a in AREAS}
    for f in report["files"]:
        name = f["file"]
        area = next((a for a, pre in AREAS.items() if name.startswith(pre)), None)
        if area is None:
            continue
        lines = [ln for ln in f["lines"] if not ln.get("gcovr/noncode", False)]
        n = len(lines)
        hit = sum(1 for ln in lines if ln["count"] > 0)
        br = [b for ln in lines for b in ln.get("branches", [])]
        bn = len(br)
        bhit = sum(1 for b in br if b["count"] > 0)
        a = areas[area]
        a["lines"] += n
        a["lines_hit"] += hit
        a["branches"] += bn
        a["branches_hit"] += bhit
        a["files"][name] = {
            "lines_pct": round(100.0 * hit / n, 2) if n else 100.0,
            "branches_pct": round(100.0 * bhit / bn, 2) if bn else 100.0,
            "lines_missed": [ln["line_number"] for ln in lines if ln["count"] == 0],
        }
    return areas


def pct(hit: int, n: int) -> float:
    return round(100.0 * hit / n, 2) if n else 0.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("gcovr_json", type=Path, help="gcovr --json output")
    ap.add_argument("--out", type=Path, required=True, help="where to write coverage.json")
    ap.add_argument("--min-lines", type=float, default=95.0,
                    help="line coverage the held areas must reach, percent (default 95)")
    ap.add_argument("--hold", default="core,app",
                    help="comma-separated areas held to --min-lines (default core,app)")
    args = ap.parse_args(argv)
    areas = summarise(json.loads(args.gcovr_json.read_text()))
    held = tuple(a for a in args.hold.split(",") if a)
    out: dict = {"min_lines_pct": args.min_lines, "tests": "tests/c/core, tests/c/app, tests/c/protocol"}
    for a, s in areas.items():
        out[f"{a}_lines_pct"] = pct(s["lines_hit"], s["lines"])
        out[f"{a}_branches_pct"] = pct(s["branches_hit"], s["branches"])
        out[f"{a}_lines"] = s["lines"]
        out[f"{a}_branches"] = s["branches"]
    out["held"] = list(held)
    out["files"] = {name: v for s in areas.values() for name, v in sorted(s["files"].items())}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    for a in AREAS:
        print(f"coverage {a:9s}: lines {out[f'{a}_lines_pct']:6.2f} % of {out[f'{a}_lines']:5d}, "
              f"branches {out[f'{a}_branches_pct']:6.2f} % of {out[f'{a}_branches']:5d}"
              + ("" if a in held else "  (reported only)"))
    short = [a for a in held if out[f"{a}_lines_pct"] < args.min_lines]
    for a in short:
        worst = sorted(areas[a]["files"].items(), key=lambda kv: kv[1]["lines_pct"])[:3]
        print(f"coverage: {a} below {args.min_lines} % of lines; lowest: "
              + ", ".join(f"{n} {v['lines_pct']} %" for n, v in worst))
    print(f"coverage: written {args.out}" + ("" if not short else " (FAILED: below target)"))
    return 1 if short else 0


if __name__ == "__main__":
    sys.exit(main())
