"""Reference trajectory and planner (MATH.md §5, §7)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from pcwsim.reference import distribution as dist, trajectory as tr
from pcwsim.reference.params import Params

P = Params()


def test_profile_boundary_conditions_and_peaks():
    for tau, want in ((0.0, 0.0), (1.0, 1.0)):
        s, s1, s2, s3 = tr.s_profile(tau)
        assert s == want and s1 == 0.0 and s2 == 0.0 and s3 == 0.0
    t = np.linspace(0, 1, 200001)
    s, s1, s2, _ = tr.s_profile(t)
    assert np.all(s1 >= -1e-9) and np.all(np.diff(s) >= -1e-13)  # monotone up to rounding
    assert np.isclose(np.abs(s2).max(), tr.S2_MAX, rtol=1e-9)
    assert np.isclose(s1.max(), tr.S1_MAX, rtol=1e-12)
    # Derivatives against finite differences.
    h = 1e-6
    for tau in (0.1, 0.37, 0.5, 0.81):
        a, b = tr.s_profile(tau + h), tr.s_profile(tau - h)
        c = tr.s_profile(tau)
        for k in range(3):
            assert np.isclose((a[k] - b[k]) / (2 * h), c[k + 1], rtol=1e-6, atol=1e-6)


@settings(max_examples=100, deadline=None)
@given(st.tuples(*[st.floats(-5, 5)] * 3), st.tuples(*[st.floats(-5, 5)] * 3), st.floats(0.2, 10))
def test_eval_ends_hold_and_theta_is_literal(start, goal, T):
    traj = tr.Trajectory(start, goal, T)
    for t, want in ((-1.0, start), (0.0, start), (T, goal), (T + 3.0, goal)):
        x, v, a = traj.eval(t)
        np.testing.assert_allclose(x, want, atol=1e-12)
        np.testing.assert_allclose(v, 0.0, atol=1e-12)
        np.testing.assert_allclose(a, 0.0, atol=1e-12)
    x, _, _ = traj.eval(T / 2)
    np.testing.assert_allclose(x, 0.5 * (np.array(start) + np.array(goal)), atol=1e-12)


def test_planner_finds_the_shortest_safe_duration(capsys):
    start, goal, phi0 = (0.0, 0.0, 0.0), (2.0, 1.0, 0.0), np.zeros(4)
    T = tr.plan_duration(P, start, goal, phi0)
    ok, worst = tr.check(P, tr.Trajectory(start, goal, T), phi0)
    ok_short, worst_short = tr.check(P, tr.Trajectory(start, goal, T * (1 - 1.5 * tr.REL_TOL)), phi0)
    with capsys.disabled():   # shown in `make test`
        print(f"\n[reference] planned 2 m x 1 m from radial wheels: T = {T:.3f} s (worst use {worst:.3f}; "
              f"{T * (1 - 1.5 * tr.REL_TOL):.3f} s uses {worst_short:.3f}); mu g bound "
              f"{tr.accel_lower_bound(P, start, goal):.3f} s")
    assert ok and not ok_short
    assert T >= tr.accel_lower_bound(P, start, goal)
    # Peak planar acceleration of the plan within margin * mu * g.
    d = math.hypot(2.0, 1.0)
    assert d * tr.S2_MAX / T ** 2 <= P.plan_margin * P.mu * P.g * (1 + 1e-12)


def test_planner_pure_rotation_and_zero_move():
    assert tr.plan_duration(P, (1.0, 1.0, 0.5), (1.0, 1.0, 0.5), np.zeros(4)) == 0.0
    T = tr.plan_duration(P, (0.0, 0.0, 0.0), (0.0, 0.0, math.pi), np.zeros(4), dist.Scheme.MTN)
    assert tr.check(P, tr.Trajectory((0, 0, 0), (0, 0, math.pi), T), np.zeros(4), dist.Scheme.MTN)[0]
    assert T >= tr.T_MIN


def test_planner_reports_infeasible():
    with pytest.raises(ValueError):
        tr.plan_duration(P.with_(plan_t_max=0.5), (0.0, 0.0, 0.0), (5.0, 0.0, 0.0), np.zeros(4))
