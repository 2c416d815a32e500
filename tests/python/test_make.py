"""The Makefile's promises to a new user: `make demo` builds what `pcwtool alloc`/`model` load,
and `make help` lists every test step (dry runs: nothing is built here)."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def make(*args: str) -> str:
    out = subprocess.run(["make", "--no-print-directory", "-C", str(REPO), *args],
                         capture_output=True, text=True, timeout=120, check=True)
    return out.stdout


def test_demo_builds_the_core_library_for_alloc_and_model():
    plan = make("-n", "-B", "demo")
    assert re.search(r"-o build/host/libpcw_core\.so\b", plan), "make demo does not link libpcw_core.so"
    assert re.search(r"-o build/host/libpcw_sil\.so\b", plan)
    assert re.search(r"-o build/host/libpcw_plant\.so\b", plan), "the SIL's default plant is in C"
    assert re.search(r"echo .*(build|run)", plan), "make demo does not say what it is doing"


def test_help_lists_every_test_step():
    text = make("help")
    steps = set()
    for mk in sorted((REPO / "mk").glob("*.mk")):
        for line in mk.read_text().splitlines():
            m = re.match(r"^TEST_STEPS\s*\+?=\s*(.*)$", line)
            if m:
                steps.update(m.group(1).split())
            m = re.match(r"^(test-[\w-]+)\s*:(?!=)", line)
            if m:
                steps.add(m.group(1))
    assert steps, "no test steps found in mk/*.mk"
    missing = sorted(s for s in steps if not re.search(rf"(^|\s){re.escape(s)}(\s|$)", text, re.M))
    assert not missing, f"make help does not list: {missing}"
    # each step of TEST_STEPS has its own line in the list, with a description after the name
    listed = {m.group(1): m.group(2).strip()
              for m in re.finditer(r"^  ([\w-]+) +(.*)$", text, re.M)}
    blank = sorted(s for s in steps if s in listed and not listed[s])
    assert not blank, f"make help lists these steps without a description (STEP_HELP_<step>): {blank}"


def test_serve_builds_the_libraries_and_runs_pcwsim_serve():
    plan = make("-n", "-B", "serve", "SERVE_ARGS=--port 0")
    run = plan.find("pcwsim serve --port 0")
    for lib in ("libpcw_sil.so", "libpcw_plant.so"):
        link = plan.find(f"-o build/host/{lib}")
        assert link != -1 and run != -1 and link < run, (lib, plan[-2000:])
