"""Non-slip conditions (MATH.md §5), float64.

Eq. 12 bounds each joint torque (necessary, not sufficient); the friction circle bounds the
contact force both torques of a wheel imply (roll torque / r along u, steer torque / b along n,
the latter transmitted through the caster offset); Eq. 14 is the paper's planning bound.
"""
from __future__ import annotations

import numpy as np

from .dynamics import Lambda_chain, J_chain
from .params import Params


def eq12_ok(p: Params, gamma, margin: float = 1.0) -> np.ndarray:
    """Per joint (8 bools): |Gamma_rho| < margin mu Q r, |Gamma_phi| < margin mu Q b."""
    return np.abs(np.asarray(gamma, dtype=float)) < margin * p.nonslip_limits


def friction_use(p: Params, gamma) -> np.ndarray:
    """Per wheel (4): |contact force| / (mu Q); <= 1 inside the friction circle."""
    g = np.asarray(gamma, dtype=float)
    fl = g[0::2] / p.r
    ft = g[1::2] / p.b
    return np.hypot(fl, ft) / (p.mu * p.Q)


def friction_circle_ok(p: Params, gamma, margin: float = 1.0) -> np.ndarray:
    return friction_use(p, gamma) <= margin


def eq13_torques(p: Params, phi, xddot) -> np.ndarray:
    """[J_i^T Lambda_i]_a xddot per wheel (4,2): actuated torques, Coriolis ignored (Eq. 13)."""
    out = np.empty((4, 2))
    for i, (bi, ph) in enumerate(zip(p.beta_arr, np.asarray(phi, dtype=float))):
        out[i] = (J_chain(p, bi, ph).T @ Lambda_chain(p, bi, ph))[1:] @ np.asarray(xddot, float)
    return out


def eq14_bound(p: Params, phi) -> np.ndarray:
    """Eq. 14 as printed, per wheel (4,3): [J_i^T Lambda_i]_a^+ ([mu Q r, mu Q b] + M_res_i),
    M_res_i = [M_R, M_T]. An element-wise bound pushed through a pseudo-inverse: a heuristic."""
    rhs = np.array([p.nonslip_roll + p.M_R, p.nonslip_steer + p.M_T])
    out = np.empty((4, 3))
    for i, (bi, ph) in enumerate(zip(p.beta_arr, np.asarray(phi, dtype=float))):
        Ja = (J_chain(p, bi, ph).T @ Lambda_chain(p, bi, ph))[1:]
        out[i] = np.linalg.pinv(Ja) @ rhs
    return out
