"""Torque distribution (MATH.md §6) and the torque-limit redistribution of
docs/ARCHITECTURE.md ("Torque-limit redistribution"), float64.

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
    limited: int             # bit j: joint j regulated (all bits when scaled)
    delivered: float         # scale factor k applied (1 unless scaled)
    scaled: bool             # infeasible: scaled down to the limits (flags SCALED|INFEASIBLE)
    achieved: np.ndarray     # (3) J_I^T gamma: the wrench actually produced
    passes: int              # redistribution passes used
    info: dict = field(default_factory=dict)  # redistribute()'s conditioning diagnostics

    @property
    def flags(self) -> int:
        return FLAG_SCALED | FLAG_INFEASIBLE if self.scaled else 0

    @property
    def limited_mask(self) -> list[bool]:
        return [bool(self.limited >> j & 1) for j in range(8)]


def redistribute(Gp, N, T_lim, p_reg: float, info: dict | None = None):
    """The redistribution algorithm of docs/ARCHITECTURE.md, step by step.
    Returns (gamma, limited bitmask, delivered, scaled, passes). info (if given) receives what
    decides how close a float32 run is to taking another branch: 'cond', the largest condition
    number of the N_S N_S^T solved; 'pivot', the smallest Cholesky pivot ratio; 'margin', the
    smallest | |G_j| - T_j | / T_j over the limit checks made."""
    Gp = np.asarray(Gp, dtype=float)
    T = np.asarray(T_lim, dtype=float)
    G = Gp.copy()
    if info is not None:
        info["margin"] = float(np.min(np.abs(np.abs(G) - T) / T))
    if np.all(np.abs(G) <= T):                                      # step 1
        return G, 0, 1.0, False, 0
    S = np.zeros(8, dtype=bool)
    feasible = False
    passes = 0
    while passes < MAX_PASSES:
        viol = np.abs(G) > T
        if info is not None and passes > 0:
            free = ~S
            if np.any(free):
                info["margin"] = min(info["margin"], float(np.min(np.abs(np.abs(G[free]) - T[free]) / T[free])))
        if passes > 0 and not np.any(viol & ~S):                   # no new violators: done
            feasible = True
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
        feasible = not np.any((np.abs(G) > T) & ~S)
    limited = int(np.sum(1 << np.flatnonzero(S)))
    if feasible:
        return G, limited, 1.0, False, passes
    # Step 4: infeasible, scale the current G into the box and flag it.
    a = np.abs(G)
    nz = a > 0.0
    k = float(np.min(T[nz] / a[nz])) if np.any(nz) else 1.0
    k = min(k, 1.0)
    return G * k, 0xFF, k, True, passes


def distribute(p: Params, phi, F, scheme: Scheme, limits: bool, T_lim=None) -> Result:
    """Gamma for wrench F (base frame) with scheme, with or without torque limits.
    T_lim defaults to p.T_lim (min of actuator and Eq. 12 limits). Without limits no projector
    is formed, so only the limited Eq. 28 case can raise SingularError."""
    Gp = particular(p, phi, F, scheme)
    JI = _J_I(p, phi)
    if not limits:
        return Result(Gp, 0, 1.0, False, JI.T @ Gp, 0)
    N = projector(p, phi, scheme)
    T = p.T_lim if T_lim is None else np.asarray(T_lim, dtype=float)
    info: dict = {}
    G, lim, k, scaled, passes = redistribute(Gp, N, T, p.reg_fraction, info)
    return Result(G, lim, k, scaled, JI.T @ G, passes, info)
