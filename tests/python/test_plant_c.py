"""The C plant (host_sim/plant_c) against the Python plant, its oracle, on the same inputs.

The bound: every ground-truth value of the two plants agrees to BOUND * (1 + |value|), at every
control cycle of every scenario, and so does the state (pose, speeds). Why that number:
- both execute the same double-precision operations in the same order (kernel.py is transcribed
  operation for operation; gcc in ISO C mode contracts no multiply-adds), so they differ at most
  by rounding where a library function does (glibc's ``hypot`` vs CPython's, Cholesky vs LAPACK
  for the 3x3 solve of ``internal_norm``). Measured on x86-64 / gcc / glibc: the state (pose,
  speeds, joint angles) is bit-identical in every scenario below, the derived outputs agree to
  4e-15 relative;
- the plant is dissipative, so rounding does not grow much: the Python plant run twice, once with
  its initial speed moved by one ulp, differs by at most 3e-12 after these runs
  (``test_bound_is_rounding_level_and_catches_a_model_change`` measures it: below BOUND / 100);
- a real modelling mismatch is far above it: changing the contact regularisation speed by 0.1 %
  moves the contact forces by 5e-3 relative (same test: more than 100 BOUND), and a missing
  term, a different load or a different IRLS stop would be larger still.
So 1e-9 passes any correct transcription on any IEEE-754 platform and catches any model change.

Drives: without noise, the encoder readings agree to one resolution step (the same quantiser on
values within BOUND; measured: identical), statuses, saturation counts and CAN frames likewise.
With noise the C drives use their own seeded generator (numpy's draws cannot be reproduced in C):
tested for reproducibility per seed and for its distribution, not draw for draw.
"""

from __future__ import annotations

import math

import can
import numpy as np
import pytest

import pcwproto
from pcwsim.plant import Drives, Plant, PlantParams
from pcwsim.plant.cplant import CDrives, CPlant
from pcwsim.plant.drives_can import DrivesCan
from pcwsim.plant.floor import Floor, Patch

BOUND = 1e-9
PERIOD_STEPS = 10                  # 2 ms control cycle at 5 kHz
Q0 = (0.65 + 2.0 + 29.0) * 9.81    # static load per wheel without payload [N]
PHI0 = (0.1, -0.2, 0.3, 0.0)


def _random_torques(roll, steer, every=PERIOD_STEPS):
    """Torques re-drawn every control cycle, uniform in +-roll / +-steer."""
    state = {}

    def torque(k, rng):
        if k % every == 0:
            g = np.empty(8)
            g[0::2] = rng.uniform(-roll, roll, 4)
            g[1::2] = rng.uniform(-steer, steer, 4)
            state["g"] = g
        return state["g"]
    return torque


def _steady(g):
    g = np.asarray(g, dtype=float)
    return lambda k, rng: g


# name -> (params, reset kwargs, torques, events {step: fn(plant)}, floor)
SCENARIOS = {
    # rolling: torques well inside the friction limits
    "rolling": (PlantParams(), {"twist": (0.4, 0.1, 0.2)}, _random_torques(1.5, 0.3), {}, None),
    # sliding: low mu, roll torques far beyond mu Q r (the wheels spin up)
    "sliding_low_mu": (PlantParams(mu=0.1), {"twist": (0.3, 0.0, 0.0)},
                       _steady(np.tile([6.0, 0.4], 4)), {}, None),
    # stick-slip transients: torques re-drawn every 2 ms at 2.5x the friction limits
    "stick_slip": (PlantParams(mu=0.3), {"twist": (0.2, -0.1, 0.3)},
                   _random_torques(2.5 * 0.3 * Q0 * 0.055, 2.5 * 0.3 * Q0 * 0.020), {}, None),
    # an off-centre payload with its own inertia (static loads shift towards it)
    "payload": (PlantParams(m_payload=60.0, i_payload=3.0, p_payload=(0.05, -0.03)),
                {"twist": (0.5, 0.2, -0.3)}, _random_torques(6.0, 1.0), {}, None),
    # per-wheel mu and loads changed mid-run (a patch of ice under two wheels, a load shift)
    "ground_changes": (PlantParams(mu=0.6), {"twist": (0.5, 0.0, 0.1)},
                       _random_torques(8.0, 1.5), {
                           1500: lambda p: p.set_ground(mu=(0.6, 0.15, 0.6, 0.05)),
                           3000: lambda p: p.set_ground(q_load=(300.0, 330.0, 290.0, 322.0)),
                           4000: lambda p: p.set_ground(mu=0.4)}, None),
    # a floor with an icy strip and a grippy patch, crossed while turning
    "floor": (PlantParams(mu=0.5), {"twist": (0.8, 0.0, 0.4)}, _steady(np.tile([2.0, 0.2], 4)),
              {}, Floor([Patch(0.15, -5.0, 0.45, 5.0, 0.05), Patch(0.3, 0.02, 0.6, 5.0, 0.9)])),
}


def run(backend, name, steps=5000, seed=7, params=None, nudge=False):
    prm, reset_kw, torque, events, floor = SCENARIOS[name]
    p = Plant(params or prm, backend=backend)
    p.reset(phi=PHI0, **reset_kw)
    if nudge:                      # the initial forward speed moved by one ulp
        nu = p.nu
        nu[0] = np.nextafter(nu[0], np.inf)
        p.reset(phi=PHI0, nu=nu)
    if floor is not None:
        p.set_floor(floor)
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(steps):
        if k in events:
            events[k](p)
        p.step(torque(k, rng))
        if k % PERIOD_STEPS == PERIOD_STEPS - 1:
            tr = p.truth()
            tr["nu"] = p.nu
            rows.append(tr)
    return rows, p


def worst_difference(rows_a, rows_b) -> tuple[float, str]:
    """max over cycles and keys of |a - b| / (1 + |a|), and where."""
    worst, where = 0.0, ""
    for k, (ra, rb) in enumerate(zip(rows_a, rows_b, strict=True)):
        assert ra.keys() == rb.keys()
        for key in ra:
            a = np.asarray(ra[key], dtype=float)
            b = np.asarray(rb[key], dtype=float)
            assert a.shape == b.shape, key
            d = float(np.max(np.abs(a - b) / (1.0 + np.abs(a))))
            if d > worst:
                worst, where = d, f"{key} at cycle {k}"
    return worst, where


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_c_plant_agrees_with_the_python_plant(name):
    rows_py, p_py = run("python", name)
    rows_c, p_c = run("c", name)
    worst, where = worst_difference(rows_py, rows_c)
    assert worst <= BOUND, f"{name}: plants differ by {worst:.3e} ({where})"
    # the scenario did what its name says
    slip = np.array([r["slipping"] for r in rows_py])
    ratio = np.array([r["friction_ratio"] for r in rows_py])
    if name == "rolling":
        assert not slip.any() and ratio.max() < 0.9
    elif name in ("sliding_low_mu", "stick_slip"):
        assert slip.mean() > 0.3 and ratio.max() > 0.99
        assert slip.mean() < 1.0 or name == "sliding_low_mu"
    elif name == "floor":
        mus = np.array([r["mu"] for r in rows_py])
        assert {0.05, 0.5, 0.9} <= set(np.unique(mus))
    assert p_c.n_steps == p_py.n_steps == 5000
    assert p_c.t == pytest.approx(p_py.t, abs=0.0)


def test_bound_is_rounding_level_and_catches_a_model_change():
    base, _ = run("python", "stick_slip", steps=2000)
    nudged, _ = run("python", "stick_slip", steps=2000, nudge=True)
    rounding, _ = worst_difference(base, nudged)
    assert 0.0 < rounding < BOUND / 100
    changed = dataclass_replace(SCENARIOS["stick_slip"][0], eps_slip=1.001e-3)
    other, _ = run("c", "stick_slip", steps=2000, params=changed)
    mismatch, _ = worst_difference(base, other)
    assert mismatch > 100 * BOUND


def dataclass_replace(obj, **kw):
    import dataclasses
    return dataclasses.replace(obj, **kw)


def test_same_api_and_truth_layout():
    py, c = Plant(), Plant(backend="c")
    assert isinstance(c, CPlant) and not isinstance(py, CPlant)
    python_only = {"dense", "kernel", "jd", "k_max", "eps2"}
    missing = {n for n in dir(py) if not n.startswith("_")} - python_only - set(dir(c))
    assert not missing, f"CPlant lacks {missing}"
    for p in (py, c):
        p.reset(twist=(0.3, 0.0, 0.1))
        p.advance(np.full(8, 0.5), 0.01)
    ta, tb = py.truth(), c.truth()
    assert list(ta) == list(tb)
    for key in ta:
        assert isinstance(tb[key], np.ndarray) == isinstance(ta[key], np.ndarray), key
        assert isinstance(tb[key], float) == isinstance(ta[key], float), key
        if isinstance(ta[key], np.ndarray):
            assert ta[key].shape == tb[key].shape and ta[key].dtype == tb[key].dtype, key
    q_a, qd_a = py.joint_state()
    q_b, qd_b = c.joint_state()
    np.testing.assert_allclose(q_b, q_a, rtol=0, atol=BOUND)
    np.testing.assert_allclose(qd_b, qd_a, rtol=0, atol=BOUND)
    assert c.energy() == pytest.approx(py.energy(), rel=BOUND)
    np.testing.assert_allclose(c.twist_world(), py.twist_world(), rtol=0, atol=BOUND)
    np.testing.assert_allclose(c.contact_forces(), py.contact_forces(), rtol=BOUND, atol=BOUND)
    # advance with a record callback: the same steps, one call each
    seen = []
    assert c.advance(np.zeros(8), 0.001, record=lambda pl: seen.append(pl.t)) == 5
    assert len(seen) == 5 and seen[-1] == pytest.approx(c.t)


def test_c_plant_refuses_bad_input_and_keeps_its_state():
    c = Plant(PlantParams(mu=0.4), backend="c")
    c.reset(twist=(0.3, 0.0, 0.0))
    c.advance(np.ones(8), 0.01)
    before = (c.pose, c.nu, c.t, c.mu)
    with pytest.raises(ValueError):
        c.step([0.0] * 7 + [math.nan])
    with pytest.raises(ValueError):
        c.step([0.0] * 7)
    with pytest.raises(ValueError):
        c.set_ground(mu=(0.4, -0.1, 0.4, 0.4))
    assert c.params.mu == 0.4
    after = (c.pose, c.nu, c.t, c.mu)
    for a, b in zip(before, after):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError):
        Plant(backend="fortran")
    with pytest.raises(ValueError):
        Plant(backend="c", dense=True)
    with pytest.raises(ValueError):
        Plant(PlantParams(eps_slip=0.0), backend="c")
    with pytest.raises(TypeError):
        CDrives(Plant())
    with pytest.raises(ValueError):
        Floor([Patch(0, 0, 1, 1, 0.1)] * 33)


# ----- drives -------------------------------------------------------------------------------

def _drive_script(d, p):
    """Commands with saturation, partial wheels, a silence beyond the watchdog and a fault."""
    rng = np.random.default_rng(3)
    out = []
    for k in range(300):
        if k < 100 or (k >= 110 and k % 3 != 0):
            g = rng.uniform(-25.0, 25.0, 8)
            wheels = (0, 1) if k % 2 else (2, 3)
            if k % 7 == 0:
                wheels = (0, 1, 2, 3)
            d.command(g, wheels=wheels)
        if k == 200:
            d.fault[1] = True
        if k == 250:
            d.fault[1] = False
        d.advance(0.002)
        m = d.measure()
        out.append((m, d.torque(), d.status(), d.n_saturated, p.t))
    return out


def test_c_drives_agree_with_the_python_drives():
    runs = {}
    for backend in ("python", "c"):
        p = Plant(PlantParams(mu=0.3), backend=backend)
        p.reset(phi=PHI0, twist=(0.2, 0.1, 0.0))
        d = Drives(p, timeout_s=0.006)
        assert isinstance(d, CDrives) == (backend == "c")
        runs[backend] = _drive_script(d, p)
    statuses = set()
    for (ma, ta, sa, na, tpa), (mb, tb, sb, nb, tpb) in zip(runs["python"], runs["c"], strict=True):
        for key, res in (("steer_angle", 1e-4), ("roll_vel", 2e-3), ("steer_vel", 2e-3)):
            assert np.max(np.abs(ma[key] - mb[key])) <= res * (1 + 1e-9), key
        np.testing.assert_array_equal(ma["status"], mb["status"])
        np.testing.assert_array_equal(sa, sb)
        np.testing.assert_array_equal(ta, tb)
        assert na == nb and tpa == tpb
        statuses |= set(sa.tolist())
    assert statuses == {0, 1, 2}            # OK, DISABLED (watchdog) and FAULT all happened


def _cmd(name, wheels, g, counter):
    a, b = wheels
    return pcwproto.encode_data(name, {f"TorqueRoll{a}": g[0], f"TorqueSteer{a}": g[1],
                                       f"TorqueRoll{b}": g[2], f"TorqueSteer{b}": g[3]}, counter)


def test_c_drives_on_the_bus_send_the_same_frames():
    id12 = pcwproto.message("DriveCmd12").frame_id
    id34 = pcwproto.message("DriveCmd34").frame_id
    frames = {}
    for backend in ("python", "c"):
        p = Plant(backend=backend)
        p.reset(phi=PHI0, twist=(0.3, 0.0, 0.2))
        dc = DrivesCan(p)
        rng = np.random.default_rng(5)
        out = []
        for k in range(200):
            g = rng.uniform(-3.0, 3.0, 8).round(2)
            dc.rx(id12, _cmd("DriveCmd12", (1, 2), g[:4], k % 16))
            if k % 5:                       # wheels 3 and 4 miss some commands
                dc.rx(id34, _cmd("DriveCmd34", (3, 4), g[4:], k % 16))
            dc.advance(0.002)
            out.extend(dc.tx())
        frames[backend] = (out, dict(dc.rejects))
    (fa, ra), (fb, rb) = frames["python"], frames["c"]
    assert ra == rb
    assert [i for i, _ in fa] == [i for i, _ in fb]
    for (i, da), (_, db) in zip(fa, fb):
        sa = pcwproto.decode(can.Message(arbitration_id=i, data=da, is_extended_id=False))
        sb = pcwproto.decode(can.Message(arbitration_id=i, data=db, is_extended_id=False))
        for sig in ("SteerAngle", "RollVel", "SteerVel"):
            res = pcwproto.message(i).get_signal_by_name(sig).scale
            assert abs(float(sa[sig]) - float(sb[sig])) <= res * (1 + 1e-9)
        assert sa["DriveStatus"] == sb["DriveStatus"]


def test_c_drive_noise_is_seeded_and_has_the_asked_sigma():
    def readings(seed):
        p = Plant(backend="c")
        p.reset(twist=(0.2, 0.0, 0.1))
        d = Drives(p, noise_angle=1e-3, noise_roll_vel=0.05, noise_steer_vel=0.05, seed=seed)
        truth = p.joint_state()[1][0::2]
        return np.array([d.measure()["roll_vel"] for _ in range(2000)]) - truth

    a, b, c = readings(1), readings(1), readings(2)
    np.testing.assert_array_equal(a, b)
    assert np.any(a != c)
    for col in a.T:
        assert np.std(col) == pytest.approx(0.05, rel=0.08)
        assert abs(np.mean(col)) < 4 * 0.05 / math.sqrt(len(col))


def test_floor_patches_are_half_open_and_the_last_wins():
    f = Floor.from_spec([[0.0, 0.0, 1.0, 1.0, 0.1], {"x0": 0.5, "y0": 0.5, "x1": 2.0, "y1": 2.0,
                                                     "mu": 0.9}])
    assert f.mu_at(0.25, 0.25, 0.6) == 0.1
    assert f.mu_at(0.75, 0.75, 0.6) == 0.9          # overlap: the later patch
    assert f.mu_at(1.0, 0.25, 0.6) == 0.6           # x1 is outside
    assert f.mu_at(0.0, 0.0, 0.6) == 0.1            # x0, y0 inside
    assert Floor.from_spec(f.as_spec()).patches == f.patches
    with pytest.raises(ValueError):
        Patch(1.0, 0.0, 0.0, 1.0, 0.1)
    with pytest.raises(ValueError):
        Patch(0.0, 0.0, 1.0, 1.0, -0.1)
    # removing the floor restores the base mu in both plants
    for backend in ("python", "c"):
        p = Plant(PlantParams(mu=0.6), backend=backend)
        p.set_floor(Floor([Patch(-1.0, -1.0, 1.0, 1.0, 0.2)]))
        np.testing.assert_array_equal(p.mu, [0.2] * 4)
        p.set_floor(None)
        np.testing.assert_array_equal(p.mu, [0.6] * 4)


def test_c_drive_bias_agrees_with_the_python_drives():
    bias = {"bias_angle": [1e-3, -2e-3, 0.0, 5e-4], "bias_roll_vel": 0.05,
            "bias_steer_vel": [0.0, 0.0, -0.02, 0.0]}
    got = {}
    for backend in ("python", "c"):
        p = Plant(backend=backend)
        p.reset(phi=PHI0, twist=(0.3, 0.0, 0.2))
        p.advance(np.zeros(8), 0.01)
        got[backend] = (Drives(p, **bias).measure(), Drives(p).measure())
    for key, res in (("steer_angle", 1e-4), ("roll_vel", 2e-3), ("steer_vel", 2e-3)):
        np.testing.assert_allclose(got["c"][0][key], got["python"][0][key], rtol=0, atol=res)
    # the bias is what moved the readings (beyond quantisation)
    shift = got["python"][0]["steer_angle"] - got["python"][1]["steer_angle"]
    np.testing.assert_allclose(shift, bias["bias_angle"], rtol=0, atol=1.01e-4)
    assert np.all(np.abs(got["c"][0]["roll_vel"] - got["c"][1]["roll_vel"] - 0.05) <= 2.01e-3)
    with pytest.raises(ValueError):
        Drives(Plant(backend="c"), bias_angle=[0.0, math.nan, 0.0, 0.0])
