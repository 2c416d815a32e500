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
 6. wheel loads from the commanded acceleration of the centre, R^T a_w,xy (load transfer,
    MATH.md §4a), and the per-wheel limits T_j = min(actuator, mu Q_i r | b);
 7. distribution with the scheme, with or without limits, exact or the paper's heuristic; a
    singular Eq. 28 matrix (paper only) falls back to the consistent MIFDC projector for that
    step and is flagged.
The integral term (K_i) is how this controller gets past the Coulomb dead band at rest (§4).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import distribution as dist
from .dynamics import model
from .ground import F_res, F_res_joints, joint_rates, limits as ground_limits, wheel_loads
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
    wheel_load: np.ndarray = None   # Q_i used for the limits, N
    t_lim: np.ndarray = None        # the step's box limits, N m


def inverse_dynamics(p: Params, phi, xdot_b, xdd_b, compensation: bool = True) -> np.ndarray:
    """F* = Lambda* xdd + mu* (+ F_comp with qa_dot = J_I xdot and each wheel's load at the
    physical acceleration of the centre, xdd without the rotating-frame term), base frame, no
    feedback."""
    Lam, mu = model(p, phi, xdot_b)
    xdot_b = np.asarray(xdot_b, dtype=float)
    xdd_b = np.asarray(xdd_b, dtype=float)
    F = Lam @ xdd_b + mu
    if compensation:
        acc = xdd_b[:2] - np.array([xdot_b[2] * xdot_b[1], -xdot_b[2] * xdot_b[0]])
        q = wheel_loads(p, phi, acc)
        rho_d, sig_d = joint_rates(p, phi, xdot_b)
        F -= F_res_joints(p, phi, rho_d, sig_d, q=q)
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
    c, s = np.cos(th), np.sin(th)
    acc_b = np.array([c * a_w[0] + s * a_w[1], -s * a_w[0] + c * a_w[1]])
    q = wheel_loads(p, phi, acc_b)
    f_comp = np.zeros(3)
    if compensation:
        f_comp = -F_res_joints(p, phi, qa_dot[0::2], xhat[2] - qa_dot[1::2], q=q)
        F = F + f_comp
    T = ground_limits(p, q)["t_lim"]
    flags = 0
    try:
        res = dist.distribute(p, phi, F, scheme, limits, T_lim=T)
    except dist.SingularError:
        flags |= dist.FLAG_EQ28_SINGULAR
        res = dist.distribute(p, phi, F, dist.Scheme.MIFDC, limits, T_lim=T)
    flags |= res.flags
    if slip_mask:
        flags |= FLAG_SLIP
    state.last_scaled = bool(res.flags & dist.FLAG_INFEASIBLE)   # anti-windup while infeasible
    state.steps += 1
    return CtrlOutput(res.gamma, res.limited, flags, res.delivered, res.achieved, F, f_comp,
                      state.pose.copy(), xhat, e_p, xdd, e, slip, slip_mask, q, T)


def _inv3(M: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Inverse of a 3x3 by cofactors into out (the Gram matrices here are SPD, cond ~ r/b)."""
    a, b, c = M[0]
    d, e, f = M[1]
    g, h, i = M[2]
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    out[0, 0], out[1, 0], out[2, 0] = A / det, B / det, C / det
    out[0, 1], out[1, 1], out[2, 1] = (c * h - b * i) / det, (a * i - c * g) / det, (b * g - a * h) / det
    out[0, 2], out[1, 2], out[2, 2] = (b * f - c * e) / det, (c * d - a * f) / det, (a * e - b * d) / det
    return out


class Workspace:
    """The control step of step() with its arrays allocated once (the benchmark's path).

    Kinematics, J_F, odometry, the body-by-body model, the resistances and the MTN / MIFDC
    particular solutions and projectors are computed into preallocated buffers with out=
    arguments. What still allocates: numpy's small temporaries inside a few expressions, the
    Eq. 28 projector (dist.projector) and the redistribution itself when a limit binds (a
    solve on the |S| violating rows). step() and Workspace.step() agree to rounding
    (tests/python/test_reference_control.py)."""

    def __init__(self, p: Params) -> None:
        from .dynamics import BASE, FORK, N_BODIES, PAYLOAD, WHEEL
        self.p = p
        self.beta = p.beta_arr.copy()
        self.pS = p.h * np.stack([np.cos(self.beta), np.sin(self.beta)], axis=-1)
        self.T_lim = p.T_lim
        self.kp, self.kv, self.ki = (np.asarray(v, dtype=float) for v in (p.kp, p.kv, p.ki))
        self.int_limit = np.asarray(p.int_limit, dtype=float)
        self.idx = (BASE, FORK, WHEEL, PAYLOAD)
        z = np.zeros
        self.psi, self.c, self.s, self.cphi, self.sphi = z(4), z(4), z(4), z(4), z(4)
        self.u, self.n, self.pC = z((4, 2)), z((4, 2)), z((4, 2))
        self.JI, self.dJ, self.A = z((8, 3)), z((8, 3)), z((8, 3))
        self.Bd = z((8, 8))
        self.AtA, self.AtAinv, self.AtB, self.JF = z((3, 3)), z((3, 3)), z((3, 8)), z((3, 8))
        self.xhat, self.Bq, self.Ax, self.e, self.slip = z(3), z(8), z(8), z(8), z(4)
        self.e_p, self.e_v, self.a_w, self.xdd, self.F, self.f_comp = z(3), z(3), z(3), z(3), z(3), z(3)
        self.pos = z((N_BODIES, 2))
        self.pos[BASE] = 0.5 * self.pS
        self.Jv, self.Jw, self.av, self.aw = z((N_BODIES, 2, 3)), z((N_BODIES, 3)), z((N_BODIES, 2)), z(N_BODIES)
        self.v = z((N_BODIES, 2))
        self.mass, self.izz = z(N_BODIES), z(N_BODIES)
        self.mass[BASE], self.mass[FORK], self.mass[WHEEL], self.mass[PAYLOAD] = (
            p.m_base, p.m_fork, p.m_wheel, p.payload_mass)
        self.izz[BASE], self.izz[FORK] = p.m_base * p.h ** 2 / 12.0, p.m_fork * p.b ** 2 / 12.0
        self.izz[WHEEL], self.izz[PAYLOAD] = p.m_wheel * p.r ** 2 / 4.0, p.payload_izz
        self.i_spin = p.m_wheel * p.r ** 2 / 2.0
        self.phid, self.gd_rho, self.gd_phi = z(4), z(4), z(4)
        self.L, self.mu, self.t3 = z((3, 3)), z(3), z(3)
        self.mv = z((N_BODIES, 2))
        self.s_rho, self.s_sig, self.sig = z(4), z(4), z(4)
        self.gp, self.N, self.G3, self.G3i, self.tmp8x3 = z(8), z((8, 8)), z((3, 3)), z((3, 3)), z((8, 3))

    def _kinematics(self, phi: np.ndarray) -> None:
        p = self.p
        np.subtract(self.beta, phi, out=self.psi)
        np.cos(self.psi, out=self.c)
        np.sin(self.psi, out=self.s)
        np.cos(phi, out=self.cphi)
        np.sin(phi, out=self.sphi)
        c, s = self.c, self.s
        self.u[:, 0], self.u[:, 1] = c, s
        self.n[:, 0], self.n[:, 1] = -s, c
        np.multiply(self.u, p.b, out=self.pC)
        self.pC += self.pS
        JI, dJ, A = self.JI, self.dJ, self.A
        JI[0::2, 0], JI[0::2, 1] = c / p.r, s / p.r
        JI[0::2, 2] = -p.h * self.sphi / p.r
        JI[1::2, 0], JI[1::2, 1] = -s / p.b, c / p.b
        JI[1::2, 2] = (p.b + p.h * self.cphi) / p.b
        dJ[0::2, 0], dJ[0::2, 1], dJ[0::2, 2] = s / p.r, -c / p.r, -p.h * self.cphi / p.r
        dJ[1::2, 0], dJ[1::2, 1], dJ[1::2, 2] = c / p.b, s / p.b, -p.h * self.sphi / p.b
        A[0::2, 0], A[1::2, 1] = 1.0, 1.0
        A[0::2, 2], A[1::2, 2] = -self.pC[:, 1], self.pC[:, 0]
        for i in range(4):
            self.Bd[2 * i, 2 * i], self.Bd[2 * i, 2 * i + 1] = p.r * c[i], -p.b * s[i]
            self.Bd[2 * i + 1, 2 * i], self.Bd[2 * i + 1, 2 * i + 1] = p.r * s[i], p.b * c[i]
        np.matmul(A.T, A, out=self.AtA)
        np.matmul(A.T, self.Bd, out=self.AtB)
        np.matmul(_inv3(self.AtA, self.AtAinv), self.AtB, out=self.JF)

    def _model(self, xd: np.ndarray) -> None:
        p = self.p
        _, FORK, WHEEL, _ = self.idx
        g_phi = self.JI[1::2]
        self.pos[FORK] = self.pS + 0.5 * p.b * self.u
        self.pos[WHEEL] = self.pC
        Jv, Jw = self.Jv, self.Jw
        Jv.fill(0.0)
        Jv[:, 0, 0], Jv[:, 1, 1] = 1.0, 1.0
        Jv[:, 0, 2], Jv[:, 1, 2] = -self.pos[:, 1], self.pos[:, 0]
        Jw.fill(0.0)
        Jw[:, 2] = 1.0
        Jw[FORK] -= g_phi
        Jw[WHEEL] -= g_phi
        np.matmul(g_phi, xd, out=self.phid)
        np.matmul(self.dJ[0::2], xd, out=self.gd_rho)
        self.gd_rho *= self.phid
        np.matmul(self.dJ[1::2], xd, out=self.gd_phi)
        self.gd_phi *= self.phid
        w = xd[2]
        for sl, lever in ((FORK, 0.5 * p.b), (WHEEL, p.b)):
            Jv[sl] -= lever * self.n[:, :, None] * g_phi[:, None, :]
        np.matmul(Jv, xd, out=self.v)
        self.av[:, 0], self.av[:, 1] = -w * self.v[:, 1], w * self.v[:, 0]
        for sl, lever in ((FORK, 0.5 * p.b), (WHEEL, p.b)):
            self.av[sl, 0] += lever * self.phid * self.n[:, 1] * w
            self.av[sl, 1] -= lever * self.phid * self.n[:, 0] * w
            self.av[sl] -= lever * (self.u * (self.phid * self.phid)[:, None] + self.n * self.gd_phi[:, None])
        self.aw.fill(0.0)
        self.aw[FORK], self.aw[WHEEL] = -self.gd_phi, -self.gd_phi
        np.einsum("kai,k,kaj->ij", Jv, self.mass, Jv, out=self.L)
        self.L += np.einsum("ki,k,kj->ij", Jw, self.izz, Jw)
        self.L += self.i_spin * (self.JI[0::2].T @ self.JI[0::2])
        np.einsum("kai,k,ka->i", Jv, self.mass, self.av, out=self.mu)
        self.mu += Jw.T @ (self.izz * self.aw)
        self.mu += self.i_spin * (self.JI[0::2].T @ self.gd_rho)

    def step(self, state: CtrlState, phi, qa_dot, dt: float, ref_pose, ref_vel, ref_acc,
             scheme: dist.Scheme = dist.Scheme.MIFDC, compensation: bool = True,
             limits: bool = True) -> tuple[np.ndarray, int, int, float]:
        """One tick as step(); returns (gamma, limited, flags, delivered). gamma is a fresh
        array only when the redistribution ran; F* is left in self.F."""
        p = self.p
        phi = np.asarray(phi, dtype=float)
        qa_dot = np.asarray(qa_dot, dtype=float)
        self._kinematics(phi)
        xd = np.matmul(self.JF, qa_dot, out=self.xhat)
        np.matmul(self.Bd, qa_dot, out=self.Bq)
        np.matmul(self.A, xd, out=self.Ax)
        np.subtract(self.Bq, self.Ax, out=self.e)
        np.hypot(self.e[0::2], self.e[1::2], out=self.slip)
        slip_mask = 0
        for i in range(4):
            if self.slip[i] > p.slip_threshold:
                slip_mask |= 1 << i
        state.pose = odometry_step(state.pose, xd, dt)
        th = state.pose[2]
        ct, st = np.cos(th), np.sin(th)
        np.subtract(ref_pose, state.pose, out=self.e_p)
        self.e_p[2] = wrap_angle(self.e_p[2])
        self.e_v[0] = ref_vel[0] - (ct * xd[0] - st * xd[1])
        self.e_v[1] = ref_vel[1] - (st * xd[0] + ct * xd[1])
        self.e_v[2] = ref_vel[2] - xd[2]
        if not state.last_scaled:
            state.integral += self.e_p * dt
            np.clip(state.integral, -self.int_limit, self.int_limit, out=state.integral)
        a = self.a_w
        np.multiply(self.kv, self.e_v, out=a)
        a += self.kp * self.e_p
        a += self.ki * state.integral
        a += ref_acc
        w = xd[2]
        self.xdd[0] = ct * a[0] + st * a[1] + w * xd[1]
        self.xdd[1] = -st * a[0] + ct * a[1] - w * xd[0]
        self.xdd[2] = a[2]
        self._model(xd)
        F = np.matmul(self.L, self.xdd, out=self.F)
        F += self.mu
        acc_b = np.array([ct * a[0] + st * a[1], -st * a[0] + ct * a[1]])
        q = wheel_loads(p, phi, acc_b)
        self.f_comp.fill(0.0)
        if compensation:
            er, et = p.eps_roll, p.eps_twist
            if er > 0:
                np.tanh(qa_dot[0::2] / er, out=self.s_rho)
            else:
                np.sign(qa_dot[0::2], out=self.s_rho)
            np.subtract(w, qa_dot[1::2], out=self.sig)
            if et > 0:
                np.tanh(self.sig / et, out=self.s_sig)
            else:
                np.sign(self.sig, out=self.s_sig)
            # each wheel's resistances with its load
            self.s_rho *= q / p.Q
            self.s_sig *= q / p.Q
            # F_comp = -F_res = M_R J_rho^T s_rho - M_T J_phi^T s_sig + M_T sum(s_sig) e3
            np.matmul(self.JI[0::2].T, self.s_rho, out=self.t3)
            self.f_comp += p.M_R * self.t3
            np.matmul(self.JI[1::2].T, self.s_sig, out=self.t3)
            self.f_comp -= p.M_T * self.t3
            self.f_comp[2] += p.M_T * self.s_sig.sum()
            F += self.f_comp
        flags = 0
        if scheme == dist.Scheme.MTN:
            np.matmul(self.JI.T, self.JI, out=self.G3)
            _inv3(self.G3, self.G3i)
            np.matmul(self.JI, self.G3i, out=self.tmp8x3)     # (J_I^T)^+
            np.matmul(self.tmp8x3, F, out=self.gp)
            if limits:
                np.matmul(self.tmp8x3, self.JI.T, out=self.N)
                np.subtract(np.eye(8), self.N, out=self.N)
        else:
            np.matmul(self.JF.T, F, out=self.gp)
            if limits:
                if scheme == dist.Scheme.MIFDC:
                    np.matmul(self.JF.T, self.JI.T, out=self.N)
                    np.subtract(np.eye(8), self.N, out=self.N)
                else:
                    try:
                        self.N[...] = dist.projector(p, phi, scheme)
                    except dist.SingularError:
                        flags |= dist.FLAG_EQ28_SINGULAR
                        np.matmul(self.JF.T, self.JI.T, out=self.N)
                        np.subtract(np.eye(8), self.N, out=self.N)
        gamma, limited, delivered, scaled, infeasible = self.gp, 0, 1.0, False, False
        if limits:
            T = ground_limits(p, q)["t_lim"]
            if np.any(np.abs(self.gp) > T):
                if int(p.redistribution) == dist.EXACT:
                    gamma, limited, delivered = dist.exact(self.JI, self.gp, self.F, T, p.alloc_backoff)
                    scaled = delivered < 1.0
                    infeasible = scaled and dist.max_fraction(self.JI, self.F, T, cap=False)[0] < 1.0
                else:
                    gamma, limited, failed, _ = dist.redistribute(self.gp, self.N, T, p.reg_fraction)
                    if failed:
                        flags |= dist.FLAG_INFEASIBLE | dist.FLAG_EXCEEDED
                        infeasible = True
        if scaled:
            flags |= dist.FLAG_SCALED
        if scaled and infeasible:
            flags |= dist.FLAG_INFEASIBLE
        if slip_mask:
            flags |= FLAG_SLIP
        state.last_scaled = infeasible
        state.steps += 1
        return gamma, limited, flags, delivered
