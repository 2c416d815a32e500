"""Plant vs the operational-space model in the no-slip regime (issue 4).

Three independent things meet here:
- the plant's own constrained dynamics: its mass matrix and velocity products projected on the
  rolling constraint, ``nu = T(phi) xdot`` (contact forces are constraint forces: ``T^T Jc^T = 0``);
- the numpy reference model (``pcwsim.reference``, written from MATH.md by another hand):
  ``Lambda*``, ``mu*``, ``J_I``, ``F_res``;
- the simulated plant, with its slipping, regularised contacts, once the contact transient has
  settled: its acceleration must be ``Lambda*^-1 (J_I^T Gamma - mu* + F_res)``.
The C core (through ``pcwffi.core``) joins when that binding exists.
"""

import numpy as np
import pytest

from pcwsim.plant.bodies import Bodies
from pcwsim.plant.params import PlantParams
from pcwsim.plant.plant import Plant

ref_params = pytest.importorskip("pcwsim.reference.params")
rdyn = pytest.importorskip("pcwsim.reference.dynamics")
rkin = pytest.importorskip("pcwsim.reference.kinematics")
rgnd = pytest.importorskip("pcwsim.reference.ground")


def constrained_model(bodies: Bodies, phi, xdot, d=1e-6):
    """(Lambda, mu, T) of the plant's bodies under rolling without slip.

    ``nu = T xdot`` so ``nu_dot = T xddot + Tdot xdot``; projecting ``M nu_dot + c = Q + Jc^T f``
    on ``T`` removes the contact forces: ``T^T M T xddot + T^T (M Tdot xdot + c) = T^T Q``.
    ``Tdot`` = dT/dphi along ``phid = T_phi xdot``, by a central difference.
    """
    bodies.update(phi)
    t = bodies.rolling_map()
    phid = t[3:7] @ xdot
    bodies.update(phi + d * phid)
    tp = bodies.rolling_map()
    bodies.update(phi - d * phid)
    tm = bodies.rolling_map()
    tdot = (tp - tm) / (2 * d)
    bodies.update(phi)
    nu = t @ xdot
    m = bodies.mass
    lam = t.T @ m @ t
    mu = t.T @ (m @ tdot @ xdot + bodies.velocity_product(nu))
    return lam, mu, t


def own_f_res(params: PlantParams, t, xdot):
    """Resistances as generalised forces with the exact sign, projected on T."""
    nu = t @ xdot
    q = np.zeros(11)
    q[7:11] = -params.m_roll * np.sign(nu[7:11])
    s = np.sign(nu[2] - nu[3:7])
    q[2] -= np.sum(params.m_turn * s)
    q[3:7] += params.m_turn * s
    return t.T @ q


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        phi = rng.uniform(-np.pi, np.pi, 4)
        xdot = rng.uniform(-1.0, 1.0, 3) * np.array([0.6, 0.6, 0.8])
        yield phi, xdot, rng


def test_own_constrained_model_equals_the_reference_model():
    """Lambda*, mu*, J_I and F_res of the reference against the plant's bodies (two derivations)."""
    rp = ref_params.Params()
    pp = PlantParams()
    b = Bodies(pp)
    for phi, xdot, _ in random_states(25, 1):
        lam, mu, t = constrained_model(b, phi, xdot)
        lam_r, mu_r = rdyn.model(rp, phi, xdot)
        np.testing.assert_allclose(lam, lam_r, atol=1e-9 * np.abs(lam_r).max())
        np.testing.assert_allclose(mu, mu_r, atol=1e-6 * (1 + np.abs(mu_r).max()))
        ji = rkin.J_I(rp, phi)
        np.testing.assert_allclose(t[7:11], ji[0::2], atol=1e-12)       # rho rows
        np.testing.assert_allclose(t[3:7], ji[1::2], atol=1e-12)        # phi rows
        np.testing.assert_allclose(own_f_res(pp, t, xdot), rgnd.F_res(rp, phi, xdot, eps_roll=0.0, eps_twist=0.0),
                                   atol=1e-9)


def sim_vs_ref_errors(dt):
    rp = ref_params.Params()
    errs = []
    for phi, xdot, rng in random_states(12, 4):
        gamma = rng.uniform(-1.0, 1.0, 8) * np.tile([2.0, 0.5], 4)
        # The sign laws are set-valued at zero rate: where a wheel's spin or yaw rate is near
        # zero the Coulomb resistance is whatever holds it there, not +-M. Test away from that.
        q = rkin.J_I(rp, phi) @ xdot
        if min(np.abs(q[0::2]).min(), np.abs(xdot[2] - q[1::2]).min()) < 0.5:
            continue
        p = Plant(PlantParams(load_transfer=False), dt=dt)   # the model's F_res: static loads
        p.reset(phi=phi, twist=xdot)
        p.advance(gamma, 0.002)
        assert not p.truth()["slipping"].any()
        v0 = p.twist
        p.step(gamma)
        phi_m, x_m = p.phi, p.twist
        p.step(gamma)
        acc_sim = (p.twist - v0) / (2 * p.dt)
        lam, mu = rdyn.model(rp, phi_m, x_m)
        ji = rkin.J_I(rp, phi_m)
        f_res = rgnd.F_res(rp, phi_m, x_m, eps_roll=0.0, eps_twist=0.0)
        acc_ref = np.linalg.solve(lam, ji.T @ gamma - mu + f_res)
        errs.append(np.linalg.norm(acc_sim - acc_ref) / (0.5 + np.linalg.norm(acc_ref)))
    assert len(errs) >= 6
    return np.array(errs)


def test_simulated_acceleration_matches_the_reference_model():
    """Rolling start, torques well inside the friction circles; 2 ms of contact transient, then
    the plant's acceleration (central difference of its twist) against the model at the same
    state. The remaining difference is the step's first-order error (casters swivel at up to
    ~30 rad/s here), so it must halve with dt; the contact regularisation adds nothing visible
    (checked: the same numbers for eps_slip = 1e-3 and 1e-4)."""
    e2 = sim_vs_ref_errors(2e-4)
    e1 = sim_vs_ref_errors(1e-4)
    assert e2.max() < 0.025
    assert e1.max() < 0.6 * e2.max()
    assert np.median(e2) < 0.005


def test_null_space_torques_do_not_accelerate_the_plant():
    """Torques in null(J_I^T) (MATH.md §3) produce no operational acceleration in the plant
    either, beyond what the resistances and velocity products do alone."""
    rp = ref_params.Params()
    for phi, _, rng in random_states(4, 9):
        ji = rkin.J_I(rp, phi)
        u, s, vt = np.linalg.svd(ji.T)
        null = vt[3:].T                                   # 8x5 basis of null(J_I^T)
        g0 = null @ rng.normal(size=5)
        g0 *= 1.5 / np.abs(g0).max()
        accs = []
        for gamma in (np.zeros(8), g0):
            p = Plant()
            p.reset(phi=phi, twist=(0.3, 0.1, 0.2))
            p.advance(gamma, 0.004)
            accs.append(p.twist)
        assert np.max(np.abs(accs[1] - accs[0])) < 2e-3 * 0.004 * 100


def native_or_skip():
    """The C core through ctypes; skipped (with the reason) where the library is not built."""
    native = pytest.importorskip("pcwffi.core")
    try:
        native.lib()
    except (OSError, FileNotFoundError) as exc:
        pytest.skip(f"C core library not available: {exc}")
    return native


def test_native_core_model_matches_the_plant_bodies():
    """The C core's Lambda*, mu* (single precision) against the plant's constrained bodies."""
    native = native_or_skip()
    b = Bodies(PlantParams())
    for phi, xdot, _ in random_states(10, 2):
        lam, mu, _ = constrained_model(b, phi, xdot)
        lam_c, mu_c = native.model(phi, xdot)
        np.testing.assert_allclose(lam_c, lam, atol=2e-4 * np.abs(lam).max())
        np.testing.assert_allclose(mu_c, mu, atol=2e-3 * (1 + np.abs(mu).max()))


def test_simulated_acceleration_matches_the_native_core():
    """Issue 4's check: for given torques the plant's acceleration matches
    ``Lambda*^-1 (J_I^T Gamma - mu* + F_res)`` computed by the firmware's core."""
    native = native_or_skip()
    errs = []
    for phi, xdot, rng in random_states(12, 4):
        gamma = rng.uniform(-1.0, 1.0, 8) * np.tile([2.0, 0.5], 4)
        ji = native.kin(phi).J_I
        q = ji @ xdot
        if min(np.abs(q[0::2]).min(), np.abs(xdot[2] - q[1::2]).min()) < 0.5:
            continue
        p = Plant(PlantParams(load_transfer=False))   # the model's F_res has the static loads
        p.reset(phi=phi, twist=xdot)
        p.advance(gamma, 0.002)
        v0 = p.twist
        p.step(gamma)
        phi_m, x_m = p.phi, p.twist
        p.step(gamma)
        acc_sim = (p.twist - v0) / (2 * p.dt)
        m = native.model_full(phi_m, x_m)
        ji = native.kin(phi_m).J_I
        f_res = native.fres(phi_m, m.qa_dot, m.sigma_dot, eps_roll=0.0, eps_twist=0.0)
        acc_c = np.linalg.solve(m.Lambda, ji.T @ gamma - m.mu + f_res)
        errs.append(np.linalg.norm(acc_sim - acc_c) / (0.5 + np.linalg.norm(acc_c)))
    assert len(errs) >= 6
    assert max(errs) < 0.025 and np.median(errs) < 0.005
