"""The C core's exact allocation (pcw_dist_exact, float32) against independent solvers.

Oracles (float64): scipy's HiGHS LP for the largest deliverable fraction alpha* (tests/python/
alloc_oracle.py), the reference's zonotope facets for the same number, and the reference's
exhaustive active-set enumeration for the closest allocation (on the LP's face when alpha* < 1).
The C code: with box limits the zonotope's facets for alpha* and a semismooth Newton method on the
3-D dual for G (pcw_dist_box.c); with the friction polygon a parametric active-set homotopy.

Cases: random steering angles, random wrench directions scaled so that the unconstrained MTN /
MIFDC torques use 0.8 to 2.5 times the limits (about a third feasible, two thirds not), box limits
of the default set and of the paper-run kind (a few N m). Tolerances (float32), measured on these
cases and printed: feasible G within 2e-4 of max |T| (measured ~1e-6); alpha within 1e-4
relative (measured ~1e-6); J_I^T G = alpha F* within 1e-4 of |F*|; infeasible G within 1e-2 of
max |T| except on faces the oracle shows to be near-degenerate (a generator within 1e-3 rad of
the face's plane), where float32 may pick another point of a face that is a sliver; never a
torque beyond its limit (exactly: the output is clamped).
"""
import numpy as np
import pytest

from alloc_oracle import exact_alloc, lp_alpha
from pcwffi import core as native
from pcwsim.reference import distribution as dist

N_CASES = 1500          # per scheme and limit set: 6000 solves in all, about 15 s


def _cases(rng, T, n):
    for _ in range(n):
        phi = rng.uniform(-np.pi, np.pi, 4)
        d = rng.normal(size=3) * np.array([100.0, 100.0, 10.0])
        J = native.kin(phi).J_I
        g1 = native.particular(phi, d, "mifdc")
        yield phi, J, d * rng.uniform(0.8, 2.5) / float(np.max(np.abs(g1) / T))


def _thin_face(J, F, T):
    _, n = lp_alpha(J, F, T)
    c = np.abs(J @ n) / (np.linalg.norm(J, axis=1) * np.linalg.norm(n))
    return bool(np.any((c > 1e-9) & (c < 1e-3)))


@pytest.mark.parametrize("box", [None, (1.93, 2.05)], ids=["default-limits", "paper-run-box"])
def test_exact_allocation_against_lp_and_enumeration(box):
    rng = np.random.default_rng(8)
    T = native.torque_limits() if box is None else np.tile(box, 4)
    stats = {"feasible": 0, "infeasible": 0, "thin": 0, "g_feas": 0.0, "g_inf": 0.0, "alpha": 0.0,
             "dir": 0.0, "iters": 0}
    for phi, J, F in _cases(rng, T, N_CASES):
        for scheme in ("mtn", "mifdc"):
            gp = native.particular(phi, F, scheme)
            a = native.alloc(phi, F, scheme, limits=True, redistribution="exact", t_lim=T)
            assert np.all(np.abs(a.gamma) <= T), "a limit exceeded"
            stats["iters"] = max(stats["iters"], a.passes)
            alpha, G = exact_alloc(J, gp, F, T)
            # the reference's facets agree with HiGHS on alpha
            ar, _ = dist.max_fraction(J, F, T)
            assert ar == pytest.approx(alpha, rel=1e-9, abs=1e-12)
            dir_err = np.linalg.norm(J.T @ a.gamma - a.delivered * F) / np.linalg.norm(F)
            stats["dir"] = max(stats["dir"], dir_err)
            assert dir_err < 1e-4
            if alpha >= 1.0:
                stats["feasible"] += 1
                assert a.delivered == 1.0 and not a.scaled
                e = np.max(np.abs(a.gamma - G)) / T.max()
                stats["g_feas"] = max(stats["g_feas"], e)
                assert e < 2e-4
                continue
            stats["infeasible"] += 1
            assert a.delivered == pytest.approx(alpha, rel=1e-4)
            stats["alpha"] = max(stats["alpha"], abs(a.delivered - alpha) / alpha)
            assert a.flags & native.FLAG_SCALED and a.flags & native.FLAG_INFEASIBLE
            if G is None or _thin_face(J, F, T):
                stats["thin"] += 1
                continue
            e = np.max(np.abs(a.gamma - G)) / T.max()
            stats["g_inf"] = max(stats["g_inf"], e)
            assert e < 1e-2
    print(f"\n[exact allocation, {'default' if box is None else box} limits] {stats['feasible']} feasible "
          f"(G err max {stats['g_feas']:.1e} of T), {stats['infeasible']} infeasible (alpha rel err max "
          f"{stats['alpha']:.1e}, G err max {stats['g_inf']:.1e} of T, {stats['thin']} on thin faces not "
          f"compared), direction err max {stats['dir']:.1e}, at most {stats['iters']} iterations")
    assert stats["feasible"] > 200 and stats["infeasible"] > 200


def test_backoff_matches_the_reference():
    """alloc_backoff d: the closest allocation to min(1, alpha*/(1+d)) of the wrench."""
    rng = np.random.default_rng(9)
    T = np.tile([1.93, 2.05], 4)
    n_band = 0
    for phi, J, F in _cases(rng, T, 300):
        gp = native.particular(phi, F, "mtn")
        a = native.alloc(phi, F, "mtn", limits=True, t_lim=T, backoff=0.01)
        G, _, alpha = dist.exact(J, gp, F, T, backoff=0.01)
        raw, _ = dist.max_fraction(J, F, T, cap=False)
        if np.all(np.abs(gp) <= T):
            continue
        assert a.delivered == pytest.approx(alpha, rel=1e-4)
        assert alpha == pytest.approx(min(1.0, raw / 1.01), rel=1e-12)
        assert np.max(np.abs(a.gamma - G)) <= 2e-3 * T.max()
        if 1.0 <= raw < 1.01:
            n_band += 1       # feasible, but within d of the boundary: SCALED, not INFEASIBLE
            assert a.flags & native.FLAG_SCALED and not a.flags & native.FLAG_INFEASIBLE
    print(f"\n[exact allocation, back-off 0.01] 300 cases match the reference; {n_band} in the band")


def test_friction_polygon_against_lp():
    """With the per-wheel friction circle (inscribed 24-gon): alpha* against HiGHS with the same
    rows, every wheel inside its circle, the direction kept."""
    from scipy.optimize import linprog
    rng = np.random.default_rng(10)
    T = np.tile([20.0, 10.0], 4)              # a box that does not bind: the circle does
    q = np.full(4, 310.49)
    fmax = 0.6 * q
    r, b = 0.055, 0.020
    th = np.radians(15.0 * np.arange(24))
    cos_p = np.cos(np.pi / 24)
    worst = 0.0
    for phi, J, F in _cases(rng, T, 200):
        F = F * 0.6                           # about half within the circles
        gp = native.particular(phi, F, "mifdc")
        a = native.exact(J, gp, F, T, circle=True, circle_force=fmax, r=r, b=b)
        use = np.hypot(a.gamma[0::2] / r, a.gamma[1::2] / b) / fmax
        assert np.all(use <= 1.0 + 1e-4)       # the polygon's vertices lie on the circle
        assert np.linalg.norm(J.T @ a.gamma - a.delivered * F) <= 1e-4 * np.linalg.norm(F)
        # LP: max alpha with the box and the polygon rows (b/r cos t, sin t) . x <= b Fmax cos(pi/24)
        rows, rhs = [], []
        for i in range(4):
            for t in th:
                row = np.zeros(9)
                row[2 * i], row[2 * i + 1] = b / r * np.cos(t), np.sin(t)
                rows.append(row)
                rhs.append(b * fmax[i] * cos_p)
        c = np.zeros(9)
        c[8] = -1.0
        res = linprog(c, A_ub=np.array(rows), b_ub=np.array(rhs), A_eq=np.hstack([J.T, -F[:, None]]),
                      b_eq=np.zeros(3), bounds=[(-t, t) for t in T] + [(0.0, 1.0)], method="highs")
        assert res.status == 0
        worst = max(worst, abs(a.delivered - res.x[8]) / res.x[8])
        assert a.delivered == pytest.approx(res.x[8], rel=2e-4)
    print(f"\n[exact allocation, friction polygon] 200 cases: alpha vs HiGHS max rel err {worst:.1e}")


def test_warm_start_along_a_slow_sweep_equals_cold():
    rng = np.random.default_rng(11)
    T = np.tile([1.93, 2.05], 4)
    hits = solves = 0
    for _ in range(20):
        phi0, dphi = rng.uniform(-np.pi, np.pi, 4), rng.normal(size=4) * 0.3
        f0, f1 = rng.normal(size=3) * [400, 400, 30], rng.normal(size=3) * [400, 400, 30]
        w = native.WarmStart()
        for t in np.linspace(0.0, 1.0, 100):
            phi = phi0 + t * dphi
            F = (1 - t) * f0 + t * f1
            J = native.kin(phi).J_I
            gp = native.particular(phi, F, "mtn")
            aw = native.exact(J, gp, F, T, warm=w, backoff=0.01)
            ac = native.exact(J, gp, F, T, backoff=0.01)
            assert aw.delivered == pytest.approx(ac.delivered, rel=1e-4)
            assert np.max(np.abs(aw.gamma - ac.gamma)) <= 5e-3 * T.max()
            solves += 1
            hits += bool(aw.flags & native.FLAG_WARM)
    print(f"\n[exact allocation] warm start accepted in {hits} of {solves} solves of slow sweeps")
    assert hits > solves / 3


def _lp_alpha_uncapped(J, F, T):
    from scipy.optimize import linprog
    c = np.zeros(9)
    c[8] = -1.0
    r = linprog(c, A_eq=np.hstack([J.T, -F[:, None]]), b_eq=np.zeros(3),
                bounds=[(-t, t) for t in T] + [(0.0, None)], method="highs")
    assert r.status == 0, r.message
    return float(r.x[8])


def test_max_fraction_is_the_lp_optimum_uncapped():
    """pcw_dist_max_fraction (the planner's API): the zonotope facets in float32 against HiGHS in
    float64, inside (> 1) and outside (< 1) the limits."""
    rng = np.random.default_rng(12)
    T = np.tile([1.93, 2.05], 4)
    worst = 0.0
    n_in = 0
    for phi, J, F in _cases(rng, T, 500):
        a_c = native.max_fraction(J, F, T)
        a_lp = _lp_alpha_uncapped(J, F, T)
        worst = max(worst, abs(a_c - a_lp) / a_lp)
        assert a_c == pytest.approx(a_lp, rel=1e-4)
        n_in += a_lp > 1.0
    assert native.max_fraction(native.kin(np.zeros(4)).J_I, [0.0, 0.0, 0.0], T) == float("inf")
    print(f"\n[max fraction] 500 cases ({n_in} inside the limits): vs HiGHS max rel err {worst:.1e}")
    assert 50 < n_in < 450


def _aligned_cases(rng, T, n, spread):
    """Casters nearly aligned with one direction of travel (every straight cruise of the demo's
    move: phi_i + beta_i = c mod pi, within `spread` rad): the generators of the four roll joints
    are then nearly coplanar, the zonotope's faces thin."""
    from pcwsim.reference.params import Params
    beta = Params().beta_arr
    for _ in range(n):
        c = rng.uniform(-np.pi, np.pi)
        phi = c - beta + np.pi * rng.integers(0, 2, 4) + rng.normal(size=4) * spread
        d = rng.normal(size=3) * np.array([100.0, 100.0, 10.0])
        J = native.kin(phi).J_I
        g1 = native.particular(phi, d, "mtn")
        yield phi, J, d * rng.uniform(0.8, 2.5) / float(np.max(np.abs(g1) / T))


@pytest.mark.parametrize("spread", [1e-2, 1e-3])
def test_exact_allocation_with_nearly_aligned_casters(spread):
    """The poses of the SIL limit runs (found there: the earlier active-set homotopy delivered up
    to 12 % less than alpha* / (1 + d) on every other step in such poses): alpha and the
    direction against HiGHS, strict and with the back-off, never beyond a limit."""
    rng = np.random.default_rng(13)
    T = np.tile([2.123, 2.094], 4).astype(np.float32).astype(float)  # the limits as the core holds them
    worst = {0.0: 0.0, 0.01: 0.0}
    n_inf = 0
    for phi, J, F in _aligned_cases(rng, T, 400, spread):
        a_lp = _lp_alpha_uncapped(J, F, T)
        n_inf += a_lp < 1.0
        for scheme in ("mtn", "mifdc"):
            gp = native.particular(phi, F, scheme)
            for d in (0.0, 0.01):
                a = native.exact(J, gp, F, T, backoff=d)
                assert np.all(np.abs(a.gamma) <= T)
                want = 1.0 if np.all(np.abs(gp) <= T) else min(1.0, a_lp / (1.0 + d))
                worst[d] = max(worst[d], abs(a.delivered - want) / want)
                assert a.delivered == pytest.approx(want, rel=1e-4)
                assert not a.flags & native.FLAG_ITER_CAP
                derr = np.linalg.norm(J.T @ a.gamma - a.delivered * F) / np.linalg.norm(F)
                assert derr < 1e-4
    print(f"\n[exact allocation, casters aligned within {spread:g} rad] 400 cases ({n_inf} infeasible): "
          f"delivered vs HiGHS max rel err {worst[0.0]:.1e} strict, {worst[0.01]:.1e} with back-off 0.01")
    assert n_inf > 100
