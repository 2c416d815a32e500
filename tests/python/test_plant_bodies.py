"""Plant rigid-body model: mass matrix, velocity-product terms, fast kernel vs dense definition."""

import numpy as np
import pytest

from pcwsim.plant.bodies import Bodies
from pcwsim.plant.params import PlantParams, patch_radius
from pcwsim.plant.plant import Plant


def rot(th):
    c, s = np.cos(th), np.sin(th)
    return np.array([[c, -s], [s, c]])


def test_patch_radius_table_one():
    assert patch_radius(0.027, 0.021) == pytest.approx(9.226e-3, abs=5e-7)
    assert PlantParams().m_turn[0] == pytest.approx(1.146, abs=1e-3)


def test_no_slip_effective_mass_at_phi_zero():
    """MATH.md check value: all phi = 0 gives Lambda* = diag(125.74, 125.74, 2.218)."""
    b = Bodies(PlantParams())
    b.update(np.zeros(4))
    t = b.rolling_map()
    lam = t.T @ b.mass @ t
    np.testing.assert_allclose(np.diag(lam), [125.74, 125.74, 2.218], atol=5e-3)
    assert np.max(np.abs(lam - np.diag(np.diag(lam)))) < 1e-9


def module_lambda(params, i, phi_i):
    """No-slip operational mass of module i alone: base link i, fork i, wheel i."""
    b = Bodies(params)
    phi = np.zeros(4)
    phi[i] = phi_i
    b.update(phi)
    t = b.rolling_map()
    rows = np.r_[2 * (1 + i):2 * (2 + i), 2 * (5 + i):2 * (6 + i)]
    m = b.jb[rows].T @ (b.w_rows[rows][:, None] * b.jb[rows])
    iy = b.i_fork + b.i_wheel_yaw
    m[2, 2] += iy
    m[2, 3 + i] -= iy
    m[3 + i, 2] -= iy
    m[3 + i, 3 + i] += iy
    m[7 + i, 7 + i] += b.i_wheel_spin
    beta = params.beta[i]
    c = 0.5 * params.h * np.array([np.cos(beta), np.sin(beta)])     # base link i: rod
    jl = np.array([[1.0, 0.0, -c[1]], [0.0, 1.0, c[0]]])
    lam = t.T @ m @ t + params.m_base * jl.T @ jl
    lam[2, 2] += params.m_base * params.h ** 2 / 12.0
    return lam


def test_module_lambda_check_value():
    """MATH.md check value for beta = 45 deg, phi = 30 deg."""
    lam = module_lambda(PlantParams(), 0, np.radians(30.0))
    want = np.array([[31.90, 0.27, -2.65], [0.27, 30.97, 2.51], [-2.65, 2.51, 0.567]])
    np.testing.assert_allclose(lam, want, atol=6e-3)


def test_mass_matrix_is_spd_and_matches_kinetic_energy():
    rng = np.random.default_rng(3)
    b = Bodies(PlantParams(m_payload=80.0, i_payload=4.0, p_payload=(0.03, -0.02)))
    for _ in range(20):
        phi = rng.uniform(-np.pi, np.pi, 4)
        b.update(phi)
        assert np.allclose(b.mass, b.mass.T)
        assert np.linalg.eigvalsh(b.mass).min() > 0.0
        nu = rng.normal(size=11)
        v = b.point_velocities(nu)
        e = 0.5 * np.sum(b.m_pts * np.sum(v * v, axis=1))
        e += 0.5 * b.i_chassis * nu[2] ** 2
        e += 0.5 * (b.i_fork + b.i_wheel_yaw) * np.sum((nu[2] - nu[3:7]) ** 2)
        e += 0.5 * b.i_wheel_spin * np.sum(nu[7:11] ** 2)
        assert b.kinetic_energy(nu) == pytest.approx(e, rel=1e-12)


def test_velocity_product_matches_finite_differences_of_body_motion():
    """h_k against the numerical derivative of each centre's world velocity.

    The motion is prescribed (constant generalised accelerations), the configuration
    integrated in closed form, so the only approximation is the central difference.
    """
    rng = np.random.default_rng(7)
    b = Bodies(PlantParams(m_payload=50.0, p_payload=(0.05, 0.01)))
    for _ in range(5):
        phi0 = rng.uniform(-np.pi, np.pi, 4)
        th0 = rng.uniform(-np.pi, np.pi)
        nu0 = rng.normal(size=11) * np.r_[1, 1, 2, 5, 5, 5, 5, 10, 10, 10, 10]
        nud = rng.normal(size=11)

        def world_vel(t):
            nu = nu0 + t * nud
            phi = phi0 + t * nu0[3:7] + 0.5 * t * t * nud[3:7]
            th = th0 + t * nu0[2] + 0.5 * t * t * nud[2]
            b.update(phi)
            return (rot(th) @ b.point_velocities(nu).T).T

        d = 1e-5
        acc_fd = (world_vel(d) - world_vel(-d)) / (2 * d)
        b.update(phi0)
        acc_b = (b.jb @ nud).reshape(9, 2) + b.accel_vp(nu0)
        acc = (rot(th0) @ acc_b.T).T
        np.testing.assert_allclose(acc, acc_fd, atol=1e-5 * (1 + np.abs(acc_fd).max()))


def test_kernel_equals_dense_step():
    """The closed-form kernel reproduces the matrix definition to rounding, slipping or not."""
    rng = np.random.default_rng(11)
    for mu in (0.6, 0.2):
        fast = Plant(PlantParams(mu=mu, m_payload=40.0, i_payload=2.0, p_payload=(0.02, 0.03)))
        dense = Plant(PlantParams(mu=mu, m_payload=40.0, i_payload=2.0, p_payload=(0.02, 0.03)),
                      dense=True)
        phi0 = rng.uniform(-np.pi, np.pi, 4)
        nu0 = rng.normal(size=11) * 0.5
        for p in (fast, dense):
            p.reset(pose=(0.3, -0.2, 0.7), phi=phi0, nu=nu0)
        for _ in range(100):
            g = rng.normal(size=8) * 6.0
            fast.step(g)
            dense.step(g)
            assert fast.n_iter == dense.n_iter
        np.testing.assert_allclose(fast.nu, dense.nu, atol=1e-10)
        np.testing.assert_allclose(fast.pose, dense.pose, atol=1e-12)
        np.testing.assert_allclose(fast.contact_forces(), dense.contact_forces(), atol=1e-8)
        assert fast.work_diss == pytest.approx(dense.work_diss, rel=1e-9)


def test_rolling_map_zeroes_the_contact_velocities():
    rng = np.random.default_rng(5)
    b = Bodies(PlantParams())
    for _ in range(10):
        b.update(rng.uniform(-np.pi, np.pi, 4))
        t = b.rolling_map()
        assert np.max(np.abs(b.jc @ t)) < 1e-12


def test_kernel_energy_equals_the_body_kinetic_energy():
    rng = np.random.default_rng(21)
    p = Plant(PlantParams(m_payload=30.0, i_payload=1.5, p_payload=(-0.04, 0.02)))
    for _ in range(10):
        phi, nu = rng.uniform(-np.pi, np.pi, 4), rng.normal(size=11)
        p.reset(phi=phi, nu=nu)
        p.bodies.update(phi)
        assert p.energy() == pytest.approx(p.bodies.kinetic_energy(nu), rel=1e-12)
