"""pcwtool loads the firmware through its own bindings (pcwffi), never the simulator (pcwsim).

Each command runs in a process where importing pcwsim raises ImportError; a command that reached
for pcwsim would fail, or (where pcwtool falls back quietly, e.g. parameter names) leave pcwsim
in sys.modules, or lose the names: all three are checked. `-i pcwsim` is the one place pcwtool
may load the simulator (python-can's entry point, by the user's choice); it is not run here.
"""
from __future__ import annotations

import json
import subprocess
import sys

from test_serve import robot  # noqa: F401 - the fixture: pcwsim serve in its own process

# Runs pcwtool's main() over each argv of argv[1] (JSON) with pcwsim unimportable; prints one
# JSON line at the end: exit status per command, the parameter names the host knows, and every
# pcwsim module that got into sys.modules anyway.
RUNNER = r'''
import importlib.abc, json, sys

class NoSimulator(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "pcwsim" or name.startswith("pcwsim."):
            raise ImportError(f"pcwtool imported the simulator: {name}")
        return None

sys.meta_path.insert(0, NoSimulator())
from pcwtool.cli import main
from pcwtool.subcommands import param

codes = []
for argv in json.loads(sys.argv[1]):
    try:
        codes.append(main(argv))
    except SystemExit as exc:     # --help, --version
        codes.append(exc.code)
names = [d.name for d in param.host_descriptors() or []]
print("\n" + json.dumps({"codes": codes, "names": names,
                         "pcwsim": sorted(m for m in sys.modules if m.split(".")[0] == "pcwsim")}))
'''


def run_without_pcwsim(commands: list[list[str]]) -> tuple[dict, subprocess.CompletedProcess]:
    out = subprocess.run([sys.executable, "-c", RUNNER, json.dumps(commands)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1]), out


def test_the_runner_does_block_pcwsim():
    # the blocker itself: a command that imports pcwsim fails under it (here `-i pcwsim`)
    res, out = run_without_pcwsim([["status", "-i", "pcwsim", "--timeout", "0.2"]])
    assert res["codes"] == [1] and "pcwsim" in out.stderr, out.stderr
    assert res["pcwsim"] == []


def test_offline_commands_do_not_import_the_simulator(tmp_path):
    png = tmp_path / "x.png"
    commands = [["--version"],
                ["alloc", "--phi", "0,0,0,0", "--force", "-100,0,0", "--json"],
                ["alloc", "--phi", "0.1,0,0,0", "--force", "-100,0,0", "--limits"],
                ["model", "--phi", "0,0,0,0", "--twist", "0.1,0,0", "--json"],
                ["busload", "--json"], ["dbc", "--json"], ["completion", "bash"],
                ["status", "-i", "virtual", "-c", "nobody", "--timeout", "0.2",
                 "--info-timeout", "0.2"],
                ["plot", str(tmp_path / "missing.blf"), "-o", str(png)]]
    commands += [[sub, "--help"] for sub in ("status", "enable", "move", "param", "monitor", "log",
                                             "plot", "busload", "dbc", "alloc", "model", "drives")]
    res, out = run_without_pcwsim(commands)
    assert res["codes"][:7] == [0] * 7, out.stderr[-3000:]
    assert res["codes"][7:9] == [1, 1], out.stderr[-3000:]      # no controller; no such log
    assert res["codes"][9:] == [0] * (len(commands) - 9)
    assert "pcwsim" not in out.stderr, out.stderr[-3000:]
    assert res["pcwsim"] == []
    # the whole table of the firmware's parameter service, named (core, then app_*)
    assert res["names"][:3] == ["r", "b", "h"] and "app_host_timeout" in res["names"], res["names"]


def test_bus_commands_against_a_served_robot_do_not_import_the_simulator(robot, tmp_path):
    # the simulator runs, in its own process; this pcwtool only speaks CAN to it
    dump = tmp_path / "params.json"
    commands = [["param", "set", "app_stop_settle", "300", *robot.args()],
                ["param", "get", "app_stop_settle", "--json", *robot.args()],
                ["param", "dump", str(dump), *robot.args()],
                ["param", "load", str(dump), *robot.args()],
                ["status", "--json", *robot.args()]]
    res, out = run_without_pcwsim(commands)
    assert res["codes"] == [0] * len(commands), out.stderr[-3000:]
    assert res["pcwsim"] == []
    got = [json.loads(line) for line in out.stdout.splitlines() if line.startswith('{"index"')]
    assert [g["value"] for g in got] == [300], out.stdout
    assert any(p["name"] == "app_stop_settle" for p in json.loads(dump.read_text())["parameters"])
