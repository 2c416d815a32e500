"""The operational-space controller of Fig. 4 (MATH.md §7), float64.

One step, from the measured joint state (angles phi, rates qa_dot):
 1. estimated twist xhat = J_F qa_dot; slip residual, per-wheel magnitude and mask;
 2. odometry: the world pose integrated with xhat over dt (exact arc, theta wrapped);
 3. world errors e_p = x_d - pose (theta wrapped), e_v = xd_d - R(theta) xhat; integral
    I += e_p dt clamped to +-int_limit, frozen on a step whose previous output was scaled;
 4. a_w = xdd_d + K_v e_v + K_p e_p + K_i I (world), then in B including the rotating-frame
    term: xdd_B = R^T a_w,xy + w [vy, -vx], wdot = a_w,theta;
 5. F* = Lambda* xdd_B + mu*(phi, xhat) + F_comp, F_comp = -F_res with the measured rho_dot
    and sigma_dot = what - phi_dot (smooth signs), or 0 with compensation off;
 6. distribution with the scheme, with or without limits; a singular Eq. 28 matrix falls back to
    the consistent MIFDC projector for that step and is flagged.
The integral term (K_i) is how this controller gets past the Coulomb dead band at rest (§4).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import distribution as dist
from .dynamics import model
from .ground import F_res, F_res_joints
from .kinematics import J_F, J_I, odometry_step, slip_residual, wrap_angle
from .params import Params

FLAG_SLIP = 0x08

__all__ = ["wrap_angle", "world_to_base_accel", "base_to_world_vel", "CtrlState", "CtrlOutput",
           "inverse_dynamics", "step", "FLAG_SLIP"]


def world_to_base_accel(theta: float, xdot_b, acc_w) -> np.ndarray:
    """xddot in B from a world acceleration, including the rotating-frame term."""
    c, s = np.cos(theta), np.sin(theta)
    ax, ay, al = (float(v) for v in acc_w)
    vx, vy, w = (float(v) for v in xdot_b)
    return np.array([c * ax + s * ay + w * vy, -s * ax + c * ay - w * vx, al])


def base_to_world_vel(theta: float, xdot_b) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    vx, vy, w = (float(v) for v in xdot_b)
    return np.array([c * vx - s * vy, s * vx + c * vy, w])


def world_to_base_vel(theta: float, vel_w) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([c * vel_w[0] + s * vel_w[1], -s * vel_w[0] + c * vel_w[1], vel_w[2]])


@dataclass
class CtrlState:
    pose: np.ndarray = field(default_factory=lambda: np.zeros(3))      # [X, Y, theta] world
    integral: np.ndarray = field(default_factory=lambda: np.zeros(3))  # clamped int of e_p
    last_scaled: bool = False
    steps: int = 0


@dataclass
class CtrlOutput:
    gamma: np.ndarray
    limited: int
    flags: int
    delivered: float
    achieved: np.ndarray
    f_star: np.ndarray       # F* requested (base frame)
    f_comp: np.ndarray
    pose: np.ndarray
    twist: np.ndarray        # estimated twist J_F qa_dot (base frame)
    e_p: np.ndarray
    xdd_b: np.ndarray        # commanded base-frame acceleration
    slip_residual: np.ndarray
    slip: np.ndarray
    slip_mask: int


def inverse_dynamics(p: Params, phi, xdot_b, xdd_b, compensation: bool = True) -> np.ndarray:
    """F* = Lambda* xdd + mu* (+ F_comp with qa_dot = J_I xdot), base frame, no feedback."""
    Lam, mu = model(p, phi, xdot_b)
    F = Lam @ np.asarray(xdd_b, dtype=float) + mu
    if compensation:
        F -= F_res(p, phi, xdot_b)
    return F


def step(p: Params, state: CtrlState, phi, qa_dot, dt: float, ref_pose, ref_vel, ref_acc,
         scheme: dist.Scheme = dist.Scheme.MIFDC, compensation: bool = True,
         limits: bool = True) -> CtrlOutput:
    """One control tick; updates state in place."""
    phi = np.asarray(phi, dtype=float)
    qa_dot = np.asarray(qa_dot, dtype=float)
    xhat = J_F(p, phi) @ qa_dot
    e = slip_residual(p, phi, qa_dot)
    slip = np.hypot(e[0::2], e[1::2])
    slip_mask = int(np.sum(1 << np.flatnonzero(slip > p.slip_threshold)))
    state.pose = odometry_step(state.pose, xhat, dt)
    th = state.pose[2]
    e_p = np.asarray(ref_pose, dtype=float) - state.pose
    e_p[2] = wrap_angle(e_p[2])
    e_v = np.asarray(ref_vel, dtype=float) - base_to_world_vel(th, xhat)
    if not state.last_scaled:
        lim = np.asarray(p.int_limit)
        state.integral = np.clip(state.integral + e_p * dt, -lim, lim)
    a_w = (np.asarray(ref_acc, dtype=float) + np.asarray(p.kv) * e_v + np.asarray(p.kp) * e_p
           + np.asarray(p.ki) * state.integral)
    xdd = world_to_base_accel(th, xhat, a_w)
    Lam, mu = model(p, phi, xhat)
    F = Lam @ xdd + mu
    f_comp = np.zeros(3)
    if compensation:
        f_comp = -F_res_joints(p, phi, qa_dot[0::2], xhat[2] - qa_dot[1::2])
        F = F + f_comp
    flags = 0
    try:
        res = dist.distribute(p, phi, F, scheme, limits)
    except dist.SingularError:
        flags |= dist.FLAG_EQ28_SINGULAR
        res = dist.distribute(p, phi, F, dist.Scheme.MIFDC, limits)
    flags |= res.flags
    if slip_mask:
        flags |= FLAG_SLIP
    state.last_scaled = res.scaled
    state.steps += 1
    return CtrlOutput(res.gamma, res.limited, flags, res.delivered, res.achieved, F, f_comp,
                      state.pose.copy(), xhat, e_p, xdd, e, slip, slip_mask)
