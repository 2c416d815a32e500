#!/usr/bin/env python3
"""Purity checks of firmware/app (the CAN application must stay a pure, portable library).

--objects O...    every undefined symbol of the objects is on the allow list: the project's own
                  pcw_* functions, mem* and single-precision math. Anything else (heap, stdio,
                  time, sockets, threads, exit) fails.
--sources F...    every #include is an allowed C header or a project header; never pcw_port.h,
                  an OS or a vendor header.
--callgraph CI... no recursion and no indirect call (delegated to the core's checker,
                  tests/c/core/check_purity.py, which reads gcc -fcallgraph-info output).
--selftest        proves the first two checks fail on a deliberately impure file.
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
from check_purity import check_includes  # noqa: E402  (one include check for both layers)

ALLOWED_SYMBOL = re.compile(
    r"^(pcw_\w+|memcpy|memset|memmove|memcmp|"
    r"(sqrt|fabs|floor|ceil|sin|cos|tan|atan2|asin|acos|exp|log|fmod|hypot|tanh|round|lrint)f)$"
)
ALLOWED_LOCAL = frozenset({"pcw_e2e.h", "pcw_can.h", "pcw_app_internal.h"})


def check_objects(objects: list[str]) -> list[str]:
    errors = []
    for obj in objects:
        out = subprocess.run(["nm", "-u", obj], check=True, capture_output=True, text=True).stdout
        for line in out.splitlines():
            sym = line.split()[-1]
            if not ALLOWED_SYMBOL.match(sym):
                errors.append(f"{obj}: references {sym}, not allowed in firmware/app")
    return errors


def check_sources(files: list[str]) -> list[str]:
    return check_includes(files, "firmware/app", extra_system=frozenset({"stdatomic.h"}),
                          extra_local=ALLOWED_LOCAL, forbidden=frozenset({"pcw/pcw_port.h"}))


def selftest() -> list[str]:
    bad = '#include <stdio.h>\n#include <stdlib.h>\n#include "pcw_port.h"\n' \
          'int f(int n) { void *p = malloc(4); printf("%p", p); free(p); return n; }\n'
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "bad.c"
        src.write_text(bad.replace('#include "pcw_port.h"\n', ""))
        obj = Path(d) / "bad.o"
        subprocess.run(["gcc", "-c", str(src), "-o", str(obj)], check=True)
        sym_errors = check_objects([str(obj)])
        src.write_text(bad)
        inc_errors = check_sources([str(src)])
    problems = []
    if not any("malloc" in e for e in sym_errors) or not any("printf" in e for e in sym_errors):
        problems.append("selftest: the symbol check did not flag malloc/printf")
    if len(inc_errors) != 3:
        problems.append(f"selftest: the include check flagged {len(inc_errors)} of 3 bad includes")
    return problems


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", nargs="*", default=[])
    ap.add_argument("--sources", nargs="*", default=[])
    ap.add_argument("--callgraph", nargs="*", default=[])
    ap.add_argument("--no-selftest", action="store_true", help="skip the checker's own test")
    args = ap.parse_args()
    errors = [] if args.no_selftest else selftest()
    errors += check_objects(args.objects) + check_sources(args.sources)
    for e in errors:
        print(f"FAIL: {e}")
    if errors:
        return 1
    print(f"app purity: {len(args.objects)} objects reference only pcw_*/mem*/float math; "
          f"{len(args.sources)} sources include only allowed headers (checker self-test passed)")
    if args.callgraph:
        core_checker = Path(__file__).resolve().parents[1] / "core" / "check_purity.py"
        rc = subprocess.run([sys.executable, str(core_checker), "--callgraph", *args.callgraph]).returncode
        if rc != 0:
            return rc
    return 0


if __name__ == "__main__":
    sys.exit(main())
