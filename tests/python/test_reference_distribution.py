"""Reference torque distribution (MATH.md §6) and the redistribution of docs/ARCHITECTURE.md."""
import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from pcwsim.reference import distribution as dist, kinematics as kin
from pcwsim.reference.params import Params
from pcwsim.reference.testing import phis, wrenches

P = Params()
SET = settings(max_examples=200, deadline=None)
SCHEMES = list(dist.Scheme)


def nonsingular(phi, scheme):
    try:
        dist.projector(P, phi, scheme)
        return True
    except dist.SingularError:
        return False


@SET
@given(phis, wrenches, st.sampled_from(SCHEMES))
def test_every_scheme_reproduces_the_wrench_without_limits(phi, F, scheme):
    assume(nonsingular(phi, scheme))
    r = dist.distribute(P, phi, F, scheme, limits=False)
    np.testing.assert_allclose(kin.J_I(P, phi).T @ r.gamma, F, atol=1e-9 * (1 + np.abs(F).max()))
    assert r.limited == 0 and r.delivered == 1.0 and not r.scaled


@SET
@given(phis, st.sampled_from([dist.Scheme.MTN, dist.Scheme.MIFDC]),
       st.lists(st.floats(-10, 10), min_size=8, max_size=8).map(np.array))
def test_consistent_null_spaces_produce_no_operational_force(phi, scheme, g_o):
    _, N = dist.particular_and_null(P, phi, np.zeros(3), scheme)
    np.testing.assert_allclose(kin.J_I(P, phi).T @ N @ g_o, 0.0, atol=1e-9)
    np.testing.assert_allclose(N @ N, N, atol=1e-9)                     # a projector
    assert np.linalg.matrix_rank(N, tol=1e-8) == 5


@SET
@given(phis, wrenches)
def test_mtn_is_minimum_norm(phi, F):
    g = dist.distribute(P, phi, F, dist.Scheme.MTN, limits=False).gamma
    np.testing.assert_allclose(g, np.linalg.lstsq(kin.J_I(P, phi).T, F, rcond=None)[0], atol=1e-9)


@SET
@given(phis)
def test_eq28_satisfies_its_own_eq27(phi):
    assume(nonsingular(phi, dist.Scheme.MIFDC_EQ28))
    # Jbar_F^T is a generalized inverse of J_F^T: Jbar_F^T J_F^T = E, so N is a projector.
    _, N = dist.particular_and_null(P, phi, np.zeros(3), dist.Scheme.MIFDC_EQ28)
    np.testing.assert_allclose(N @ N, N, atol=1e-7)
    np.testing.assert_allclose(N @ kin.J_F(P, phi).T, 0.0, atol=1e-9)


def test_eq28_null_space_leaks_and_its_matrix_changes_sign(capsys):
    """Measure, print and assert the Eq. 28 leak (MATH.md §6: median ~38 N per 1 N m)."""
    rng = np.random.default_rng(20261213)
    n = 3000
    det0 = np.linalg.det(dist.eq28_matrix(P, np.zeros(4)))
    leak, raw, flips, singular = [], [], 0, 0
    for _ in range(n):
        phi = rng.uniform(-np.pi, np.pi, 4)
        flips += np.sign(np.linalg.det(dist.eq28_matrix(P, phi))) != np.sign(det0)
        try:
            _, N = dist.particular_and_null(P, phi, np.zeros(3), dist.Scheme.MIFDC_EQ28)
        except dist.SingularError:
            singular += 1
            continue
        g = rng.normal(size=8)
        g /= np.linalg.norm(g)                                 # 1 N m of Gamma_o (2-norm)
        JIt = kin.J_I(P, phi).T
        leak.append(np.linalg.norm(JIt @ N @ g))
        raw.append(np.linalg.norm(JIt @ g))
    med, med_raw, frac = np.median(leak), np.median(raw), flips / n
    with capsys.disabled():   # shown in `make test`, not only with -s
        print(f"\n[reference] Eq. 28 null-space leak: median {med:.1f} N per 1 N m of Gamma_o "
              f"(no projection at all: {med_raw:.1f} N); det(J_F M_a J_I) changes sign in "
              f"{100 * frac:.2f}% of {n} configurations; {singular} rejected as singular")
    assert med > 10.0                  # clearly nonzero: the leak is real
    assert 20.0 < med < 60.0           # and of the size MATH.md reports (~38 N)
    assert 0.003 < frac < 0.1          # a small fraction, MATH.md says about 2%


def test_eq28_near_singular_configuration_is_rejected():
    # Bisect along a path from phi = 0 to a configuration where the determinant has flipped.
    rng = np.random.default_rng(7)
    d0 = np.linalg.det(dist.eq28_matrix(P, np.zeros(4)))
    while True:
        phi1 = rng.uniform(-np.pi, np.pi, 4)
        if np.sign(np.linalg.det(dist.eq28_matrix(P, phi1))) != np.sign(d0):
            break
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        same = np.sign(np.linalg.det(dist.eq28_matrix(P, mid * phi1))) == np.sign(d0)
        lo, hi = (mid, hi) if same else (lo, mid)
    with pytest.raises(dist.SingularError):
        dist.distribute(P, lo * phi1, np.array([10.0, 0.0, 0.0]), dist.Scheme.MIFDC_EQ28, True,
                        redistribution=dist.PAPER)
    # The exact allocation needs no projector (Eq. 28's Gp is MIFDC's): defined there too.
    dist.distribute(P, lo * phi1, np.array([10.0, 0.0, 0.0]), dist.Scheme.MIFDC_EQ28, True)
    # Without limits Eq. 28 needs no projector: Gp = J_F^T F is always defined.
    r = dist.distribute(P, lo * phi1, np.array([10.0, 0.0, 0.0]), dist.Scheme.MIFDC_EQ28, False)
    np.testing.assert_allclose(kin.J_I(P, lo * phi1).T @ r.gamma, [10.0, 0.0, 0.0], atol=1e-9)
    # The consistent schemes are fine there.
    for s in (dist.Scheme.MTN, dist.Scheme.MIFDC):
        dist.distribute(P, lo * phi1, np.array([10.0, 0.0, 0.0]), s, True)


@settings(max_examples=400, deadline=None)
@given(phis, wrenches, st.sampled_from(SCHEMES))
def test_exact_limits_are_never_exceeded_and_the_direction_kept(phi, F, scheme):
    r = dist.distribute(P, phi, F, scheme, limits=True)
    T = P.T_lim
    assert np.all(np.abs(r.gamma) <= T * (1 + 1e-12))
    JIt = kin.J_I(P, phi).T
    np.testing.assert_allclose(r.achieved, JIt @ r.gamma, atol=1e-9)
    Gp = dist.particular(P, phi, F, scheme)
    if np.all(np.abs(Gp) <= T):
        np.testing.assert_array_equal(r.gamma, Gp)
        assert r.limited == 0 and not r.scaled
    np.testing.assert_allclose(r.achieved, r.delivered * F, atol=1e-7 * (1 + np.abs(F).max()))
    assert 0.0 <= r.delivered <= 1.0 and r.scaled == (r.delivered < 1.0)


@settings(max_examples=400, deadline=None)
@given(phis, wrenches, st.sampled_from(SCHEMES))
def test_paper_heuristic_within_limits_when_it_succeeds(phi, F, scheme):
    assume(nonsingular(phi, scheme))
    r = dist.distribute(P, phi, F, scheme, limits=True, redistribution=dist.PAPER)
    T = P.T_lim
    Gp, N = dist.particular_and_null(P, phi, F, scheme)
    assert r.delivered == 1.0 and not r.scaled
    if np.all(np.abs(Gp) <= T):
        np.testing.assert_array_equal(r.gamma, Gp)
        assert r.limited == 0 and not r.failed
    elif not r.failed:
        assert np.all(np.abs(r.gamma) <= T * (1 + 1e-12))
        assert r.limited != 0
        S = np.array(r.limited_mask)
        np.testing.assert_allclose(np.abs(r.gamma[S]), P.reg_fraction * T[S], rtol=1e-9)
        if scheme != dist.Scheme.MIFDC_EQ28:
            np.testing.assert_allclose(r.achieved, F, atol=1e-8 * (1 + np.abs(F).max()))
    else:
        assert r.flags == dist.FLAG_INFEASIBLE | dist.FLAG_EXCEEDED


def test_infeasible_request_is_scaled_and_flagged():
    phi = np.array([0.2, -0.4, 1.0, 2.5])
    F = np.array([3000.0, -1000.0, 50.0])           # far beyond 4 * mu Q
    for s in SCHEMES:
        r = dist.distribute(P, phi, F, s, limits=True)
        assert r.scaled and r.limited != 0 and 0 < r.delivered < 0.5
        assert np.all(np.abs(r.gamma) <= P.T_lim * (1 + 1e-12))
        np.testing.assert_allclose(r.achieved, r.delivered * F, atol=1e-6)


@pytest.mark.parametrize("phi, F, passes", [
    ([0.7, 0.3, 1.3, 2.6], [-184.0, 286.0, -113.0], 1),     # one violator, one pass
    ([-1.0, 1.9, -0.3, -1.4], [175.0, -621.0, -106.0], 4),  # regulating creates new violators
])
def test_violations_are_regulated_and_the_wrench_kept(phi, F, passes):
    phi, F = np.array(phi), np.array(F)
    r0 = dist.distribute(P, phi, F, dist.Scheme.MIFDC, limits=False)
    assert np.count_nonzero(np.abs(r0.gamma) > P.T_lim) == 1
    r = dist.distribute(P, phi, F, dist.Scheme.MIFDC, limits=True, redistribution=dist.PAPER)
    assert not r.failed and r.limited != 0 and r.passes == passes
    np.testing.assert_allclose(r.achieved, F, atol=1e-9)
    S = np.array(r.limited_mask)
    assert np.count_nonzero(S) >= passes              # each pass adds at least one joint
    np.testing.assert_allclose(np.abs(r.gamma[S]), P.reg_fraction * P.T_lim[S])


def test_redistribution_follows_the_written_algorithm_on_a_hand_case():
    # N = projector onto the complement of e_0 in R^8 has rank 7: regulating joint 1 alone
    # just sets it; the others are untouched (rank-5 limit not hit).
    N = np.eye(8)
    N[0, 0] = 0.0
    Gp = np.array([1.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    T = np.full(8, 2.0)
    g, lim, failed, passes = dist.redistribute(Gp, N, T, 0.5)
    np.testing.assert_allclose(g, [1.0, 1.0, 0, 0, 0, 0, 0, 0])
    assert lim == 0b10 and not failed and passes == 1
    # A joint outside the range of N cannot be regulated: singular -> the heuristic fails and
    # returns its last iterate (here Gp) as it is.
    Gp = np.array([5.0, 1.0, 0, 0, 0, 0, 0, 0])
    g, lim, failed, _ = dist.redistribute(Gp, N, T, 0.5)
    assert failed
    np.testing.assert_allclose(g, Gp)
    # Six violators exceed rank N = 5: fails.
    Gp = np.array([0.0, 0.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0])
    g, lim, failed, _ = dist.redistribute(Gp, np.eye(8), T, 0.5)
    assert failed and np.max(np.abs(g)) == 3.0


def test_eq28_is_the_consistent_projector_when_M_a_is_a_multiple_of_E(monkeypatch):
    # MATH.md §6: Eq. 28 reduces to Jbar_F^T = J_I^T only if M_a is proportional to E.
    phi = np.array([0.4, -1.1, 2.2, 0.9])
    _, N_cons = dist.particular_and_null(P, phi, np.zeros(3), dist.Scheme.MIFDC)
    monkeypatch.setattr(dist, "M_actuated", lambda p, ph: 3.7 * np.eye(8))
    _, N28 = dist.particular_and_null(P, phi, np.zeros(3), dist.Scheme.MIFDC_EQ28)
    np.testing.assert_allclose(N28, N_cons, atol=1e-12)
