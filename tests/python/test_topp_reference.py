"""The firmware's time-optimal planner (pcw_topp, float32, through pcwffi.core) against the
independent reference (pcwsim.reference.topp: the same problem stated directly, each grid
point's LP solved by HiGHS, the steering angles integrated by scipy).

The C planner's grid is an input of the reference (the grid is a choice of the method; the
constraints and the passes are what is compared).
"""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from pcwffi import core as native
from pcwsim.reference import topp
from pcwsim.reference.params import Params

# MIF-fast's firmware parameters (pcwsim.paper.FAST_FW) and a plainer set
FAST = Params(plan_mode=1.0, com_height=0.25, mu=0.44, plan_margin=1.0, friction_circle=1.0).as_float32()
PLAIN = Params(plan_mode=1.0, com_height=0.25, plan_margin=0.85).as_float32()
FIG5 = ((0.0, 0.0, 0.0), (2.0, 1.0, 0.0), (0.0, 0.0, 0.0, 0.0))
REL = 0.005  # durations within 0.5 % (float32 LPs vs HiGHS in float64, phi by RK2 vs RK45)


def both(p, start, goal, phi0):
    c = native.topp_plan(start, goal, phi0, params=p)
    assert c.fail == "NONE", c.fail
    r = topp.plan(p, start, goal, phi0, c.s)
    return c, r


@pytest.mark.parametrize("p", [FAST, PLAIN], ids=["fast", "plain"])
def test_fig5_duration_matches_the_reference(p):
    c, r = both(p, *FIG5)
    assert abs(c.duration / r.duration - 1.0) < REL, (c.duration, r.duration)
    # the speed profile too, point by point (m/s)
    assert np.max(np.abs(c.v - np.sqrt(r.x))) < 0.02
    # the steering angles of the firmware's grid against scipy's integration
    start, dq, _ = topp.path(FIG5[0], FIG5[1], p)
    assert np.max(np.abs(c.phi - topp.steering(p, start, dq, c.s, FIG5[2]))) < 5e-3


def test_fig5_plan_is_feasible_in_the_reference_set():
    """Every segment's (u_i, x_i) of the firmware's plan is inside the reference's feasible set at
    its grid point (limits relaxed by 0.5 % for float32)."""
    p = FAST
    c = native.topp_plan(*FIG5, params=p)
    x = c.v ** 2
    u = np.diff(x) / (2.0 * np.diff(c.s))
    for i in range(len(c.s) - 1):
        assert topp.feasible(p, FIG5[0], FIG5[1], c.phi[i], c.s[i], u[i], x[i], tol=0.005), i


def test_issue_bound_without_jerk_and_lift_margin():
    """The issue's independent bound for the Fig. 5 move (friction circle at 0.85 mu Q_i, load
    transfer with the centre of mass 0.25 m up, no jerk limit): 1.52 s. The reference with the
    lift margin off and a 64-gon reproduces it; the firmware's choices (16-gon, 30 % lift margin,
    jerk 40 m/s^3) cost the rest."""
    q, k = topp.Q_MIN, topp.POLY
    try:
        topp.Q_MIN, topp.POLY = 0.0, 64
        c = native.topp_plan(*FIG5, params=PLAIN)
        r = topp.plan(PLAIN.with_(plan_jerk=1e6), *FIG5, c.s)
    finally:
        topp.Q_MIN, topp.POLY = q, k
    assert 1.49 < r.duration < 1.55, r.duration


def test_load_transfer_slows_the_move():
    c_lt, _ = both(PLAIN, *FIG5)
    c_st, r_st = both(PLAIN.with_(load_transfer=0.0), *FIG5)
    assert abs(c_st.duration / r_st.duration - 1.0) < REL
    assert c_st.duration < c_lt.duration - 0.1


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-1.0, 1.0),
       st.lists(st.floats(-3.1, 3.1), min_size=4, max_size=4))
def test_random_moves_match_the_reference(dx, dy, dth, phi0):
    if np.hypot(dx, dy) + abs(dth) * 0.239 < 0.05:
        return
    c, r = both(PLAIN, (0.1, -0.2, 0.3), (0.1 + dx, -0.2 + dy, 0.3 + dth), phi0)
    assert abs(c.duration / r.duration - 1.0) < 0.01, (c.duration, r.duration)
