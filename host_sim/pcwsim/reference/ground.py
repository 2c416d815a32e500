"""Wheel-ground interaction (MATH.md §4), float64.

Resistances per wheel: rolling M_R = f_o Q r on the roll joint, turning M_T = mu_o Q p on the
passive twist sigma_i (rate sigma_dot_i = w - phi_dot_i). Their operational wrench by virtual
work, with s(.) the sign (or its smooth version tanh(v/eps) used in control):

    F_res = - sum_i [ M_R s(rho_dot_i) J_I,rho_i^T + M_T s(sigma_dot_i) (e3 - J_I,phi_i^T) ]
"""
from __future__ import annotations

import numpy as np

from .kinematics import J_I, geometry
from .params import Params, patch_radius  # noqa: F401  (re-exported)


def smooth_sign(v, eps: float):
    """tanh(v / eps); eps <= 0 gives the exact sign (plant and power checks)."""
    v = np.asarray(v, dtype=float)
    return np.sign(v) if eps <= 0.0 else np.tanh(v / eps)


def joint_rates(p: Params, phi, xdot):
    """(rho_dot (4,), sigma_dot (4,)) implied by the base twist."""
    xdot = np.asarray(xdot, dtype=float)
    q = J_I(p, phi) @ xdot
    return q[0::2], xdot[2] - q[1::2]


def F_res(p: Params, phi, xdot, eps: float | None = None) -> np.ndarray:
    """Operational wrench of the resistances (3) by virtual work; eps None = p.sign_eps."""
    eps = p.sign_eps if eps is None else eps
    xdot = np.asarray(xdot, dtype=float)
    JI = J_I(p, phi)
    q = JI @ xdot
    s_rho = smooth_sign(q[0::2], eps)
    s_sig = smooth_sign(xdot[2] - q[1::2], eps)
    F = -p.M_R * (JI[0::2].T @ s_rho)
    F += p.M_T * (JI[1::2].T @ s_sig)
    F[2] -= p.M_T * np.sum(s_sig)
    return F


def F_comp(p: Params, phi, xdot, eps: float | None = None) -> np.ndarray:
    """What the actuators must add to overcome the resistances: -F_res."""
    return -F_res(p, phi, xdot, eps)


def F_res_eq11(p: Params, phi, xdot, eps: float | None = None) -> np.ndarray:
    """The paper's Eq. 11, for comparison only: rolling force f_o Q along -s(rho_dot) u_i at the
    contact with its moment, turning resistance as a pure moment. Loses the M_T / b lateral force."""
    eps = p.sign_eps if eps is None else eps
    _, u, _, _, pC = geometry(p, phi)
    rho_d, sig_d = joint_rates(p, phi, xdot)
    f = -(p.F_R * smooth_sign(rho_d, eps))[:, None] * u          # (4,2)
    moment = np.sum(pC[:, 0] * f[:, 1] - pC[:, 1] * f[:, 0]) - p.M_T * np.sum(smooth_sign(sig_d, eps))
    return np.array([f[:, 0].sum(), f[:, 1].sum(), moment])


def dissipated_power(p: Params, phi, xdot, eps: float | None = None) -> float:
    """Power the resistances take out of the motion (>= 0)."""
    eps = p.sign_eps if eps is None else eps
    rho_d, sig_d = joint_rates(p, phi, xdot)
    return float(p.M_R * np.sum(smooth_sign(rho_d, eps) * rho_d)
                 + p.M_T * np.sum(smooth_sign(sig_d, eps) * sig_d))
