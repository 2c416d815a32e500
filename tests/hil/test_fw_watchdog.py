"""pcw-fw over vcan: the host heartbeat watchdog, in simulated time (lockstep).

The firmware's default host timeout is 250 ms; CtrlStatus goes out every 50 ms, so a state change
is seen at most 50 ms (+ one tick of attribution, see fwharness) after it happened.
"""

from __future__ import annotations

from fwharness import HEARTBEAT_TICKS, PERIOD_US

HOST_TIMEOUT_MS = 250
STATUS_PERIOD_MS = 50
TICK_MS = PERIOD_US / 1000.0


def first_tick(rig, state: str, since: int) -> int:
    for s in rig.frames("CtrlStatus", since):
        if s.frame["State"] == state:
            return s.tick
    raise AssertionError(f"no CtrlStatus with State {state} since tick {since}")


def test_heartbeat_loss_enabled_faults_within_timeout(rig, firmware, measure):
    """ENABLED, heartbeat stops: FAULT HOST_TIMEOUT after the timeout, not before; zero torque."""
    rig.boot()
    rig.enable()
    rig.step(3 * HEARTBEAT_TICKS)  # heartbeats keep it enabled meanwhile
    assert rig.state() == "ENABLED"
    rig.heartbeat = False
    last_hb = rig.heartbeat_ticks[-1]
    rig.run_until(lambda r: r.state() == "FAULT", HOST_TIMEOUT_MS // 2 + 60)
    fault_tick = first_tick(rig, "FAULT", last_hb)
    seen_ms = (fault_tick - last_hb) * TICK_MS
    print(f"heartbeat loss -> FAULT seen after {seen_ms:.0f} ms of sim time")
    measure("heartbeat_loss_to_fault_seen_ms_sim", seen_ms)
    # Every status before the timeout says ENABLED: no early trip.
    for s in rig.frames("CtrlStatus", last_hb):
        if (s.tick - last_hb) * TICK_MS < HOST_TIMEOUT_MS:
            assert s.frame["State"] == "ENABLED", (s.tick, s.frame.signals)
    assert HOST_TIMEOUT_MS <= seen_ms <= HOST_TIMEOUT_MS + STATUS_PERIOD_MS + 2 * TICK_MS
    assert rig.latest["CtrlStatus"]["FaultCode"] == "HOST_TIMEOUT"
    # Zero torque from the tick of the fault on (it is at most one status period before seen).
    rig.step(10)
    assert rig.max_abs_torque(fault_tick) == 0.0
    assert "ENABLED -> FAULT" in firmware.log()


def test_invalid_heartbeats_do_not_feed_the_watchdog(rig):
    """Only valid HostHeartbeat frames count: bad-CRC heartbeats and other frames do not. (Two
    bad ones: a third in the supervision window would end the session, the next test.)"""
    rig.boot()
    rig.enable()
    rig.heartbeat = False
    start = rig.tick
    n_bad = 0
    # Keep the bus busy with frames that must not count as a heartbeat: two bad-CRC heartbeats
    # and a valid NOP command every 50 ms.
    while rig.state() == "ENABLED" and rig.tick - start < HOST_TIMEOUT_MS // 2 + 60:
        if (rig.tick - start) % 40 == 0 and n_bad < 2:
            msg = rig.send("HostHeartbeat")
            msg.data[-1] ^= 0x5A
            n_bad += 1
        if (rig.tick - start) % 25 == 0:
            rig.command("NOP")
        rig.step()
    assert rig.state() == "FAULT", rig.status_summary()
    assert rig.latest["CtrlStatus"]["FaultCode"] == "HOST_TIMEOUT"
    seen_ms = (first_tick(rig, "FAULT", start) - start) * TICK_MS
    assert seen_ms <= HOST_TIMEOUT_MS + STATUS_PERIOD_MS + 2 * TICK_MS + 50  # last good hb < start
    diag = rig.fresh_diag()
    assert diag["RejBadCrc"] == n_bad


def test_a_burst_of_bad_heartbeats_ends_the_session_and_stops(rig, measure):
    """Bad-CRC heartbeats one after the other (a replaying or babbling node on the host's
    stream): the third failed frame in the window ends the host session and faults the enabled
    robot (MASQUERADE) in that cycle; zero torque from then on."""
    rig.boot()
    rig.enable()
    start = rig.tick
    for _ in range(3):
        msg = rig.send("HostHeartbeat")
        msg.data[-1] ^= 0x5A
        rig.step()
    rig.run_until(lambda r: r.state() == "FAULT", 40)
    fault_tick = first_tick(rig, "FAULT", start)
    st = rig.latest["CtrlStatus"]
    assert st["FaultCode"] == "MASQUERADE", rig.status_summary()
    measure("bad_heartbeat_burst_to_fault_seen_ms_sim", (fault_tick - start) * TICK_MS)
    sup = rig.fresh_page("SUPERVISION")
    assert str(sup["FaultStream"]) == "HOST" and str(sup["FaultCheck"]) == "CRC", sup.signals
    rig.step(5)
    assert rig.max_abs_torque(fault_tick + 1) == 0.0


def test_heartbeat_loss_while_moving_stops_then_faults(rig, firmware, measure):
    """MOVING (the plant as drives), heartbeat stops: STOPPING (controlled stop), then FAULT
    HOST_TIMEOUT and zero torque, the robot at rest."""
    rig.use_plant(substeps=1)  # 500 Hz plant: enough for a stop, half the cost in the VM
    rig.boot()
    rig.enable()
    rig.send("HostMoveGoal", {"X": 0.3, "Y": 0.0, "Theta": 0.0, "Duration": 0.0})
    rig.run_until(lambda r: r.state() == "MOVING", 300)  # the planner: ~110 ticks
    rig.step(40)  # under way
    assert rig.state() == "MOVING", rig.status_summary()
    v0 = float(rig.latest["CtrlTwist"]["Vx"]) if "CtrlTwist" in rig.latest else 0.0
    rig.heartbeat = False
    last_hb = rig.heartbeat_ticks[-1]
    rig.run_until(lambda r: r.state() == "FAULT", 600)
    stop_tick = first_tick(rig, "STOPPING", last_hb)
    fault_tick = first_tick(rig, "FAULT", last_hb)
    stop_ms = (stop_tick - last_hb) * TICK_MS
    print(f"moving at {v0:.3f} m/s: STOPPING seen {stop_ms:.0f} ms after the last heartbeat, "
          f"FAULT {(fault_tick - last_hb) * TICK_MS:.0f} ms")
    measure("heartbeat_loss_to_stopping_seen_ms_sim", stop_ms)
    measure("heartbeat_loss_to_fault_moving_ms_sim", (fault_tick - last_hb) * TICK_MS)
    assert HOST_TIMEOUT_MS <= stop_ms <= HOST_TIMEOUT_MS + STATUS_PERIOD_MS + 2 * TICK_MS
    assert rig.latest["CtrlStatus"]["FaultCode"] == "HOST_TIMEOUT"
    assert rig.latest["CtrlStatus"]["GoalStatus"] == "ABORTED"
    rig.step(10)
    assert rig.max_abs_torque(fault_tick) == 0.0
    tw = rig.latest["CtrlTwist"]
    assert abs(float(tw["Vx"])) < 0.02 and abs(float(tw["Vy"])) < 0.02, tw.signals
    assert "MOVING -> STOPPING" in firmware.log() and "STOPPING -> FAULT" in firmware.log()
