"""pcw-fw over vcan: boot, status decoding, CtrlInfo, enable with fresh drives and heartbeat."""

from __future__ import annotations

import pcwproto

from fwharness import PERIOD_US


def test_boot_to_idle_and_info(rig, firmware):
    """BOOT -> IDLE; CtrlStatus and CtrlInfo decode (CRC, range, counters) and say what we run."""
    rig.run_until(lambda r: r.state() == "IDLE", 40)
    st = rig.latest["CtrlStatus"]
    assert st["FaultCode"] == "NONE"
    assert st["RxRejects"] == 0
    rig.run_until(lambda r: "CtrlInfo" in r.latest, 510)  # CtrlInfo: 1 s = 500 ticks
    info = rig.latest["CtrlInfo"]
    assert info["ProtocolVersion"] == pcwproto.PROTOCOL_VERSION
    assert info["ControlPeriod"] == PERIOD_US
    assert info.num("Lockstep") == 1
    assert "state BOOT -> IDLE" in firmware.log()


def test_drive_commands_every_tick_zero_when_idle(rig):
    """One DriveCmd12/34 pair per SimTick in every state, all zero torque while not enabled."""
    rig.boot()
    start = rig.tick
    rig.step(50)
    pairs = rig.torques(start)
    assert 48 <= len(pairs) <= 51
    assert rig.max_abs_torque() == 0.0


def test_telemetry_rates_in_sim_time(rig):
    """CtrlStatus every 50 ms and CtrlPose every 20 ms of simulated time (25 and 10 ticks)."""
    rig.boot()
    start = rig.tick
    rig.step(200)
    n_status = len(rig.frames("CtrlStatus", start))
    n_pose = len(rig.frames("CtrlPose", start))
    assert 7 <= n_status <= 9, n_status
    assert 19 <= n_pose <= 21, n_pose


def test_enable_needs_fresh_drives(rig):
    """ENABLE with a silent drive is refused (NOT_ALLOWED) and counted; with all four it works."""
    rig.boot()
    rig.drives.silent[2] = True
    rig.step(10)  # drive 3 older than the drive timeout (3 cycles)
    rig.command("ENABLE")
    st = rig.fresh_status()
    assert st["State"] == "IDLE"
    assert st["RxRejects"] == 1
    assert rig.fresh_diag()["RejNotAllowed"] == 1
    rig.drives.silent[2] = False
    rig.step(5)
    rig.enable()
    st = rig.latest["CtrlStatus"]
    assert st["Scheme"] == "MIFDC" and st.num("Compensation") == 1 and st.num("TorqueLimits") == 1
    assert st["FaultCode"] == "NONE"


def test_enable_then_disable(rig, firmware):
    rig.boot()
    rig.enable(scheme="MTN", compensation=0, torque_limits=0)
    assert rig.latest["CtrlStatus"]["Scheme"] == "MTN"
    rig.command("DISABLE")
    rig.run_until(lambda r: r.state() == "IDLE", 40)
    start = rig.tick
    rig.step(5)
    assert rig.max_abs_torque(start) == 0.0
    assert "IDLE -> ENABLED" in firmware.log() and "ENABLED -> IDLE" in firmware.log()
