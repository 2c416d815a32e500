"""Dynamics (MATH.md §3), float64: M_i, Lambda_i, and Lambda*, mu* body by body.

Bodies per module i: base link (slender rod, centre at h/2 along beta_i, yaw rate w), fork
(slender rod of length b from p_S to p_C, centre at p_S + b/2 u_i, yaw rate w - phi_dot_i),
wheel (thin disc, centre above p_C, yaw rate w - phi_dot_i, spin rho_dot_i). Plus the payload
at the operational point. Every velocity is written with the quasi-velocities xdot (base frame):

    v_k = J_k(phi) xdot,   w_k = J_wk(phi) xdot,   rho_dot_i = J_I,rho_i xdot,
    phi_dot_i = J_I,phi_i xdot   (the phi-dependence moves along the motion).

The world acceleration in B components is a_k = J_k xddot + Jdot_k xdot + w x v_k (the last term
from B's rotation); Kane's equations then give

    Lambda* = sum J_k^T m_k J_k + J_wk^T I_k J_wk + I_s J_rho^T J_rho
    mu*     = sum J_k^T m_k (Jdot_k xdot + w x v_k) + J_wk^T I_k Jdot_wk xdot + I_s J_rho^T Jdot_rho xdot

The gyroscopic torque of the spinning wheel is horizontal and does no work on the planar motion.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import J_chain, J_I, dJ_I_dphi, geometry
from .params import Params

N_BODIES = 13
# Body index as in the C core: 3i base link i, 3i+1 fork i, 3i+2 wheel i, 12 payload.
BASE = np.arange(0, 12, 3)
FORK = BASE + 1
WHEEL = BASE + 2
PAYLOAD = 12


def M_chain(p: Params, phi_i: float) -> np.ndarray:
    """M_i (3x3, chain coordinates [sigma, rho, phi]) of MATH.md §3."""
    m1, m2, m3 = p.m_wheel, p.m_fork, p.m_base
    c2, c3 = p.b / 2.0, p.h / 2.0
    I1z, I1s = m1 * p.r ** 2 / 4.0, m1 * p.r ** 2 / 2.0
    I2, I3 = m2 * p.b ** 2 / 12.0, m3 * p.h ** 2 / 12.0
    cphi, sphi = np.cos(phi_i), np.sin(phi_i)
    M11 = I1z + I2 + I3 + m2 * c2 ** 2 + m3 * (p.b ** 2 + 2.0 * p.b * c3 * cphi + c3 ** 2)
    M22 = I1s + (m1 + m2 + m3) * p.r ** 2
    M33 = I3 + m3 * c3 ** 2
    M12 = m3 * c3 * p.r * sphi
    M13 = I3 + m3 * c3 * (c3 + p.b * cphi)
    return np.array([[M11, M12, M13], [M12, M22, M12], [M13, M12, M33]])


def Lambda_chain(p: Params, beta_i: float, phi_i: float) -> np.ndarray:
    """Lambda_i = J_i^-T M_i J_i^-1 (3x3)."""
    Jinv = np.linalg.inv(J_chain(p, beta_i, phi_i))
    return Jinv.T @ M_chain(p, phi_i) @ Jinv


def M_actuated(p: Params, phi) -> np.ndarray:
    """M_a (8x8): block diagonal of the actuated (rho, phi) blocks of the M_i (Eq. 28)."""
    Ma = np.zeros((8, 8))
    for i, ph in enumerate(np.asarray(phi, dtype=float)):
        Ma[2 * i:2 * i + 2, 2 * i:2 * i + 2] = M_chain(p, ph)[1:, 1:]
    return Ma


@dataclass
class Bodies:
    """Every body's partial velocities and inertia, index k as BASE/FORK/WHEEL/PAYLOAD.
    Jv (13,2,3), Jw (13,3), mass (13,), izz (13,); the wheel spin
    has Js (4,3) = J_I rho rows and spin inertia i_spin. Velocity-dependent accelerations
    (only with xdot): av (13,2) = Jdot xdot + w x v, aw (13,), as_ (4,) spin."""
    Jv: np.ndarray
    Jw: np.ndarray
    mass: np.ndarray
    izz: np.ndarray
    Js: np.ndarray
    i_spin: float
    pos: np.ndarray          # (13,2) centre of mass in B
    av: np.ndarray | None = None
    aw: np.ndarray | None = None
    as_: np.ndarray | None = None


def bodies(p: Params, phi, xdot=None) -> Bodies:
    phi = np.asarray(phi, dtype=float)
    psi, u, n, pS, pC = geometry(p, phi)
    JI = J_I(p, phi)
    g_rho, g_phi = JI[0::2], JI[1::2]                   # (4,3) each
    pos = np.zeros((N_BODIES, 2))
    pos[BASE] = 0.5 * pS
    pos[FORK] = pS + 0.5 * p.b * u
    pos[WHEEL] = pC
    # Rigid-body part: velocity of the point of B at pos is [vx - w y, vy + w x].
    Jv = np.zeros((N_BODIES, 2, 3))
    Jv[:, 0, 0] = 1.0
    Jv[:, 1, 1] = 1.0
    Jv[:, 0, 2] = -pos[:, 1]
    Jv[:, 1, 2] = pos[:, 0]
    # Forks and wheels move in B as psi = beta - phi turns: d(pos)/dt|_B = -l phi_dot n.
    for sl, lever in ((FORK, 0.5 * p.b), (WHEEL, p.b)):
        Jv[sl] -= lever * n[:, :, None] * g_phi[:, None, :]
    Jw = np.zeros((N_BODIES, 3))
    Jw[:, 2] = 1.0
    Jw[FORK] -= g_phi
    Jw[WHEEL] -= g_phi
    mass = np.empty(N_BODIES)
    mass[BASE], mass[FORK], mass[WHEEL], mass[PAYLOAD] = p.m_base, p.m_fork, p.m_wheel, p.payload_mass
    izz = np.empty(N_BODIES)
    izz[BASE] = p.m_base * p.h ** 2 / 12.0
    izz[FORK] = p.m_fork * p.b ** 2 / 12.0
    izz[WHEEL] = p.m_wheel * p.r ** 2 / 4.0
    izz[PAYLOAD] = p.payload_izz
    bd = Bodies(Jv, Jw, mass, izz, g_rho.copy(), p.m_wheel * p.r ** 2 / 2.0, pos)
    if xdot is None:
        return bd
    xdot = np.asarray(xdot, dtype=float)
    w = xdot[2]
    phid = g_phi @ xdot                                  # (4,)
    dJ = dJ_I_dphi(p, phi)
    gdot_rho = (dJ[0::2] @ xdot) * phid                  # d/dt(J_I,rho) xdot
    gdot_phi = (dJ[1::2] @ xdot) * phid                  # d/dt(J_I,phi) xdot
    v = Jv @ xdot                                        # (13,2)
    av = np.empty((N_BODIES, 2))
    av[:, 0] = -w * v[:, 1]                              # w x v, rotation of B
    av[:, 1] = w * v[:, 0]
    for sl, lever in ((FORK, 0.5 * p.b), (WHEEL, p.b)):
        # Jdot xdot of the rigid part: lever arm turns, d(pos)/dt = -lever phid n.
        av[sl, 0] += lever * phid * n[:, 1] * w
        av[sl, 1] -= lever * phid * n[:, 0] * w
        # d/dt(-lever n phid), dn/dt = phid u.
        av[sl] -= lever * (u * (phid * phid)[:, None] + n * gdot_phi[:, None])
    aw = np.zeros(N_BODIES)
    aw[FORK] = -gdot_phi
    aw[WHEEL] = -gdot_phi
    bd.av, bd.aw, bd.as_ = av, aw, gdot_rho
    return bd


def lambda_star(p: Params, phi) -> np.ndarray:
    bd = bodies(p, phi)
    L = np.einsum("kai,k,kaj->ij", bd.Jv, bd.mass, bd.Jv)
    L += np.einsum("ki,k,kj->ij", bd.Jw, bd.izz, bd.Jw)
    L += bd.i_spin * bd.Js.T @ bd.Js
    return L


def mu_star(p: Params, phi, xdot) -> np.ndarray:
    bd = bodies(p, phi, xdot)
    mu = np.einsum("kai,k,ka->i", bd.Jv, bd.mass, bd.av)
    mu += bd.Jw.T @ (bd.izz * bd.aw)
    mu += bd.i_spin * bd.Js.T @ bd.as_
    return mu


def model(p: Params, phi, xdot):
    """(Lambda* (3x3), mu* (3)) at steering angles phi and base twist xdot."""
    bd = bodies(p, phi, xdot)
    L = np.einsum("kai,k,kaj->ij", bd.Jv, bd.mass, bd.Jv)
    L += np.einsum("ki,k,kj->ij", bd.Jw, bd.izz, bd.Jw)
    L += bd.i_spin * bd.Js.T @ bd.Js
    mu = np.einsum("kai,k,ka->i", bd.Jv, bd.mass, bd.av)
    mu += bd.Jw.T @ (bd.izz * bd.aw)
    mu += bd.i_spin * bd.Js.T @ bd.as_
    return L, mu


def kinetic_energy(p: Params, phi, xdot) -> float:
    """Sum of the bodies' kinetic energies (translation, yaw, wheel spin)."""
    bd = bodies(p, phi)
    xdot = np.asarray(xdot, dtype=float)
    v = bd.Jv @ xdot
    w = bd.Jw @ xdot
    s = bd.Js @ xdot
    return 0.5 * (np.sum(bd.mass * np.sum(v * v, axis=1)) + np.sum(bd.izz * w * w)
                  + bd.i_spin * np.sum(s * s))
