"""pcw-fw over vcan: issue 9's findings on the real process (the C tests in
tests/c/app/test_app_findings.c cover every case; these show the same on the bus, in sim time).

- a recording of a host's frames replayed after the host went silent: nothing accepted;
- a second sender on a drive's ID (its own in-sequence counters, every cycle): MASQUERADE
  within a few cycles, zero torque;
- 40 parameter SETs in one cycle: one applied, the rest BUSY, every request answered or counted.
"""

from __future__ import annotations

import pcwproto

from fwharness import PERIOD_US, encode

TICK_MS = PERIOD_US / 1000.0
HOST_TIMEOUT_MS = 250


def test_replay_after_silence_is_rejected(rig, measure):
    rig.boot()
    start = rig.tick
    rig.enable()
    rig.command("DISABLE")
    rig.run_until(lambda r: r.state() == "IDLE", 40)
    recording = [m for t, m in rig.host_sent if t >= start]
    recording += [m for _, m in rig.host_sent if m.arbitration_id == 0x080][-5:]
    # The host goes silent (and away: nobody opens a new session); the controller's host
    # timeout closes its session.
    rig.heartbeat = False
    rig.is_host = False
    rig.step(int(HOST_TIMEOUT_MS / TICK_MS) + 20)
    assert rig.key is None, "the silent host's session was not closed"
    before = rig.fresh_diag()
    replay_from = rig.tick
    # The attacker replays the recording: heartbeats, ENABLE, a goal's worth of frames.
    for msg in recording:
        rig.send_raw(msg)
        rig.step()
    rig.step(30)
    after = rig.fresh_diag()
    n = len(recording)
    rejected = after["RejTotal"] - before["RejTotal"]
    print(f"replayed {n} recorded host frames after {HOST_TIMEOUT_MS + 20 * TICK_MS:.0f} ms of "
          f"silence: {rejected} rejected (NO_SESSION {after['RejNoSession'] - before['RejNoSession']})")
    measure("replay_after_silence_frames", n)
    measure("replay_after_silence_rejected", rejected)
    assert rejected == n, (before, after)
    assert all(str(s.frame["State"]) == "IDLE" for s in rig.frames("CtrlStatus", replay_from))
    assert rig.max_abs_torque(replay_from) == 0.0


def test_masquerading_drive_faults(rig, measure):
    rig.boot()
    rig.enable()
    start = rig.tick
    counter = pcwproto.CounterSender(7)
    # One extra Drive1State per cycle with its own in-sequence counter, sent before the real one.
    while rig.state() == "ENABLED" and rig.tick - start < 60:
        rig.send_raw(encode("Drive1State", {"SteerAngle": 0.0, "RollVel": 0.0, "SteerVel": 0.0,
                                            "DriveStatus": "OK"}, counter.next()))
        rig.step()
    st = rig.fresh_status()
    assert st["State"] == "FAULT" and st["FaultCode"] == "MASQUERADE", rig.status_summary()
    fault_tick = next(s.tick for s in rig.frames("CtrlStatus", start) if str(s.frame["State"]) == "FAULT")
    measure("masquerade_to_fault_seen_ms_sim", (fault_tick - start) * TICK_MS)
    sup = rig.fresh_page("SUPERVISION")
    assert str(sup["FaultStream"]) == "DRIVE1", sup.signals
    assert int(sup["Masquerades"]) >= 1
    rig.step(3)
    assert rig.max_abs_torque(fault_tick + 1) == 0.0


def test_parameter_flood_is_answered_busy_and_counted(rig, measure):
    rig.boot()
    # SET parameter 0 to the value it has (any index would do; this one needs no name table).
    rig.send("HostParamRequest", {"Op": "GET", "Field": "VALUE", "Index": 0, "Value": 0.0})
    rig.run_until(lambda r: "CtrlParamResponse" in r.latest, 20)
    value = float(rig.latest["CtrlParamResponse"]["Value"])
    rig.step(int(pcwproto.min_gap_s("HostParamRequest") * 1e3 / TICK_MS) + 2)
    first = rig.tick
    for _ in range(40):
        rig.send("HostParamRequest", {"Op": "SET", "Field": "VALUE", "Index": 0, "Value": value})
    rig.step(60)
    answers = [s.frame for s in rig.frames("CtrlParamResponse", first)]
    results = [str(a["Result"]) for a in answers]
    page = rig.fresh_page("PARAM")
    rx = rig.fresh_page("RX")
    busy, unanswered = int(page["ParamBusy"]), int(page["ParamUnanswered"])
    print(f"40 SETs in one cycle: {len(answers)} answered ({results.count('OK')} OK, "
          f"{results.count('BUSY')} BUSY), BUSY counted {busy}, unanswered counted {unanswered}, "
          f"RX overflows {int(rx['RxOverflows'])}")
    measure("param_flood_answered", len(answers))
    measure("param_flood_busy_counted", busy)
    measure("param_flood_unanswered_counted", unanswered)
    assert int(rx["RxOverflows"]) == 0
    assert results.count("OK") == 1
    assert busy == 39
    assert len(answers) + unanswered == 40
    assert all(r in ("OK", "BUSY") for r in results), results
