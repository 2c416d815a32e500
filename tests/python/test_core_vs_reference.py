"""The C core (float32, through pcwffi.core over build/host/libpcw_core.so) against the numpy
reference (float64, written from MATH.md) on random configurations.

The library is a prerequisite of `make test-python` (mk/15-reference.mk): a missing library is
an error here, not a skip. Branch decisions (a torque at its limit, a pivot at its tolerance, a
determinant at the Eq. 28 guard) may legitimately go either way between float32 and float64;
such cases are recognised from the reference's own margins and only those are excused.
"""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, example, given, settings, strategies as st

from pcwffi import core as native
from pcwsim.reference import control as ctrl, distribution as dist, dynamics as dyn
from pcwsim.reference import ground, kinematics as kin, nonslip, trajectory as tr
from pcwsim.reference.params import Params
from pcwsim.reference.testing import payloads as _payloads, phis, twists, wrenches
from pcwsim.reference.tolerances import (ATOL_FRES, BRANCH_MARGIN, COND_MAX, DET_BAND, FLOOR_MU, PIVOT_BAND,
                                         TOL_CHAIN, TOL_DIST, TOL_DYN, TOL_EQ14, TOL_KIN, TOL_MU,
                                         TOL_PER_COND, TOL_PLAN, TOL_TRAJ, TOL_UTIL)

# float32 tolerances: written once, in pcwsim.reference.tolerances (also in the vector header).
N_CONFIGS = 1000     # random configurations per main property (issue 2: at least 1000)

P = Params().as_float32()      # the values the C core holds
MANY = settings(max_examples=N_CONFIGS, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])
SOME = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SCHEMES = list(dist.Scheme)
payloads = _payloads.map(lambda par: par.as_float32())


def close(c, r, tol, floor=0.0, what="", atol=0.0):
    """max |c - r| <= tol * (max |r| + floor) + atol."""
    c, r = np.asarray(c, dtype=float), np.asarray(r, dtype=float)
    scale = float(np.max(np.abs(r))) + floor
    err = float(np.max(np.abs(c - r))) if r.size else 0.0
    bound = tol * max(scale, 1e-30) + atol
    assert err <= bound, f"{what}: |C - numpy| = {err:.3e} > {tol:g} * {scale:.3e} + {atol:g}\nC     {c}\nnumpy {r}"


def f32(x):
    """Inputs rounded to float32 first, so both sides start from the same numbers."""
    return np.asarray(x, dtype=np.float32).astype(float)


# ---- parameters ---------------------------------------------------------------------------

def test_parameter_names_and_defaults_agree():
    defaults = native.params_default()
    mine = native.params_array(P)
    for d, v in zip(native.param_descriptors(), mine):
        assert np.float32(v) == np.float32(d.default), d.name
    assert set(defaults) == {d.name for d in native.param_descriptors()}
    close(native.torque_limits(), P.T_lim, 1e-6, what="T_lim")
    g, ref = native.ground_coeffs(), ground.coeffs(P)
    for key in ("Q", "p", "F_R", "M_R", "M_T"):
        assert g[key] == pytest.approx(ref[key], rel=1e-6), key


@pytest.mark.parametrize("change", [dict(b=0.3), dict(m_base=-1.0), dict(reg_fraction=1.0),
                                    dict(r=float("nan")), dict(plan_margin=0.0)])
def test_invalid_parameter_sets_are_rejected_by_both(change):
    bad = P.with_(**change)
    with pytest.raises(ValueError):
        bad.validate()
    ok, reason = native.params_validate(bad)
    assert not ok and reason


# ---- kinematics ---------------------------------------------------------------------------

@MANY
@given(phis, twists, st.lists(st.floats(-30, 30), min_size=8, max_size=8))
def test_kinematics(phi, xd, qd_noise):
    phi, xd = f32(phi), f32(xd)
    k = native.kin(phi)
    close(k.J_I, kin.J_I(P, phi), TOL_KIN, what="J_I")
    close(k.J_F, kin.J_F(P, phi), TOL_KIN, what="J_F")
    close(k.A, kin.A_matrix(P, phi), TOL_KIN, what="A")
    close(k.B, kin.B_matrix(P, phi), TOL_KIN, what="B")
    qd, sd = native.joint_rates(phi, xd)
    close(qd, kin.J_I(P, phi) @ xd, TOL_KIN, 1e-3, what="qa_dot")
    close(sd, kin.sigma_dot(P, phi, xd), TOL_KIN, 1e-3, what="sigma_dot")
    q = f32(np.asarray(qd_noise))
    close(native.twist(phi, q), kin.J_F(P, phi) @ q, TOL_KIN, 1e-3, what="J_F qa_dot")
    e, s = native.slip(phi, q)
    close(e, kin.slip_residual(P, phi, q), 10 * TOL_KIN, 1e-3, what="slip residual")
    close(s, kin.slip_per_wheel(P, phi, q), 10 * TOL_KIN, 1e-3, what="slip per wheel")
    for i in range(4):
        close(native.wheel_jacobian(i, phi[i]), kin.J_chain(P, P.beta_arr[i], phi[i]), TOL_KIN, what="J_i")
        close(native.contact_point(i, phi[i]), kin.geometry(P, phi)[4][i], TOL_KIN, what="p_C")


@SOME
@given(st.tuples(st.floats(-10, 10), st.floats(-10, 10), st.floats(-3.1, 3.1)).map(np.array), twists,
       st.floats(0.0, 0.1))
def test_odometry(pose, xd, dt):
    pose, xd, dt = f32(pose), f32(xd), float(np.float32(dt))
    c, r = native.odom_step(pose, xd, dt), kin.odometry_step(pose, xd, dt)
    close(c[:2], r[:2], TOL_KIN, 1.0, what="odometry X, Y")
    assert abs(kin.wrap_angle(c[2] - r[2])) < 1e-5
    assert -math.pi - 1e-6 <= c[2] <= math.pi + 1e-6


# ---- dynamics -----------------------------------------------------------------------------

@MANY
@given(phis, twists, payloads)
def test_dynamics_model(phi, xd, par):
    phi, xd = f32(phi), f32(xd)
    m = native.model_full(phi, xd, params=par)
    L, mu = dyn.model(par, phi, xd)
    close(m.Lambda, L, TOL_DYN, what="Lambda*")
    close(m.mu, mu, TOL_MU, FLOOR_MU, what="mu*")
    close(m.F_res, ground.F_res(par, phi, xd), TOL_MU, FLOOR_MU, what="F_res", atol=ATOL_FRES)
    close(m.qa_dot, kin.J_I(par, phi) @ xd, TOL_KIN, 1e-3, what="qa_dot")
    close(native.lambda_chain_sum(phi, params=par), L, TOL_CHAIN, what="Lambda* by chains")
    close(native.actuated_mass(phi, params=par), dyn.M_actuated(par, phi), TOL_DYN, what="M_a")


@SOME
@given(phis)
def test_chain_model_and_bodies(phi):
    phi = f32(phi)
    for i in range(4):
        close(native.chain_mass(phi[i]), dyn.M_chain(P, phi[i]), TOL_DYN, what="M_i")
        close(native.lambda_i(i, phi[i]), dyn.Lambda_chain(P, P.beta_arr[i], phi[i]), TOL_CHAIN, what="Lambda_i")
    bd = dyn.bodies(P, phi)
    d = 1e-6
    for k, b in enumerate(native.bodies(phi)):
        assert b["mass"] == pytest.approx(bd.mass[k], rel=1e-6)
        assert b["izz"] == pytest.approx(bd.izz[k], rel=1e-6, abs=1e-12)
        close(b["pos"], bd.pos[k], TOL_DYN, what=f"body {k} pos")
        close(b["jv"], bd.Jv[k], TOL_DYN, what=f"body {k} jv")
        close(b["jw"], bd.Jw[k], TOL_DYN, what=f"body {k} jw")
        if b["kind"] == "wheel":
            i = b["wheel"]
            close(b["js"], bd.Js[i], TOL_DYN, what=f"wheel {i} js")
            assert b["ispin"] == pytest.approx(bd.i_spin, rel=1e-6)
            # d/dphi_i of the Jacobians: central differences of the reference's.
            e = np.zeros(4)
            e[i] = d
            bp, bm = dyn.bodies(P, phi + e), dyn.bodies(P, phi - e)
            close(b["djv"], (bp.Jv[k] - bm.Jv[k]) / (2 * d), 1e-4, what=f"body {k} djv")
            close(b["djw"], (bp.Jw[k] - bm.Jw[k]) / (2 * d), 1e-4, 1.0, what=f"body {k} djw")
            close(b["djs"], (bp.Js[i] - bm.Js[i]) / (2 * d), 1e-4, what=f"body {k} djs")


# ---- ground and non-slip ------------------------------------------------------------------

@MANY
@given(phis, twists, st.sampled_from([0.05, 0.5, 2.0]), st.sampled_from([0.05, 0.5, 2.0]))
def test_ground(phi, xd, er, et):
    phi, xd = f32(phi), f32(xd)
    qd, sd = native.joint_rates(phi, xd)
    rho, sig = qd[0::2], sd
    close(native.fres(phi, qd, sd, er, et), ground.F_res_joints(P, phi, rho, sig, er, et),
          TOL_MU, FLOOR_MU, what="F_res (eps)", atol=ATOL_FRES)
    close(native.fres(phi, qd, sd, er, et, form="eq11"), ground.F_res_eq11_joints(P, phi, rho, sig, er, et),
          TOL_MU, FLOOR_MU, what="F_res Eq. 11", atol=ATOL_FRES)
    close(native.joint_resistance(qd, sd, er, et), ground.joint_resistance(P, rho, sig, er, et),
          TOL_MU, FLOOR_MU, what="joint resistance",
          atol=ATOL_FRES * 0.02)   # per joint: M_T / eps_twist without the x12 of J_I,phi
    # Exact sign, away from zero rates (where float32 and float64 may disagree on the sign).
    if np.min(np.abs(rho)) > 1e-3 and np.min(np.abs(sig)) > 1e-3:
        close(native.fres(phi, qd, sd, 0.0, 0.0), ground.F_res_joints(P, phi, rho, sig, 0.0, 0.0),
              TOL_MU, FLOOR_MU, what="F_res exact sign", atol=ATOL_FRES)


@SOME
@given(st.lists(st.floats(-15, 15), min_size=8, max_size=8).map(np.array), st.floats(0.3, 1.0), phis)
def test_nonslip(gamma, margin, phi):
    gamma, margin, phi = f32(gamma), float(np.float32(margin)), f32(phi)
    lim = P.nonslip_limits
    if np.all(np.abs(np.abs(gamma) - margin * lim) > 1e-4 * lim):
        want = sum(1 << j for j in range(8) if abs(gamma[j]) > margin * lim[j])
        assert native.eq12_check(gamma, margin) == want
    util, v = native.circle_check(gamma, margin)
    # (a torque of 1e-30 N m squares below float32's range: an absolute floor)
    close(util, nonslip.friction_use(P, gamma), 1e-5, what="friction circle", atol=1e-12)
    ref = nonslip.friction_use(P, gamma)
    if np.all(np.abs(ref - margin) > 1e-4):
        assert v == sum(1 << i for i in range(4) if ref[i] > margin)
    mres = [P.M_R, P.M_T]
    ref14 = nonslip.eq14_bound(P, phi)
    for i in range(4):
        close(native.eq14_bound(i, phi[i], mres), ref14[i], TOL_EQ14, what="Eq. 14")
    acc = gamma[:2] / 2.0
    if abs(math.hypot(*acc) - margin * P.mu * P.g) > 1e-4:
        assert native.accel_check(acc, margin) == (math.hypot(*acc) <= margin * P.mu * P.g)


# ---- distribution -------------------------------------------------------------------------

def eq28_ratio(par, phi):
    M = dist.eq28_matrix(par, phi)
    return abs(np.linalg.det(M)) / np.prod(np.linalg.norm(M, axis=1))


def near_branch(res: dist.Result) -> bool:
    """True when float32 may take another branch of the redistribution than float64."""
    info = res.info
    if info.get("margin", np.inf) < BRANCH_MARGIN:
        return True
    pv = info.get("pivot", np.inf)
    if dist.REDIST_RTOL / PIVOT_BAND < pv < dist.REDIST_RTOL * PIVOT_BAND:
        return True
    return info.get("cond", 1.0) > COND_MAX


def exact_near_branch(par, phi, F, T, r: dist.Result, g32=None) -> bool:
    """True when float32 may legitimately differ from float64 in the exact allocation: a joint
    (of either result) within 1e-3 of the at-limit threshold, alpha within 1e-3 of 1 (the
    feasible set is a sliver there), or (alpha < 1) a face of the limit zonotope with a generator
    within 1e-3 rad of its plane (there the optimum itself moves by N m for 1e-4 of alpha;
    MATH.md §6a)."""
    for g in (r.gamma, g32):
        if g is None:
            continue
        u = np.abs(g) / T
        if np.any((u > 1 - 1e-3) & (u < 1 - 1e-6)):
            return True
    JI = kin.J_I(par, phi)
    alpha, n = dist.max_fraction(JI, F, T, cap=False)
    if abs(alpha - 1.0) < 1e-3:
        return True
    if alpha < 1.0:
        c = np.abs(JI @ n) / (np.linalg.norm(JI, axis=1) * np.linalg.norm(n))
        if np.any((c > 1e-9) & (c < 1e-3)):
            return True
        # parallel generators among the face's free joints (e.g. phi_2 = phi_4 = 0): the split
        # between them is where float32 differs (a known limit, pcw_dist.h)
        K = np.flatnonzero(c <= 1e-9)
        U = JI[K] / np.linalg.norm(JI[K], axis=1)[:, None]
        cos = np.abs(U @ U.T) - np.eye(len(K))
        if np.any(cos > 1 - 1e-4):
            return True
    return False


def compare_alloc(par, phi, F, scheme, limits, redistribution=dist.EXACT):
    """The C core's allocation against the reference's, with the same per-wheel limits (static
    loads at phi's contact points)."""
    paper = redistribution == dist.PAPER
    red = "paper" if paper else "exact"
    T = ground.limits(par, ground.wheel_loads(par, phi))["t_lim"]
    if scheme == dist.Scheme.MIFDC_EQ28 and limits and paper:
        ratio = eq28_ratio(par, phi)
        if par.eq28_tol / DET_BAND < ratio < par.eq28_tol * DET_BAND:
            return "near"
        if ratio <= par.eq28_tol:
            a = native.alloc(phi, F, int(scheme), limits, params=par, redistribution=red)
            assert a.status == "PCW_ERR_SINGULAR" and a.flags & native.FLAG_EQ28_SINGULAR
            with pytest.raises(dist.SingularError):
                dist.distribute(par, phi, F, scheme, limits, T_lim=T, redistribution=redistribution)
            return "singular"
    r = dist.distribute(par, phi, F, scheme, limits, T_lim=T, redistribution=redistribution)
    a = native.alloc(phi, F, int(scheme), limits, params=par, redistribution=red)
    if limits and (near_branch(r) if paper else exact_near_branch(par, phi, F, T, r, a.gamma)):
        if not paper:
            assert np.all(np.abs(a.gamma) <= T * (1 + 1e-6))
        return "near"
    assert a.status == "PCW_OK"
    assert a.flags == r.flags, (a.flags, r.flags)
    if not (limits and not paper and r.delivered < 1.0):
        # (alpha < 1: a joint can sit a hair inside its bound in float32, see exact_near_branch)
        assert a.limited_mask == r.limited, (a.limited_mask, r.limited)
    if limits and not paper:
        # exact: float32 tolerances stated in pcw_dist.h (measured: feasible 1e-5 of max |G|,
        # alpha 1e-6 relative, infeasible G 1e-5 median)
        tol = 2e-4 if r.delivered == 1.0 else 1e-2   # alpha < 1: thin faces (pcw_dist.h)
        close(a.gamma, r.gamma, tol, what=f"gamma {scheme.name} exact")
        assert a.delivered == pytest.approx(r.delivered, rel=1e-4)
        close(a.achieved, r.achieved, tol, 1.0, what="achieved wrench")
        return "ok"
    tol = TOL_DIST if not limits else TOL_PER_COND * max(1.0, r.info.get("cond", 1.0))
    close(a.gamma, r.gamma, tol, what=f"gamma {scheme.name} limits={limits}")
    close(a.achieved, r.achieved, tol, 1.0, what="achieved wrench")
    assert a.delivered == pytest.approx(r.delivered, abs=tol * 10)
    return "ok"


@MANY
@given(phis, wrenches, st.sampled_from(SCHEMES))
def test_distribution(phi, F, scheme):
    phi, F = f32(phi), f32(F)
    outcomes = [compare_alloc(P, phi, F, scheme, lim) for lim in (False, True)]
    outcomes.append(compare_alloc(P, phi, F, scheme, True, dist.PAPER))
    assume("near" not in outcomes)


@SOME
@given(phis, wrenches, st.sampled_from(SCHEMES), payloads)
def test_distribution_with_payload(phi, F, scheme, par):
    phi, F = f32(phi), f32(F)
    assume("near" not in [compare_alloc(par, phi, F, scheme, lim) for lim in (False, True)]
           + [compare_alloc(par, phi, F, scheme, True, dist.PAPER)])


@MANY
@given(phis, wrenches, st.sampled_from(SCHEMES))
@example(np.array([0.0, 0.75, 0.0, 0.0]), np.array([851.0, 0.0, 0.0]), dist.Scheme.MTN)  # cond 6e3
def test_particular_projector_and_redistribution_alone(phi, F, scheme):
    phi, F = f32(phi), f32(F)
    if scheme == dist.Scheme.MIFDC_EQ28:
        assume(eq28_ratio(P, phi) > P.eq28_tol * DET_BAND)
    Gp, N = dist.particular_and_null(P, phi, F, scheme)
    close(native.particular(phi, F, int(scheme)), Gp, TOL_DIST, what="Gp")
    Nc = native.projector(phi, int(scheme))
    close(Nc, N, TOL_DIST * 10, what="N")
    # The algorithm on identical float32 inputs (the C projector, the C Gp).
    gp32 = f32(native.particular(phi, F, int(scheme)))
    info: dict = {}
    g, lim, failed, passes = dist.redistribute(gp32, Nc, f32(P.T_lim), float(np.float32(P.reg_fraction)), info)
    a = native.redistribute(gp32, Nc, f32(P.T_lim), P.reg_fraction)
    r = dist.Result(g, lim, 1.0, False, np.zeros(3), passes, info, failed)
    assume(not near_branch(r))
    assert (a.limited_mask, a.flags, a.passes) == (lim, r.flags, passes)
    tol_cond = TOL_PER_COND * max(1.0, info.get("cond", 1.0))
    close(a.gamma, g, tol_cond, what="redistributed gamma")
    assert a.delivered == 1.0


# ---- controller -----------------------------------------------------------------------------

refs = st.tuples(*[st.floats(-2, 2)] * 3, *[st.floats(-1, 1)] * 3, *[st.floats(-3, 3)] * 3).map(np.array)


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(phis, twists, st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-3, 3)).map(np.array),
       refs, st.sampled_from(SCHEMES), st.booleans(), st.booleans(), st.sampled_from([0.002, 0.01]),
       st.floats(0.0, 0.05), payloads)
def test_controller_steps(phi, xd, pose0, ref, scheme, comp, limits, dt, slip_noise, par):
    phi, xd, pose0, ref = f32(phi), f32(xd), f32(pose0), f32(ref)
    c = native.Controller(par)
    c.set_pose(pose0)
    s = ctrl.CtrlState(pose=pose0.copy())
    q = np.zeros(8)
    q[1::2] = phi
    qd = kin.J_I(par, phi) @ xd
    qd[0] += slip_noise / par.r                 # optional slip on wheel 1
    qd = f32(qd)
    for _ in range(3):
        if scheme == dist.Scheme.MIFDC_EQ28:
            ratio = eq28_ratio(par, phi)
            assume(not par.eq28_tol / DET_BAND < ratio < par.eq28_tol * DET_BAND)
        r = ctrl.step(par, s, phi, qd, dt, ref[0:3], ref[3:6], ref[6:9], scheme, comp, limits)
        o = c.step(q, qd, ref[0:3], ref[3:6], ref[6:9], scheme=int(scheme), compensation=comp,
                   limits=limits, dt=dt)
        slip = r.slip
        assume(np.all(np.abs(slip - par.slip_threshold) > 1e-4))
        close(o.twist, r.twist, TOL_KIN, 1e-3, what="twist")
        close(o.pose[:2], r.pose[:2], TOL_KIN, 1.0, what="pose")
        assert abs(kin.wrap_angle(o.pose[2] - r.pose[2])) < 1e-5
        close(o.f_comp, r.f_comp, TOL_MU, FLOOR_MU, what="F_comp", atol=ATOL_FRES)
        # F* is large when the (random) reference is far away: relative comparison.
        close(o.f_star, r.f_star, TOL_MU, FLOOR_MU, what="F*", atol=ATOL_FRES)
        assert o.slip_mask == r.slip_mask
        if limits:
            r_dist = dist.distribute(par, phi, r.f_star, scheme, limits, T_lim=r.t_lim)
            if exact_near_branch(par, phi, r.f_star, r.t_lim, r_dist, o.gamma):
                return
            # Q_i = W/4 + transfer: a difference of large terms near lift-off, so relative to m g
            close(o.wheel_load, r.wheel_load, 1e-5, par.total_mass * par.g, what="wheel loads (load transfer)")
            close(o.t_lim, r.t_lim, 1e-4, what="per-wheel limits")
        assert (o.flags & ~native.FLAG_WARM) == r.flags
        assert o.limited_mask == r.limited or r.delivered < 1.0
        tol = TOL_DIST if not limits else (2e-4 if r.delivered == 1.0 else 1e-2)
        # F* carries the float32 error of the law; gamma is compared relative to it.
        close(o.gamma, r.gamma, max(tol, 2 * TOL_MU), FLOOR_MU * 0.1, what="gamma", atol=ATOL_FRES * 0.1)
        close(c.integral, s.integral, 1e-4, 1e-4, what="integral")


# ---- trajectory and planner -------------------------------------------------------------------

poses = st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-4, 4))


@MANY
@given(poses, poses, st.floats(0.1, 20.0), st.floats(-0.2, 1.2))
def test_trajectory_eval(start, goal, T, frac):
    start, goal, T = f32(start), f32(goal), float(np.float32(T))
    t = float(np.float32(frac * T))
    x, v, a = native.traj_eval(start, goal, T, t)
    rx, rv, ra = tr.Trajectory(tuple(start), tuple(goal), T).eval(t)
    move = float(np.max(np.abs(goal - start))) + 1e-3
    close(x, rx, TOL_TRAJ, move, what="x")
    close(v, rv, TOL_TRAJ, move * tr.S1_MAX / T, what="xd")
    close(a, ra, TOL_TRAJ, move * tr.S2_MAX / T ** 2, what="xdd")
    tau = float(np.float32(frac))
    prof = native.traj_profile(tau)
    ref = np.array(tr.s_profile(tau))
    close(prof, ref, TOL_TRAJ, 10.0, what="profile")


# Each check integrates ~1e3 RK steps in Python: few examples, and no shrinking (minutes).
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-1.5, 1.5)), phis,
       st.floats(1.5, 5.0), st.sampled_from(SCHEMES))
def test_planner_check_utilisation(goal, phi0, T, scheme):
    start = (0.0, 0.0, 0.0)
    goal, phi0 = tuple(f32(goal)), f32(phi0)
    ok, util = tr.check(P, tr.Trajectory(start, goal, T), phi0, scheme)
    assume(math.isfinite(util))
    c_ok, fail, c_util = native.traj_check(start, goal, phi0, T, int(scheme))
    if abs(util - 1.0) > TOL_UTIL:
        assert c_ok == ok, (fail, c_util, util)
    if ok and c_ok:   # the C check stops at its first failure: compare passing candidates only
        assert c_util == pytest.approx(util, rel=TOL_UTIL)


@pytest.mark.parametrize("goal, phi0, scheme", [
    ((2.0, 1.0, 0.0), (0.0, 0.0, 0.0, 0.0), dist.Scheme.MIFDC),          # the paper's Fig. 5 move
    ((2.0, 1.0, 0.0), (0.0, 0.0, 0.0, 0.0), dist.Scheme.MTN),
    ((-1.0, 0.5, 1.0), (0.3, -1.2, 2.0, 0.1), dist.Scheme.MIFDC),
    ((0.0, 0.0, 3.0), (0.0, 0.0, 0.0, 0.0), dist.Scheme.MTN),           # pure rotation
])
def test_planner_duration(goal, phi0, scheme, capsys):
    start = (0.0, 0.0, 0.0)
    T_ref = tr.plan_duration(P, start, goal, np.array(phi0), scheme)
    plan = native.traj_plan(start, goal, phi0, int(scheme))
    with capsys.disabled():   # shown in `make test`
        print(f"\n[core vs reference] plan to {goal} ({scheme.name}): C {plan.duration:.4f} s "
              f"({plan.candidates} candidates, {plan.iterations} iterations), numpy {T_ref:.4f} s")
    assert plan.outcome == "shortest"
    assert plan.duration == pytest.approx(T_ref, rel=TOL_PLAN)
