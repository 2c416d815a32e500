"""Point-to-point trajectory and the shortest-safe-duration planner (MATH.md §5, §7), float64.

Each coordinate of [X, Y, theta] (world) follows x0 + (x1 - x0) s(t/T) with the 7th-order
s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7: velocity, acceleration and jerk are zero at
both ends. The heading change is taken the short way (wrapped to (-pi, pi]).

Planner: the smallest T (to PLAN_TOL) such that along the motion, sampled at PLAN_SAMPLES
instants with the steering angles integrated from phi_dot = J_I,phi xdot (RK4 between samples),
the torques the chosen scheme needs for F* = Lambda* xddot + mu* + F_comp (no feedback, no
limits) stay within margin * T_lim (which includes Eq. 12), every wheel within margin of its
friction circle, and the planar acceleration within margin * mu * g. Bisection on T: below the
mu*g bound every T fails, so the search starts there.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import distribution as dist
from .control import wrap_angle, world_to_base_accel
from .dynamics import model
from .ground import F_res
from .kinematics import J_I
from .nonslip import friction_use
from .params import Params

PLAN_SAMPLES = 64
PLAN_TOL = 1.0e-3      # s, bisection stops when the bracket is this narrow
PLAN_T_MAX = 60.0      # s, longest duration considered
# max |s''| of the 7th-order profile, reached where s''' = 0: tau = 1/2 -/+ sqrt(5)/10.
S2_MAX = 7.513188404399293
S1_MAX = 35.0 / 16.0   # s'(1/2)


def s_profile(tau):
    """(s, s', s'', s''') in tau, clipped to [0, 1]."""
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
        d = np.asarray(self.goal, dtype=float) - np.asarray(self.start, dtype=float)
        d[2] = wrap_angle(d[2])
        return d

    def eval(self, t: float):
        """(pose, vel, acc) in the world at time t (clamped to [0, T])."""
        d = self.delta
        x0 = np.asarray(self.start, dtype=float)
        if self.T <= 0.0:
            return x0 + d, np.zeros(3), np.zeros(3)
        s, s1, s2, _ = s_profile(t / self.T)
        inside = 0.0 <= t <= self.T
        return x0 + d * s, d * s1 / self.T * inside, d * s2 / self.T ** 2 * inside


def _base_twist(theta: float, vel_w) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([c * vel_w[0] + s * vel_w[1], -s * vel_w[0] + c * vel_w[1], vel_w[2]])


def check(p: Params, traj: Trajectory, phi0, scheme: dist.Scheme = dist.Scheme.MIFDC,
          compensation: bool = True, samples: int = PLAN_SAMPLES, margin: float | None = None):
    """(ok, worst) for one candidate: worst is the largest used fraction of any bound."""
    margin = p.plan_margin if margin is None else margin
    phi = np.array(phi0, dtype=float)
    T = traj.T
    h = T / (samples - 1)
    tl = margin * p.T_lim
    worst = 0.0

    def phidot(t, ph):
        pose, vel, _ = traj.eval(t)
        return J_I(p, ph)[1::2] @ _base_twist(pose[2], vel)

    for k in range(samples):
        t = k * h
        pose, vel, acc = traj.eval(t)
        xd = _base_twist(pose[2], vel)
        xdd = world_to_base_accel(pose[2], xd, acc)
        Lam, mu = model(p, phi, xd)
        F = Lam @ xdd + mu
        if compensation:
            F -= F_res(p, phi, xd)
        try:
            Gp, _ = dist.particular_and_null(p, phi, F, scheme)
        except dist.SingularError:
            return False, np.inf
        used = max(np.max(np.abs(Gp) / tl),
                   np.max(friction_use(p, Gp)) / margin,
                   np.hypot(acc[0], acc[1]) / (margin * p.mu * p.g))
        worst = max(worst, float(used))
        if k + 1 < samples:  # RK4 for phi over [t, t + h]
            k1 = phidot(t, phi)
            k2 = phidot(t + h / 2, phi + h / 2 * k1)
            k3 = phidot(t + h / 2, phi + h / 2 * k2)
            k4 = phidot(t + h, phi + h * k3)
            phi = phi + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return worst <= 1.0, worst


def plan_duration(p: Params, start, goal, phi0, scheme: dist.Scheme = dist.Scheme.MIFDC,
                  compensation: bool = True, samples: int = PLAN_SAMPLES,
                  tol: float = PLAN_TOL, t_max: float = PLAN_T_MAX) -> float:
    """Shortest safe duration of the move start -> goal; raises ValueError if none <= t_max."""
    d = Trajectory(tuple(start), tuple(goal), 1.0).delta
    lin = float(np.hypot(d[0], d[1]))
    if lin == 0.0 and d[2] == 0.0:
        return 0.0
    margin = p.plan_margin
    # Necessary: peak planar acceleration lin * S2_MAX / T^2 <= margin mu g.
    lo = np.sqrt(lin * S2_MAX / (margin * p.mu * p.g)) if lin > 0 else 0.0
    hi = max(2.0 * lo, 0.5)
    while not check(p, Trajectory(tuple(start), tuple(goal), hi), phi0, scheme, compensation,
                    samples)[0]:
        lo, hi = hi, 2.0 * hi
        if hi > t_max:
            if check(p, Trajectory(tuple(start), tuple(goal), t_max), phi0, scheme,
                     compensation, samples)[0]:
                hi = t_max
                break
            raise ValueError("no safe duration up to t_max")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if check(p, Trajectory(tuple(start), tuple(goal), mid), phi0, scheme, compensation,
                 samples)[0]:
            hi = mid
        else:
            lo = mid
    return float(hi)
