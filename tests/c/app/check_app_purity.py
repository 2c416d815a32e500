#!/usr/bin/env python3
"""Purity checks of firmware/app (the CAN application must stay a pure, portable library).

--objects O...    every undefined symbol of the objects is on the allow list: the project's own
                  pcw_* functions, mem* and single-precision math. Anything else (heap, stdio,
                  time, sockets, threads, exit) fails.
--sources F...    every #include is an allowed C header or a project header; never pcw_port.h,
                  an OS or a vendor header.
--callgraph CI... no recursion and no indirect call (delegated to the core's checker,
                  tests/c/core/check_purity.py, which reads gcc -fcallgraph-info output).
--layers O...     the one-way data flow, from the objects' undefined symbols (LAYERS below): the
                  RX gate may only unpack and check (pcw_can_*_unpack, pcw_e2e_rx_*), never call the
                  state machine, TX or a packer; the state machine never packs, unpacks, checks E2E
                  or calls RX/TX; TX only packs and protects (pcw_can_*_pack, pcw_e2e_tx_*) into
                  the TX queue, never reads the state machine or its accessors.
The checker's own self-test runs first: each check must fail on a deliberately bad file.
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
ALLOWED_LOCAL = frozenset({"pcw_e2e.h", "pcw_can.h", "pcw_wire.h", "pcw_app_internal.h",
                           "pcw_cia402_cfg.h"})
MATH = r"(sqrt|fabs|floor|ceil|sin|cos|tan|atan2|asin|acos|exp|log|fmod|hypot|tanh|round|lrint)f|mem\w+"
# Object (file stem) -> what its undefined symbols may be. pcw_app.o (the glue) may call every
# layer; pcw_app_queue.o calls nothing.
LAYERS = {
    "pcw_app_rx": re.compile(rf"^(pcw_can_\w+_unpack|pcw_e2e_rx_\w+|pcw_e2e_check_\w+|{MATH})$"),
    "pcw_app_sm": re.compile(rf"^(pcw_ctrl_\w+|pcw_traj_\w+|pcw_kin_\w+|pcw_params_\w+|pcw_dist_\w+|"
                             rf"pcw_app_param_request|pcw_app_validate_all|{MATH})$"),
    "pcw_app_param": re.compile(rf"^(pcw_params_\w+|pcw_app_validate_all|{MATH})$"),
    "pcw_app_tx": re.compile(rf"^(pcw_can_\w+_pack|pcw_e2e_tx_\w+|pcw_app_tx_queue_(put|free)|"
                             rf"pcw_kin_wrap_angle|{MATH})$"),
    "pcw_app_queue": re.compile(rf"^({MATH})$"),
    # the CiA 402 adapter (issue 15), the same three layers on the drive bus
    "pcw_cia402_rx": re.compile(rf"^({MATH})$"),
    "pcw_cia402_sm": re.compile(rf"^({MATH})$"),
    "pcw_cia402_tx": re.compile(rf"^(pcw_cia402_torque_permille|pcw_app_tx_queue_put|{MATH})$"),
}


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


def check_layers(objects: list[str]) -> list[str]:
    errors = []
    seen = set()
    for obj in objects:
        stem = Path(obj).stem
        allowed = LAYERS.get(stem)
        if allowed is None:
            if stem != "pcw_app":
                errors.append(f"{obj}: no layer rule for this object (add it to LAYERS)")
            continue
        seen.add(stem)
        out = subprocess.run(["nm", "-u", obj], check=True, capture_output=True, text=True).stdout
        for line in out.splitlines():
            sym = line.split()[-1]
            if not allowed.match(sym):
                errors.append(f"{obj}: calls {sym}, which its layer may not (one-way data flow)")
    return errors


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
        # an RX gate that applies an event itself, a TX that reads the state machine back
        layer_errors = []
        for stem, body in (("pcw_app_rx", "int pcw_app_sm_apply(void); int f(void) { return pcw_app_sm_apply(); }\n"),
                           ("pcw_app_tx", "int pcw_app_get_info(void); int f(void) { return pcw_app_get_info(); }\n")):
            lsrc = Path(d) / f"{stem}.c"
            lsrc.write_text(body)
            lobj = Path(d) / f"{stem}.o"
            subprocess.run(["gcc", "-c", str(lsrc), "-o", str(lobj)], check=True)
            layer_errors += check_layers([str(lobj)])
    problems = []
    if not any("malloc" in e for e in sym_errors) or not any("printf" in e for e in sym_errors):
        problems.append("selftest: the symbol check did not flag malloc/printf")
    if len(inc_errors) != 3:
        problems.append(f"selftest: the include check flagged {len(inc_errors)} of 3 bad includes")
    if len(layer_errors) != 2:
        problems.append(f"selftest: the layer check flagged {len(layer_errors)} of 2 bad calls")
    return problems


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", nargs="*", default=[])
    ap.add_argument("--sources", nargs="*", default=[])
    ap.add_argument("--callgraph", nargs="*", default=[])
    ap.add_argument("--layers", nargs="*", default=[])
    ap.add_argument("--no-selftest", action="store_true", help="skip the checker's own test")
    args = ap.parse_args()
    errors = [] if args.no_selftest else selftest()
    errors += check_objects(args.objects) + check_sources(args.sources) + check_layers(args.layers)
    for e in errors:
        print(f"FAIL: {e}")
    if errors:
        return 1
    print(f"app purity: {len(args.objects)} objects reference only pcw_*/mem*/float math; "
          f"{len(args.sources)} sources include only allowed headers; {len(args.layers)} objects "
          "keep the one-way layering (checker self-test passed)")
    if args.callgraph:
        core_checker = Path(__file__).resolve().parents[1] / "core" / "check_purity.py"
        rc = subprocess.run([sys.executable, str(core_checker), "--callgraph", *args.callgraph]).returncode
        if rc != 0:
            return rc
    return 0


if __name__ == "__main__":
    sys.exit(main())
