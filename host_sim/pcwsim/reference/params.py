"""Robot parameters: Table I of the paper plus the modelling choices of docs/MATH.md §3, §8.

Float64 oracle. Field names follow the C ``pcw_params_t`` where one exists (see
``firmware/core/include/pcw/pcw_params.h``); derived quantities (Q, p, M_R, M_T, T_lim) are
properties so they cannot drift from the primary values.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

# The square layout of the steering axes (MATH.md §1; Fig. 2 is missing from the paper).
BETA_DEG = (45.0, 135.0, 225.0, 315.0)
N_WHEELS = 4
N_JOINTS = 8


def patch_radius(a: float, b: float) -> float:
    """Mean distance of an a x b rectangle's points from its centre (MATH.md §4)."""
    d = math.hypot(a, b)
    return (2.0 * d + (a * a / b) * math.log((b + d) / a) + (b * b / a) * math.log((a + d) / b)) / 12.0


def _tuple3(x: float) -> tuple[float, float, float]:
    return (x, x, x)


@dataclass(frozen=True)
class Params:
    # Geometry (Table I), metres.
    r: float = 0.055            # wheel radius
    b: float = 0.020            # caster offset (steering axis to contact point)
    h: float = 0.219            # robot centre to steering axis
    beta: tuple[float, float, float, float] = tuple(math.radians(d) for d in BETA_DEG)  # rad
    # Masses per module (MATH.md §3: wheel thin disc, fork and base link slender rods), kg.
    m_wheel: float = 0.65
    m_fork: float = 2.0
    m_base: float = 29.0
    # Payload: a rigid body with its centre of mass at the operational point.
    payload_mass: float = 0.0   # kg
    payload_izz: float = 0.0    # kg m^2, yaw inertia about its centre
    g: float = 9.81
    # Wheel-ground interaction (Table I).
    f_o: float = 0.06           # rolling friction coefficient
    mu_o: float = 0.4           # cohesion coefficient (turning resistance)
    mu: float = 0.6             # static friction coefficient
    patch_a: float = 0.027      # contact patch length, m
    patch_b: float = 0.021      # contact patch width, m (Table I reuses the letter b)
    # Actuators, N m.
    tau_roll_max: float = 20.0
    tau_steer_max: float = 10.0
    # Torque-limit redistribution: regulated joints are driven to p * T_lim (0 < p < 1).
    reg_fraction: float = 0.9
    # Operational-space gains, per world axis [X, Y, theta] (1/s^2, 1/s, 1/s^3). The integral
    # removes the Coulomb dead band at rest (MATH.md §4); its state is clamped to int_limit.
    kp: tuple[float, float, float] = _tuple3(100.0)
    kv: tuple[float, float, float] = _tuple3(20.0)
    ki: tuple[float, float, float] = _tuple3(200.0)
    int_limit: tuple[float, float, float] = _tuple3(0.01)   # m s, m s, rad s
    # Smooth sign tanh(v / eps) of the resistances in control and planning, rad/s:
    # eps_roll on rho_dot (0.5 rad/s is about 27 mm/s at the contact), eps_twist on sigma_dot
    # (0.01 rad/s: trailing casters creep at |sigma_dot| of a few mrad/s while the turning
    # resistance already holds, and each wheel's M_T reaches the yaw through h/b, about 11x;
    # firmware/core/README.md has the measurement).
    eps_roll: float = 0.5
    eps_twist: float = 0.01
    # Slip detection: per-wheel |e_i| of the slip residual above this, m/s.
    slip_threshold: float = 0.02
    # Planner: fraction of T_lim, of the friction circle and of mu*g a plan may use.
    plan_margin: float = 0.8
    plan_t_max: float = 120.0   # s
    # Eq. 28: J_F M_a J_I singular when |det| <= eq28_tol * product of its row norms.
    eq28_tol: float = 1.0e-4
    # Allocation at the limits: 0 = exact (MATH.md §6a), 1 = the paper's heuristic (no fallback).
    redistribution: float = 0.0
    friction_circle: float = 0.0        # 1: the inscribed 24-gon of mu Q_i joins the limits
    # Load transfer (MATH.md §4a): centre-of-mass heights above the ground (assumptions).
    com_height: float = 0.15            # robot without payload, m
    payload_com_height: float = 0.40    # the payload's own centre of mass, m
    load_transfer: float = 1.0          # 1: wheel loads from the commanded acceleration
    alloc_backoff: float = 0.01         # exact allocation: deliver alpha* / (1 + d) (MATH.md §6a)
    # Planner: 0 = the septic profile stretched, 1 = time-optimal time scaling (pcw_topp.h).
    plan_mode: float = 0.0
    plan_jerk: float = 40.0             # time-optimal plan: jerk limit of the ends, m/s^3

    # ---- derived -------------------------------------------------------------------------
    @property
    def beta_arr(self) -> np.ndarray:
        return np.asarray(self.beta, dtype=float)

    @property
    def module_mass(self) -> float:
        return self.m_wheel + self.m_fork + self.m_base

    @property
    def robot_mass(self) -> float:
        return N_WHEELS * self.module_mass

    @property
    def total_mass(self) -> float:
        return self.robot_mass + self.payload_mass

    @property
    def mass_height(self) -> float:
        """sum m_k z_k of robot and payload, kg m (the tipping moment per m/s^2)."""
        return self.robot_mass * self.com_height + self.payload_mass * self.payload_com_height

    @property
    def Q(self) -> float:
        """Vertical load per wheel: a quarter of robot plus payload weight (MATH.md §4)."""
        return self.total_mass * self.g / N_WHEELS

    @property
    def p_patch(self) -> float:
        return patch_radius(self.patch_a, self.patch_b)

    @property
    def F_R(self) -> float:
        return self.f_o * self.Q

    @property
    def M_R(self) -> float:
        return self.f_o * self.Q * self.r

    @property
    def M_T(self) -> float:
        return self.mu_o * self.Q * self.p_patch

    @property
    def nonslip_roll(self) -> float:
        return self.mu * self.Q * self.r

    @property
    def nonslip_steer(self) -> float:
        return self.mu * self.Q * self.b

    @property
    def actuator_limits(self) -> np.ndarray:
        return np.tile([self.tau_roll_max, self.tau_steer_max], N_WHEELS)

    @property
    def nonslip_limits(self) -> np.ndarray:
        return np.tile([self.nonslip_roll, self.nonslip_steer], N_WHEELS)

    @property
    def T_lim(self) -> np.ndarray:
        """Overall per-joint limit, MATH.md order: min(actuator, Eq. 12)."""
        return np.minimum(self.actuator_limits, self.nonslip_limits)

    def with_(self, **kw) -> "Params":
        return replace(self, **kw)

    def as_float32(self) -> "Params":
        """The same set with every value rounded to float32: exactly what the C core holds,
        so comparisons against it see only the arithmetic's rounding, not the inputs'."""
        def r32(v):
            return tuple(float(np.float32(x)) for x in v) if isinstance(v, tuple) else float(np.float32(v))
        return replace(self, **{f.name: r32(getattr(self, f.name)) for f in fields(self)})

    def validate(self) -> None:
        """Raise ValueError naming the first offending field; the set is never half-applied."""
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            for x in vals:
                if not math.isfinite(x):
                    raise ValueError(f"{f.name}: not finite")
        pos = ("r", "b", "h", "m_wheel", "m_fork", "m_base", "g", "patch_a", "patch_b",
               "tau_roll_max", "tau_steer_max", "eps_roll", "eps_twist", "slip_threshold",
               "plan_t_max", "eq28_tol")
        for name in pos:
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name}: must be > 0")
        for name in ("payload_mass", "payload_izz", "f_o", "mu_o", "mu"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name}: must be >= 0")
        if not 0.0 < self.reg_fraction < 1.0:
            raise ValueError("reg_fraction: must be in (0, 1)")
        if not 0.0 < self.plan_margin <= 1.0:
            raise ValueError("plan_margin: must be in (0, 1]")
        if self.b >= self.h:
            raise ValueError("b: caster offset must be smaller than h")
        for name in ("kp", "kv", "ki", "int_limit"):
            if any(x < 0.0 for x in getattr(self, name)):
                raise ValueError(f"{name}: gains must be >= 0")


DEFAULT = Params()
