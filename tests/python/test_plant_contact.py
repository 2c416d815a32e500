"""Plant contacts: rolling without slip for small torques, slip beyond the friction circle,
the resistances, the ground-truth record."""

import numpy as np
import pytest

from pcwsim.plant.params import G_ACC, PlantParams
from pcwsim.plant.plant import Plant

ALONG_X = np.arctan2(np.sin(np.radians([45, 135, 225, 315])), np.cos(np.radians([45, 135, 225, 315])))
"""phi_i = beta_i: every wheel heads along +x of B (psi_i = 0)."""


def rolling_twist(p: Plant) -> np.ndarray:
    """Base twist implied by the joint rates alone (least squares over the 8 rolling equations),
    the odometry a firmware would compute; independent of the plant's own twist."""
    q, qd = p.joint_state()
    b = p.bodies
    b.update(p.phi)
    pc = b.contact_points()
    a = np.zeros((8, 3))
    rhs = np.zeros(8)
    for i in range(4):
        a[2 * i:2 * i + 2, 0:2] = np.eye(2)
        a[2 * i:2 * i + 2, 2] = [-pc[i, 1], pc[i, 0]]
        rhs[2 * i:2 * i + 2] = p.params.r * b.u[i] * qd[2 * i] + p.params.b * b.n[i] * qd[2 * i + 1]
    return np.linalg.lstsq(a, rhs, rcond=None)[0]


def test_pure_roll_matches_the_analytic_acceleration():
    """All wheels along +x, equal roll torques: a straight line, no steering, and
    X = a t^2 / 2 with a = 4 (tau - M_R) / (r m_eff), m_eff = m_total + 4 I_spin / r^2.
    Constant loads (the analytic model has them; load transfer: test_plant_load_transfer.py)."""
    p = Plant(PlantParams(load_transfer=False))
    p.reset(phi=ALONG_X)
    tau = 3.0
    g = np.zeros(8)
    g[0::2] = tau
    p.advance(g, 1.0)
    par = p.params
    m_eff = par.m_total + 4 * p.bodies.i_wheel_spin / par.r ** 2
    a = 4 * (tau - par.m_roll[0]) / (par.r * m_eff)
    assert p.pose[0] == pytest.approx(0.5 * a, rel=1e-3)
    assert p.twist[0] == pytest.approx(a, rel=1e-3)
    assert abs(p.pose[1]) < 1e-9 and abs(p.pose[2]) < 1e-9
    np.testing.assert_allclose(p.phi, ALONG_X, atol=1e-9)
    tr = p.truth()
    assert not tr["slipping"].any()
    assert np.max(tr["slip_speed"]) < 1e-3
    # Equal wheels pushing the same way: no internal force.
    assert tr["internal_norm"] < 1e-6


def test_resistances_stop_a_rolling_robot_at_the_coulomb_rate():
    """Coasting straight: the rolling resistance alone decelerates at 4 M_R / (r m_eff)."""
    p = Plant()
    p.reset(phi=ALONG_X, twist=(0.5, 0.0, 0.0))
    par = p.params
    m_eff = par.m_total + 4 * p.bodies.i_wheel_spin / par.r ** 2
    p.advance(np.zeros(8), 0.2)
    assert p.twist[0] == pytest.approx(0.5 - 0.2 * 4 * par.m_roll[0] / (par.r * m_eff), rel=1e-3)
    p.advance(np.zeros(8), 1.0)
    assert abs(p.twist[0]) < 1e-3


def test_small_torques_roll_without_slip_and_match_the_rolling_kinematics():
    rng = np.random.default_rng(1)
    p = Plant()
    p.reset(phi=rng.uniform(-np.pi, np.pi, 4), twist=(0.3, -0.2, 0.4))
    g = rng.uniform(-1.0, 1.0, 8) * np.tile([2.0, 0.3], 4)
    worst_slip = 0.0
    worst_twist = 0.0
    for _ in range(200):
        p.advance(g, 0.005)
        tr = p.truth()
        worst_slip = max(worst_slip, np.max(tr["slip_speed"]))
        worst_twist = max(worst_twist, np.max(np.abs(rolling_twist(p) - p.twist)))
        assert not tr["slipping"].any()
        assert np.max(tr["friction_ratio"]) < 0.9
    assert worst_slip < 2e-3                 # the regularised contact's creep, m/s
    assert worst_twist < 3e-3


def test_roll_torque_beyond_mu_q_r_slips():
    """Eq. 12 bound mu Q r = 10.25 N m: 12 N m on every wheel spins them; the contact force
    saturates at the friction circle, and the robot accelerates at mu g (less resistance).
    Constant loads: with load transfer the rear wheels would hold longer."""
    p = Plant(PlantParams(load_transfer=False))
    p.reset(phi=ALONG_X)
    par = p.params
    assert par.mu * par.q[0] * par.r == pytest.approx(10.25, abs=0.01)
    g = np.zeros(8)
    g[0::2] = 12.0
    p.advance(g, 0.3)
    tr = p.truth()
    assert tr["slipping"].all()
    assert np.all(tr["slip_long"] < -0.1)          # wheel surface runs backwards over ground
    assert np.all(np.abs(tr["friction_ratio"] - 1.0) < 2e-3)
    v0 = p.twist[0]
    p.advance(g, 0.1)
    a = (p.twist[0] - v0) / 0.1
    # Net force 4 mu Q forward on the whole mass (the spinning wheels' rolling resistance
    # acts between wheel and fork and only slows the spin).
    assert a == pytest.approx(4 * par.mu * par.q[0] / par.m_total, rel=0.01)


@pytest.mark.parametrize("mu, slips", [(0.2, True), (0.6, False)])
def test_low_friction_slips_where_normal_friction_holds(mu, slips):
    """5 N m of roll torque: below mu Q r at mu = 0.6 (10.25 N m), above it at 0.2 (3.42)
    (constant loads: at 0.2 the load transfer would unload the front wheels further)."""
    p = Plant(PlantParams(mu=mu, load_transfer=False))
    p.reset(phi=ALONG_X)
    g = np.zeros(8)
    g[0::2] = 5.0
    p.advance(g, 0.3)
    tr = p.truth()
    assert bool(tr["slipping"].all()) is slips
    assert bool(tr["slipping"].any()) is slips


def test_set_ground_mid_run_makes_a_rolling_robot_slip():
    p = Plant()
    p.reset(phi=ALONG_X)
    g = np.zeros(8)
    g[0::2] = 5.0
    p.advance(g, 0.1)
    assert not p.truth()["slipping"].any()
    p.set_ground(mu=(0.6, 0.1, 0.1, 0.6))          # the rear wheels (2, 3: x < 0) reach ice
    p.advance(g, 0.2)
    assert p.truth()["slipping"].tolist() == [False, True, True, False]


def test_steer_torque_beyond_mu_q_b_swivels_the_wheel_in_place():
    """A steer torque above mu Q b (3.73 N m) plus the turning resistance at rest makes the
    contact slide sideways: slip is lateral, the chassis barely moves."""
    p = Plant()
    p.reset(phi=ALONG_X)
    g = np.zeros(8)
    g[1] = 6.0
    p.advance(g, 0.05)
    tr = p.truth()
    assert tr["slipping"][0] and not tr["slipping"][1:].any()
    assert abs(tr["slip_lat"][0]) > 10 * abs(tr["slip_long"][0])
    g[1] = 0.5                                      # below M_T: no swivelling, only the
    p.reset(phi=ALONG_X)                            # regularised law's creep (< eps_turn)
    p.advance(g, 0.05)
    assert abs(p.nu[3]) < p.params.eps_turn


def test_opposed_torques_squeeze_without_moving():
    """Front wheels push backwards, rear wheels forwards, equally: no net wrench, the robot
    stays put, and all of the contact force is internal (a squeeze)."""
    p = Plant()
    p.reset(phi=ALONG_X)
    g = np.zeros(8)
    g[0::2] = np.array([-3.0, 3.0, 3.0, -3.0])      # wheels 1, 4 at x > 0
    p.advance(g, 0.2)
    tr = p.truth()
    assert np.max(np.abs(p.pose)) < 1e-3
    f = tr["contact_force"]
    assert np.linalg.norm(f.sum(axis=0)) < 1.0
    assert tr["internal_norm"] == pytest.approx(np.linalg.norm(f), rel=1e-3)
    # Pairs front-rear (1-2, 3-4) are squeezed (positive), the left-right pairs carry nothing
    # along their line; with the force f per wheel along x, a pair on an x line carries f.
    pairs = dict(zip([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)], tr["internal_pairs"]))
    fx = np.abs(f[:, 0]).mean()
    assert pairs[(0, 1)] == pytest.approx(fx, rel=1e-3) and pairs[(2, 3)] == pytest.approx(fx, rel=1e-3)
    assert abs(pairs[(0, 3)]) < 1e-6 and abs(pairs[(1, 2)]) < 1e-6


def test_truth_record_is_complete_and_consistent():
    p = Plant(PlantParams(m_payload=50.0))
    p.reset(phi=ALONG_X, twist=(0.2, 0.0, 0.0))
    p.advance(np.full(8, 0.5), 0.01)
    tr = p.truth()
    for key in ("t", "pose", "twist", "twist_world", "q", "qd", "gamma", "slip_long", "slip_lat",
                "slip_speed", "slipping", "contact_force", "contact_force_wheel",
                "friction_ratio", "internal_pairs", "internal_norm", "m_roll", "m_turn",
                "energy", "work_motor", "work_diss", "iterations"):
        assert key in tr
    assert tr["t"] == pytest.approx(0.01)
    np.testing.assert_allclose(np.hypot(tr["slip_long"], tr["slip_lat"]), tr["slip_speed"])
    fw = tr["contact_force_wheel"]
    np.testing.assert_allclose(np.hypot(fw[:, 0], fw[:, 1]),
                               np.hypot(*tr["contact_force"].T))
    assert p.q[0] == pytest.approx((4 * 31.65 + 50.0) * G_ACC / 4)


def test_truth_matches_the_body_model():
    """truth() works on the kernel's floats; recompute its slip and internal force here from
    the dense body model and a least-squares projection."""
    rng = np.random.default_rng(12)
    p = Plant(PlantParams(mu=0.3))
    p.reset(phi=rng.uniform(-np.pi, np.pi, 4), twist=(0.3, -0.1, 0.4))
    p.advance(rng.uniform(-6, 6, 8), 0.05)
    tr = p.truth()
    b = p.bodies
    b.update(p.phi)
    vs = b.contact_velocities(p.nu)
    np.testing.assert_allclose(tr["slip_long"], np.einsum("ij,ij->i", vs, b.u), atol=1e-12)
    np.testing.assert_allclose(tr["slip_lat"], np.einsum("ij,ij->i", vs, b.n), atol=1e-12)
    f = tr["contact_force"]
    pc = b.contact_points()
    a = np.zeros((8, 3))
    a[0::2, 0] = 1.0
    a[1::2, 1] = 1.0
    a[0::2, 2] = -pc[:, 1]
    a[1::2, 2] = pc[:, 0]
    fv = f.ravel()
    f_int = fv - a @ np.linalg.lstsq(a, fv, rcond=None)[0]
    assert tr["internal_norm"] == pytest.approx(np.linalg.norm(f_int), rel=1e-6, abs=1e-9)
    e = pc[1] - pc[0]
    assert tr["internal_pairs"][0] == pytest.approx(0.5 * (f[0] - f[1]) @ e / np.linalg.norm(e))
    assert tr["energy"] == pytest.approx(b.kinetic_energy(p.nu))


def test_static_loads_balance_the_weight_and_its_moments():
    par = PlantParams()
    np.testing.assert_allclose(par.q, 310.49, atol=0.01)          # Table I
    off = PlantParams(m_payload=100.0, p_payload=(0.08, -0.03))
    q = off.q
    b = np.radians([45, 135, 225, 315])
    ps = 0.219 * np.stack([np.cos(b), np.sin(b)], axis=1)
    assert q.sum() == pytest.approx(off.m_total * G_ACC)
    # moments about the centre: the robot's own masses are symmetric, only the payload's count
    np.testing.assert_allclose(q @ ps, 100.0 * G_ACC * np.array([0.08, -0.03]), atol=1e-9)
    assert q[0] > q[1] and q[3] > q[2]                            # front wheels carry more
    assert PlantParams(q_load=(100, 200, 300, 400)).q.tolist() == [100, 200, 300, 400]


def test_world_pose_follows_the_heading():
    """The same straight roll from a rotated start moves along the rotated x axis."""
    th = 0.7
    p = Plant()
    p.reset(pose=(1.0, -2.0, th), phi=ALONG_X)
    g = np.zeros(8)
    g[0::2] = 3.0
    p.advance(g, 0.5)
    d = p.pose[:2] - np.array([1.0, -2.0])
    assert np.linalg.norm(d) > 0.1
    assert np.arctan2(d[1], d[0]) == pytest.approx(th, abs=1e-9)
    assert p.pose[2] == pytest.approx(th, abs=1e-9)
    vw = p.twist_world()
    assert vw[:2] == pytest.approx(p.twist[0] * np.array([np.cos(th), np.sin(th)]), abs=1e-12)


def test_vertical_load_sets_the_friction_limit():
    """Halving Q halves mu Q r: 6 N m rolls at full load (limit 10.25) and slips at half (5.1)."""
    g = np.zeros(8)
    g[0::2] = 6.0
    for q, slips in ((310.49, False), (155.0, True)):
        p = Plant()
        p.set_ground(q_load=q)
        p.reset(phi=ALONG_X)
        p.advance(g, 0.2)
        assert bool(p.truth()["slipping"].all()) is slips
