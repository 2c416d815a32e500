"""SIL: the firmware library against the plant, commanded over CAN only (short moves).

Each run here is a real lockstep simulation (firmware + drives + plant at 5 kHz); the moves are
shorter than the demo's so that the file stays well under a minute. Runs are shared between
tests through module fixtures.
"""
import math

import numpy as np
import pytest

from pcwsim.paper import TORQUE_LSB, metrics, window
from pcwsim.scenario import MoveSpec, plan_duration, run_move

GOAL = (0.4, 0.2, 0.0)
LIM_FW = {"tau_roll_max": 4.2}


def _requested(planned: float) -> float:
    """The planner's shortest safe duration rounded up to HostMoveGoal's 0.1 s, as the demo does:
    requested explicitly it is accepted as is, so a comparison runs one trajectory."""
    return math.ceil(planned * 10.0 - 1e-6) / 10.0


@pytest.fixture(scope="module")
def mtn_runs():
    duration = _requested(plan_duration("MTN", GOAL)[0])
    out = {}
    for comp in (True, False):
        out[comp] = run_move(MoveSpec(name=f"MTN-{1 if comp else 2}", scheme="MTN",
                                      compensation=comp, goal=GOAL, duration=duration,
                                      settle_s=0.5))
    return out


def test_move_reaches_the_goal(mtn_runs):
    run = mtn_runs[True]
    assert run.goal_status == "DONE"
    assert run.move_duration == pytest.approx(run.spec.duration, abs=1e-3)   # not stretched
    m = metrics(run)
    # MATH.md §4: the Coulomb dead band alone allows ~6 mm without integral action; the firmware
    # uses integral action, so the plant's true pose ends well inside a centimetre.
    assert m["final_pos_err_m"] < 0.01
    # the reference ends at the goal, and the plant's truth tracked it along the way
    ref_end = run.arrays["ref"][window(run)][-1]       # before DISABLE (then it holds the pose)
    assert np.allclose(ref_end, GOAL, atol=1e-4)
    assert m["max_pos_err_m"] < 0.05
    assert m["slip_time_s"] == 0.0          # mu = 0.6 and a planned move: no slip


def test_compensation_reduces_position_tracking_error(mtn_runs):
    on, off = metrics(mtn_runs[True]), metrics(mtn_runs[False])
    # the plant always has the resistances (74.5 N of rolling friction alone); without the
    # feed-forward the feedback has to build up that force from error
    assert on["rms_pos_err_m"] < 0.8 * off["rms_pos_err_m"]
    assert on["max_pos_err_m"] < off["max_pos_err_m"]


def test_mifdc_with_limits_keeps_every_joint_within_t_lim():
    # lowered roll limit + a payload the firmware does not know: the planner's feed-forward sits
    # at 80 % of T_lim and the feedback pushes past it, so the redistribution must act
    duration = _requested(plan_duration("MIFDC", GOAL, fw_params=LIM_FW)[0])
    spec = MoveSpec(name="MIF-lim", scheme="MIFDC", compensation=True, torque_limits=True,
                    goal=GOAL, duration=duration, settle_s=0.3, fw_params=LIM_FW,
                    plant_params={"m_payload": 60.0, "i_payload": 3.6})
    run = run_move(spec)
    m = metrics(run)
    assert run.goal_status == "DONE"
    assert run.move_duration == pytest.approx(duration, abs=1e-3)
    assert run.t_lim[0] == pytest.approx(4.2, abs=1e-5)   # the SET went through, read back
    assert m["limited_cycles"] > 0, "the redistribution never acted: the test would be vacuous"
    g = np.abs(run.arrays["gamma"])
    assert np.all(g <= run.t_lim + TORQUE_LSB / 2)
    assert m["limit_violation_samples"] == 0


def test_firmware_odometry_agrees_with_plant_truth_without_slip(mtn_runs):
    # no slip: the least-squares odometry from the drives' quantised encoder states must follow
    # the plant's true pose; the CtrlPose telemetry carries the same pose at 0.2 mm resolution
    run = mtn_runs[True]
    a = run.arrays
    w = window(run)
    drift = np.hypot(*(a["odom"][w, :2] - a["pose"][w, :2]).T)
    assert drift.max() < 0.005
    rows = run.telemetry["CtrlPose"]
    tp = np.array([r[0] for r in rows])
    xp = np.array([[float(r[1]["X"]), float(r[1]["Y"])] for r in rows])
    # a frame sent in the cycle starting at t carries the pose of that cycle's step, which the
    # per-cycle record stamps t + one period
    k = np.searchsorted(a["t"], tp + 0.002 - 1e-9)
    assert np.abs(xp - a["odom"][k, :2]).max() <= 1e-4 + 1e-6
