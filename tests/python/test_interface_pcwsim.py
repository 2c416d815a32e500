"""The `pcwsim` python-can interface, used the way any python-can script would use it."""
import threading
import time

import can
import pytest

import pcwproto
from pcwproto.node import HostNode


class Host:
    """Reads the bus with a plain recv() loop (no host session: a listener)."""

    def __init__(self, bus):
        self.bus = bus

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


def test_enable_needs_a_session_then_a_short_move_reaches_its_goal(bus):
    cmd = {"Command": "ENABLE", "Scheme": "MIFDC", "Compensation": 1, "TorqueLimits": 0}
    with HostNode(bus) as node:
        node.wait_for(lambda: (st := node.latest.get("CtrlStatus")) is not None
                      and st["State"] == "IDLE", 10)
        # Without a host session (a plain CRC, as protocol 1 sent it): refused, NO_SESSION
        raw = pcwproto.encode("HostCommand", cmd, counter=0)
        node.send_raw(raw.arbitration_id, bytes(raw.data))
        assert node.wait_for(lambda: int(node.latest["CtrlStatus"]["RxRejects"]) > 0, 10)
        assert node.wait_for(lambda: node.reject_counts().get("NO_SESSION", 0) > 0, 10)
        assert node.latest["CtrlStatus"]["State"] == "IDLE"
        node.check_version()
        st = node.command("ENABLE", ("ENABLED",), timeout=10, extra=cmd)   # opens the session
        node.send("HostMoveGoal", {"X": 0.3, "Y": 0.0, "Theta": 0.0, "Duration": 0.0},
                  avoid_counter=int(st["GoalCounter"]))
        done = node.wait_for(lambda: (st := node.latest["CtrlStatus"])["GoalStatus"] == "DONE"
                             and st, 60)
        assert done, f"the goal did not finish: {node.latest['CtrlStatus']}, rejects {node.reject_counts()}, session {node.session_open} {node.proto.session.lost}"
        assert done["FaultCode"] == "NONE"
        pose = node.wait_new("CtrlPose", 5)
        assert pose["X"] == pytest.approx(0.3, abs=0.01)
        assert abs(bus.plant.pose[0] - 0.3) < 0.01      # ground truth agrees
        node.command("DISABLE", ("IDLE",), timeout=10)


def test_heartbeat_keeps_its_period_in_the_robots_clock(bus):
    """At realtime_factor 4 a wall-clock heartbeat (50 ms) would be 200 ms of the robot's time,
    near its 250 ms host timeout: the node beats in the simulation's clock (failed before: the
    session closed at once on the C plant, which keeps up with 4x)."""
    with HostNode(bus) as node:
        node.connect(timeout=10)
        t0 = bus.sim_time
        while bus.sim_time - t0 < 4.0:              # 4 s of the robot's time, ~1 s of ours
            assert node.session_open, node.proto.session.lost
            time.sleep(0.05)
        page = node.wait_new("CtrlDiag.DRIVES", 5)
        period_ms = 1e3 * pcwproto.cycle_s("HostHeartbeat")
        assert int(page["HostHeartbeatAge"]) <= 2 * period_ms
        assert node.session_open


def test_a_session_that_ends_at_once_says_what_the_controller_saw(bus):
    """A heartbeat slower than the host timeout (0.3 s against 250 ms): the controller closes
    the session; the refusal names the host supervision and the heartbeat's age it reported."""
    with HostNode(bus, heartbeat_period=0.3) as node:
        with pytest.raises(node.Refused, match=r"ended at once: the controller closed .*"
                                               r"host supervision \w+.*heartbeat age \d+ ms"):
            node.connect(timeout=10)


def test_heartbeat_loss_stops_the_robot(bus):
    node = HostNode(bus).__enter__()
    try:
        node.command("ENABLE", ("ENABLED",), timeout=10,
                     extra={"Scheme": "MTN", "Compensation": 1, "TorqueLimits": 0})
        node._stop_heartbeat()          # the host goes silent, its session stays
        st = node.wait_for(lambda: (f := node.latest["CtrlStatus"])["State"] == "FAULT" and f, 20)
        assert st and st["FaultCode"] == "HOST_TIMEOUT"
        assert not node.wait_for(lambda: node.session_open is False, 5) is None
    finally:
        node.close()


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
