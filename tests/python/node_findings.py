"""Issue 9's findings, measured on the SIL firmware as a black-box client on the wire would
(protocol version 1 host: no session). Run from the repo root with the venv:

    .venv/bin/python tests/python/node_findings.py
"""
from __future__ import annotations

import json
import sys

sys.path[:0] = ["host_sim", "protocol", "tools"]

import pcwproto  # noqa: E402
from pcwsim.sil import SilRunner  # noqa: E402


def boot(host_heartbeat=True):
    r = SilRunner(keep_frames=False, host_heartbeat=host_heartbeat)
    rec = []
    r.on_frame = lambda fr: rec.append(fr) if fr.src == "host" else None
    r.wait_for(lambda s: s.state() == "IDLE", 1.0, "IDLE")
    r.run(0.2)
    return r, rec


def names(rec):
    out = []
    for fr in rec:
        name = pcwproto.message(fr.can_id).name
        sig = pcwproto.message(fr.can_id).decode(fr.data)
        out.append((name, sig, fr))
    return out


def replay():
    r, rec = boot()
    r.command("ENABLE", "MIFDC", True, True)
    r.wait_for(lambda s: s.state() == "ENABLED", 1.0, "ENABLED")
    r.move_goal(0.05, 0.0, 0.0)
    r.wait_for(lambda s: s.info.goal_status_name == "DONE", 10.0, "DONE")
    r.command("DISABLE")
    r.wait_for(lambda s: s.state() == "IDLE", 1.0, "IDLE")
    i = r.param_index("app_stop_settle")
    r.param("SET", i, 300.0)
    r.param("SET", i, 200.0)
    r.host.heartbeat = False
    frames = names(rec)
    hb = [f for n, s, f in frames if n == "HostHeartbeat"][-3:]
    enable = next(f for n, s, f in frames if n == "HostCommand" and s["Command"] == "ENABLE")
    goal = next(f for n, s, f in frames if n == "HostMoveGoal")
    setp = next(f for n, s, f in frames if n == "HostParamRequest" and s["Op"] == "SET"
                and s["Value"] == 300.0)
    disable = next(f for n, s, f in frames if n == "HostCommand" and s["Command"] == "DISABLE")
    res = {"enable_accepted": 0, "goal_accepted": 0, "param_set_applied": 0, "tries": 5}
    for k in range(5):
        r.run(0.3 + 0.1 * k)                       # silence longer than host_timeout
        for f in hb:
            r.send_raw(f.can_id, f.data)
            r.run(0.05)
        r.send_raw(enable.can_id, enable.data)
        r.run(0.02)
        if r.state() == "ENABLED":
            res["enable_accepted"] += 1
            r.send_raw(goal.can_id, goal.data)
            r.run(0.02)
            if r.info.goal_status_name in ("ACCEPTED", "STRETCHED") or r.state() == "MOVING":
                res["goal_accepted"] += 1
            r.run(0.3)
        r.send_raw(disable.can_id, disable.data)
        r.run(0.3)
        r.host.heartbeat = True
        r.command("CLEAR_FAULT")
        r.run(0.1)
        r.host.heartbeat = False
        r.run(0.3)
        r.send_raw(setp.can_id, setp.data)
        r.run(0.05)
        if abs(_param(r, i) - 300.0) < 1e-3:
            res["param_set_applied"] += 1
        r.host.heartbeat = True
        try:                      # the replay may have put the legit host out of sequence
            r.param("GET", i)
        except TimeoutError:
            pass
        r.param("SET", i, 200.0)
        r.host.heartbeat = False
    return res


def _param(r, i):
    import ctypes
    v = ctypes.c_float()
    r.fw.lib.pcw_sil_param_get.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.POINTER(ctypes.c_float)]
    r.fw.lib.pcw_sil_param_get(r.fw._inst, i, ctypes.byref(v))
    return v.value


def masquerade(roll_vel=8.0, seconds=3.0):
    r, _ = boot()
    r.command("ENABLE", "MIFDC", True, True)
    r.wait_for(lambda s: s.state() == "ENABLED", 1.0, "ENABLED")
    r.run(0.1)
    fid = pcwproto.message("Drive1State").frame_id
    state = {"last": None}

    def watch(fr):
        if fr.can_id == fid and fr.src == "drv":
            state["last"] = fr.data[-2] >> 4
    r.on_frame = watch
    r.run(0.01)
    import pcwsim.sil as sil
    t_lim = [min(20.0, 0.6 * (0.65 + 2 + 29) * 9.81 * 0.055), min(10.0, 0.6 * (0.65 + 2 + 29) * 9.81 * 0.02)] * 4
    rej0 = r.info.rejects[1]
    at_lim = 0
    n = int(seconds / r.period_s)
    fault_t = None
    max_ratio = 0.0
    for k in range(n):
        c = (state["last"] + 1) % 16
        phi = 0.0
        data = pcwproto.encode_data("Drive1State", {"SteerAngle": phi, "RollVel": roll_vel,
                                                    "SteerVel": 0.0, "DriveStatus": "OK"}, c)
        r._pending_drive_states.insert(0, (fid, data))
        r.cycle()
        tq = list(r.info.torque)
        ratio = max(abs(t) / l for t, l in zip(tq, t_lim))
        max_ratio = max(max_ratio, ratio)
        if ratio > 0.99:
            at_lim += 1
        if fault_t is None and r.state() not in ("ENABLED", "MOVING", "STOPPING"):
            fault_t = k * r.period_s
    return {"real_drive_rejected_bad_counter": r.info.rejects[1] - rej0,
            "cycles_at_T_lim": at_lim, "seconds_at_T_lim": at_lim * r.period_s,
            "max_torque_over_T_lim": round(max_ratio, 3),
            "state_after": r.state(), "fault_after": int(r.info.fault),
            "time_to_fault_s": fault_t}


def roll_rate():
    r, _ = boot()
    r.command("ENABLE", "MIFDC", True, True)
    r.wait_for(lambda s: s.state() == "ENABLED", 1.0, "ENABLED")
    fid = pcwproto.message("Drive1State").frame_id
    rej0 = r.info.rx_rejects
    # replace the real drive 1's frame by one with 65 rad/s (same counter, so no masquerade)
    for k in range(5):
        r.cycle()
        new = []
        for cid, data in r._pending_drive_states:
            if cid == fid:
                data = pcwproto.encode_data("Drive1State", {"SteerAngle": 0.0, "RollVel": 65.0,
                                                            "SteerVel": 0.0, "DriveStatus": "OK"},
                                            data[-2] >> 4)
            new.append((cid, data))
        r._pending_drive_states = new
    r.cycle()
    return {"rejects": r.info.rx_rejects - rej0, "state": r.state(), "fault": int(r.info.fault)}


def flood(n=40):
    r, _ = boot()
    i = r.param_index("app_stop_settle")
    seen = len(r.rec.telemetry.get("CtrlParamResponse", []))
    for k in range(n):
        fid, data = r.codec.encode("HostParamRequest", {"Op": "SET", "Field": "VALUE",
                                                        "Index": i, "Value": 100.0 + k})
        r.send_raw(fid, data)
    r.run(0.2)
    resp = r.rec.telemetry.get("CtrlParamResponse", [])[seen:]
    results = [str(s["Result"]) for _, s in resp]
    st = r.fw.status()
    # RX ring overflow: 100 frames in one cycle
    ov0 = st.rx_overflows
    for k in range(100):
        fid, data = r.codec.encode("HostParamRequest", {"Op": "GET", "Field": "VALUE",
                                                        "Index": i, "Value": 0.0})
        r.send_raw(fid, data)
    r.run(0.1)
    diag_names = {str(s["Page"]) for _, s in r.rec.telemetry.get("CtrlDiag", [])}
    return {"requests": n, "applied_value": _param(r, i), "answers": len(resp),
            "ok": results.count("OK"), "busy": results.count("BUSY"),
            "unanswered": n - len(resp), "rx_overflows_internal": r.fw.status().rx_overflows - ov0,
            "rx_overflow_on_bus": any("RxOverflow" in str(s) for _, s in r.rec.telemetry.get("CtrlDiag", [])),
            "diag_pages": sorted(diag_names)}


def validation():
    r, _ = boot()
    out = {}
    for label, sets in [("kv_dt_2", {"kv_x": 1000.0}), ("tau_roll_max_200", {"tau_roll_max": 200.0}),
                        ("all_gains_0", {f"{g}_{a}": 0.0 for g in ("ki", "kp", "kv")
                                         for a in ("x", "y", "theta")}),
                        ("host_timeout_10s", {"app_host_timeout": 10000.0})]:
        r2, _ = boot()
        res = [r2.param("SET", r2.param_index(k), v)[0] for k, v in sets.items()]
        out[label] = "accepted" if all(x == "OK" for x in res) else f"refused {res}"
    return out


if __name__ == "__main__":
    print(json.dumps({"replay": replay(), "masquerade": {v: masquerade(v) for v in (8.0, 20.0, 40.0)}, "roll_rate_65": roll_rate(),
                      "flood": flood(), "validation": validation()}, indent=1))
