"""An independent oracle for the exact allocation (tests only): scipy's HiGHS LP.

  alpha* = max{a in [0,1] : a F in J^T box}, with the LP's equality duals n (the facet normal).
The closest allocation is then the reference's enumeration (pcwsim.reference.distribution.enum_qp)
on the face the LP's duals fix, so alpha* (the LP) and the facets (the reference) are two methods,
and the C core's homotopy a third.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from pcwsim.reference import distribution as dist


def lp_alpha(J: np.ndarray, F: np.ndarray, T: np.ndarray):
    """(alpha*, n): the largest deliverable fraction and the equality duals (facet normal)."""
    c = np.zeros(9)
    c[8] = -1.0
    r = linprog(c, A_eq=np.hstack([J.T, -F[:, None]]), b_eq=np.zeros(3),
                bounds=[(-t, t) for t in T] + [(0.0, 1.0)], method="highs")
    assert r.status == 0, r.message
    return float(r.x[8]), np.asarray(r.eqlin.marginals, dtype=float)


def exact_alloc(J: np.ndarray, Gp: np.ndarray, F: np.ndarray, T: np.ndarray):
    """(alpha*, G*) with alpha* and the face from HiGHS, G* by enumeration on that face."""
    if np.all(np.abs(Gp) <= T):
        return 1.0, Gp.copy()
    alpha, n = lp_alpha(J, F, T)
    if alpha >= 1.0 - 1e-12:
        return 1.0, dist.enum_qp(J, Gp, F, T)
    if n @ F < 0:
        n = -n
    d = J @ n
    on = np.abs(d) <= 1e-9 * np.linalg.norm(J, axis=1) * np.linalg.norm(n)
    G = np.where(on, 0.0, np.sign(d) * T)
    K = np.flatnonzero(on)
    if K.size:
        U = np.linalg.svd(J[K].T)[0][:, :min(2, K.size)]
        GK = dist.enum_qp(J[K] @ U, alpha * Gp[K], (alpha * F - J[~on].T @ G[~on]) @ U, T[K],
                          rank=min(2, K.size))
        if GK is None:
            return alpha, None
        G[K] = GK
    return alpha, G
