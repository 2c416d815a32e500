"""Reference wheel-ground interaction and non-slip checks (MATH.md §4, §5, §8)."""
import numpy as np
from hypothesis import given, settings, strategies as st

from pcwsim.reference import ground, kinematics as kin, nonslip
from pcwsim.reference.params import Params, patch_radius
from pcwsim.reference.testing import payloads, phis, twists

P = Params()
SET = settings(max_examples=200, deadline=None)


def test_table_one_derived_numbers():
    assert np.isclose(P.Q, 310.49, atol=0.005)
    assert np.isclose(P.robot_mass, 126.6)
    assert np.isclose(P.p_patch * 1e3, 9.226, atol=5e-4)
    assert np.isclose(P.M_T, 1.146, atol=5e-4)
    assert np.isclose(P.nonslip_roll, 10.25, atol=5e-3)
    assert np.isclose(P.nonslip_steer, 3.73, atol=5e-3)
    assert np.isclose(P.F_R, 18.63, atol=5e-3)
    assert np.isclose(P.M_R, 1.025, atol=5e-4)
    np.testing.assert_allclose(P.T_lim, np.tile([P.nonslip_roll, P.nonslip_steer], 4))


def test_patch_radius_is_the_mean_distance_of_the_patch():
    # Independent: midpoint rule over the rectangle.
    a, b, n = P.patch_a, P.patch_b, 1200
    x = (np.arange(n) + 0.5) / n * a - a / 2
    y = (np.arange(n) + 0.5) / n * b - b / 2
    mean = np.mean(np.hypot(x[:, None], y[None, :]))
    assert np.isclose(patch_radius(a, b), mean, rtol=1e-6)
    # A square: closed form (sqrt(2) + asinh(1)) a / 6.
    assert np.isclose(patch_radius(1.0, 1.0), (np.sqrt(2) + np.arcsinh(1.0)) / 6)


@SET
@given(phis, twists, payloads, st.sampled_from([0.0, 0.05, 0.5]))
def test_F_res_power_is_minus_the_dissipated_power(phi, xd, par, eps):
    F = ground.F_res(par, phi, xd, eps, eps)
    diss = ground.dissipated_power(par, phi, xd, eps, eps)
    assert diss >= 0.0
    assert np.isclose(F @ xd, -diss, rtol=1e-10, atol=1e-10)


@SET
@given(phis, twists)
def test_eq11_differs_by_the_lateral_force_of_the_turning_resistance(phi, xd):
    # Same rolling part; Eq. 11 loses a force M_T s / b along n_i at each contact point.
    eps = 0.0
    _, _, n, _, pC = kin.geometry(P, phi)
    _, sig = ground.joint_rates(P, phi, xd)
    s = np.sign(sig)
    f = (P.M_T * s / P.b)[:, None] * n
    lost = np.array([f[:, 0].sum(), f[:, 1].sum(), np.sum(pC[:, 0] * f[:, 1] - pC[:, 1] * f[:, 0])])
    np.testing.assert_allclose(ground.F_res(P, phi, xd, eps, eps) - ground.F_res_eq11(P, phi, xd, eps, eps),
                               lost, atol=1e-9)


def test_eq11_does_not_conserve_power_when_wheels_swivel():
    phi = np.array([0.3, -1.0, 2.0, 0.1])
    xd = np.array([0.4, 0.1, 0.9])
    diss = ground.dissipated_power(P, phi, xd, 0.0, 0.0)
    p11 = ground.F_res_eq11(P, phi, xd, 0.0, 0.0) @ xd
    assert abs(p11 + diss) > 0.05 * diss


@SET
@given(phis, twists)
def test_compensation_is_minus_F_res_and_smooth_sign_is_bounded(phi, xd):
    np.testing.assert_allclose(ground.F_comp(P, phi, xd), -ground.F_res(P, phi, xd))
    v = np.linspace(-1, 1, 101)
    s = ground.smooth_sign(v, P.eps_roll)
    assert np.all(np.abs(s) <= 1) and np.all(np.diff(s) >= 0)
    assert ground.smooth_sign(0.0, P.eps_roll) == 0.0


def test_resistance_at_rest_is_zero_with_smooth_sign():
    np.testing.assert_allclose(ground.F_res(P, np.zeros(4), np.zeros(3)), 0.0)


@SET
@given(st.lists(st.floats(-30, 30), min_size=8, max_size=8).map(np.array))
def test_eq12_and_friction_circle(gamma):
    ok12 = nonslip.eq12_ok(P, gamma)
    np.testing.assert_array_equal(ok12, np.abs(gamma) < np.tile([P.mu * P.Q * P.r, P.mu * P.Q * P.b], 4))
    fc = nonslip.friction_circle_ok(P, gamma)
    # The friction circle is stronger than Eq. 12: inside the circle implies Eq. 12 (<=).
    for i in range(4):
        if fc[i]:
            assert abs(gamma[2 * i]) <= P.nonslip_roll + 1e-12
            assert abs(gamma[2 * i + 1]) <= P.nonslip_steer + 1e-12
    # Exactly on the circle: both torques at 1/sqrt(2) of their Eq. 12 limit.
    g = np.tile([P.nonslip_roll, P.nonslip_steer], 4) / np.sqrt(2)
    np.testing.assert_allclose(nonslip.friction_use(P, g), 1.0)


@settings(max_examples=50, deadline=None)
@given(phis)
def test_eq14_bound_meets_eq13_with_equality(phi):
    bound = nonslip.eq14_bound(P, phi)
    tau = np.array([nonslip.eq13_torques(P, phi, bound[i])[i] for i in range(4)])
    np.testing.assert_allclose(tau, np.tile([P.nonslip_roll + P.M_R, P.nonslip_steer + P.M_T], (4, 1)),
                               rtol=1e-9)
