#!/usr/bin/env python3
"""make lint: cppcheck with the MISRA C:2012 addon, findings judged against one deviation file.

Runs cppcheck (its own warning/style/portability checks plus the misra addon) over the given
sources, matches every finding against tests/lint/misra_deviations.toml (rule, file globs,
optional regular expression on the flagged line) and writes out/lint.json:
  findings            findings no deviation justifies (each listed; make lint fails on any)
  suppressed          findings a deviation justifies, total and per rule and kind
  misra_rules_checked the MISRA C:2012 rules the installed addon implements
  unused_deviations   entries that matched nothing (stale: remove them)
"""
from __future__ import annotations

import argparse
import collections
import fnmatch
import json
import re
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

ADDON_PATHS = ("/usr/lib/x86_64-linux-gnu/cppcheck/addons/misra.py",
               "/usr/share/cppcheck/addons/misra.py", "/usr/lib/cppcheck/addons/misra.py")


def addon_rules() -> list[str]:
    """The rules the misra addon checks: its misra_X_Y methods."""
    for p in ADDON_PATHS:
        if Path(p).exists():
            ids = set(re.findall(r"def misra_(\d+)_(\d+)\(", Path(p).read_text()))
            return sorted((f"{a}.{b}" for a, b in ids), key=lambda r: tuple(map(int, r.split("."))))
    return []


def glob_match(path: str, pattern: str) -> bool:
    # "**" spans directories, "*" does not.
    rx = re.escape(pattern).replace(r"\*\*", "\0").replace(r"\*", "[^/]*").replace("\0", ".*")
    return re.fullmatch(rx, path) is not None


def run_cppcheck(args, sources: list[str]) -> Path:
    xml_out = args.build / "cppcheck.xml"
    cache = args.build / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    cmd = ["cppcheck", "--addon=misra", "--std=c11", "--enable=warning,style,performance,portability",
           "--inline-suppr", "-q", "--xml", f"--cppcheck-build-dir={cache}", f"-j{args.jobs}",
           *[f"-I{i}" for i in args.include], *[f"-D{d}" for d in args.define], *sources]
    with open(xml_out, "w") as err:
        rc = subprocess.run(cmd, stderr=err, stdout=subprocess.DEVNULL).returncode
    if rc != 0:
        sys.exit(f"lint: cppcheck exited {rc} ({' '.join(cmd)})")
    return xml_out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sources", nargs="+", help="files or directories to check")
    ap.add_argument("--deviations", type=Path, default=Path("tests/lint/misra_deviations.toml"))
    ap.add_argument("-I", dest="include", action="append", default=[], help="include directory")
    ap.add_argument("-D", dest="define", action="append", default=[], help="preprocessor define")
    ap.add_argument("--build", type=Path, default=Path("build/lint"), help="cppcheck work dir")
    ap.add_argument("--out", type=Path, default=Path("out/lint.json"))
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--xml", type=Path, help="judge this cppcheck XML instead of running cppcheck")
    args = ap.parse_args(argv)

    devs = tomllib.loads(args.deviations.read_text())["deviation"]
    for i, d in enumerate(devs):
        for key in ("rule", "files", "kind", "why"):
            if key not in d:
                sys.exit(f"lint: deviation {i + 1} ({d.get('rule')}) has no '{key}'")
        if d["kind"] not in ("deviation", "false-positive", "generated", "host-only"):
            sys.exit(f"lint: deviation {i + 1} ({d['rule']}): unknown kind {d['kind']!r}")
        d["_rx"] = re.compile(d["match"]) if "match" in d else None
        d["_used"] = 0
    args.build.mkdir(parents=True, exist_ok=True)
    xml_path = args.xml or run_cppcheck(args, args.sources)
    root = ET.parse(xml_path).getroot()
    lines_cache: dict[str, list[str]] = {}

    def line_of(f: str, n: int) -> str:
        if f not in lines_cache:
            try:
                lines_cache[f] = Path(f).read_text(errors="replace").splitlines()
            except OSError:
                lines_cache[f] = []
        ls = lines_cache[f]
        return ls[n - 1] if 0 < n <= len(ls) else ""

    findings, suppressed = [], collections.Counter()
    by_kind = collections.Counter()
    seen = set()
    for e in root.iter("error"):
        rid = e.get("id")
        if rid in ("missingInclude", "missingIncludeSystem", "checkersReport", "unmatchedSuppression"):
            continue
        loc = e.find("location")
        f = loc.get("file") if loc is not None else ""
        n = int(loc.get("line")) if loc is not None else 0
        key = (rid, f, n)
        if key in seen:  # the same finding through several configurations/includes
            continue
        seen.add(key)
        src = line_of(f, n)
        dev = next((d for d in devs if d["rule"] == rid
                    and any(glob_match(f, g) for g in d["files"])
                    and (d["_rx"] is None or d["_rx"].search(src))), None)
        if dev is None:
            findings.append({"rule": rid, "file": f, "line": n, "severity": e.get("severity"),
                             "message": e.get("msg"), "source": src.strip()})
        else:
            dev["_used"] += 1
            suppressed[rid] += 1
            by_kind[dev["kind"]] += 1
    rules = addon_rules()
    out = {
        "tool": subprocess.run(["cppcheck", "--version"], capture_output=True, text=True).stdout.strip(),
        "sources": args.sources,
        "findings": len(findings),
        "findings_list": findings,
        "suppressed": sum(suppressed.values()),
        "suppressed_by_rule": dict(sorted(suppressed.items())),
        "suppressed_by_kind": dict(sorted(by_kind.items())),
        "deviations": len(devs),
        "misra_rules_checked": len(rules),
        "misra_rules": rules,
        "unused_deviations": [f"{d['rule']} {d['files']}" for d in devs if d["_used"] == 0],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    for fi in findings:
        print(f"{fi['file']}:{fi['line']}: {fi['rule']}: {fi['message']}\n    {fi['source']}")
    for u in out["unused_deviations"]:
        print(f"lint: unused deviation (remove it): {u}")
    print(f"lint: {len(findings)} unjustified findings, {out['suppressed']} suppressed by "
          f"{len(devs)} deviations ({', '.join(f'{k} {v}' for k, v in out['suppressed_by_kind'].items())}), "
          f"{len(rules)} MISRA C:2012 rules checked; {args.out}")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
