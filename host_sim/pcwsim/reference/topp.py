"""Time-optimal time scaling of the straight path, independently of the firmware (test oracle).

The firmware's planner (firmware/core/include/pcw/pcw_topp.h) solves, per grid point, a small LP
in (u = s_ddot, x = s_dot^2, w) with its own active-set method on a null-space parametrisation
of the torques. This module states the same problem directly and hands it to HiGHS
(scipy.optimize.linprog): variables (u, x, Gamma[8]) with the equality J_I^T Gamma = F*(u, x),

    F*(u, x) = Lambda*(phi) (A1 u + A2 x) + mu*(phi, xdot_1) x + F_comp(Q(u))
    (F_comp with the smooth signs at the joint rates of s_dot = 1 m/s)
    |Gamma_j| <= m tau_max_j,
    per wheel and edge k of the inscribed polygon (sides K):
        n_k . (Gamma_rho / r, Gamma_phi / b) <= (m mu cos(pi/K) cos(pi/24) - f_o max(0, -n_k,rho sgn rho_dot)) Q_i(u)
    Q_i(u) >= q_min Q,  0 <= x <= cap(s)  (joint rates, jerk-limited ends),

with the reference's kinematics, dynamics (the 13 bodies), loads and resistances, and the
steering angles along the path integrated by scipy (solve_ivp) rather than taken from the
firmware. TOPP-RA: backward controllable sets, then the greedy forward pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import linprog

from .dynamics import model
from .ground import F_res_joints, joint_rates, wheel_loads
from .kinematics import J_I
from .params import Params

# The firmware's constants (pcw_topp.h), restated: the oracle checks the method, not the choices.
POLY = 16
RATE_MAX = 150.0    # rad/s
Q_MIN = 0.3         # of the static load
ALLOC_POLY_COS = float(np.cos(np.pi / 24))  # inside the allocation's 24-gon (its inner circle)


@dataclass
class Point:
    """The affine pieces of one grid point's constraints."""
    JI: np.ndarray      # (8, 3)
    fa: np.ndarray      # F* per unit u
    fx: np.ndarray      # F* per unit x
    fc: np.ndarray      # F* at u = x = 0
    q0: np.ndarray      # wheel loads at u = 0
    qa: np.ndarray      # per unit u
    sgn_rho: np.ndarray  # sign of the wheels' spin along the path
    cap: float          # upper bound of x


def path(start, goal, p: Params):
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    d = goal - start
    length = float(np.sqrt(d[0] ** 2 + d[1] ** 2 + ((p.h + p.b) * d[2]) ** 2))
    return start, d / length, length


def unit_twist(start, dq, s):
    th = start[2] + dq[2] * s
    c, sn = np.cos(th), np.sin(th)
    return np.array([c * dq[0] + sn * dq[1], -sn * dq[0] + c * dq[1], dq[2]])


def steering(p: Params, start, dq, s_grid, phi0) -> np.ndarray:
    """phi at the grid points: dphi/ds = J_I,phi(phi) xdot_1(s) (phi rows of J_I)."""
    def rhs(s, phi):
        return (J_I(p, phi) @ unit_twist(start, dq, s))[1::2]
    sol = solve_ivp(rhs, (0.0, float(s_grid[-1])), np.asarray(phi0, float), t_eval=s_grid,
                    rtol=1e-8, atol=1e-10, max_step=0.1 * p.b, method="RK45")
    return sol.y.T


def point(p: Params, start, dq, length, s, phi) -> Point:
    xb = unit_twist(start, dq, s)
    a1 = xb.copy()
    a2 = np.array([dq[2] * xb[1], -dq[2] * xb[0], 0.0])
    lam, mu1 = model(p, phi, xb)
    q0 = wheel_loads(p, phi, np.zeros(2))
    q1 = wheel_loads(p, phi, xb[:2])
    rho_d, sig_d = joint_rates(p, phi, xb)
    # smooth signs (the parameters' eps) at the rates of s_dot = 1 m/s
    fc0 = -F_res_joints(p, phi, rho_d, sig_d, q=q0)
    fc1 = -F_res_joints(p, phi, rho_d, sig_d, q=q1)
    JI = J_I(p, phi)
    rates = np.abs(JI @ xb)
    cap = (RATE_MAX / rates.max()) ** 2 if rates.max() > 0 else 1e6
    dend = max(min(s, length - s), 0.0)
    vj = 0.5 * p.plan_jerk ** (1 / 3) * (6.0 * dend) ** (2 / 3)
    return Point(JI, lam @ a1 + (fc1 - fc0), lam @ a2 + mu1, fc0, q0, q1 - q0, np.sign(rho_d),
                 min(cap, vj * vj))


def constraints(p: Params, pt: Point):
    """A_ub z <= b_ub, A_eq z = b_eq over z = (u, x, Gamma[8])."""
    m = p.plan_margin
    rows, rhs = [], []
    taus = np.tile([p.tau_roll_max, p.tau_steer_max], 4) * m
    for j in range(8):
        for sg in (1.0, -1.0):
            r = np.zeros(10)
            r[2 + j] = sg
            rows.append(r)
            rhs.append(taus[j])
    ang = 2 * np.pi * np.arange(POLY) / POLY
    rad = m * p.mu * np.cos(np.pi / POLY) * ALLOC_POLY_COS
    for i in range(4):
        for c, sn in zip(np.cos(ang), np.sin(ang)):
            rk = rad - p.f_o * max(0.0, -c * pt.sgn_rho[i])
            r = np.zeros(10)
            r[2 + 2 * i] = c / p.r
            r[3 + 2 * i] = sn / p.b
            r[0] = -rk * pt.qa[i]
            rows.append(r)
            rhs.append(rk * pt.q0[i])
        r = np.zeros(10)
        r[0] = -pt.qa[i]
        rows.append(r)
        rhs.append(pt.q0[i] - Q_MIN * p.Q)
    a_eq = np.zeros((3, 10))
    a_eq[:, 0] = -pt.fa
    a_eq[:, 1] = -pt.fx
    a_eq[:, 2:] = pt.JI.T
    return np.array(rows), np.array(rhs), a_eq, pt.fc.copy()


def _lp(c, a_ub, b_ub, a_eq, b_eq, bounds):
    r = linprog(c, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=b_eq, bounds=bounds, method="highs")
    return r if r.status == 0 else None


@dataclass
class Plan:
    s: np.ndarray
    x: np.ndarray       # s_dot^2 at the grid points
    t: np.ndarray
    h: np.ndarray       # upper ends of the controllable sets

    @property
    def duration(self) -> float:
        return float(self.t[-1])


def plan(p: Params, start, goal, phi0, s_grid) -> Plan:
    """TOPP-RA over the given grid (s_grid[0] = 0, s_grid[-1] = L)."""
    start, dq, length = path(start, goal, p)
    s_grid = np.asarray(s_grid, float)
    phis = steering(p, start, dq, s_grid, phi0)
    pts = [point(p, start, dq, length, s, ph) for s, ph in zip(s_grid, phis)]
    n = len(s_grid)
    free = [(None, None)] * 8
    h = np.zeros(n)
    for i in range(n - 2, -1, -1):
        d = s_grid[i + 1] - s_grid[i]
        a_ub, b_ub, a_eq, b_eq = constraints(p, pts[i])
        extra = np.zeros((2, 10))
        extra[0, :2] = (2 * d, 1.0)
        extra[1, :2] = (-2 * d, -1.0)
        r = _lp(np.r_[0.0, -1.0, np.zeros(8)], np.vstack([a_ub, extra]), np.r_[b_ub, h[i + 1], 0.0],
                a_eq, b_eq, [(None, None), (0.0, pts[i].cap)] + free)
        if r is None:
            raise ValueError(f"backward pass: no feasible point at s = {s_grid[i]:.4f}")
        h[i] = max(r.x[1], 0.0)
    x = np.zeros(n)
    for i in range(n - 1):
        d = s_grid[i + 1] - s_grid[i]
        xi = min(x[i], h[i])
        a_ub, b_ub, a_eq, b_eq = constraints(p, pts[i])
        r = _lp(np.r_[-1.0, 0.0, np.zeros(8)], a_ub, b_ub, a_eq, b_eq,
                [((-xi) / (2 * d), (h[i + 1] - xi) / (2 * d)), (xi, xi)] + free)
        if r is None:
            raise ValueError(f"forward pass: no feasible point at s = {s_grid[i]:.4f}")
        x[i + 1] = min(max(xi + 2 * d * r.x[0], 0.0), h[i + 1])
    x[-1] = 0.0
    v = np.sqrt(x)
    t = np.r_[0.0, np.cumsum(2 * np.diff(s_grid) / (v[:-1] + v[1:]))]
    return Plan(s_grid, x, t, h)


def feasible(p: Params, start, goal, phi, s, u, x, tol: float = 0.0) -> bool:
    """Is (u, x) at path coordinate s with steering angles phi inside the feasible set (with the
    friction and actuator limits relaxed by the fraction tol)?"""
    start_, dq, length = path(start, goal, p)
    pt = point(p, start_, dq, length, s, phi)
    a_ub, b_ub, a_eq, b_eq = constraints(p, pt)
    fixed = a_ub[:, 0] * u
    rel = np.abs(b_ub - 0.0) * tol
    r = linprog(np.zeros(8), A_ub=a_ub[:, 2:], b_ub=b_ub - fixed + rel + 1e-9,
                A_eq=a_eq[:, 2:], b_eq=b_eq - a_eq[:, 0] * u - a_eq[:, 1] * x,
                bounds=[(None, None)] * 8, method="highs")
    return r.status == 0 and x <= pt.cap * (1 + tol) + 1e-9
