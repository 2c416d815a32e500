"""Reference dynamics (MATH.md §3): check values, the chain model, kinetic energy, and mu*
against finite differences of the bodies' actual motion along a trajectory."""
import numpy as np
from hypothesis import given, settings, strategies as st

from pcwsim.reference import dynamics as dyn, kinematics as kin
from pcwsim.reference.params import Params
from pcwsim.reference.testing import accels, payloads, phis, twists

P = Params()
SET = settings(max_examples=100, deadline=None)


def test_check_values():
    L = dyn.Lambda_chain(P, np.radians(45.0), np.radians(30.0))
    np.testing.assert_allclose(L, [[31.90, 0.27, -2.65], [0.27, 30.97, 2.51], [-2.65, 2.51, 0.567]],
                               atol=6e-3)
    np.testing.assert_allclose(dyn.lambda_star(P, np.zeros(4)), np.diag([125.74, 125.74, 2.218]),
                               atol=6e-3)


@SET
@given(phis, payloads)
def test_body_model_equals_sum_of_chain_models(phi, par):
    # Body by body (this module) against J_i^-T M_i J_i^-1 from MATH.md's M_i, plus the payload.
    chain = sum(dyn.Lambda_chain(par, b, f) for b, f in zip(par.beta_arr, phi))
    chain = chain + np.diag([par.payload_mass, par.payload_mass, par.payload_izz])
    np.testing.assert_allclose(dyn.lambda_star(par, phi), chain, rtol=1e-10, atol=1e-10)


@SET
@given(phis)
def test_wheel_centre_velocity_is_rolling(phi):
    bd = dyn.bodies(P, phi)
    _, u, _, _, _ = kin.geometry(P, phi)
    JI = kin.J_I(P, phi)
    np.testing.assert_allclose(bd.Jv[dyn.WHEEL], P.r * u[:, :, None] * JI[0::2][:, None, :], atol=1e-12)


# ---- the bodies' motion computed from the geometry alone ---------------------------------------

def body_world(p, pose, phi):
    """World centre-of-mass positions (13,2) and yaw angles (13,) straight from the geometry."""
    X, Y, th = pose
    R = kin.rot(th)
    psi, u, _, pS, pC = kin.geometry(p, phi)
    local = np.zeros((dyn.N_BODIES, 2))
    local[dyn.BASE], local[dyn.FORK], local[dyn.WHEEL] = 0.5 * pS, pS + 0.5 * p.b * u, pC
    yaw = np.full(dyn.N_BODIES, th)
    yaw[dyn.FORK] = yaw[dyn.WHEEL] = th + psi
    return np.array([X, Y]) + local @ R.T, yaw


def rollout(p, c, x0, phi0, h, n):
    """RK4 of pose and phi under xdot(t) = c0 + c1 t + c2 t^2 (base frame). Returns states (n+1, 7)
    and rho_dot (n+1, 4)."""
    def xdot(t):
        return c[0] + c[1] * t + c[2] * t * t

    def f(t, s):
        xd = xdot(t)
        th = s[2]
        pd = np.array([np.cos(th) * xd[0] - np.sin(th) * xd[1],
                       np.sin(th) * xd[0] + np.cos(th) * xd[1], xd[2]])
        return np.concatenate([pd, kin.J_I(p, s[3:])[1::2] @ xd])

    s = np.concatenate([x0, phi0])
    out = [s]
    rd = [kin.J_I(p, phi0)[0::2] @ xdot(0.0)]
    for k in range(n):
        t = k * h
        k1 = f(t, s)
        k2 = f(t + h / 2, s + h / 2 * k1)
        k3 = f(t + h / 2, s + h / 2 * k2)
        k4 = f(t + h, s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(s)
        rd.append(kin.J_I(p, s[3:])[0::2] @ xdot(t + h))
    return np.array(out), np.array(rd), xdot


def coefficients(data):
    c0 = data.draw(twists)
    c1 = data.draw(accels)
    c2 = data.draw(accels)
    return np.array([c0, c1, c2 * 0.5])


def inertia_force_by_fd(par, c, phi0):
    """At t* = m h along xdot(t) = c0 + c1 t + c2 t^2: the steering state, xdot, xddot, the
    generalized inertia force from finite differences of the bodies' geometric motion, and the
    size of the summed body terms. 5-point stencils (error O(h^4)) because a swivelling caster
    turns at up to v / b ~ 75 rad/s."""
    h, m = 1e-4, 100
    states, rho_dot, xdot = rollout(par, c, np.array([0.3, -0.1, 0.7]), phi0, h, m + 2)
    t = m * h
    s = states[m]
    pos = [body_world(par, st_[:3], st_[3:]) for st_ in states[m - 2:m + 3]]
    w2 = np.array([-1.0, 16.0, -30.0, 16.0, -1.0]) / (12 * h * h)
    w1 = np.array([1.0, -8.0, 0.0, 8.0, -1.0]) / (12 * h)
    a_world = sum(wk * q[0] for wk, q in zip(w2, pos))                     # (13,2)
    alpha = sum(wk * q[1] for wk, q in zip(w2, pos))                       # (13,)
    rho_dd = sum(wk * r for wk, r in zip(w1, rho_dot[m - 2:m + 3]))        # (4,)
    # Kane: generalized inertia force with the partial velocities at the instant.
    bd = dyn.bodies(par, s[3:])
    a_B = a_world @ kin.rot(s[2])                                            # rows R^T a
    terms = np.concatenate([np.einsum("kai,k,ka->ki", bd.Jv, bd.mass, a_B),
                            bd.Jw * (bd.izz * alpha)[:, None],
                            bd.Js * (bd.i_spin * rho_dd)[:, None]])
    return s[3:], xdot(t), c[1] + 2 * c[2] * t, terms.sum(axis=0), 1.0 + np.abs(terms).sum(axis=0)


@settings(max_examples=40, deadline=None)
@given(st.data(), phis, payloads)
def test_mu_star_against_finite_differences_of_the_motion(data, phi0, par):
    phi, xd, xdd, F_inertia, scale = inertia_force_by_fd(par, coefficients(data), phi0)
    L, mu = dyn.model(par, phi, xd)
    # Tolerance relative to the size of the individual body terms that are summed.
    err = np.abs(L @ xdd + mu - F_inertia)
    assert np.all(err <= 1e-5 * scale), (L @ xdd + mu, F_inertia, err / scale)


def test_mu_star_is_not_trivially_small_in_that_check():
    # Guard for the test above: the velocity-dependent part is a sizeable fraction of the
    # total, so a wrong or missing mu* fails the comparison.
    rng = np.random.default_rng(3)
    big = 0
    for _ in range(50):
        phi = rng.uniform(-np.pi, np.pi, 4)
        xd = rng.uniform([-1.5, -1.5, -3], [1.5, 1.5, 3])
        _, mu = dyn.model(P, phi, xd)
        big += np.abs(mu).max() > 1.0
    assert big > 40


@settings(max_examples=60, deadline=None)
@given(phis, twists, payloads)
def test_lambda_star_against_kinetic_energy_of_the_bodies(phi, xd, par):
    # Velocities by central differences of the geometric positions, not from the Jacobians.
    h = 1e-6
    pose = np.array([0.2, 0.5, -0.4])
    qd = kin.J_I(par, phi) @ xd
    fwd = body_world(par, kin.odometry_step(pose, xd, h), phi + h * qd[1::2])
    bwd = body_world(par, kin.odometry_step(pose, xd, -h), phi - h * qd[1::2])
    v = (fwd[0] - bwd[0]) / (2 * h)
    w = (fwd[1] - bwd[1]) / (2 * h)
    bd = dyn.bodies(par, phi)
    ke = 0.5 * (np.sum(bd.mass * np.sum(v * v, axis=1)) + np.sum(bd.izz * w * w)
                + bd.i_spin * np.sum(qd[0::2] ** 2))
    L = dyn.lambda_star(par, phi)
    assert np.isclose(0.5 * xd @ L @ xd, ke, rtol=1e-6, atol=1e-9)
    assert np.isclose(dyn.kinetic_energy(par, phi, xd), ke, rtol=1e-6, atol=1e-9)


@SET
@given(phis, twists)
def test_energy_identity_of_mu_star(phi, xd):
    # Necessary (not sufficient, MATH.md §3): xdot^T mu* = 1/2 xdot^T dLambda*/dt xdot.
    qd = kin.J_I(P, phi) @ xd
    d = 1e-6
    dL = (dyn.lambda_star(P, phi + d * qd[1::2]) - dyn.lambda_star(P, phi - d * qd[1::2])) / (2 * d)
    _, mu = dyn.model(P, phi, xd)
    assert np.isclose(xd @ mu, 0.5 * xd @ dL @ xd, rtol=1e-5, atol=1e-6)


@SET
@given(phis)
def test_lambda_star_is_spd_and_mu_is_quadratic(phi):
    L = dyn.lambda_star(P, phi)
    np.testing.assert_allclose(L, L.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(L) > 0)
    xd = np.array([0.3, -0.7, 1.1])
    np.testing.assert_allclose(dyn.mu_star(P, phi, 2 * xd), 4 * dyn.mu_star(P, phi, xd), rtol=1e-12,
                               atol=1e-12)
    np.testing.assert_allclose(dyn.mu_star(P, phi, np.zeros(3)), 0.0, atol=0)


def mu_chain_recipe(p, phi, xd):
    """The recipe MATH.md §3 warns about: mu_i from the phi-dependence of the chain's own M_i and
    J_i (Christoffel terms of M_i(phi), Lambda_i Jdot_i qdot), summed. Kept here only to show
    that the energy identity cannot tell it from the true mu*, and the motion test can."""
    mu = np.zeros(3)
    d = 1e-6
    for b, f in zip(p.beta_arr, phi):
        J = kin.J_chain(p, b, f)
        qd = np.linalg.solve(J, xd)                       # [sigma, rho, phi] rates
        dM = (dyn.M_chain(p, f + d) - dyn.M_chain(p, f - d)) / (2 * d)
        dJ = (kin.J_chain(p, b, f + d) - kin.J_chain(p, b, f - d)) / (2 * d)
        Cq = dM @ qd * qd[2]
        Cq[2] -= 0.5 * qd @ dM @ qd
        Jinv = np.linalg.inv(J)
        mu += Jinv.T @ Cq - dyn.Lambda_chain(p, b, f) @ (dJ * qd[2]) @ qd
    return mu


def test_chain_recipe_passes_the_energy_identity_but_not_the_motion(capsys):
    rng = np.random.default_rng(11)
    diffs, trues = [], []
    for _ in range(400):
        phi = rng.uniform(-np.pi, np.pi, 4)
        xd = rng.uniform([-1, -1, -1.5], [1, 1, 1.5])
        qd = kin.J_I(P, phi) @ xd
        dL = (dyn.lambda_star(P, phi + 1e-6 * qd[1::2]) - dyn.lambda_star(P, phi - 1e-6 * qd[1::2])) / 2e-6
        wrong = mu_chain_recipe(P, phi, xd)
        assert np.isclose(xd @ wrong, 0.5 * xd @ dL @ xd, rtol=1e-4, atol=1e-5)   # energy: passes
        true = dyn.mu_star(P, phi, xd)
        diffs.append(np.linalg.norm(wrong - true))
        trues.append(np.linalg.norm(true))
    # The motion test rejects it where it accepts the body-by-body mu*.
    c = np.array([[0.6, -0.4, 1.0], [0.5, 0.3, -1.0], [0.0, 0.0, 0.0]])
    phi, xd, xdd, F_inertia, scale = inertia_force_by_fd(P, c, np.array([0.2, 1.0, -2.0, 2.9]))
    L, mu = dyn.model(P, phi, xd)
    assert np.all(np.abs(L @ xdd + mu - F_inertia) <= 1e-5 * scale)
    assert np.any(np.abs(L @ xdd + mu_chain_recipe(P, phi, xd) - F_inertia) > 1e-2 * scale)
    with capsys.disabled():
        print(f"\n[reference] chain-recipe mu*: median error {np.median(diffs):.1f} N where the body-by-body "
              f"mu* has median {np.median(trues):.1f} N (|v| <= 1.4 m/s, |w| <= 1.5 rad/s)")
    assert np.median(diffs) > np.median(trues)
