"""Reference kinematics (MATH.md §2) against identities and the physical caster geometry."""
import numpy as np
from hypothesis import given, settings, strategies as st

from pcwsim.reference import kinematics as kin
from pcwsim.reference.params import Params
from pcwsim.reference.testing import angle, phis, twists

P = Params()
SET = settings(max_examples=200, deadline=None)


@SET
@given(angle, angle)
def test_det_J_i_is_b_r(beta, phi):
    assert np.isclose(np.linalg.det(kin.J_chain(P, beta, phi)), P.b * P.r, rtol=1e-12, atol=0)


@SET
@given(phis)
def test_J_F_J_I_is_identity(phi):
    JI, JF = kin.J_I(P, phi), kin.J_F(P, phi)
    np.testing.assert_allclose(JF @ JI, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(JI.T @ JF.T, np.eye(3), atol=1e-12)


@SET
@given(phis)
def test_closed_form_J_I_is_B_inverse_A(phi):
    np.testing.assert_allclose(kin.J_I(P, phi),
                               np.linalg.solve(kin.B_matrix(P, phi), kin.A_matrix(P, phi)),
                               rtol=1e-12, atol=1e-9)


@SET
@given(phis)
def test_dJ_I_dphi_matches_finite_difference(phi):
    d = 1e-6
    D = kin.dJ_I_dphi(P, phi)
    for i in range(4):
        e = np.zeros(4)
        e[i] = d
        fd = (kin.J_I(P, phi + e) - kin.J_I(P, phi - e)) / (2 * d)
        np.testing.assert_allclose(D[2 * i:2 * i + 2], fd[2 * i:2 * i + 2], atol=1e-6)


def chain_base_pose(p, beta, sigma, rho, phi, contact0=(0.3, -0.2)):
    """Base pose of one caster chain from the ground: twist sigma about the contact's vertical
    axis, roll rho along the wheel heading (world heading sigma + beta), steer phi at p_S."""
    alpha = sigma + beta
    heading = np.array([np.cos(alpha), np.sin(alpha)])
    contact = np.asarray(contact0) + p.r * rho * heading
    steer_axis = contact - p.b * heading
    theta = sigma + phi
    c, s = np.cos(theta), np.sin(theta)
    origin = steer_axis - np.array([[c, -s], [s, c]]) @ (p.h * np.array([np.cos(beta), np.sin(beta)]))
    return np.array([origin[0], origin[1], theta])


@SET
@given(angle, angle, angle)
def test_J_i_matches_chain_geometry(beta, sigma, phi):
    # Central differences of the chain's base pose, rotated into B, give J_i's columns.
    q0 = np.array([sigma, 0.0, phi])
    d = 1e-6
    pose0 = chain_base_pose(P, beta, *q0)
    th = pose0[2]
    Rt = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
    J = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = d
        dp = (chain_base_pose(P, beta, *(q0 + e)) - chain_base_pose(P, beta, *(q0 - e))) / (2 * d)
        J[:2, j] = Rt @ dp[:2]
        J[2, j] = dp[2]
    np.testing.assert_allclose(kin.J_chain(P, beta, phi), J, atol=1e-8)


def wheel_centres_world(p, pose, phi):
    _, _, _, _, pC = kin.geometry(p, phi)
    return pose[:2] + pC @ kin.rot(pose[2]).T


@SET
@given(phis, twists, angle)
def test_wheels_roll_without_slip_under_J_I(phi, xdot, theta):
    # Move the base with xdot and the steering with phi_dot = J_I,phi xdot: each wheel centre
    # must move along its heading at r rho_dot, with no lateral velocity.
    qd = kin.J_I(P, phi) @ xdot
    h = 1e-6
    pose = np.array([0.1, -0.4, theta])
    ahead = wheel_centres_world(P, kin.odometry_step(pose, xdot, h), phi + h * qd[1::2])
    back = wheel_centres_world(P, kin.odometry_step(pose, xdot, -h), phi - h * qd[1::2])
    v = (ahead - back) / (2 * h)
    psi_w = theta + P.beta_arr - phi
    u = np.stack([np.cos(psi_w), np.sin(psi_w)], axis=1)
    np.testing.assert_allclose(v, (P.r * qd[0::2])[:, None] * u, atol=1e-7)


@SET
@given(phis, twists, st.lists(st.floats(-5, 5), min_size=8, max_size=8))
def test_slip_residual_zero_iff_consistent(phi, xdot, noise):
    qd = kin.J_I(P, phi) @ xdot
    np.testing.assert_allclose(kin.slip_residual(P, phi, qd), 0.0, atol=1e-10)
    np.testing.assert_allclose(kin.twist_from_joints(P, phi, qd), xdot, atol=1e-10)
    # Wheel rates that imply contact velocities z outside range(A) (no rigid motion explains
    # them) appear in the residual unchanged: e = z.
    A, B = kin.A_matrix(P, phi), kin.B_matrix(P, phi)
    z = np.asarray(noise)
    z = z - A @ np.linalg.lstsq(A, z, rcond=None)[0]
    e = kin.slip_residual(P, phi, qd + np.linalg.solve(B, z))
    np.testing.assert_allclose(e, z, atol=1e-9)


@SET
@given(phis, twists)
def test_sigma_dot_is_w_minus_phi_dot(phi, xdot):
    qd = kin.J_I(P, phi) @ xdot
    np.testing.assert_allclose(kin.sigma_dot(P, phi, xdot), xdot[2] - qd[1::2], atol=1e-12)


def test_odometry_constant_twist_is_a_circle():
    xdot = np.array([0.5, 0.2, 0.8])
    pose = np.array([1.0, 2.0, 0.3])
    T, n = 2.0, 2000
    x = pose.copy()
    for _ in range(n):
        x = kin.odometry_step(x, xdot, T / n)
    # Closed form: centre of the circle and the rotated radius vector.
    one = kin.odometry_step(pose, xdot, T)
    np.testing.assert_allclose(x, one, atol=1e-9)
    v = np.hypot(0.5, 0.2)
    radius = v / 0.8
    # The base origin stays on a circle of this radius around a fixed centre.
    c, s = np.cos(pose[2]), np.sin(pose[2])
    centre = pose[:2] + np.array([[c, -s], [s, c]]) @ (np.array([-0.2, 0.5]) / 0.8)
    assert np.isclose(np.linalg.norm(one[:2] - centre), radius, rtol=1e-12)
    # Straight line and tiny rotation branch agree with Euler to first order.
    y = kin.odometry_step(pose, np.array([0.5, 0.2, 1e-9]), 0.01)
    z = kin.odometry_step(pose, np.array([0.5, 0.2, 0.0]), 0.01)
    np.testing.assert_allclose(y, z, atol=1e-11)
