"""Point-to-point trajectory and the shortest-safe-duration planner (MATH.md §5, §7), float64.

Each world coordinate of [X, Y, theta] follows x0 + (x1 - x0) s(t/T) with the 7th-order
s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7: velocity, acceleration and jerk are zero at
both ends. theta is interpolated literally (no wrapping: goal = start + 2 pi is a full turn);
before t = 0 the start holds, after T the goal (as the C core, pcw_traj.h).

Planner: the smallest T such that along the motion the torques the scheme needs (no limits) for
F* = Lambda* xdd + mu* + F_comp stay within margin * T_lim, Eq. 12 and the friction circle hold
with the margin, and the planar acceleration stays within margin * mu * g. Checked at
CHECKS + 1 evenly spaced instants; the steering angles are integrated between them from
phi_dot = J_I,phi xdot (RK4, steps of at most 0.1 b of contact travel, the travel bounded by the
base's path plus (h + b) times the turn). Search: a lower bound from margin * mu * g, doubling
until feasible (up to plan_t_max), bisection until hi - lo <= REL_TOL * hi; the result is hi.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import distribution as dist
from .control import inverse_dynamics, world_to_base_accel, world_to_base_vel
from .ground import limits as ground_limits, wheel_loads
from .params import Params

CHECKS = 128           # PCW_TRAJ_CHECKS: checked at CHECKS + 1 instants
REL_TOL = 0.01         # PCW_TRAJ_REL_TOL
T_MIN = 0.05           # PCW_TRAJ_T_MIN, s
MAX_STEPS = 32768      # PCW_TRAJ_MAX_STEPS
STEP_TRAVEL_B = 0.1    # integration step: at most 0.1 b of contact travel
# max |s''| of the profile, where the third derivative vanishes: tau = 1/2 -/+ sqrt(5)/10.
S2_MAX = 7.513188404399293
S1_MAX = 35.0 / 16.0   # s'(1/2)


def s_profile(tau):
    """(s, ds, dds, ddds) with respect to tau, tau clipped to [0, 1]."""
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    t2, t3 = t * t, t * t * t
    s = t2 * t2 * (35.0 - 84.0 * t + 70.0 * t2 - 20.0 * t3)
    s1 = t3 * (140.0 - 420.0 * t + 420.0 * t2 - 140.0 * t3)
    s2 = t2 * (420.0 - 1680.0 * t + 2100.0 * t2 - 840.0 * t3)
    s3 = t * (840.0 - 5040.0 * t + 8400.0 * t2 - 4200.0 * t3)
    return s, s1, s2, s3


@dataclass(frozen=True)
class Trajectory:
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    T: float

    @property
    def delta(self) -> np.ndarray:
        return np.asarray(self.goal, dtype=float) - np.asarray(self.start, dtype=float)

    def eval(self, t: float):
        """(pose, vel, acc) in the world at time t; the ends hold outside [0, T]."""
        d = self.delta
        x0 = np.asarray(self.start, dtype=float)
        if self.T <= 0.0:
            return x0 + d, np.zeros(3), np.zeros(3)
        s, s1, s2, _ = s_profile(t / self.T)
        inside = float(0.0 <= t <= self.T)
        return x0 + d * s, d * s1 / self.T * inside, d * s2 / self.T ** 2 * inside


def n_steps(p: Params, traj: Trajectory) -> int:
    """Integration steps of one candidate: contact travel / (0.1 b), a multiple of CHECKS."""
    d = traj.delta
    travel = math.hypot(d[0], d[1]) + (p.h + p.b) * abs(d[2])
    per = max(1, math.ceil(travel / (STEP_TRAVEL_B * p.b) / CHECKS))
    return min(CHECKS * per, MAX_STEPS)


def check(p: Params, traj: Trajectory, phi0, scheme: dist.Scheme = dist.Scheme.MIFDC,
          compensation: bool = True, margin: float | None = None):
    """(passed, worst): worst is the largest used fraction of any bound (1 = at the margin)."""
    margin = p.plan_margin if margin is None else margin
    phi = np.array(phi0, dtype=float)
    n = n_steps(p, traj)
    every = n // CHECKS
    h = traj.T / n
    worst = 0.0

    # The base-frame twist at every step and half step, vectorised: th = x0 + d s(tau).
    d = traj.delta
    tau = np.arange(2 * n + 1) / (2.0 * n)
    sv, s1, _, _ = s_profile(tau)
    th = traj.start[2] + d[2] * sv
    vw = d[:, None] * (s1 / traj.T)[None, :]
    c, sn = np.cos(th), np.sin(th)
    tw = np.stack([c * vw[0] + sn * vw[1], -sn * vw[0] + c * vw[1], vw[2]], axis=1)
    beta = p.beta_arr

    def phidot(j, ph):
        # J_I,phi rows in closed form (kinematics.J_I): [-sin psi, cos psi, b + h cos phi] / b.
        vx, vy, w = tw[j]
        psi = beta - ph
        return (-np.sin(psi) * vx + np.cos(psi) * vy + (p.b + p.h * np.cos(ph)) * w) / p.b

    for k in range(n + 1):
        if k % every == 0:
            pose, vel, acc = traj.eval(k * h)
            xd = world_to_base_vel(pose[2], vel)
            xdd = world_to_base_accel(pose[2], xd, acc)
            F = inverse_dynamics(p, phi, xd, xdd, compensation)
            Gp = dist.particular(p, phi, F, scheme)        # no limits: never singular
            # wheel loads with load transfer from the planned acceleration (B, physical)
            q = wheel_loads(p, phi, xdd[:2] - np.array([xd[2] * xd[1], -xd[2] * xd[0]]))
            tl = margin * ground_limits(p, q)["t_lim"]
            use = np.hypot(Gp[0::2] / p.r, Gp[1::2] / p.b) / (p.mu * q)
            used = max(float(np.max(np.abs(Gp) / tl)),
                       float(np.max(use)) / margin,
                       math.hypot(acc[0], acc[1]) / (margin * p.mu * p.g))
            worst = max(worst, used)
            ns = np.stack([p.mu * q * p.r, p.mu * q * p.b], axis=1).reshape(8)
            if not np.all(np.abs(Gp) <= margin * ns):
                worst = max(worst, 1.0 + 1e-12)
        if k < n:
            k1 = phidot(2 * k, phi)
            k2 = phidot(2 * k + 1, phi + h / 2 * k1)
            k3 = phidot(2 * k + 1, phi + h / 2 * k2)
            k4 = phidot(2 * k + 2, phi + h * k3)
            phi = phi + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return worst <= 1.0, worst


def accel_lower_bound(p: Params, start, goal) -> float:
    """Below this duration the peak planar acceleration exceeds margin * mu * g."""
    d = np.asarray(goal, dtype=float) - np.asarray(start, dtype=float)
    return math.sqrt(math.hypot(d[0], d[1]) * S2_MAX / (p.plan_margin * p.mu * p.g))


def plan_duration(p: Params, start, goal, phi0, scheme: dist.Scheme = dist.Scheme.MIFDC,
                  compensation: bool = True) -> float:
    """Shortest safe duration of start -> goal (s); ValueError if none up to plan_t_max."""
    start, goal = tuple(map(float, start)), tuple(map(float, goal))

    def ok(T):
        return check(p, Trajectory(start, goal, T), phi0, scheme, compensation)[0]

    if start == goal:
        return 0.0
    lo = 0.0
    hi = max(accel_lower_bound(p, start, goal), T_MIN)
    while not ok(hi):
        if hi >= p.plan_t_max:
            raise ValueError("no safe duration up to plan_t_max")
        lo, hi = hi, min(2.0 * hi, p.plan_t_max)
    while hi - lo > REL_TOL * hi:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return float(hi)
