"""Plant energy: conservation without dissipation, the balance with it, stability of the step."""

import numpy as np
import pytest

from pcwsim.plant.params import PlantParams
from pcwsim.plant.plant import Plant

SCALE = np.r_[0.5, 0.5, 1.0, 3.0, 3.0, 3.0, 3.0, 10.0, 10.0, 10.0, 10.0]


def test_frictionless_coasting_conserves_energy():
    """No contact friction, no resistances: only the velocity-product terms act. A wrong
    c(phi, nu) or mass matrix shows up as drift here."""
    rng = np.random.default_rng(2)
    p = Plant(PlantParams(mu=0.0, f_o=0.0, mu_o=0.0))
    p.reset(phi=rng.uniform(-3, 3, 4), nu=rng.normal(size=11) * SCALE)
    e0 = p.energy()
    e = np.empty(2500)
    for k in range(e.size):
        p.step(np.zeros(8))
        e[k] = p.energy()
    assert np.max(np.abs(e - e0)) < 1e-4 * e0
    assert p.work_diss == 0.0


def test_frictionless_balance_with_torques_converges_with_dt():
    """Motor work = energy gained. The step is first order in the configuration terms, so
    the error must halve with dt (free casters spinning at up to 160 rad/s here)."""
    errs = []
    for dt in (4e-4, 2e-4):
        rng = np.random.default_rng(8)
        p = Plant(PlantParams(mu=0.0, f_o=0.0, mu_o=0.0), dt=dt)
        p.reset(phi=rng.uniform(-3, 3, 4), nu=rng.normal(size=11) * SCALE)
        e0 = p.energy()
        p.advance(rng.normal(size=8) * 0.2, 0.5)
        errs.append((p.energy() - e0) - p.work_motor)
        assert abs(errs[-1]) < 1e-2 * p.work_motor
    assert 1.6 < errs[0] / errs[1] < 2.4


@pytest.mark.parametrize("mu", [0.6, 0.2])
def test_energy_balance_with_friction(mu):
    """E(T) - E(0) = motor work - dissipated energy, rolling and slipping (mu = 0.2)."""
    rng = np.random.default_rng(5)
    p = Plant(PlantParams(mu=mu))
    p.reset(phi=rng.uniform(-3, 3, 4), twist=(0.3, 0.1, 0.2))
    e0 = p.energy()
    gamma = np.clip(rng.normal(size=8) * 3.0, -3.0, 3.0)
    gamma[1::2] *= 0.3                                  # steer torques of a realistic size
    p.advance(gamma, 1.0)
    assert p.work_diss > 0.0
    err = (p.energy() - e0) - (p.work_motor - p.work_diss)
    assert abs(err) < 1e-3 * (abs(p.work_motor) + p.work_diss)


def test_coasting_energy_never_increases_and_decays():
    """No input: with the implicit dissipation every step loses energy (to rounding)."""
    rng = np.random.default_rng(3)
    p = Plant()
    p.reset(phi=rng.uniform(-3, 3, 4), nu=rng.normal(size=11) * SCALE)   # slipping start
    e = [p.energy()]
    for _ in range(5000):
        p.step(np.zeros(8))
        e.append(p.energy())
    e = np.array(e)
    assert np.max(np.diff(e)) <= 1e-9 * e[0]
    assert e[-1] < 1e-6 * e[0]
    assert np.all(np.abs(p.nu) < 1e-3)


def test_ten_seconds_at_5khz_stays_finite_under_random_torques():
    """10 s at 5 kHz, torques re-drawn every 0.1 s up to beyond the friction limits at
    mu = 0.4 (mu Q r = 6.8 N m, mu Q b = 2.5 N m): slipping, sticking and reversing contacts
    all happen. The state stays finite, the energy account closes, and the contact forces stay
    on or inside the friction circle (to the IRLS tolerance)."""
    rng = np.random.default_rng(9)
    p = Plant(PlantParams(mu=0.4))
    p.reset()
    lim = np.tile([8.0, 2.0], 4)
    worst_ratio = 0.0
    slipped = 0
    samples = 0
    for _ in range(100):
        g = rng.uniform(-1.0, 1.0, 8) * lim
        for _ in range(50):
            p.advance(g, 0.002)
            tr = p.truth()
            worst_ratio = max(worst_ratio, tr["friction_ratio"].max())
            slipped += int(tr["slipping"].any())
            samples += 1
    assert p.t == pytest.approx(10.0)
    assert np.all(np.isfinite(p.nu)) and np.all(np.isfinite(p.pose))
    assert 0.1 * samples < slipped < 0.9 * samples
    assert worst_ratio < 1.02
    err = p.energy() - (p.work_motor - p.work_diss)
    assert abs(err) < 1e-2 * (abs(p.work_motor) + p.work_diss)


from hypothesis import given, settings, strategies as st  # noqa: E402

_angles = st.lists(st.floats(-np.pi, np.pi), min_size=4, max_size=4)
_speeds = st.lists(st.floats(-1.0, 1.0), min_size=11, max_size=11)


@settings(max_examples=150, deadline=None)
@given(phi=_angles, nu=_speeds, scale=st.floats(0.0, 3.0), mu=st.sampled_from([0.1, 0.6, 1.0]))
def test_a_step_without_torque_never_gains_energy(phi, nu, scale, mu):
    """From any state, slipping or not, one unforced step loses energy (implicit dissipation)."""
    p = Plant(PlantParams(mu=mu))
    p.reset(phi=phi, nu=np.asarray(nu) * SCALE * scale)
    e0 = p.energy()
    p.step(np.zeros(8))
    assert p.energy() <= e0 * (1.0 + 1e-12) + 1e-15
    assert p.work_diss >= 0.0
