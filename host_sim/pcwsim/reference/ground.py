"""Wheel-ground interaction (MATH.md §4), float64.

Resistances per wheel: rolling M_R = f_o Q r on the roll joint, turning M_T = mu_o Q p on the
passive twist sigma_i (rate sigma_dot_i = w - phi_dot_i). Their operational wrench by virtual
work, with s(.) the sign (or its smooth version tanh(v/eps) used in control):

    F_res = - sum_i [ M_R s(rho_dot_i) J_I,rho_i^T + M_T s(sigma_dot_i) (e3 - J_I,phi_i^T) ]

eps_roll applies to rho_dot, eps_twist to sigma_dot (both rad/s); eps = 0 is the exact sign.
The ``*_joints`` functions take measured joint rates (what the controller does); the others take
a base twist and use qa_dot = J_I xdot (planner, diagnostics).
"""
from __future__ import annotations

import numpy as np

from .kinematics import J_I, geometry
from .params import Params, patch_radius  # noqa: F401  (re-exported)


def wheel_loads(p: Params, phi, acc=None) -> np.ndarray:
    """Q_i (4,), N, MATH.md §4a: rigid chassis on four equally compliant contacts, so the loads are
    affine in the contact position, Q_i = c0 + c . p_C,i (the minimum-norm loads), with
    sum Q_i = m g and sum Q_i p_C,i = -m z_c acc (moments about the ground; centre of mass at the
    robot centre, acc its horizontal acceleration in B, at most mu g in magnitude: beyond it the
    wheels slide). acc None or load_transfer off: static. Loads below 0.25 % of m g are held
    there (a wheel about to lift)."""
    pC = geometry(p, phi)[4]
    a = np.zeros(2) if acc is None or not p.load_transfer else np.asarray(acc, dtype=float)
    an = float(np.hypot(a[0], a[1]))
    if an > p.mu * p.g:
        a = a * (p.mu * p.g / an)
    W = p.total_mass * p.g
    A = np.vstack([np.ones(4), pC[:, 0], pC[:, 1]])           # (3, 4)
    rhs = np.array([W, -p.mass_height * a[0], -p.mass_height * a[1]])
    q = A.T @ np.linalg.solve(A @ A.T, rhs)
    return np.maximum(q, 0.0025 * W)


def limits(p: Params, q=None) -> dict:
    """The allocation's limit set for wheel loads q (None: the static Q for every wheel):
    per-joint box T_j = min(actuator, mu Q_i r | b), which one governs (1 actuator, 2 non-slip),
    and the friction-circle force mu Q_i per wheel."""
    qq = np.full(4, p.Q) if q is None else np.asarray(q, dtype=float)
    ns = np.stack([p.mu * qq * p.r, p.mu * qq * p.b], axis=1).reshape(8)
    act = p.actuator_limits
    return {"t_lim": np.minimum(act, ns), "reason": np.where(act <= ns, 1, 2),
            "circle": bool(p.friction_circle), "circle_force": p.mu * qq}


def coeffs(p: Params) -> dict:
    """Magnitudes of the resistances: Q, p, F_R = f_o Q, M_R = f_o Q r, M_T = mu_o Q p."""
    return dict(Q=p.Q, p=p.p_patch, F_R=p.F_R, M_R=p.M_R, M_T=p.M_T)


def smooth_sign(v, eps: float):
    """tanh(v / eps); eps <= 0 gives the exact sign (0 at 0)."""
    v = np.asarray(v, dtype=float)
    return np.sign(v) if eps <= 0.0 else np.tanh(v / eps)


def _eps(p: Params, eps_roll, eps_twist):
    return (p.eps_roll if eps_roll is None else eps_roll,
            p.eps_twist if eps_twist is None else eps_twist)


def joint_rates(p: Params, phi, xdot):
    """(rho_dot (4,), sigma_dot (4,)) implied by the base twist."""
    xdot = np.asarray(xdot, dtype=float)
    q = J_I(p, phi) @ xdot
    return q[0::2], xdot[2] - q[1::2]


def joint_resistance(p: Params, rho_dot, sigma_dot, eps_roll=None, eps_twist=None) -> np.ndarray:
    """Resistance torques opposing the motion, qa order: [-M_R s(rho_dot_i), -M_T s(sigma_dot_i)]
    (the second acts on the passive twist, listed in the phi slot)."""
    er, et = _eps(p, eps_roll, eps_twist)
    out = np.empty(8)
    out[0::2] = -p.M_R * smooth_sign(rho_dot, er)
    out[1::2] = -p.M_T * smooth_sign(sigma_dot, et)
    return out


def F_res_joints(p: Params, phi, rho_dot, sigma_dot, eps_roll=None, eps_twist=None,
                 q=None) -> np.ndarray:
    """F_res (3) by virtual work at given wheel spin and twist rates; q: the wheel loads (each
    wheel's M_R and M_T scale with its load), None: the static Q."""
    er, et = _eps(p, eps_roll, eps_twist)
    JI = J_I(p, phi)
    ls = 1.0 if q is None else np.asarray(q, dtype=float) / p.Q
    s_rho = ls * smooth_sign(rho_dot, er)
    s_sig = ls * smooth_sign(sigma_dot, et)
    F = -p.M_R * (JI[0::2].T @ s_rho)
    F += p.M_T * (JI[1::2].T @ s_sig)
    F[2] -= p.M_T * np.sum(s_sig)
    return F


def F_res(p: Params, phi, xdot, eps_roll=None, eps_twist=None) -> np.ndarray:
    """F_res (3) at the joint rates of the base twist xdot (qa_dot = J_I xdot)."""
    rho_d, sig_d = joint_rates(p, phi, xdot)
    return F_res_joints(p, phi, rho_d, sig_d, eps_roll, eps_twist)


def F_comp(p: Params, phi, xdot, eps_roll=None, eps_twist=None) -> np.ndarray:
    """What the actuators must add to overcome the resistances: -F_res."""
    return -F_res(p, phi, xdot, eps_roll, eps_twist)


def F_res_eq11_joints(p: Params, phi, rho_dot, sigma_dot, eps_roll=None, eps_twist=None):
    """The paper's Eq. 11, for comparison only: rolling force f_o Q along -s(rho_dot) u_i at the
    contact with its moment, turning resistance as a pure moment. Loses the M_T / b lateral force."""
    er, et = _eps(p, eps_roll, eps_twist)
    _, u, _, _, pC = geometry(p, phi)
    f = -(p.F_R * smooth_sign(rho_dot, er))[:, None] * u          # (4,2)
    moment = np.sum(pC[:, 0] * f[:, 1] - pC[:, 1] * f[:, 0]) - p.M_T * np.sum(smooth_sign(sigma_dot, et))
    return np.array([f[:, 0].sum(), f[:, 1].sum(), moment])


def F_res_eq11(p: Params, phi, xdot, eps_roll=None, eps_twist=None) -> np.ndarray:
    rho_d, sig_d = joint_rates(p, phi, xdot)
    return F_res_eq11_joints(p, phi, rho_d, sig_d, eps_roll, eps_twist)


def dissipated_power(p: Params, phi, xdot, eps_roll=None, eps_twist=None) -> float:
    """Power the resistances take out of the motion (>= 0)."""
    er, et = _eps(p, eps_roll, eps_twist)
    rho_d, sig_d = joint_rates(p, phi, xdot)
    return float(p.M_R * np.sum(smooth_sign(rho_d, er) * rho_d)
                 + p.M_T * np.sum(smooth_sign(sig_d, et) * sig_d))
