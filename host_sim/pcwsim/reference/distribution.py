"""Torque distribution (MATH.md §6), the exact allocation at the limits (MATH.md §6a) and the
paper's redistribution heuristic (docs/ARCHITECTURE.md), float64.

The exact allocation here is written from its definition, by a different method than the C core's
homotopy: the largest deliverable fraction from the facets of the zonotope J_I^T box (every facet
normal is the cross product of two generators J_j), and the closest allocation by enumerating
active sets (free / at +T / at -T) and keeping the KKT point. Box limits only (the friction
polygon is checked against the C core by the tests' KKT oracle, not here).

Every scheme is a particular solution Gp of F = J_I^T Gamma and a null projector N (8x8):
  MTN          Gp = J_I (J_I^T J_I)^-1 F,  N = E - J_I (J_I^T J_I)^-1 J_I^T
  MIFDC        Gp = J_F^T F,               N = E - J_F^T J_I^T          (consistent: J_I^T N = 0)
  MIFDC_EQ28   Gp = J_F^T F,               N = E - J_F^T Jbar_F^T,
               Jbar_F^T = (J_F M_a J_I)^-T J_I^T M_a^T   (Eq. 28 as printed; its null space leaks)

Singularity rules are the C core's documented ones (pcw_mat.h, pcw_dist.h), so branch decisions
agree: a Cholesky pivot d_k of N_S N_S^T is singular when d_k <= REDIST_RTOL * max_j |A_jj|;
J_F M_a J_I when |det| <= eq28_tol * (product of its row norms), eq28_tol a parameter.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from .dynamics import M_actuated
from .kinematics import J_F as _J_F, J_I as _J_I
from .params import Params

REDIST_RTOL = 1.0e-4    # PCW_DIST_REDIST_RTOL
MAX_PASSES = 8          # PCW_DIST_MAX_PASSES
NULL_RANK = 5           # rank of every scheme's N
FLAG_SCALED = 0x01
FLAG_INFEASIBLE = 0x02
FLAG_EQ28_SINGULAR = 0x04
FLAG_EXCEEDED = 0x20
EXACT, PAPER = 0, 1     # redistribution


class Scheme(enum.IntEnum):
    MTN = 0
    MIFDC = 1
    MIFDC_EQ28 = 2


class SingularError(ArithmeticError):
    """A matrix is singular to the documented tolerance (PCW_ERR_SINGULAR)."""


def chol_solve(A: np.ndarray, b: np.ndarray, rtol: float = REDIST_RTOL,
               info: dict | None = None) -> np.ndarray:
    """Solve SPD A x = b by Cholesky, rejecting pivots d_k <= rtol * max |A_jj|.
    info (if given) receives 'pivot': the smallest d_k / max |A_jj| met."""
    n = A.shape[0]
    L = np.zeros_like(A)
    dmax = np.max(np.abs(np.diag(A)))
    thr = rtol * dmax
    for k in range(n):
        d = A[k, k] - L[k, :k] @ L[k, :k]
        if info is not None:
            info["pivot"] = min(info.get("pivot", np.inf), float(d / dmax))
        if not d > thr:
            raise SingularError(f"Cholesky pivot {k}: {d:.3e} <= {thr:.3e}")
        L[k, k] = np.sqrt(d)
        for i in range(k + 1, n):
            L[i, k] = (A[i, k] - L[i, :k] @ L[k, :k]) / L[k, k]
    y = np.linalg.solve(L, b) if n else b
    return np.linalg.solve(L.T, y)


def inv3_guarded(M: np.ndarray, rtol: float) -> tuple[np.ndarray, float]:
    """3x3 inverse with |det| <= rtol * prod(row norms) rejected; returns (inverse, det)."""
    det = float(np.linalg.det(M))
    scale = float(np.prod(np.linalg.norm(M, axis=1)))
    if not abs(det) > rtol * scale:
        raise SingularError(f"det {det:.3e} <= {rtol:g} * {scale:.3e}")
    return np.linalg.inv(M), det


def eq28_matrix(p: Params, phi) -> np.ndarray:
    """J_F M_a J_I (3x3), whose inverse Eq. 28 needs; it can become singular."""
    return _J_F(p, phi) @ M_actuated(p, phi) @ _J_I(p, phi)


def particular(p: Params, phi, F, scheme: Scheme) -> np.ndarray:
    """Gp (8) of a scheme: the torques without limits (needs no projector, never singular)."""
    F = np.asarray(F, dtype=float)
    JI = _J_I(p, phi)
    if scheme == Scheme.MTN:
        return JI @ np.linalg.solve(JI.T @ JI, F)          # (J_I^T)^+ F
    if scheme in (Scheme.MIFDC, Scheme.MIFDC_EQ28):
        return _J_F(p, phi).T @ F
    raise ValueError(f"unknown scheme {scheme!r}")


def projector(p: Params, phi, scheme: Scheme) -> np.ndarray:
    """N (8x8) of a scheme; raises SingularError for a singular Eq. 28 matrix."""
    JI = _J_I(p, phi)
    E = np.eye(8)
    if scheme == Scheme.MTN:
        return E - JI @ np.linalg.solve(JI.T @ JI, JI.T)
    JF = _J_F(p, phi)
    if scheme == Scheme.MIFDC:
        return E - JF.T @ JI.T
    if scheme == Scheme.MIFDC_EQ28:
        Ma = M_actuated(p, phi)
        K, _ = inv3_guarded(JF @ Ma @ JI, p.eq28_tol)
        return E - JF.T @ (K.T @ JI.T @ Ma.T)
    raise ValueError(f"unknown scheme {scheme!r}")


def particular_and_null(p: Params, phi, F, scheme: Scheme):
    """(Gp (8), N (8x8)); raises SingularError for a singular Eq. 28 matrix."""
    return particular(p, phi, F, scheme), projector(p, phi, scheme)


@dataclass
class Result:
    gamma: np.ndarray        # (8) joint torques, MATH.md order
    limited: int             # bit j: joint j at a limit (exact) / regulated (paper)
    delivered: float         # fraction of the wrench delivered (exact: alpha; paper: 1)
    scaled: bool             # exact: delivered < 1 (flags SCALED|INFEASIBLE)
    achieved: np.ndarray     # (3) J_I^T gamma: the wrench actually produced
    passes: int              # paper: redistribution passes
    info: dict = field(default_factory=dict)  # conditioning diagnostics (paper)
    failed: bool = False     # paper: the heuristic failed (flags INFEASIBLE|EXCEEDED)

    @property
    def flags(self) -> int:
        if self.failed:
            return FLAG_INFEASIBLE | FLAG_EXCEEDED
        f = FLAG_SCALED if self.scaled else 0
        if self.scaled and self.info.get("alpha_raw", 0.0) < 1.0:
            f |= FLAG_INFEASIBLE       # the full wrench is beyond the limits (not the back-off band)
        return f

    @property
    def limited_mask(self) -> list[bool]:
        return [bool(self.limited >> j & 1) for j in range(8)]


def redistribute(Gp, N, T_lim, p_reg: float, info: dict | None = None):
    """The paper's heuristic of docs/ARCHITECTURE.md, step by step, without a fallback.
    Returns (gamma, limited bitmask, failed, passes): when it fails (more than 5 violators, a
    singular N_S N_S^T, passes exhausted, or rounding leaving a regulated joint above its limit)
    gamma is its last iterate as it is. info (if given) receives what decides how close a float32
    run is to taking another branch: 'cond', the largest condition number of the N_S N_S^T
    solved; 'pivot', the smallest Cholesky pivot ratio; 'margin', the smallest
    | |G_j| - T_j | / T_j over the limit checks made."""
    Gp = np.asarray(Gp, dtype=float)
    T = np.asarray(T_lim, dtype=float)
    G = Gp.copy()
    if info is not None:
        info["margin"] = float(np.min(np.abs(np.abs(G) - T) / T))
    if np.all(np.abs(G) <= T):                                      # step 1
        return G, 0, False, 0
    S = np.zeros(8, dtype=bool)
    feasible = False
    passes = 0
    while passes < MAX_PASSES:
        viol = np.abs(G) > T
        if info is not None and passes > 0:
            free = ~S
            if np.any(free):
                info["margin"] = min(info["margin"], float(np.min(np.abs(np.abs(G[free]) - T[free]) / T[free])))
        if passes > 0 and not np.any(viol & ~S):                   # no new violators
            feasible = not np.any(viol)
            break
        S |= viol                                                   # step 2, S only grows
        if np.count_nonzero(S) > NULL_RANK:
            break
        idx = np.flatnonzero(S)
        t = np.sign(G[idx]) * p_reg * T[idx]
        NS = N[idx]
        if info is not None:
            info["cond"] = max(info.get("cond", 1.0), float(np.linalg.cond(NS @ NS.T)))
        try:
            y = chol_solve(NS @ NS.T, t - Gp[idx], info=info)
        except SingularError:
            break
        G = Gp + N @ (NS.T @ y)                                      # step 3
        passes += 1
    else:
        feasible = not np.any(np.abs(G) > T)
    limited = int(np.sum(1 << np.flatnonzero(S)))
    return G, limited, not feasible, passes


# ---- the exact allocation (MATH.md §6a) ----------------------------------------------------------

def max_fraction(J: np.ndarray, F, T, cap: bool = True) -> tuple[float, np.ndarray | None]:
    """(alpha*, n): the largest alpha in [0, 1] with alpha F in J^T box, from the facets of the
    zonotope Z = sum_j [-T_j, T_j] J_j: every facet normal is n = J_a x J_b (a != b, not
    parallel), its support value h(n) = sum_j T_j |n . J_j|, and alpha* = min over the normals
    with n . F > 0 of h(n) / (n . F). n: the minimising normal (None when alpha* = 1 is capped
    with no facet binding)."""
    F = np.asarray(F, dtype=float)
    T = np.asarray(T, dtype=float)
    a, b = np.triu_indices(8, 1)
    n = np.cross(J[a], J[b])                                         # (28, 3)
    ok = np.linalg.norm(n, axis=1) > 1e-12 * np.linalg.norm(J[a], axis=1) * np.linalg.norm(J[b], axis=1)
    n = n[ok]
    nF = n @ F
    n = n * np.sign(nF)[:, None]
    nF = np.abs(nF)
    h = np.abs(n @ J.T) @ T
    # (cap=False: the uncapped gauge ratio, > 1 when F is inside with room to spare)
    with np.errstate(divide="ignore"):
        al = np.where(nF > 1e-300, h / np.where(nF > 1e-300, nF, 1.0), np.inf)
    k = int(np.argmin(al))
    if al[k] >= 1.0 and cap:
        return 1.0, None
    return float(al[k]), n[k]


def enum_qp(J: np.ndarray, g0, b, T, rank: int = 3):
    """argmin |G - g0|^2 s.t. J^T G = b, |G| <= T (J: m x k, k = rank of the equations) by
    enumerating every pattern of joints free / at +T / at -T with at most m - rank at a bound;
    the unique KKT point (strictly convex), or None if there is none (infeasible)."""
    g0 = np.asarray(g0, dtype=float)
    b = np.asarray(b, dtype=float)
    T = np.asarray(T, dtype=float)
    m = J.shape[0]
    P = _patterns(m, max(m - rank, 0))
    fixed = P != 0.0
    free = ~fixed
    Gfix = P * T
    JJ = np.einsum("ja,jb->jab", J, J)
    M = np.einsum("pj,jab->pab", free.astype(float), JJ)
    rhs = b[None, :] - Gfix @ J - (free * g0[None, :]) @ J
    w, V = np.linalg.eigh(M)
    tol = 1e-10 * np.maximum(w[:, -1:], 1e-300)
    good = (w > tol).sum(axis=1) >= rank
    winv = np.where(w > tol, 1.0 / np.where(w > tol, w, 1.0), 0.0)
    lam = np.einsum("pab,pb,pcb,pc->pa", V, winv, V, rhs)
    G = np.where(free, g0[None, :] + lam @ J.T, Gfix)
    eq_ok = np.linalg.norm(G @ J - b[None, :], axis=1) <= 1e-7 * (1.0 + np.linalg.norm(b))
    box_ok = np.all(np.abs(G) <= T * (1.0 + 1e-9) + 1e-12, axis=1)
    mu = (g0[None, :] + lam @ J.T - G) * P                          # bound multipliers, >= 0
    dual_ok = np.all(mu >= -1e-8 * (1.0 + np.abs(mu).max(axis=1))[:, None], axis=1)
    hit = np.flatnonzero(good & eq_ok & box_ok & dual_ok)
    return None if hit.size == 0 else G[hit[0]]


_PATTERN_CACHE: dict = {}


def _patterns(m: int, kmax: int) -> np.ndarray:
    key = (m, kmax)
    if key not in _PATTERN_CACHE:
        import itertools
        rows = []
        for k in range(kmax + 1):
            for idx in itertools.combinations(range(m), k):
                for sg in itertools.product((-1.0, 1.0), repeat=k):
                    r = np.zeros(m)
                    r[list(idx)] = sg
                    rows.append(r)
        _PATTERN_CACHE[key] = np.array(rows).reshape(-1, m)
    return _PATTERN_CACHE[key]


def exact(J: np.ndarray, Gp, F, T, backoff: float = 0.0):
    """(gamma, limited mask, alpha): the exact allocation with box limits T (MATH.md §6a).
    Gp within the limits: Gp. Otherwise with alpha* = max_fraction() (uncapped) the delivered
    fraction is a = min(1, alpha* / (1 + backoff)) and G = argmin |G - a Gp|^2 with J^T G = a F in
    the box: for backoff = 0 and alpha* < 1 on the facet with normal n (every joint with
    n . J_j != 0 at sgn(n . J_j) T_j, the closest point among the rest with the in-plane
    equations); otherwise (interior) by enumeration."""
    Gp = np.asarray(Gp, dtype=float)
    F = np.asarray(F, dtype=float)
    T = np.asarray(T, dtype=float)
    if np.all(np.abs(Gp) <= T):
        return Gp.copy(), at_limit_mask(Gp, T), 1.0
    alpha_raw, n = max_fraction(J, F, T, cap=False)
    a = min(1.0, alpha_raw / (1.0 + backoff))
    if a < alpha_raw or alpha_raw >= 1.0:
        G = enum_qp(J, a * Gp, a * F, T)
        if G is None:
            raise ArithmeticError("exact allocation: no KKT point although the facets say feasible")
        alpha = a
    else:
        alpha = alpha_raw
        d = J @ n
        on = np.abs(d) <= 1e-9 * np.linalg.norm(J, axis=1) * np.linalg.norm(n)
        G = np.where(on, 0.0, np.sign(d) * T)
        K = np.flatnonzero(on)
        if K.size:
            rhs = alpha * F - J[~on].T @ G[~on]
            U = np.linalg.svd(J[K].T)[0][:, :min(2, K.size)]          # the facet's plane
            GK = enum_qp(J[K] @ U, alpha * Gp[K], rhs @ U, T[K], rank=min(2, K.size))
            if GK is None:
                raise ArithmeticError("exact allocation: empty face")
            G[K] = GK
    G = np.clip(G, -T, T)
    return G, at_limit_mask(G, T), alpha


AT_LIMIT_RTOL = 1e-5   # PCW_DIST_AT_LIMIT_RTOL


def at_limit_mask(G, T) -> int:
    """Bit j: |G_j| within AT_LIMIT_RTOL of T_j (the exact allocation's `limited`)."""
    at = np.abs(G) >= np.asarray(T) * (1.0 - AT_LIMIT_RTOL)
    return int(np.sum(1 << np.flatnonzero(at)))


def distribute(p: Params, phi, F, scheme: Scheme, limits: bool, T_lim=None,
               redistribution: int | None = None) -> Result:
    """Gamma for wrench F (base frame) with scheme, with or without torque limits.
    T_lim defaults to p.T_lim (min of actuator and Eq. 12 limits, static Q); pass the per-wheel
    limits of ground.limits(p, q) for loads q. redistribution: EXACT or PAPER (default: the
    parameter set's). Without limits no projector is formed, so only the limited Eq. 28 case of
    PAPER can raise SingularError (EXACT uses no projector: Eq. 28's Gp is MIFDC's)."""
    Gp = particular(p, phi, F, scheme)
    JI = _J_I(p, phi)
    if not limits:
        return Result(Gp, 0, 1.0, False, JI.T @ Gp, 0)
    T = p.T_lim if T_lim is None else np.asarray(T_lim, dtype=float)
    red = int(p.redistribution) if redistribution is None else int(redistribution)
    if red == EXACT:
        G, lim, alpha = exact(JI, Gp, F, T, p.alloc_backoff)
        res = Result(G, lim, alpha, alpha < 1.0, JI.T @ G, 0)
        res.info["alpha_raw"] = max_fraction(JI, F, T, cap=False)[0] if alpha < 1.0 else 1.0
        return res
    N = projector(p, phi, scheme)
    info: dict = {}
    G, lim, failed, passes = redistribute(Gp, N, T, p.reg_fraction, info)
    return Result(G, lim, 1.0, False, JI.T @ G, passes, info, failed)
