"""The operational-space controller of Fig. 4 (MATH.md §7), float64.

One step: odometry (xdot = J_F qa_dot, pose integrated over dt), dynamics (Lambda*, mu*), the
compensation wrench, the law and the distribution. The reference trajectory and the errors live
in the world frame; the law is applied in the base frame B:

    a_w     = xddot_d + K_v (xdot_d - xdot_w) + K_p (x_d - x) + K_i int(x_d - x) dt   (world)
    xddot_B = [R^T a_w,xy + w [vy, -vx], a_w,theta]   (d/dt of R^T v_w: B rotates at w)
    F*      = Lambda* xddot_B + mu* + F_comp,  F_comp = -F_res(smooth sign)  (or 0 when off)

The heading error is wrapped to (-pi, pi]. K_i (default 0) is the integral action MATH.md §4
mentions for the Coulomb dead band at rest.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import distribution as dist
from .dynamics import model
from .ground import F_res
from .kinematics import J_F, odometry_step
from .params import Params


def wrap_angle(a: float) -> float:
    """To (-pi, pi]."""
    return float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))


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


@dataclass
class CtrlState:
    pose: np.ndarray = field(default_factory=lambda: np.zeros(3))      # [X, Y, theta] world
    integral: np.ndarray = field(default_factory=lambda: np.zeros(3))  # int of the pose error


@dataclass
class CtrlOutput:
    gamma: np.ndarray
    F: np.ndarray            # F* requested (base frame)
    xdot: np.ndarray         # estimated twist (base frame)
    xddot_cmd: np.ndarray    # commanded base-frame acceleration
    dist: dist.Result


def law(p: Params, phi, xdot_b, pose, integral, ref_pose, ref_vel, ref_acc, compensation: bool):
    """(F* (3), xddot_B (3)) of the operational-space law at a state."""
    Lam, mu = model(p, phi, xdot_b)
    e_p = np.asarray(ref_pose, dtype=float) - np.asarray(pose, dtype=float)
    e_p[2] = wrap_angle(e_p[2])
    e_v = np.asarray(ref_vel, dtype=float) - base_to_world_vel(pose[2], xdot_b)
    a_w = (np.asarray(ref_acc, dtype=float) + np.asarray(p.kv) * e_v + np.asarray(p.kp) * e_p
           + np.asarray(p.ki) * integral)
    xdd = world_to_base_accel(pose[2], xdot_b, a_w)
    F = Lam @ xdd + mu
    if compensation:
        F -= F_res(p, phi, xdot_b)
    return F, xdd


def step(p: Params, state: CtrlState, phi, qa_dot, dt: float, ref_pose, ref_vel, ref_acc,
         scheme: dist.Scheme = dist.Scheme.MIFDC, compensation: bool = True,
         limits: bool = True) -> CtrlOutput:
    """One control tick; updates state (odometry, integral) in place."""
    xdot = J_F(p, phi) @ np.asarray(qa_dot, dtype=float)
    state.pose = odometry_step(state.pose, xdot, dt)
    e_p = np.asarray(ref_pose, dtype=float) - state.pose
    e_p[2] = wrap_angle(e_p[2])
    state.integral = state.integral + e_p * dt
    F, xdd = law(p, phi, xdot, state.pose, state.integral, ref_pose, ref_vel, ref_acc, compensation)
    res = dist.distribute(p, phi, F, scheme, limits)
    return CtrlOutput(res.gamma, F, xdot, xdd, res)
