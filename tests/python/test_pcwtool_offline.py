"""pcwtool log/plot (over the virtual bus with the fake CTRL) and the offline busload/dbc."""
from __future__ import annotations

import re
import threading

import can
import pytest

import pcwproto
from pcwtool.cli import main
from test_pcwtool_fakectrl import FakeCtrl, new_channel


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Logs in every format, recorded while the fake CTRL runs a move commanded by pcwtool."""
    out = tmp_path_factory.mktemp("logs")
    files = {}
    channel = new_channel()
    with FakeCtrl(channel, move_duration=0.5):
        mover = threading.Thread(target=main, args=(["move", "1", "0.5", "0", "-q", "--interface",
                                                     "virtual", "--channel", channel],))
        path = out / "run.asc"
        mover.start()
        assert main(["log", str(path), "--duration", "1.0", "--interface", "virtual",
                     "--channel", channel]) == 0
        mover.join()
        files[".asc"] = path
        for ext in (".blf", ".log", ".csv"):
            path = out / f"run{ext}"
            assert main(["log", str(path), "--count", "40", "--duration", "2", "--interface",
                         "virtual", "--channel", channel]) == 0
            files[ext] = path
    return files


@pytest.mark.parametrize("ext", [".asc", ".blf", ".log", ".csv"])
def test_log_writes_readable_decodable_files(recorded, ext):
    frames = [m for m in can.LogReader(str(recorded[ext])) if not m.is_error_frame]
    assert len(frames) >= 40
    names = {pcwproto.decode(m).name for m in frames}  # every recorded frame decodes
    assert {"CtrlStatus", "CtrlPose"} <= names


def test_log_captured_the_move_and_heartbeat(recorded):
    names = [pcwproto.decode(m).name for m in can.LogReader(str(recorded[".asc"]))]
    assert "HostHeartbeat" in names and "HostMoveGoal" in names and "HostCommand" in names


def test_log_rejects_unknown_format(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:         # a usage error
        main(["log", str(tmp_path / "x.xyz"), "--interface", "virtual", "--channel", "x"])
    assert exc.value.code == 2
    assert "unknown log format" in capsys.readouterr().err


@pytest.mark.parametrize("ext", [".asc", ".blf"])
def test_plot_makes_a_png(recorded, ext, tmp_path, capsys):
    png = tmp_path / f"plot{ext}.png"
    assert main(["plot", str(recorded[ext]), "-o", str(png)]) == 0
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert f"wrote {png}" in capsys.readouterr().out


def test_plot_of_a_log_without_pcw_frames_fails(tmp_path, capsys):
    path = tmp_path / "foreign.asc"
    with can.Logger(str(path)) as logger:
        logger(can.Message(arbitration_id=0x7AB, data=b"\x01\x02", is_extended_id=False, timestamp=1.0))
    assert main(["plot", str(path)]) == 1
    assert "no valid pcw frames" in capsys.readouterr().err


def test_busload_default_is_within_budget(capsys):
    assert main(["busload", "--check"]) == 0
    out = capsys.readouterr().out
    total = float(re.search(r"total\s+([\d.]+)%\s*$", out, re.M).group(1))
    assert total <= 50.0
    assert math_close(total, pcwproto.bus_load().total * 100, 0.01)
    for name in ("DriveCmd12", "Drive4State", "CtrlStatus", "CtrlInfo"):
        assert name in out
    assert "SimTick" not in out
    classic = int(re.search(r"classic CAN 1 Mbit/s: (\d+) Hz at 50% load", out).group(1))
    fd = int(re.search(r"CAN FD 1/5 Mbit/s: (\d+) Hz at 50% load", out).group(1))
    assert classic == round(pcwproto.max_control_rate()) and fd > classic


def test_busload_over_budget_check_fails(capsys):
    assert main(["busload", "--control-rate", "1000", "--check"]) == 1
    assert "OVER the 50% budget" in capsys.readouterr().out
    assert main(["busload", "--control-rate", "1000", "--fd", "--check"]) == 0


def test_dbc_table(capsys):
    assert main(["dbc", "--signals"]) == 0
    out = capsys.readouterr().out
    db = pcwproto.load_database()
    for msg in db.messages:
        assert re.search(rf"^0x{msg.frame_id:03X}\s+{msg.name}\s", out, re.M), msg.name
    assert re.search(r"^0x080\s+HostHeartbeat\s+HOST\s+CTRL\s+50 ms\s+2\s+Counter, CRC$", out, re.M)
    assert "Command            bit  0 u4" in out and "3=ESTOP" in out


def math_close(a: float, b: float, tol: float) -> bool:
    return abs(a - b) <= tol
