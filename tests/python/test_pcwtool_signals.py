"""pcwtool in a process of its own: Ctrl-C and SIGTERM stop the robot, a terminal gets the
progress bar and a pipe does not. The fake CTRL runs in the same process (fakectrl_main.py)."""
from __future__ import annotations

import fcntl
import json
import os
import pty
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import can
import pytest

HERE = Path(__file__).resolve().parent
MAIN = HERE / "fakectrl_main.py"


def start(tmp_path: Path, options: dict, *argv: str, **popen) -> tuple[subprocess.Popen, Path]:
    report = tmp_path / "report.json"
    proc = subprocess.Popen([sys.executable, str(MAIN), str(report), json.dumps(options), *argv],
                            cwd=HERE, **popen)
    return proc, report


def wait_line(proc: subprocess.Popen, text: str, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if text in line:
            return
        if not line and proc.poll() is not None:
            break
    raise AssertionError(f"no {text!r} from the child (exit {proc.poll()})")


def on_terminal(tmp_path: Path, options: dict, *argv: str) -> tuple[int, str]:
    """Run the command with a 100-column pseudo-terminal as stdout and stderr: (status, text)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    proc, _ = start(tmp_path, options, *argv, stdout=slave, stderr=slave)
    os.close(slave)
    chunks = []
    try:
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:      # EIO: the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        proc.wait(timeout=30)
    finally:
        os.close(master)
        proc.kill()
    return proc.returncode, b"".join(chunks).decode(errors="replace")


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_a_move_sends_disable(tmp_path, sig, code):
    proc, report = start(tmp_path, {"move_duration": 30.0}, "move", "1", "0", "0",
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_line(proc, "MOVING")
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == code, err
    doc = json.loads(report.read_text())
    assert doc["commands"] == ["ENABLE", "DISABLE"], doc
    assert doc["state"] == "IDLE" and doc["goal_status"] == "ABORTED"
    assert "DISABLE" in err and "Traceback" not in err


def test_sigterm_ends_enable_hold_with_disable(tmp_path):
    proc, report = start(tmp_path, {}, "enable", "--hold",
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_line(proc, "holding")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 143, err
    assert json.loads(report.read_text())["commands"] == ["ENABLE", "DISABLE"]


def test_sigterm_closes_the_log_file(tmp_path):
    path = tmp_path / "run.blf"
    proc, report = start(tmp_path, {}, "log", str(path),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    frames = list(can.LogReader(str(path)))      # a complete, readable BLF
    assert len(frames) > 10 and "frames" in out


def test_progress_bar_on_a_terminal_only(tmp_path):
    rc, text = on_terminal(tmp_path, {"move_duration": 0.5}, "move", "1", "0", "0")
    assert rc == 0, text
    assert "100/100 %" in text and "\r" in text       # the bar, redrawn in place


def test_status_watch_into_a_pipe_ends_on_ctrl_c(tmp_path):
    proc, report = start(tmp_path, {}, "status", "--watch", "0.1",
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(3.0)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "\x1b" not in out
    snapshots = [s for s in out.split("\n\n") if "state      IDLE" in s]
    assert len(snapshots) >= 2, out


def test_monitor_redraws_in_place_on_a_terminal(tmp_path):
    rc, text = on_terminal(tmp_path, {}, "monitor", "--duration", "0.6", "--refresh", "0.1")
    assert rc == 0, text
    assert text.count("\x1b[H\x1b[J") >= 3 and "Ctrl-C to stop" in text
