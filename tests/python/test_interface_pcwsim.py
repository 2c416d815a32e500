"""The `pcwsim` python-can interface, used the way any python-can script would use it."""
import threading
import time

import can
import pytest

import pcwproto


class Host:
    """A minimal host: heartbeat thread, counters per message, decoded receive."""

    def __init__(self, bus, period_s=0.02):
        self.bus = bus
        self.counters = {}
        self.stop = threading.Event()
        self.period_s = period_s
        self.thread = threading.Thread(target=self._beat, daemon=True)

    def send(self, name, signals=None):
        c = self.counters.get(name, 0)
        self.counters[name] = (c + 1) % 16
        self.bus.send(pcwproto.encode(name, signals or {}, counter=c))

    def _beat(self):
        while not self.stop.is_set():
            self.send("HostHeartbeat")
            self.stop.wait(self.period_s)

    def wait(self, name, pred=lambda f: True, timeout=20.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msg = self.bus.recv(0.5)
            if msg is None:
                continue
            fr = pcwproto.decode(msg)
            if fr.name == name and pred(fr):
                return fr
        raise AssertionError(f"no {name} matching within {timeout} s")


@pytest.fixture
def bus():
    b = can.Bus(interface="pcwsim", realtime_factor=4.0)
    yield b
    b.shutdown()


def test_entry_point_and_status_arrive(bus):
    assert type(bus).__name__ == "PcwSimBus"
    h = Host(bus)
    st = h.wait("CtrlStatus", timeout=10)
    assert st["State"] == "IDLE"                # booted; nobody enabled it
    info = h.wait("CtrlInfo", timeout=10)
    assert int(info["ProtocolVersion"]) == pcwproto.PROTOCOL_VERSION
    assert info["Lockstep"] == "YES"
    # the drive side stays hidden by default
    for _ in range(50):
        msg = bus.recv(0.5)
        assert msg is not None
        assert msg.arbitration_id not in (0x20, 0x21, 0x30, 0x31, 0x32, 0x33, 0x40)


def test_enable_needs_heartbeats_then_a_short_move_reaches_its_goal(bus):
    h = Host(bus)
    h.wait("CtrlStatus", lambda f: f["State"] == "IDLE", timeout=10)
    cmd = {"Command": "ENABLE", "Scheme": "MIFDC", "Compensation": 1, "TorqueLimits": 0}
    h.send("HostCommand", cmd)                   # no heartbeat yet: refused
    st = h.wait("CtrlStatus", timeout=10)
    st = h.wait("CtrlStatus", timeout=10)
    assert st["State"] == "IDLE"
    assert int(st["RxRejects"]) > 0
    h.thread.start()
    try:
        time.sleep(0.2)
        h.send("HostCommand", cmd)
        h.wait("CtrlStatus", lambda f: f["State"] == "ENABLED", timeout=10)
        h.send("HostMoveGoal", {"X": 0.3, "Y": 0.0, "Theta": 0.0, "Duration": 0.0})
        done = h.wait("CtrlStatus", lambda f: f["GoalStatus"] == "DONE", timeout=60)
        assert done["FaultCode"] == "NONE"
        pose = h.wait("CtrlPose", timeout=5)
        assert pose["X"] == pytest.approx(0.3, abs=0.01)
        assert abs(bus.plant.pose[0] - 0.3) < 0.01      # ground truth agrees
    finally:
        h.stop.set()
        h.thread.join()


def test_heartbeat_loss_stops_the_robot(bus):
    h = Host(bus)
    h.thread.start()
    h.wait("CtrlStatus", lambda f: f["State"] == "IDLE", timeout=10)
    h.send("HostCommand", {"Command": "ENABLE", "Scheme": "MTN", "Compensation": 1,
                           "TorqueLimits": 0})
    h.wait("CtrlStatus", lambda f: f["State"] == "ENABLED", timeout=10)
    h.stop.set()
    h.thread.join()
    st = h.wait("CtrlStatus", lambda f: f["State"] == "FAULT", timeout=20)
    assert st["FaultCode"] == "HOST_TIMEOUT"


def test_drive_traffic_option_and_clean_shutdown():
    b = can.Bus(interface="pcwsim", realtime_factor=0, drive_traffic=True)
    try:
        seen = set()
        end = time.monotonic() + 10
        while time.monotonic() < end and not {0x20, 0x21, 0x30, 0x40} <= seen:
            msg = b.recv(0.5)
            if msg is not None:
                seen.add(msg.arbitration_id)
        assert {0x20, 0x21, 0x30, 0x40} <= seen
    finally:
        b.shutdown()
    assert not b._thread.is_alive()
    with pytest.raises(can.CanOperationError):
        b.send(can.Message(arbitration_id=0x80, data=b"\0\0", is_extended_id=False))


def test_pcwtool_works_against_the_simulation():
    import subprocess
    import sys
    from pathlib import Path
    tool = Path(sys.executable).with_name("pcwtool")
    if not tool.exists():
        pytest.skip("pcwtool is not installed in this environment")
    out = subprocess.run([str(tool), "status", "--interface", "pcwsim"], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "IDLE" in out.stdout and "lockstep YES" in out.stdout


def test_realtime_factor_paces_sim_time_against_the_wall_clock():
    # 0.1x is far below any machine's free-running speed (about 1x here), so pacing sets the rate
    factor = 0.1
    b = can.Bus(interface="pcwsim", realtime_factor=factor)
    try:
        t0 = time.monotonic()
        time.sleep(1.5)
        sim, wall = b.sim_time, time.monotonic() - t0
    finally:
        b.shutdown()
    assert 0.5 * factor * wall < sim <= factor * wall + 0.01


def test_missing_library_is_a_clear_initialisation_error(tmp_path):
    with pytest.raises(can.CanInitializationError, match="make build/host/libpcw_sil.so"):
        can.Bus(interface="pcwsim", sil_lib=str(tmp_path / "libpcw_sil.so"))
