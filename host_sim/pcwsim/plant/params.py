"""Physical parameters of the plant: bodies, layout, ground, regularisation.

The plant is meant to check the firmware's model, so it takes its numbers from the bodies
(MATH.md §3 and Table I) and derives everything else itself: the robot's mass, the default
vertical load per wheel, the contact-patch radius of the turning resistance. Nothing here is
imported from ``pcwsim.reference`` or the C core on purpose.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

G_ACC = 9.81
"""Gravity [m/s^2]; the value that reproduces Table I's Q = 310.49 N."""


def patch_radius(a: float, b: float) -> float:
    """Mean distance of the points of an ``a x b`` rectangle from its centre [m].

    MATH.md §4 reads the paper's "geometrical averaging radius" this way: with a uniform
    pressure the Coulomb moment of the patch about its centre is exactly ``mu_o Q p``.
    """
    d = math.hypot(a, b)
    return (2.0 * d + (a * a / b) * math.log((b + d) / a) + (b * b / a) * math.log((a + d) / b)) / 12.0


@dataclasses.dataclass
class PlantParams:
    """Everything the plant's physics needs. Units SI; angles in radians.

    Geometry and masses default to MATH.md §3 / Table I. ``q_load`` (vertical load per wheel,
    4 values) defaults to the static distribution (``static_loads``): ``m_total g / 4`` for the
    symmetric layout with a centred payload. Loads stay constant during a run (no load transfer).
    """

    r: float = 0.055                 # wheel radius
    b: float = 0.020                 # caster offset (steer axis to contact point)
    h: float = 0.219                 # robot centre to steer axis
    beta_deg: tuple = (45.0, 135.0, 225.0, 315.0)
    m_wheel: float = 0.65            # thin disc
    m_fork: float = 2.0              # slender rod of length b
    m_base: float = 29.0             # per base link: slender rod of length h
    # Payload: a rigid body fixed to the chassis.
    m_payload: float = 0.0
    i_payload: float = 0.0           # yaw inertia about its own centre of mass [kg m^2]
    p_payload: tuple = (0.0, 0.0)    # its centre of mass in B [m]
    # Ground (Table I).
    mu: float = 0.6                  # static friction coefficient (friction circle mu Q)
    f_o: float = 0.06                # rolling friction coefficient
    mu_o: float = 0.4                # cohesion coefficient of the turning resistance
    patch_a: float = 0.027
    patch_b: float = 0.021
    q_load: tuple | None = None      # vertical load per wheel [N]; None: static distribution
    # Load transfer (docs/MATH.md §4a): the loads follow the bodies' accelerations every step.
    load_transfer: bool = True
    # Heights of the centres of mass above the ground [m] (assumptions, as the firmware's
    # com_height 0.15 m for the robot and payload_com_height 0.40 m: wheel centre at r, fork
    # at 0.08, base links at 0.157 give the robot's 0.15 m)
    z_base: float = 0.157
    z_fork: float = 0.08
    z_payload: float = 0.40
    # The loads follow their quasi-static value through a first-order lag of this time constant
    # [s]: the chassis's pitch and roll on its tyres (a mode of some 15 Hz) rather than an
    # instantaneous reaction to every contact transient of the 5 kHz step.
    load_tau: float = 0.01
    # Regularisation speeds of the three Coulomb laws (see README.md, "Friction law").
    eps_slip: float = 1e-3           # contact slip speed [m/s] at which |F| = mu Q / sqrt(2)
    eps_roll: float = 1e-2           # wheel spin rate [rad/s] for the rolling resistance
    eps_turn: float = 1e-2           # wheel yaw rate [rad/s] for the turning resistance
    slip_threshold: float = 1e-2     # |slip velocity| [m/s] above which truth flags "slipping"

    # ----- derived quantities -------------------------------------------------------------
    @property
    def beta(self) -> np.ndarray:
        return np.radians(np.asarray(self.beta_deg, dtype=float))

    @property
    def m_total(self) -> float:
        return 4.0 * (self.m_wheel + self.m_fork + self.m_base) + self.m_payload

    @property
    def q(self) -> np.ndarray:
        """Vertical load per wheel [N] (4,): ``q_load`` if given, else the static distribution."""
        if self.q_load is None:
            return self.static_loads()
        q = np.asarray(self.q_load, dtype=float).reshape(4)
        return q.copy()

    def static_loads(self) -> np.ndarray:
        """Static vertical loads [N] (4,) of the robot at rest on level ground.

        Four supports make the problem statically indeterminate; with a rigid chassis we take
        the minimum-norm loads that balance the weight and its two moments (for the square
        layout that is the planar, least-squares distribution). The supports are taken at the
        steer axes and the forks' and wheels' masses there too (the 2 cm caster offset moves
        them with phi; ignored). With a centred payload this is exactly ``m_total g / 4``.
        """
        beta = self.beta
        ps = self.h * np.stack([np.cos(beta), np.sin(beta)], axis=1)
        m_mod = self.m_fork + self.m_wheel
        first = (self.m_base * 0.5 * ps + m_mod * ps).sum(axis=0)
        first = first + self.m_payload * np.asarray(self.p_payload, dtype=float)
        com = first / self.m_total
        a = np.vstack([np.ones(4), ps[:, 0], ps[:, 1]])
        rhs = self.m_total * G_ACC * np.array([1.0, com[0], com[1]])
        return a.T @ np.linalg.solve(a @ a.T, rhs)

    @property
    def p_patch(self) -> float:
        return patch_radius(self.patch_a, self.patch_b)

    @property
    def m_roll(self) -> np.ndarray:
        """Rolling resistance moment ``M_R = f_o Q r`` per wheel [N m]."""
        return self.f_o * self.q * self.r

    @property
    def m_turn(self) -> np.ndarray:
        """Turning resistance moment ``M_T = mu_o Q p`` per wheel [N m]."""
        return self.mu_o * self.q * self.p_patch

    def validate(self) -> None:
        """Raise ValueError with a reason if the set cannot describe a robot."""
        for name in ("r", "b", "h", "m_wheel", "m_fork", "m_base", "patch_a", "patch_b",
                     "eps_slip", "eps_roll", "eps_turn", "slip_threshold"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("m_payload", "i_payload", "mu", "f_o", "mu_o"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if len(self.beta_deg) != 4:
            raise ValueError("beta_deg needs 4 angles")
        if np.any(self.q < 0.0):
            raise ValueError("q_load must be >= 0")
