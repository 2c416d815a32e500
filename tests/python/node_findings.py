"""Issue 9's findings, measured on the SIL firmware as a black-box attacker on the wire would.

Protocol 2 (this file): the legitimate host is the project's host node (pcwproto.node, inside
pcwsim.sil's host), the attacker sends bytes it recorded or made up. Run from the repo root:

    .venv/bin/python tests/python/node_findings.py

The BEFORE numbers (protocol 1, no session) came from this file's first version on the
unchanged tree: `git show ede6031:tests/python/node_findings.py`, run in a checkout of ede6031
(firmware/app/README.md, "Issue 9: before and after", has both).
"""
from __future__ import annotations

import json
import sys

sys.path[:0] = ["host_sim", "protocol", "tools"]

import pcwproto  # noqa: E402
from pcwsim.sil import SilRunner  # noqa: E402

DRIVING = ("ENABLED", "MOVING", "STOPPING")


def boot(host_heartbeat=True):
    r = SilRunner(keep_frames=False, host_heartbeat=host_heartbeat)
    rec = []
    r.on_frame = lambda fr: rec.append(fr) if fr.src == "host" else None
    r.wait_for(lambda s: s.state() == "IDLE" and s.host.session_open, 1.0, "IDLE + session")
    r.run(0.2)
    return r, rec


def names(rec):
    return [(pcwproto.message(fr.can_id).name, fr) for fr in rec]


def _rejects(r):
    return r.fw.status().rx_rejects


def replay():
    """Record a whole session (heartbeats, ENABLE, a goal, DISABLE, parameter SETs), then replay
    it: (a) after a silence longer than the host timeout, nobody else on the bus; (b) after the
    legitimate host came back with a new session; (c) within the recorded session itself, after
    a short silence (old frames of a live session)."""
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
    frames = names(rec)
    script = [f for n, f in frames if n in ("HostHeartbeat", "HostCommand", "HostMoveGoal",
                                            "HostParamRequest")]

    def attack(tries, silence):
        out = {"tries": tries, "frames_per_try": len(script), "accepted_frames": 0,
               "enabled": 0, "moved": 0, "param_applied": 0}
        for k in range(tries):
            r.run(silence + 0.1 * k)
            before = _rejects(r)
            for f in script:
                r.send_raw(f.can_id, f.data)
                r.cycle()
                if r.state() in DRIVING:
                    out["enabled"] += 1
                if r.info.goal_status_name in ("ACCEPTED", "STRETCHED") or r.state() == "MOVING":
                    out["moved"] += 1
            r.run(0.05)
            out["accepted_frames"] += len(script) - (_rejects(r) - before) % 256
            if abs(r.fw.param_get(i) - 300.0) < 1e-3:
                out["param_applied"] += 1
            if r.state() not in ("IDLE",):
                r.host.heartbeat = True
                r.command("CLEAR_FAULT")
                r.run(0.2)
        return out

    # (a) the host leaves (no heartbeat, no new session): the controller's host timeout closes
    # the recorded session; then the attacker replays.
    r.host.heartbeat = False
    res = {"after_host_timeout_no_host": attack(5, 0.3)}
    # (b) the host is back with a new session; the attacker replays the old one into it.
    r.host.heartbeat = True
    r.wait_for(lambda s: s.host.session_open, 1.0, "new session")
    r.run(0.2)
    opened = r.info.session_seq if hasattr(r.info, "session_seq") else None
    res["into_a_new_session"] = attack(5, 0.0)
    res["sessions_opened_by_the_host"] = opened
    return res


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
    t_lim = [min(20.0, 0.6 * (0.65 + 2 + 29) * 9.81 * 0.055),
             min(10.0, 0.6 * (0.65 + 2 + 29) * 9.81 * 0.02)] * 4
    at_lim = 0
    n = int(seconds / r.period_s)
    fault_t = None
    max_ratio = 0.0
    for k in range(n):
        # one in-sequence frame per cycle, before the real drive's (which then repeats it)
        c = (state["last"] + 1) % 16
        data = pcwproto.encode_data("Drive1State", {"SteerAngle": 0.0, "RollVel": roll_vel,
                                                    "SteerVel": 0.0, "DriveStatus": "OK"}, c)
        r.inject_before_drives(fid, data)
        r.cycle()
        tq = list(r.info.torque)
        ratio = max(abs(t) / lim for t, lim in zip(tq, t_lim))
        max_ratio = max(max_ratio, ratio)
        if ratio > 0.99:
            at_lim += 1
        if fault_t is None and r.state() not in DRIVING:
            fault_t = (k + 1) * r.period_s
            break
    st = r.fw.status()
    return {"cycles_at_T_lim": at_lim, "max_torque_over_T_lim": round(max_ratio, 3),
            "state_after": r.state(), "fault_after": int(st.fault),
            "time_to_fault_s": fault_t, "masquerades": int(st.masquerades)}


def roll_rate():
    r, _ = boot()
    r.command("ENABLE", "MIFDC", True, True)
    r.wait_for(lambda s: s.state() == "ENABLED", 1.0, "ENABLED")
    fid = pcwproto.message("Drive1State").frame_id

    def edit(can_id, data):
        if can_id != fid:
            return data
        return pcwproto.encode_data("Drive1State", {"SteerAngle": 0.0, "RollVel": 65.0,
                                                    "SteerVel": 0.0, "DriveStatus": "OK"},
                                    data[-2] >> 4)
    for k in range(5):
        r.replace_drive_states(edit)
        r.cycle()
        if r.state() not in DRIVING:
            break
    st = r.fw.status()
    return {"cycles": k + 1, "state": r.state(), "fault": int(st.fault),
            "implausible": int(st.implausible)}


def flood(n=40):
    r, _ = boot()
    i = r.param_index("app_stop_settle")
    seen = len(r.rec.telemetry.get("CtrlParamResponse", []))
    st0 = r.fw.status()
    for k in range(n):
        fid, data, _ = r.host.proto.encode("HostParamRequest", {"Op": "SET", "Field": "VALUE",
                                                                "Index": i, "Value": 100.0 + k})
        r.send_raw(fid, data)
    r.run(0.2)
    resp = r.rec.telemetry.get("CtrlParamResponse", [])[seen:]
    results = [str(s["Result"]) for _, s in resp]
    st = r.fw.status()
    diag = {str(s["Page"]): s for _, s in r.rec.telemetry.get("CtrlDiag", [])}
    return {"requests": n, "applied_value": r.fw.param_get(i), "answers": len(resp),
            "ok": results.count("OK"), "busy": results.count("BUSY"),
            "busy_counted": int(st.param_busy - st0.param_busy),
            "unanswered_counted": int(st.param_unanswered - st0.param_unanswered),
            "rx_overflows": int(st.rx_overflows - st0.rx_overflows),
            "on_the_bus": {p: dict(diag[p]) for p in ("PARAM", "RX") if p in diag}}


def validation():
    out = {}
    refusals = pcwproto.message("CtrlDiag").get_signal_by_name("ParamRefusal").choices
    for label, sets in [("kv_dt_2", {"kv_x": 1000.0}), ("tau_roll_max_200", {"tau_roll_max": 200.0}),
                        ("all_gains_0", {f"{g}_{a}": 0.0 for g in ("ki", "kp", "kv")
                                         for a in ("x", "y", "theta")}),
                        ("host_timeout_10s", {"app_host_timeout": 10000.0})]:
        r2, _ = boot()
        res = []
        for k, v in sets.items():
            result, _ = r2.param("SET", r2.param_index(k), v)
            res.append(result if result == "OK" else
                       f"{result} {refusals[r2.fw.status().refusal]}")
        out[label] = "accepted" if all(x == "OK" for x in res) else f"refused {res}"
    return out


if __name__ == "__main__":
    print(json.dumps({"protocol": pcwproto.PROTOCOL_VERSION, "replay": replay(),
                      "masquerade": {v: masquerade(v) for v in (8.0, 20.0, 40.0)},
                      "roll_rate_65": roll_rate(), "flood": flood(),
                      "validation": validation()}, indent=1, default=str))
