"""pcwtool's commanding subcommands against the fake CTRL node, over python-can's virtual bus."""
from __future__ import annotations

import threading
import time

import can
import pytest

import pcwproto
from pcwtool.cli import main
from pcwtool.subcommands import param as param_cmd
from test_pcwtool_fakectrl import FakeCtrl, new_channel


@pytest.fixture
def channel() -> str:
    return new_channel()


def run(channel: str, *argv: str) -> int:
    args = list(argv)
    # The interface flags belong to the (innermost) subcommand.
    return main(args + ["--interface", "virtual", "--channel", channel])


def test_enable_round_trip_and_heartbeat(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        assert run(channel, "enable", "--scheme", "MTN", "--no-torque-limits") == 0
        assert ctrl.state == "ENABLED"
        assert (ctrl.scheme, ctrl.compensation, ctrl.torque_limits) == ("MTN", 1, 0)
        assert ctrl.real_commands == ["ENABLE"]
        assert ctrl.heartbeats, "no heartbeat before ENABLE"
    out = capsys.readouterr().out
    assert "ENABLE: state ENABLED, scheme MTN" in out


def test_heartbeat_is_sent_every_50ms_with_valid_counters(channel):
    with FakeCtrl(channel, move_duration=0.6) as ctrl:
        t0 = time.monotonic()
        assert run(channel, "move", "0.5", "0.2", "0", "-q") == 0
        elapsed = time.monotonic() - t0
        beats = list(ctrl.heartbeats)
    assert len(beats) >= 0.6 / 0.05 - 2
    assert len(beats) <= elapsed / 0.05 + 2
    counters = [c for _, c in beats]
    assert all((b - a) % 16 == 1 for a, b in zip(counters, counters[1:])), counters
    gaps = [b - a for (a, _), (b, _) in zip(beats, beats[1:])]
    # What matters is that the firmware's host watchdog (250 ms) is always fed; 200 ms leaves it
    # margin and does not trip on a loaded machine's scheduling jitter.
    assert max(gaps) < 0.2, gaps
    assert ctrl.rejects["BAD_CRC"] == ctrl.rejects["BAD_COUNTER"] == 0


def test_enable_rejected_exits_nonzero_with_reason(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        ctrl.state, ctrl.fault = "ESTOP", "ESTOP"
        assert run(channel, "enable") == 1
        assert ctrl.state == "ESTOP"
    err = capsys.readouterr().err
    assert "ENABLE rejected by the controller in state ESTOP" in err
    assert "NOT_ALLOWED" in err


def test_disable_estop_clear(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        ctrl.state = "ENABLED"
        assert run(channel, "disable") == 0
        assert ctrl.state == "IDLE"
        assert run(channel, "estop") == 0
        assert ctrl.state == "ESTOP" and ctrl.real_commands.count("ESTOP") >= 1
        assert run(channel, "status") == 1  # ESTOP: non-zero status
        assert run(channel, "clear") == 0
        assert ctrl.state == "IDLE"
        assert run(channel, "clear") == 1  # nothing to clear: rejected
    out = capsys.readouterr().out
    assert "DISABLE: state IDLE" in out and "ESTOP: state ESTOP" in out
    assert "CLEAR_FAULT: state IDLE" in out


def test_status_prints_state_pose_firmware(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        ctrl.pose = [1.25, -0.5, 0.1]
        assert run(channel, "status") == 0
    out = capsys.readouterr().out
    assert "state      IDLE" in out
    assert "X +1.2500 m  Y -0.5000 m" in out
    assert f"protocol {pcwproto.PROTOCOL_VERSION}" in out and "control period 2000 us" in out
    assert "can        ERROR_ACTIVE" in out


def test_newer_firmware_refused_before_any_command(channel, capsys):
    with FakeCtrl(channel, protocol_version=pcwproto.PROTOCOL_VERSION + 1) as ctrl:
        assert run(channel, "enable") == 1
        assert ctrl.commands == []  # not even the counter-sync NOP
    err = capsys.readouterr().err
    assert f"protocol version {pcwproto.PROTOCOL_VERSION + 1}" in err and "update pcwtool" in err


def test_no_controller_is_a_clear_timeout(channel, capsys):
    assert run(channel, "enable", "--info-timeout", "0.2") == 1
    assert "no CtrlInfo from the controller" in capsys.readouterr().err


def test_move_done_with_progress_and_disable(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        assert run(channel, "move", "1.0", "0.5", "0.25", "--duration", "3") == 0
        assert ctrl.goal_status == "DONE" and ctrl.state == "IDLE"
        assert ctrl.real_commands == ["ENABLE", "DISABLE"]
    captured = capsys.readouterr()
    assert "done: X +1.0000 m  Y +0.5000 m  theta +0.2500 rad" in captured.out
    # the progress bar is drawn on a terminal only: test_pcwtool_signals.py


def test_move_rejected_by_planner(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        assert run(channel, "move", "8", "0", "0") == 1
        assert ctrl.goal_status == "REJECTED_UNSAFE"
    assert "goal rejected: REJECTED_UNSAFE" in capsys.readouterr().err


def test_move_fault_reports_fault_code(channel, capsys):
    with FakeCtrl(channel, fault_during_move=True):
        assert run(channel, "move", "1", "0", "0", "-q") == 1
    assert "move failed: goal ABORTED, state FAULT, fault DRIVE_TIMEOUT" in capsys.readouterr().err


def test_move_goal_out_of_protocol_range(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        with pytest.raises(SystemExit) as exc:     # a usage error, found before any frame
            run(channel, "move", "20", "0", "0")
        assert exc.value.code == 2
        assert ctrl.goal_status == "NONE" and ctrl.commands == []
    assert "HostMoveGoal.X: 20 m is outside [-16.384, 16.383] m" in capsys.readouterr().err


def test_move_stretched_is_reported(channel, capsys):
    with FakeCtrl(channel):
        assert run(channel, "move", "0.1", "0", "0", "--duration", "0.1", "-q") == 0
    assert "stretched" in capsys.readouterr().out


def test_param_list_get_set(channel, capsys, monkeypatch):
    monkeypatch.setattr(param_cmd, "host_descriptors", lambda: [
        param_cmd.Descriptor("r", "m"), param_cmd.Descriptor("b", "m"),
        param_cmd.Descriptor("kp_x", "1/s^2")])
    with FakeCtrl(channel) as ctrl:
        assert run(channel, "param", "list") == 0
        assert run(channel, "param", "get", "b") == 0
        assert run(channel, "param", "set", "kp_x", "250") == 0
        assert ctrl.params[2].value == 250.0
        assert run(channel, "param", "get", "2") == 0
        assert run(channel, "param", "set", "kp_x", "5000") == 1   # outside the range
        ctrl.state = "ENABLED"
        assert run(channel, "param", "set", "r", "0.06") == 1      # not in IDLE
        assert ctrl.params[0].value == 0.055
        assert run(channel, "param", "get", "nosuch") == 2         # no such name: usage
    captured = capsys.readouterr()
    lines = [ln for ln in captured.out.splitlines() if ln.strip().startswith(("0 ", "1 ", "2 "))]
    assert len(lines) == 3 and "kp_x" in lines[2] and "1000" in lines[2]
    assert "b = 0.02 m" in captured.out      # the single's shortest decimal
    assert "kp_x = 250 1/s^2" in captured.out
    assert "refused: BAD_VALUE" in captured.err and "refused: REJECTED_STATE" in captured.err


def test_param_without_names_uses_indices(channel, capsys, monkeypatch):
    monkeypatch.setattr(param_cmd, "host_descriptors", lambda: None)
    with FakeCtrl(channel):
        assert run(channel, "param", "get", "0") == 0
        assert run(channel, "param", "get", "r") == 2
    captured = capsys.readouterr()
    assert "#0 = 0.055" in captured.out
    assert "use an index" in captured.err


def test_monitor_scroll_decodes_and_counts_invalid(channel, capsys):
    with FakeCtrl(channel), can.Bus(interface="virtual", channel=channel) as other:
        def inject():
            time.sleep(0.1)
            good = pcwproto.encode("HostHeartbeat", {}, counter=1)
            other.send(can.Message(arbitration_id=0x080, is_extended_id=False,
                                   data=bytes([good.data[0], good.data[1] ^ 1])))
        t = threading.Thread(target=inject)
        t.start()
        assert run(channel, "monitor", "--scroll", "--duration", "0.4") == 0
        t.join()
    out = capsys.readouterr().out
    assert "CtrlStatus" in out and "State=IDLE" in out
    assert "BAD_CRC" in out


def test_monitor_table(channel, capsys):
    with FakeCtrl(channel):
        assert run(channel, "monitor", "--duration", "0.3", "--refresh", "0.1") == 0
    out = capsys.readouterr().out
    last = out.split("\x1b[H\x1b[J")[-1]
    assert "0x100" in last and "CtrlStatus" in last and "/s" in last
    assert "Page=TIMING" in last  # one line per CtrlDiag page


def test_consecutive_runs_stay_in_counter_sequence(channel):
    """Every run starts its counters at 0; the controller remembers the previous run's. The
    counter-sync NOP keeps the real commands from being rejected as repetitions."""
    with FakeCtrl(channel) as ctrl:
        for _ in range(3):
            assert run(channel, "enable") == 0
            assert run(channel, "disable") == 0
        assert ctrl.real_commands == ["ENABLE", "DISABLE"] * 3


def test_reset_pose(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        ctrl.pose = [1.0, 2.0, 0.5]
        assert run(channel, "reset-pose") == 0
        assert ctrl.pose == [0.0, 0.0, 0.0]
        ctrl.state = "ENABLED"
        assert run(channel, "reset-pose") == 1
    assert "RESET_POSE rejected by the controller in state ENABLED" in capsys.readouterr().err


def test_slow_controller_clear_from_estop(channel, capsys):
    """Statuses still saying ESTOP after CLEAR_FAULT are not a new fault: wait for IDLE."""
    with FakeCtrl(channel, command_delay=0.15) as ctrl:
        ctrl.state, ctrl.fault = "ESTOP", "ESTOP"
        assert run(channel, "clear") == 0
        assert ctrl.state == "IDLE"
    assert "CLEAR_FAULT: state IDLE" in capsys.readouterr().out


def test_enable_hold_exits_nonzero_when_the_controller_faults(channel, capsys):
    with FakeCtrl(channel) as ctrl:
        def fault_later():
            time.sleep(0.6)
            ctrl.state, ctrl.fault = "FAULT", "DRIVE_TIMEOUT"
        t = threading.Thread(target=fault_later)
        t.start()
        t0 = time.monotonic()
        assert run(channel, "enable", "--hold") == 1
        t.join()
        assert time.monotonic() - t0 >= 0.6
        assert len(ctrl.heartbeats) >= 0.6 / 0.05 - 2  # the heartbeat ran while holding
    assert "the controller left ENABLED: state FAULT, fault DRIVE_TIMEOUT" in capsys.readouterr().err
