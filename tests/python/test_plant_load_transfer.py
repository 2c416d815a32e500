"""Load transfer (MATH.md §4a) three ways: the plant from its own bodies' accelerations, the C
core and the numpy reference from the acceleration of the centre with the robot's mass height.

The plant resolves the statically indeterminate support the same way (equally compliant contacts:
loads affine in the contact position) but from every body at its own height and position (forks
and wheels move with the casters); the core and the reference put the centre of mass at the
robot centre. The difference is the forks' and wheels' offset: about 2 N of 310 N.
"""
import numpy as np
import pytest

from pcwffi import core as native
from pcwsim.plant import Plant, PlantParams
from pcwsim.reference import ground
from pcwsim.reference.params import Params

BETA = np.radians([45.0, 135.0, 225.0, 315.0])


def _drive(phi, gamma, steps=500, **kw):
    p = Plant(PlantParams(**kw), dt=2e-4)
    p.reset(phi=phi)
    tw = []
    for _ in range(steps):
        p.step(np.asarray(gamma, dtype=float))
        tw.append(p.twist.copy())
    tw = np.array(tw)
    acc = (tw[-1, :2] - tw[-51, :2]) / (50 * 2e-4)        # steady, B frame (no rotation here)
    return p, acc


def test_at_rest_the_loads_carry_the_weight():
    p, _ = _drive(np.zeros(4), np.zeros(8), steps=60)
    q = p.truth()["wheel_load"]
    assert q.sum() == pytest.approx(p.params.m_total * 9.81, rel=1e-9)
    np.testing.assert_allclose(q, q[0], rtol=1e-9)         # symmetric: m g / 4 each


@pytest.mark.parametrize("phi, gamma", [
    (BETA, np.tile([3.0, 0.0], 4)),                        # all wheels along +x, pushing forward
    (BETA - np.pi / 2, np.tile([2.5, 0.0], 4)),            # all along +y
    (BETA + 0.3, np.tile([-2.0, 0.0], 4)),                 # braking, casters turned
])
def test_plant_core_and_reference_agree(phi, gamma):
    p, acc = _drive(phi, gamma)
    assert np.linalg.norm(acc) > 0.5                       # a real acceleration
    q_plant = p.truth()["wheel_load"]
    q_core = native.wheel_loads(p.phi, acc)
    q_ref = ground.wheel_loads(Params(), p.phi, acc)
    np.testing.assert_allclose(q_core, q_ref, atol=1e-3)
    np.testing.assert_allclose(q_plant, q_ref, atol=3.0)   # the forks' and wheels' offsets
    # the transfer itself is much larger than that: accelerating unloads the leading wheels
    q_static = ground.wheel_loads(Params(), p.phi, None)
    assert np.abs(q_ref - q_static).max() > 20.0
    lead = np.asarray(ground.geometry(Params(), p.phi)[4]) @ acc > 0
    assert np.all(q_plant[lead] < q_static[lead])


def test_payload_height_raises_the_transfer():
    lo, acc_lo = _drive(BETA, np.tile([3.0, 0.0], 4), m_payload=50.0, z_payload=0.2)
    hi, acc_hi = _drive(BETA, np.tile([3.0, 0.0], 4), m_payload=50.0, z_payload=0.8)
    d_lo = np.ptp(lo.truth()["wheel_load"])
    d_hi = np.ptp(hi.truth()["wheel_load"])
    assert d_hi > d_lo + 20.0
    ref = ground.wheel_loads(Params(payload_mass=50.0, payload_com_height=0.8), hi.phi, acc_hi)
    np.testing.assert_allclose(hi.truth()["wheel_load"], ref, atol=3.0)


def test_contacts_and_resistances_follow_the_loads():
    """The friction circle of each contact is mu Q_i of its current load: under a hard push the
    unloaded front wheels reach it first."""
    p, _ = _drive(BETA, np.tile([6.5, 0.0], 4), steps=800, mu=0.25)
    tr = p.truth()
    q = tr["wheel_load"]
    front = np.asarray(ground.geometry(Params(), p.phi)[4])[:, 0] > 0
    assert np.all(q[front] < q[~front])
    assert tr["slipping"][front].all() and not tr["slipping"][~front].any()
    np.testing.assert_allclose(tr["friction_ratio"][front], 1.0, atol=5e-3)


def test_load_transfer_off_or_explicit_loads_keep_them_constant():
    p, _ = _drive(BETA, np.tile([3.0, 0.0], 4), load_transfer=False)
    np.testing.assert_allclose(p.truth()["wheel_load"], p.params.q)
    p, _ = _drive(BETA, np.tile([3.0, 0.0], 4), q_load=(300.0, 320.0, 320.0, 300.0))
    np.testing.assert_allclose(p.truth()["wheel_load"], [300.0, 320.0, 320.0, 300.0])
