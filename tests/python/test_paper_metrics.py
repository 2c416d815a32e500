"""The demo's metrics on synthetic records with known answers (no simulation needed)."""
import json

import numpy as np
import pytest

from pcwsim.paper import (RUN_ORDER, TORQUE_LSB, fast_table, limit_table, markdown_fast_table,
                          markdown_limit_table, markdown_table, metrics,
                          reversals, table)
from pcwsim.scenario import MoveRun, MoveSpec, torque_limits

DT = 0.002


def _run(gamma, ref, pose, slipping=None, delivered=None, t_lim=None, duration=1.0, settle=0.2):
    n = len(gamma)
    t = (np.arange(n) + 1) * DT
    arrays = {
        "t": t, "gamma": np.asarray(gamma, float), "ref": np.asarray(ref, float),
        "pose": np.asarray(pose, float),
        "slipping": np.zeros((n, 4), bool) if slipping is None else slipping,
        "delivered": np.ones(n) if delivered is None else delivered,
        "limited": np.zeros(n, int),
    }
    return MoveRun(spec=MoveSpec(name="x", goal=(1.0, 0.0, 0.0), settle_s=settle),
                   arrays=arrays, telemetry={}, fw_params={},
                   t_lim=np.tile([10.0, 4.0], 4) if t_lim is None else t_lim,
                   t_goal=0.0, t_start=0.0, t_end=duration, move_duration=duration,
                   goal_status="DONE", final_state="IDLE", frames=[], sim_time_s=t[-1])


def test_tracking_errors_against_truth():
    n = 600                                     # 1.2 s = move + settle
    ref = np.zeros((n, 3))
    ref[:, 0] = np.linspace(0, 1, n)
    pose = ref.copy()
    pose[:, 1] += 0.003                         # 3 mm lateral error all along
    pose[:, 2] += 0.01
    m = metrics(_run(np.zeros((n, 8)), ref, pose))
    assert m["rms_pos_err_m"] == pytest.approx(0.003)
    assert m["max_pos_err_m"] == pytest.approx(0.003)
    assert m["rms_theta_err_rad"] == pytest.approx(0.01)
    assert m["final_pos_err_m"] == pytest.approx(0.003)   # goal (1, 0), truth (1, 0.003)
    assert m["window_s"] == pytest.approx(1.2)


def test_torque_ratio_violations_and_total_variation():
    n = 600                                      # exactly the window (move 1 s + settle 0.2 s)
    g = np.zeros((n, 8))
    g[::2, 1] = 1.0                              # joint phi1 toggles 0, 1, 0, 1 ...
    g[300, 0] = 10.0 + TORQUE_LSB / 4            # at the limit within rounding: not a violation
    g[301, 0] = 10.5                             # a real violation
    m = metrics(_run(g, np.zeros((n, 3)), np.zeros((n, 3))))
    assert m["max_torque_ratio"] == pytest.approx(1.05)
    assert m["limit_violation_samples"] == 1
    # toggling by 1 N m every cycle: |dG| = 1 per cycle on phi1, plus the roll spike: up to
    # 10.00125, on to 10.5, back to 0
    expected = ((n - 1) * 1.0 + 10.5 + 10.5) / ((n - 1) * DT)
    assert m["torque_tv_nm_per_s"] == pytest.approx(expected)


def test_slip_time_and_delivered():
    n = 600
    slip = np.zeros((n, 4), bool)
    slip[100:150, 2] = True
    slip[120:130, 3] = True                      # overlapping: counted once
    deliv = np.ones(n)
    deliv[200] = 0.4
    m = metrics(_run(np.zeros((n, 8)), np.zeros((n, 3)), np.zeros((n, 3)), slip, deliv))
    assert m["slip_time_s"] == pytest.approx(50 * DT)
    assert m["min_delivered"] == pytest.approx(0.4)


def test_torque_limits_from_firmware_parameters():
    fw = {"m_wheel": 0.65, "m_fork": 2.0, "m_base": 29.0, "g": 9.81, "payload_mass": 0.0,
          "mu": 0.6, "r": 0.055, "b": 0.02, "tau_roll_max": 20.0, "tau_steer_max": 10.0}
    t = torque_limits(fw)
    assert t[0] == pytest.approx(10.25, abs=0.01)     # MATH.md §5: mu Q r
    assert t[1] == pytest.approx(3.73, abs=0.01)      # mu Q b
    fw["tau_roll_max"] = 4.2
    assert torque_limits(fw)[0::2] == pytest.approx([4.2] * 4)


def test_tables_list_every_run():
    r = {k: 0.0 for k in ("rms_pos_err_m", "max_pos_err_m", "rms_theta_err_rad",
                          "final_pos_err_m", "max_torque_ratio", "torque_tv_nm_per_s",
                          "min_delivered", "slip_time_s", "duration_s")}
    r["limit_violation_samples"] = 0
    lim = {"violations": 0, "max_ratio": 0.0, "reversals": 0, "scaled_cycles": 0, "min_delivered": 1.0,
           "force_error_max_n": 0.0, "dir_error_max_n": 0.0, "guard_clamps": 0, "rms_pos_mm": 0.0,
           "max_pos_mm": 0.0, "rms_theta_mrad": 0.0, "final_pos_mm": 0.0, "aborted": False,
           "payload_kg": 0.0}
    fast = {"friction_use_max": 0.0}
    res = {name: dict(r, **lim, **fast) for name in RUN_ORDER}
    txt = table(res) + limit_table(res) + fast_table(res)
    md = markdown_table(res) + markdown_limit_table(res) + markdown_fast_table(res)
    for name in RUN_ORDER:
        assert name in txt and f"| {name} |" in md
    json.dumps(res)


def test_reversals_count_alternating_torque_steps_only():
    g = np.zeros((10, 8))
    g[1::2, 0] = 0.2                 # 0, 0.2, 0, 0.2 ...: every step reverses, 0.2 N m each
    g[:, 1] = np.linspace(0, 5, 10)  # a steady ramp: no reversal
    g[::2, 2] = 0.02                 # alternating, but steps below 0.05 N m: not counted
    assert reversals(g) == 8
