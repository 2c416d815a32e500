"""`pcwsim serve`: one simulated robot behind the socketcand protocol, shared by many processes.

The protocol is checked byte for byte with a raw TCP client and through python-can's own
socketcand client (the one every python-can tool uses), on an in-process server whose engine is
python-can's virtual bus (fast, no simulation). The robot itself (SIL firmware + plant) is
checked from separate processes: pcwtool, python-can's logger, cantools.
"""
from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import pytest

import pcwproto
from pcwsim.serve import SocketcandServer

REPO = Path(__file__).resolve().parents[2]
FRAME = re.compile(r"< frame ([0-9A-F]{3}|[0-9A-F]{8}) (\d+\.\d{6}) ([0-9A-F]*) >")


# -- the protocol, on an in-process server over a virtual bus ---------------------------------

@pytest.fixture
def vserver():
    """A server whose engine is a virtual bus; `robot` is the other end of that bus."""
    channel = f"serve-test-{time.monotonic_ns()}"
    engine = can.Bus(interface="virtual", channel=channel)
    robot = can.Bus(interface="virtual", channel=channel)
    server = SocketcandServer(engine, port=0, rawmode_holdoff_s=0.05, log=lambda *a: None)
    server.start()
    try:
        yield server, robot
    finally:
        server.shutdown()
        engine.shutdown()
        robot.shutdown()


class Raw:
    """A socketcand client written from the protocol description (doc/protocol.md)."""

    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=5)
        self.buf = ""

    def send(self, text: str) -> None:
        self.sock.sendall(text.encode("ascii"))

    def element(self, timeout: float = 5.0) -> str | None:
        deadline = time.monotonic() + timeout
        while True:
            start, end = self.buf.find("<"), self.buf.find(">")
            if start != -1 and end > start:
                out, self.buf = self.buf[start:end + 1], self.buf[end + 1:]
                return out
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self.sock.settimeout(left)
            try:
                data = self.sock.recv(4096)
            except socket.timeout:
                return None
            if not data:
                return None
            self.buf += data.decode("ascii")

    def until(self, pred, timeout: float = 5.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            el = self.element(deadline - time.monotonic())
            if el is not None and pred(el):
                return el
        raise AssertionError("no matching element")

    def close(self) -> None:
        self.sock.close()


def test_handshake_rawmode_frames_and_echo(vserver):
    server, robot = vserver
    c = Raw(server.port)
    assert c.element() == "< hi >"
    c.send("< open pcw0 >")
    assert c.element() == "< ok >"
    c.send("< rawmode >")
    assert c.element() == "< ok >"
    time.sleep(0.1)  # the hold-off after rawmode (python-can reads "< ok >" alone)
    robot.send(can.Message(arbitration_id=0x100, data=bytes([1, 2, 0xAB, 0, 0, 0, 0, 0x10]),
                           is_extended_id=False))
    robot.send(can.Message(arbitration_id=0x1ABCDEF0, data=b"", is_extended_id=True))
    m = FRAME.fullmatch(c.until(lambda e: e.startswith("< frame ")))
    assert m.group(1) == "100" and m.group(3) == "0102AB0000000010"
    assert abs(float(m.group(2)) - time.time()) < 5.0
    m = FRAME.fullmatch(c.until(lambda e: e.startswith("< frame ")))
    assert m.group(1) == "1ABCDEF0" and m.group(3) == ""
    c.send("< echo >")
    assert c.until(lambda e: not e.startswith("< frame ")) == "< echo >"
    # send: lower-case unpadded hex with spaces (python-can's and the doc's syntax), DLC, id
    c.send("< send 80 2 30 7b >< send 1AAAAAAA 0 >")
    got = [robot.recv(2.0), robot.recv(2.0)]
    assert got[0].arbitration_id == 0x080 and bytes(got[0].data) == b"\x30\x7b"
    assert not got[0].is_extended_id
    assert got[1].arbitration_id == 0x1AAAAAAA and got[1].is_extended_id and got[1].dlc == 0
    c.close()


def test_unknown_bus_is_refused_and_closed(vserver):
    server, _ = vserver
    c = Raw(server.port)
    assert c.element() == "< hi >"
    c.send("< open can7 >")
    assert c.element() == "< error could not open bus >"
    assert c.element(timeout=2.0) is None        # the server closed the connection
    c.close()


def test_malformed_commands_do_not_break_the_session(vserver):
    server, robot = vserver
    c = Raw(server.port)
    c.element()
    c.send("< open pcw0 >< rawmode >")
    assert c.element() == "< ok >" and c.element() == "< ok >"
    c.send("< send 80 2 30 >")            # one byte short: ignored, as socketcand does
    c.send("< send 80 9 1 2 3 4 5 6 7 8 9 >")   # DLC above 8
    c.send("< send zz 1 1 >")
    c.send("< bogus >")
    assert c.until(lambda e: not e.startswith("< frame ")) == "< error unknown command >"
    c.send("< send 81 1 5 >")
    msg = robot.recv(2.0)
    assert msg.arbitration_id == 0x081 and bytes(msg.data) == b"\x05"
    assert robot.recv(0.2) is None
    assert server.stats()["bad_commands"] == 4     # three malformed sends, one unknown command
    c.close()


def test_python_can_clients_see_each_other_but_not_themselves(vserver):
    server, robot = vserver
    kw = dict(interface="socketcand", host="127.0.0.1", port=server.port, channel="pcw0")
    with can.Bus(**kw) as a, can.Bus(**kw) as b:
        time.sleep(0.1)
        a.send(can.Message(arbitration_id=0x080, data=b"\x30\x7b", is_extended_id=False))
        seen_by_b = b.recv(2.0)
        assert seen_by_b is not None and seen_by_b.arbitration_id == 0x080
        at_robot = robot.recv(2.0)
        assert at_robot is not None and bytes(at_robot.data) == b"\x30\x7b"
        robot.send(can.Message(arbitration_id=0x100, data=bytes(8), is_extended_id=False))
        for bus in (a, b):
            msg = bus.recv(2.0)
            assert msg is not None and msg.arbitration_id == 0x100
        assert a.recv(0.3) is None      # no echo of its own frame (as a SocketCAN raw socket)
    assert robot.recv(0.2) is None      # and nothing went back to the robot twice


def test_python_can_reads_a_backlog_without_cut_frames(vserver, caplog):
    """python-can's client reads 1024 bytes at a time and warns for every frame a read cuts in
    two (into cantools monitor's screen too): a backlog of frames of every length arrives whole."""
    import logging

    server, robot = vserver
    with can.Bus(interface="socketcand", host="127.0.0.1", port=server.port, channel="pcw0") as bus:
        time.sleep(0.4)                            # past the hold-off after rawmode
        caplog.set_level(logging.DEBUG, logger="can.interfaces.socketcand")
        sent = [can.Message(arbitration_id=0x100 + k % 0x80, data=bytes(range(k % 9)),
                            is_extended_id=k % 7 == 0) for k in range(3000)]
        for msg in sent:
            robot.send(msg)
        time.sleep(0.5)                            # let a backlog build up before reading
        got = []
        while len(got) < len(sent):
            msg = bus.recv(2.0)
            assert msg is not None, f"{len(got)} of {len(sent)} frames arrived"
            got.append(msg)
    assert [(m.arbitration_id, bytes(m.data), m.is_extended_id) for m in got] == \
        [(m.arbitration_id, bytes(m.data), m.is_extended_id) for m in sent]
    cut = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert cut == []


def test_loopback_only_by_default(vserver):
    server, _ = vserver
    assert server.address[0] == "127.0.0.1"
    port_hex = f"{server.port:04X}"
    listening = [ln.split()[1] for ln in Path("/proc/net/tcp").read_text().splitlines()[1:]
                 if ln.split()[1].endswith(":" + port_hex) and ln.split()[3] == "0A"]
    assert listening == ["0100007F:" + port_hex]


# -- one robot, many processes -----------------------------------------------------------------

class Served:
    def __init__(self, proc: subprocess.Popen, port: int, lines: list[str]) -> None:
        self.proc, self.port, self.lines = proc, port, lines

    @property
    def bus_kwargs(self) -> dict:
        return dict(interface="socketcand", host="127.0.0.1", port=self.port, channel="pcw0")

    def args(self) -> list[str]:
        # On a loaded machine the simulation can fall below real time (the server says so):
        # give the wall-clock timeouts room (CtrlInfo comes once a second of the robot's time).
        return ["-i", "socketcand", "-O", f"port={self.port}", "--timeout", "10",
                "--info-timeout", "10"]

    def pcwtool(self, *argv: str, timeout: float = 120) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "pcwtool", *argv, *self.args()],
                              capture_output=True, text=True, timeout=timeout)


def serve(*extra: str) -> Served:
    proc = subprocess.Popen([sys.executable, "-m", "pcwsim", "serve", "--port", "0", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    port = None
    deadline = time.monotonic() + 60
    while port is None and time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        m = re.search(r"on socketcand 127\.0\.0\.1:(\d+)", line)
        if m:
            port = int(m.group(1))
    if port is None:
        proc.kill()
        raise AssertionError("pcwsim serve did not start:\n" + "".join(lines))
    threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True).start()
    return Served(proc, port, lines)


@pytest.fixture
def robot():
    s = serve()
    try:
        yield s
    finally:
        s.proc.send_signal(signal.SIGINT)
        try:
            assert s.proc.wait(timeout=20) == 0, "".join(s.lines)
        finally:
            s.proc.kill()


def test_a_parameter_set_in_one_process_is_read_in_another(robot):
    r = robot.pcwtool("param", "set", "app_stop_settle", "300")
    assert r.returncode == 0, r.stderr
    r = robot.pcwtool("param", "get", "app_stop_settle")
    assert r.returncode == 0, r.stderr
    assert "app_stop_settle = 300 ms" in r.stdout


def test_a_moves_pose_is_seen_by_the_next_process(robot, tmp_path):
    log = tmp_path / "move.blf"
    r = robot.pcwtool("move", "0.3", "0.1", "0", "--log", str(log))
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""          # nothing from python-can's client either (split TCP reads)
    r = robot.pcwtool("status", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["CtrlStatus"]["State"] == "IDLE" and doc["CtrlStatus"]["GoalStatus"] == "DONE"
    assert doc["CtrlPose"]["X"] == pytest.approx(0.3, abs=0.01)
    assert doc["CtrlPose"]["Y"] == pytest.approx(0.1, abs=0.01)
    names = {pcwproto.decode(m).name for m in can.LogReader(str(log))}
    assert {"HostMoveGoal", "HostHeartbeat", "CtrlStatus", "CtrlPose"} <= names


def test_python_can_logger_and_cantools_join_the_same_robot(robot, tmp_path):
    log = tmp_path / "bus.log"
    logger = subprocess.Popen([sys.executable, "-m", "can.logger", "-i", "socketcand", "-c", "pcw0",
                               "--bus-kwargs", "host=127.0.0.1", f"port={robot.port}",
                               "-f", str(log)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
    try:
        time.sleep(2.0)
        r = robot.pcwtool("enable", "--scheme", "MTN")   # ends: the robot faults HOST_TIMEOUT
        assert r.returncode == 0, r.stderr
        time.sleep(1.0)
    finally:
        logger.send_signal(signal.SIGINT)
        logger.communicate(timeout=20)
    frames = [m for m in can.LogReader(str(log)) if not m.is_error_frame]
    names = [pcwproto.decode(m).name for m in frames]
    assert "HostCommand" in names and "HostHeartbeat" in names and "CtrlStatus" in names
    decoded = subprocess.run([sys.executable, "-m", "cantools", "decode", "--single-line",
                              str(REPO / "protocol" / "pcw.dbc")], input=log.read_text(),
                             capture_output=True, text=True, timeout=60)
    assert "CtrlStatus(State: ENABLED" in decoded.stdout, decoded.stdout[-2000:]


def test_several_clients_cause_no_rejects(robot):
    """The can_bridge set-up of the issue fed the robot its own frames (UNKNOWN_ID rejects,
    then a FAULT); the server never does, with any number of clients listening."""
    with can.Bus(**robot.bus_kwargs) as listener, can.Bus(**robot.bus_kwargs) as other:
        for argv in (("param", "set", "app_stop_settle", "250"), ("param", "get", "mu"),
                     ("move", "0.1", "0", "0"), ("reset-pose",)):
            r = robot.pcwtool(*argv)
            assert r.returncode == 0, r.stderr
        assert listener.recv(2.0) is not None and other.recv(2.0) is not None
    r = robot.pcwtool("status", "--json")
    doc = json.loads(r.stdout)
    assert doc["CtrlStatus"]["State"] == "IDLE" and doc["CtrlStatus"]["FaultCode"] == "NONE"
    assert doc["CtrlDiag"]["REJECTS_2"]["RejUnknownId"] == 0
    assert doc["CtrlDiag"]["REJECTS_1"]["RejBadCrc"] == 0
    assert doc["CtrlPose"]["X"] == 0.0                     # reset-pose after the move


def test_ctrl_c_during_a_move_stops_the_robot(robot):
    with can.Bus(**robot.bus_kwargs) as watch:
        mover = subprocess.Popen([sys.executable, "-m", "pcwtool", "move", "2", "0", "0",
                                  "--duration", "8", *robot.args()],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            states = []

            def state_until(pred, timeout):
                deadline = time.monotonic() + timeout
                while time.monotonic() < deadline:
                    msg = watch.recv(0.5)
                    if msg is None or msg.arbitration_id != 0x100:
                        continue
                    st = pcwproto.decode(msg)
                    states.append(str(st["State"]))
                    if pred(st):
                        return st
                raise AssertionError(f"states seen: {states[-20:]}")

            state_until(lambda st: st["State"] == "MOVING" and float(st["MoveProgress"]) > 5, 60)
            mover.send_signal(signal.SIGINT)
            _, err = mover.communicate(timeout=30)
            assert mover.returncode == 130, err
            assert "DISABLE" in err
            st = state_until(lambda st: st["State"] in ("IDLE", "FAULT"), 20)
            assert st["State"] == "IDLE" and st["GoalStatus"] == "ABORTED", states[-20:]
            assert "STOPPING" in states              # a controlled stop, not a watchdog trip
        finally:
            mover.kill()


def test_the_simulators_lag_is_reported():
    s = serve("--realtime-factor", "1000")        # far beyond any machine: it falls behind
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not any("behind real time" in ln for ln in s.lines):
            time.sleep(0.2)
        assert any("behind real time" in ln for ln in s.lines), "".join(s.lines)
    finally:
        s.proc.send_signal(signal.SIGINT)
        s.proc.wait(timeout=20)
    assert re.search(r"simulated [\d.]+ s in [\d.]+ s", "".join(s.lines)), "".join(s.lines)


@pytest.mark.parametrize("option, env, lib", [
    (["-E", "sil_lib=/nonexistent/libpcw_sil.so"], {}, "libpcw_sil.so"),
    ([], {"PCW_PLANT_LIB": "/nonexistent/libpcw_plant.so"}, "libpcw_plant.so"),
])
def test_a_missing_library_is_a_one_line_error(option, env, lib):
    r = subprocess.run([sys.executable, "-m", "pcwsim", "serve", "--port", "0", *option],
                       capture_output=True, text=True, timeout=60, env=dict(os.environ, **env))
    assert r.returncode == 1
    assert "Traceback" not in r.stderr and f"make build/host/{lib}" in r.stderr, r.stderr


def test_serve_help_explains_how_to_connect():
    r = subprocess.run([sys.executable, "-m", "pcwsim", "serve", "--help"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0
    assert "socketcand" in r.stdout and "pcwtool" in r.stdout and "--host" in r.stdout
