"""The command-line contract of pcwtool (README "Exit status"; issue 14 §2).

Over python-can's virtual bus against the fake CTRL (test_pcwtool_fakectrl.py) where the
controller's side does not matter, against the SIL firmware (`-i pcwsim`) where it does.
Signals (SIGINT/SIGTERM) and TTY behaviour need a process of their own: test_pcwtool_signals.py.
"""
from __future__ import annotations

import json
import re

import can
import pytest

import pcwproto
from pcwtool.cli import build_parser, main
from pcwtool.subcommands import param as param_cmd
from test_pcwtool_fakectrl import FakeCtrl, new_channel

# realtime_factor 1: pcwtool's heartbeat keeps the wall clock (50 ms) while the simulated robot
# keeps its own; at 2 (75 ms of wall clock to spare against the 250 ms host timeout) a fresh
# clone's make test on a loaded 2-core machine tripped HOST_TIMEOUT, at 3 (83 ms) more often.
SIM = ["--interface", "pcwsim", "-O", "realtime_factor=1"]


@pytest.fixture
def channel() -> str:
    return new_channel()


@pytest.fixture
def names(monkeypatch):
    """The fake controller's three parameters, named."""
    monkeypatch.setattr(param_cmd, "host_descriptors", lambda: [
        param_cmd.Descriptor("r", "m"), param_cmd.Descriptor("b", "m"),
        param_cmd.Descriptor("kp_x", "1/s^2")])


def run(channel: str, *argv: str) -> int:
    return main(list(argv) + ["--interface", "virtual", "--channel", channel])


def usage_exit(argv: list[str]) -> int:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    return exc.value.code


def one_line_error(err: str) -> bool:
    """An error is one line (plus at most one hint line), never a traceback."""
    lines = err.strip().splitlines()
    return "Traceback" not in err and 1 <= len(lines) <= 2


# -- --version, parsing ------------------------------------------------------------------------

def test_version(capsys):
    assert usage_exit(["--version"]) == 0
    out = capsys.readouterr().out
    assert re.match(r"pcwtool \d+\.\d+\.\d+", out)
    assert f"protocol version {pcwproto.PROTOCOL_VERSION}" in out


def test_negative_numbers_in_comma_lists_space_form(capsys):
    assert main(["alloc", "--phi", "-0.5,0,0,0.25", "--force", "-100,0,0", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["J_I"] and len(doc["gamma"]) == 8
    assert main(["alloc", "--phi", "0,0,0,0", "--force", "-1e2,-2.5e1,-5", "--json"]) == 0
    assert main(["model", "--phi", "-0.1,-0.2,0,0", "--twist", "-0.5,0,-0.1", "--json"]) == 0


def test_negative_numbers_everywhere_else():
    args = build_parser().parse_args(["move", "-1e-1", "-2", "-.5", "--duration", "3"])
    assert (args.x, args.y, args.theta) == (-0.1, -2.0, -0.5)
    # a real option after the numbers still parses as an option
    args = build_parser().parse_args(["alloc", "--phi", "-1,0,0,0", "--force", "1,2,3", "--limits"])
    assert args.phi == [-1.0, 0.0, 0.0, 0.0] and args.limits


# -- exit status: 0 done, 1 refused/failed, 2 usage ------------------------------------------

def test_usage_errors_exit_2(capsys):
    assert usage_exit(["bogus"]) == 2
    assert usage_exit(["move", "1"]) == 2
    assert usage_exit(["alloc", "--phi", "1,2", "--force", "0,0,0"]) == 2


def test_rejected_faulted_timed_out_exit_1(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        assert run(channel, "clear") == 1                       # rejected: nothing to clear
        assert run(channel, "move", "8", "0", "0", "--move-timeout", "5") == 1   # planner: unsafe
        ctrl.state, ctrl.fault = "ESTOP", "ESTOP"
        assert run(channel, "status") == 1                      # the robot is in ESTOP
        assert run(channel, "enable") == 1                      # rejected in ESTOP
    with FakeCtrl(channel, fault_during_move=True):
        assert run(channel, "move", "1", "0", "0") == 1         # faulted during the move
    assert run(new_channel(), "enable", "--info-timeout", "0.2") == 1   # nobody answers
    err = capsys.readouterr().err
    assert "Traceback" not in err


def test_drives_that_nobody_hears_exit_1(capsys):
    assert main(["drives", "-i", "virtual", "-c", new_channel(), "--duration", "0.2"]) == 1
    out, err = capsys.readouterr()
    assert "SILENT" in out and one_line_error(err) and "no drive heard" in err


def test_no_such_interface_exits_1_with_a_hint(capsys):
    # No CAN in this kernel (errno 97) or no such device (errno 19): either way a hint.
    assert main(["status", "-i", "socketcan", "-c", "pcwnosuch0"]) == 1
    err = capsys.readouterr().err
    assert one_line_error(err), err
    assert err.startswith("pcwtool status: ") and "pcwnosuch0" in err
    assert "hint:" in err and ("vcan" in err or "pcwsim" in err)


def test_unknown_channel_of_pcwsim_is_refused(capsys):
    assert main(["status", "-i", "pcwsim", "-c", "bogus"]) == 1
    err = capsys.readouterr().err
    assert "bogus" in err and "pcwsim" in err and one_line_error(err), err


def test_unknown_bus_option_is_a_usage_error(capsys):
    assert usage_exit(["status", "-i", "pcwsim", "-O", "bogus=1"]) == 2
    err = capsys.readouterr().err
    assert "bogus" in err and "realtime_factor" in err       # says what it does take
    assert usage_exit(["status", "-i", "virtual", "-c", "x", "-O", "bogus=1"]) == 2


def test_unknown_interface_name_is_a_usage_error(capsys):
    # python-can would say only 'Unknown interface type' once the bus opens (channel None)
    assert usage_exit(["status", "-i", "bogus"]) == 2
    err = capsys.readouterr().err
    assert "-i bogus" in err and "socketcand" in err and "virtual" in err, err


def test_unknown_monitor_filter_is_a_usage_error(capsys):
    assert usage_exit(["monitor", "--filter", "Bogus", "--duration", "0.1", "-i", "virtual"]) == 2
    err = capsys.readouterr().err
    assert "Bogus" in err and "CtrlStatus" in err


def test_debug_anywhere_on_the_line_shows_the_traceback(capsys):
    argv = ["status", "-i", "virtual", "-c", new_channel(), "--timeout", "0.1"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert one_line_error(err) and "no CtrlStatus" in err
    from pcwtool.errors import ToolError
    for at in (0, 1, len(argv)):
        with pytest.raises(ToolError):
            main(argv[:at] + ["--debug"] + argv[at:])


# -- --json -----------------------------------------------------------------------------------

def test_status_json(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        ctrl.pose = [1.25, -0.5, 0.1]
        assert run(channel, "status", "--json") == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["CtrlStatus"]["State"] == "IDLE"
    assert doc["CtrlPose"]["X"] == pytest.approx(1.25, abs=1e-3)
    assert doc["CtrlInfo"]["ProtocolVersion"] == pcwproto.PROTOCOL_VERSION
    assert doc["CtrlDiag"]["CAN"]["CanState"] == "ERROR_ACTIVE"
    assert "Counter" not in doc["CtrlStatus"] and "CRC" not in doc["CtrlStatus"]


def test_param_json(channel, capsys, names):
    with FakeCtrl(channel):
        assert run(channel, "param", "list", "--json") == 0
        listed = json.loads(capsys.readouterr().out)
        assert run(channel, "param", "set", "kp_x", "250", "--json") == 0
        set_doc = json.loads(capsys.readouterr().out)
        assert run(channel, "param", "get", "b", "--json") == 0
        got = json.loads(capsys.readouterr().out)
    assert [p["name"] for p in listed] == ["r", "b", "kp_x"]
    assert listed[2] == {"index": 2, "name": "kp_x", "value": 100.0, "min": 0.0, "max": 1000.0,
                         "default": 100.0, "unit": "1/s^2"}
    assert set_doc == {"index": 2, "name": "kp_x", "value": 250.0, "unit": "1/s^2"}
    assert got["name"] == "b" and got["value"] == pytest.approx(0.02)


def test_busload_json(capsys):
    assert main(["busload", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["total"] == pytest.approx(pcwproto.bus_load().total)
    assert {m["name"] for m in doc["messages"]} >= {"CtrlStatus", "DriveCmd12", "HostHeartbeat"}
    assert doc["max_control_rate_hz"]["classic"] == pytest.approx(pcwproto.max_control_rate())
    assert doc["within_budget"] is True


def test_dbc_json(capsys):
    assert main(["dbc", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["protocol_version"] == pcwproto.PROTOCOL_VERSION
    by_name = {m["name"]: m for m in doc["messages"]}
    assert set(by_name) == {m.name for m in pcwproto.load_database().messages}
    goal = {s["name"]: s for s in by_name["HostMoveGoal"]["signals"]}
    assert goal["X"]["unit"] == "m" and goal["X"]["minimum"] == pytest.approx(-16.384)
    assert by_name["HostMoveGoal"]["id"] == 0x090
    assert by_name["CtrlStatus"]["cycle_time_ms"] == 50


# -- parameters: ranges in refusals, dump and load ---------------------------------------------

def test_refusal_says_the_range(channel, capsys, names):
    with FakeCtrl(channel):
        assert run(channel, "param", "set", "kp_x", "5000") == 1
    err = capsys.readouterr().err
    assert "BAD_VALUE" in err and re.search(r"\b0\b.*\b1000\b", err), err
    assert one_line_error(err)


def test_refusal_says_the_range_on_the_firmware(capsys):
    assert main(["param", "set", "app_host_timeout", "5", *SIM]) == 1
    err = capsys.readouterr().err
    assert "BAD_VALUE" in err and re.search(r"\b100\b.*\b1000\b.*ms", err), err
    assert "[RANGE]" in err    # the controller's reason (CtrlDiag ParamRefusal)


def test_unsafe_set_refused_with_the_controllers_reason(capsys):
    """Issue 9: kv_x = 1000 is in range, but kv dt = 2 at the 2 ms period is unstable."""
    assert main(["param", "set", "kv_x", "1000", *SIM]) == 1
    err = capsys.readouterr().err
    assert "INVALID_SET" in err and "GAINS_UNSTABLE" in err, err


def test_param_dump_and_load(channel, capsys, names, tmp_path):
    path = tmp_path / "params.json"
    with FakeCtrl(channel) as ctrl:
        assert run(channel, "param", "dump", str(path)) == 0
        doc = json.loads(path.read_text())
        assert [p["name"] for p in doc["parameters"]] == ["r", "b", "kp_x"]
        assert doc["protocol_version"] == pcwproto.PROTOCOL_VERSION
        for p in doc["parameters"]:
            p["value"] = {"r": 0.06, "b": 0.025, "kp_x": 300.0}[p["name"]]
        path.write_text(json.dumps(doc))
        assert run(channel, "param", "load", str(path)) == 0
        assert [round(p.value, 6) for p in ctrl.params] == [0.06, 0.025, 300.0]
    assert "3 parameters" in capsys.readouterr().out


def test_param_load_is_all_or_nothing(channel, capsys, names, tmp_path):
    path = tmp_path / "params.json"
    with FakeCtrl(channel) as ctrl:
        before = [p.value for p in ctrl.params]
        # one value outside its range: refused before anything is written
        path.write_text(json.dumps({"parameters": [{"name": "r", "value": 0.06},
                                                   {"name": "kp_x", "value": 5000}]}))
        assert run(channel, "param", "load", str(path)) == 1
        assert [p.value for p in ctrl.params] == pytest.approx(before, rel=1e-6)
        err = capsys.readouterr().err
        assert "kp_x" in err and "1000" in err and "nothing was changed" in err
        # an unknown name: refused before anything is written
        path.write_text(json.dumps({"parameters": [{"name": "r", "value": 0.06},
                                                   {"name": "nosuch", "value": 1}]}))
        assert run(channel, "param", "load", str(path)) == 1
        assert [p.value for p in ctrl.params] == pytest.approx(before, rel=1e-6)
        assert "nosuch" in capsys.readouterr().err
        # refused by the controller part-way (a cross rule, b < r): what was set is restored
        ctrl.cross_rule = lambda values: values[1] < values[0]
        path.write_text(json.dumps({"parameters": [{"name": "r", "value": 0.03},
                                                   {"name": "b", "value": 0.04}]}))
        assert run(channel, "param", "load", str(path)) == 1
        assert [p.value for p in ctrl.params] == pytest.approx(before, rel=1e-6)
        assert "INVALID_SET" in capsys.readouterr().err
        # the same rule, but a valid whole set whose order matters: b first would break it
        path.write_text(json.dumps({"parameters": [{"name": "b", "value": 0.09},
                                                   {"name": "r", "value": 0.15}]}))
        assert run(channel, "param", "load", str(path)) == 0
        assert [round(p.value, 6) for p in ctrl.params[:2]] == [0.15, 0.09]
        # not in IDLE: nothing is written
        ctrl.state = "ENABLED"
        path.write_text(json.dumps({"parameters": [{"name": "kp_x", "value": 200}]}))
        assert run(channel, "param", "load", str(path)) == 1
        assert ctrl.params[2].value == before[2]
    err = capsys.readouterr().err
    assert "IDLE" in err and "nothing was changed" in err


def test_param_load_rejects_a_malformed_file(channel, capsys, names, tmp_path):
    path = tmp_path / "params.json"
    path.write_text("{not json")
    with FakeCtrl(channel):
        assert run(channel, "param", "load", str(path)) == 1
    assert "params.json" in capsys.readouterr().err


# -- output: no escapes or bars into pipes, units ----------------------------------------------

def test_no_progress_bar_or_escapes_when_not_a_tty(channel, capsys):
    with FakeCtrl(channel):
        assert run(channel, "move", "1", "0.5", "0") == 0
        assert run(channel, "monitor", "--duration", "0.3", "--refresh", "0.1") == 0
    captured = capsys.readouterr()
    for text in (captured.out, captured.err):
        assert "\r" not in text and "\x1b" not in text and "%|" not in text
    assert "CtrlStatus" in captured.out and "done: X +1.0000 m" in captured.out


def test_monitor_shows_units_from_the_dbc(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        ctrl.pose = [1.25, -0.5, 0.1]
        assert run(channel, "monitor", "--scroll", "--duration", "0.3") == 0
    out = capsys.readouterr().out
    assert re.search(r"CtrlPose\s+X=1\.25 m Y=-0\.5 m Theta=0\.1 rad", out), out[:500]
    assert re.search(r"CtrlTorque12\s+TorqueRoll1=0 N\.m TorqueSteer1=0 N\.m", out)
    assert re.search(r"CtrlStatus .* MoveProgress=0 % RxRejects=0 ", out)
    assert re.search(r"CtrlStatus\s+State=IDLE ", out)     # enums stay names, no unit


def test_log_reports_bus_time_against_wall_time(capsys, tmp_path):
    # Asked for 1000x, the machine gives a few x: the frames span far less time than the wall.
    path = tmp_path / "lag.asc"
    assert main(["log", str(path), "--duration", "1", "-i", "pcwsim",
                 "-O", "realtime_factor=1000"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"timestamps span [\d.]+ s", out), out
    assert "behind" in out or "slower" in out


# -- moves: the goal to its end ----------------------------------------------------------------

def test_move_reports_stretched_after_planning(channel, capsys):
    with FakeCtrl(channel, plan_time=0.3):
        assert run(channel, "move", "0.1", "0", "0", "--duration", "0.1") == 0
    assert "stretched" in capsys.readouterr().out


def test_move_rejected_after_planning_fails_at_once(channel, capsys):
    import time
    with FakeCtrl(channel, plan_time=0.3) as ctrl:
        t0 = time.monotonic()
        assert run(channel, "move", "8", "0", "0", "--move-timeout", "20") == 1
        assert time.monotonic() - t0 < 5.0
        assert ctrl.real_commands == ["ENABLE", "DISABLE"]   # enabled here, disabled again
    assert "REJECTED_UNSAFE" in capsys.readouterr().err


def test_move_stretched_on_the_firmware(capsys):
    assert main(["move", "0.5", "0", "0", "--duration", "0.3", *SIM]) == 0
    out = capsys.readouterr().out
    assert "stretched" in out and re.search(r"done: X \+0\.(5|49)", out), out


def test_move_log_records_the_move(channel, capsys, tmp_path):
    path = tmp_path / "move.blf"
    with FakeCtrl(channel):
        assert run(channel, "move", "1", "0", "0", "--log", str(path)) == 0
    names = [pcwproto.decode(m).name for m in can.LogReader(str(path)) if not m.is_error_frame]
    for name in ("HostHeartbeat", "HostCommand", "HostMoveGoal", "CtrlStatus", "CtrlPose"):
        assert name in names, name
    assert f"{path}" in capsys.readouterr().out


# -- shell completion --------------------------------------------------------------------------

def test_completion_script(capsys):
    assert main(["completion", "bash"]) == 0
    out = capsys.readouterr().out
    assert "complete" in out and "pcwtool" in out


@pytest.mark.parametrize("line, expected", [
    ("pcwtool mo", {"monitor", "move", "model"}),
    ("pcwtool monitor --filter CtrlS", {"CtrlStatus", "CtrlSlip"}),
    ("pcwtool param get app_host_t", {"app_host_timeout"}),
    ("pcwtool move 1 2 3 --sch", {"--scheme"}),
])
def test_completion_completes(line, expected, tmp_path):
    import os
    import subprocess
    import sys
    out = tmp_path / "completions"
    env = dict(os.environ, _ARGCOMPLETE="1", COMP_LINE=line, COMP_POINT=str(len(line)),
               COMP_TYPE="9", _ARGCOMPLETE_IFS="\n", _ARGCOMPLETE_STDOUT_FILENAME=str(out))
    subprocess.run([sys.executable, "-m", "pcwtool"], env=env, timeout=60, check=False,
                   capture_output=True)
    words = set(out.read_text().split()) if out.exists() else set()
    assert expected <= words, words


# -- the documentation says the same -----------------------------------------------------------

def test_readme_exit_status_table_matches_the_tool():
    from pathlib import Path

    from pcwtool import cli, errors

    readme = (Path(__file__).resolve().parents[2] / "tools" / "pcwtool" / "README.md").read_text()
    section = readme.split("## Exit status", 1)[1].split("\n## ", 1)[0]
    table = {int(m.group(1)) for m in re.finditer(r"^\|\s*(\d+)\s*\|", section, re.M)}
    epilog = {int(m.group(1)) for m in re.finditer(r"^\s+(\d+)\s", cli.EPILOG, re.M)}
    epilog |= {int(n) for n in re.findall(r"\((\d+): SIGTERM\)", cli.EPILOG)}
    assert table == {errors.EXIT_OK, errors.EXIT_FAILED, errors.EXIT_USAGE, 130, 143, 141}
    assert epilog == table - {141}, epilog
    import signal
    assert errors.Interrupted(signal.SIGINT).exit_code == 130
    assert errors.Interrupted(signal.SIGTERM).exit_code == 143
