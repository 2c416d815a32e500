"""Kinematics of the four-caster base (MATH.md §2), float64.

Conventions: xdot = [vx, vy, w] in the base frame B; qa = [rho_1, phi_1, ..., rho_4, phi_4];
wheel heading in B psi_i = beta_i - phi_i, u_i = [cos psi, sin psi], n_i = [-sin psi, cos psi],
steering axis p_S,i = h [cos beta_i, sin beta_i], contact point p_C,i = p_S,i + b u_i.
"""
from __future__ import annotations

import numpy as np

from .params import Params


def geometry(p: Params, phi):
    """psi (4,), u (4,2), n (4,2), p_S (4,2), p_C (4,2) for steering angles phi (4,)."""
    phi = np.asarray(phi, dtype=float)
    beta = p.beta_arr
    psi = beta - phi
    c, s = np.cos(psi), np.sin(psi)
    u = np.stack([c, s], axis=-1)
    n = np.stack([-s, c], axis=-1)
    pS = p.h * np.stack([np.cos(beta), np.sin(beta)], axis=-1)
    pC = pS + p.b * u
    return psi, u, n, pS, pC


def J_chain(p: Params, beta_i: float, phi_i: float) -> np.ndarray:
    """J_i of one wheel (3x3, columns [sigma, rho, phi]): base twist from chain joint rates."""
    psi = beta_i - phi_i
    sb, cb, sp, cp = np.sin(beta_i), np.cos(beta_i), np.sin(psi), np.cos(psi)
    return np.array([
        [p.h * sb + p.b * sp, p.r * cp, p.h * sb],
        [-p.h * cb - p.b * cp, p.r * sp, -p.h * cb],
        [1.0, 0.0, 1.0],
    ])


def A_matrix(p: Params, phi) -> np.ndarray:
    """A (8x3): rows 2i, 2i+1 give the base-point velocity at contact i."""
    _, _, _, _, pC = geometry(p, phi)
    A = np.zeros((8, 3))
    A[0::2, 0] = 1.0
    A[1::2, 1] = 1.0
    A[0::2, 2] = -pC[:, 1]
    A[1::2, 2] = pC[:, 0]
    return A


def B_matrix(p: Params, phi) -> np.ndarray:
    """B (8x8, block diagonal 2x2 per wheel): [[r C, -b S], [r S, b C]] of psi."""
    psi, _, _, _, _ = geometry(p, phi)
    c, s = np.cos(psi), np.sin(psi)
    B = np.zeros((8, 8))
    for i in range(4):
        B[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[p.r * c[i], -p.b * s[i]], [p.r * s[i], p.b * c[i]]]
    return B


def J_I(p: Params, phi, out: np.ndarray | None = None) -> np.ndarray:
    """Inverse Jacobian J_I = B^-1 A (8x3), in closed form:
    row rho_i = [cos psi, sin psi, -h sin phi] / r, row phi_i = [-sin psi, cos psi, b + h cos phi] / b.
    """
    phi = np.asarray(phi, dtype=float)
    psi = p.beta_arr - phi
    c, s = np.cos(psi), np.sin(psi)
    J = np.empty((8, 3)) if out is None else out
    J[0::2, 0] = c / p.r
    J[0::2, 1] = s / p.r
    J[0::2, 2] = -p.h * np.sin(phi) / p.r
    J[1::2, 0] = -s / p.b
    J[1::2, 1] = c / p.b
    J[1::2, 2] = (p.b + p.h * np.cos(phi)) / p.b
    return J


def dJ_I_dphi(p: Params, phi, out: np.ndarray | None = None) -> np.ndarray:
    """Row-wise derivative of J_I: rows 2i, 2i+1 differentiated by their own phi_i."""
    phi = np.asarray(phi, dtype=float)
    psi = p.beta_arr - phi
    c, s = np.cos(psi), np.sin(psi)
    D = np.empty((8, 3)) if out is None else out
    D[0::2, 0] = s / p.r
    D[0::2, 1] = -c / p.r
    D[0::2, 2] = -p.h * np.cos(phi) / p.r
    D[1::2, 0] = c / p.b
    D[1::2, 1] = s / p.b
    D[1::2, 2] = -p.h * np.sin(phi) / p.b
    return D


def J_F(p: Params, phi) -> np.ndarray:
    """Forward (least-squares odometry) Jacobian J_F = (A^T A)^-1 A^T B (3x8)."""
    A = A_matrix(p, phi)
    return np.linalg.solve(A.T @ A, A.T @ B_matrix(p, phi))


def twist_from_joints(p: Params, phi, qa_dot) -> np.ndarray:
    return J_F(p, phi) @ np.asarray(qa_dot, dtype=float)


def slip_per_wheel(p: Params, phi, qa_dot) -> np.ndarray:
    """|(e_2i, e_2i+1)| per wheel (4,), m/s."""
    e = slip_residual(p, phi, qa_dot)
    return np.hypot(e[0::2], e[1::2])


def slip_residual(p: Params, phi, qa_dot) -> np.ndarray:
    """e = B qa_dot - A J_F qa_dot (8): zero when the wheels agree on one rigid motion."""
    qa_dot = np.asarray(qa_dot, dtype=float)
    A, B = A_matrix(p, phi), B_matrix(p, phi)
    Bq = B @ qa_dot
    return Bq - A @ np.linalg.solve(A.T @ A, A.T @ Bq)


def sigma_dot(p: Params, phi, xdot) -> np.ndarray:
    """Twist rate of each wheel, sigma_dot_i = w - phi_dot_i (4,)."""
    xdot = np.asarray(xdot, dtype=float)
    return xdot[2] - (J_I(p, phi) @ xdot)[1::2]


def odometry_step(pose, xdot, dt: float) -> np.ndarray:
    """Integrate the world pose [X, Y, theta] over dt with the body twist held constant
    (exact SE(2) exponential: no drift for arcs, and exactly Euler when w = 0); theta is
    wrapped to (-pi, pi]."""
    X, Y, th = (float(v) for v in pose)
    vx, vy, w = (float(v) for v in xdot)
    dth = w * dt
    if abs(dth) < 1e-6:
        # Series of sin(x)/x and (1 - cos x)/x: avoids 0/0 with error below 1e-13.
        a = 1.0 - dth * dth / 6.0
        c = dth / 2.0 - dth ** 3 / 24.0
    else:
        a = np.sin(dth) / dth
        c = (1.0 - np.cos(dth)) / dth
    dx = (a * vx - c * vy) * dt
    dy = (c * vx + a * vy) * dt
    ct, st = np.cos(th), np.sin(th)
    return np.array([X + ct * dx - st * dy, Y + st * dx + ct * dy, wrap_angle(th + dth)])


def wrap_angle(a: float) -> float:
    """To (-pi, pi]."""
    return float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))


def rot(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])
