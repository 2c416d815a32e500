"""Rigid-body kinematics and dynamics of the robot, written from its 13 bodies.

Generalised speeds (quasi-velocities, Kane's method), index order of every 11-vector here:

    nu = [vx, vy, w, phid_1..phid_4, rhod_1..rhod_4]

``vx, vy`` are the velocity of the robot centre expressed in the base frame B, ``w`` the yaw rate.
The configuration that matters is ``phi`` only (the pose enters nowhere because B-frame
components are used; the wheel spin angles are cyclic). No rolling constraint is imposed:
the wheel-ground contact is a force (``plant.py``).

Bodies (MATH.md §1, §3):
- chassis: the four base links (slender rods ``m_base``, length ``h``, centre at ``h/2`` along
  ``beta_i``) plus an optional payload, welded into one body;
- fork i: slender rod ``m_fork``, length ``b``, centre ``p_S + (b/2) u_i``, yaw rate ``w - phid_i``;
- wheel i: thin disc ``m_wheel``, centre above ``p_C = p_S + b u_i``, yaw rate ``w - phid_i``
  (inertia ``m r^2/4``), spin ``rhod_i`` about its axle (inertia ``m r^2/2``).

Each centre of mass k has a B-frame velocity ``v_k = Jb_k(phi) nu``. Its world acceleration,
expressed in B, is ``Jb_k nu_dot + h_k`` with the velocity-product part (derived in README.md)

    h_k = w perp(V) - w^2 p_k + c_k phid_i (2 w - phid_i) u_i,    perp([x, y]) = [-y, x],

``c_k`` the distance of the centre from the steer axis (0 for the chassis, b/2 fork, b wheel).
The yaw rates are constant combinations of ``nu`` and the gyroscopic moment of the spinning
wheel is horizontal (carried by the normal loads), so Kane's equations read

    M(phi) nu_dot + c(phi, nu) = Q_gen,   M = sum_k m_k Jb_k^T Jb_k + yaw and spin inertias,
                                          c = sum_k m_k Jb_k^T h_k.
"""

from __future__ import annotations

import numpy as np

from .params import PlantParams

N_NU = 11
IDX_W = 2
IDX_PHI = slice(3, 7)
IDX_RHO = slice(7, 11)


class Bodies:
    """Mass matrix, velocity-product terms and contact Jacobians for one parameter set.

    Built for a cheap time step: constants are precomputed and the per-configuration
    matrices are written into arrays owned by this object (``update`` overwrites them).
    """

    def __init__(self, params: PlantParams):
        params.validate()
        self.params = params
        p = params
        beta = p.beta
        self.p_s = p.h * np.stack([np.cos(beta), np.sin(beta)], axis=1)          # (4, 2)

        # Chassis: base links + payload, as one body (mass, centre, inertia about centre).
        m_links = np.full(4, p.m_base)
        c_links = 0.5 * self.p_s
        masses = np.concatenate([m_links, [p.m_payload]])
        centres = np.vstack([c_links, np.asarray(p.p_payload, dtype=float)])
        own = np.concatenate([m_links * p.h ** 2 / 12.0, [p.i_payload]])
        self.m_chassis = float(masses.sum())
        self.p_chassis = (masses[:, None] * centres).sum(axis=0) / self.m_chassis
        d = centres - self.p_chassis
        self.i_chassis = float((own + masses * (d ** 2).sum(axis=1)).sum())

        self.i_fork = p.m_fork * p.b ** 2 / 12.0
        self.i_wheel_yaw = p.m_wheel * p.r ** 2 / 4.0
        self.i_wheel_spin = p.m_wheel * p.r ** 2 / 2.0

        # Point masses: 0 chassis, 1..4 forks, 5..8 wheels. c_k: distance from the steer axis.
        self.n_pts = 9
        self.m_pts = np.concatenate([[self.m_chassis], np.full(4, p.m_fork), np.full(4, p.m_wheel)])
        self.c_pts = np.concatenate([[0.0], np.full(4, 0.5 * p.b), np.full(4, p.b)])
        self.w_rows = np.repeat(self.m_pts, 2)                                   # (18,)
        self.wheel_of_pt = np.array([-1, 0, 1, 2, 3, 0, 1, 2, 3])

        # Constant part of M: chassis rotation about its centre, yaw of forks and wheels, spin.
        m0 = np.zeros((N_NU, N_NU))
        m0[IDX_W, IDX_W] += self.i_chassis
        iy = self.i_fork + self.i_wheel_yaw
        for i in range(4):
            f = 3 + i
            m0[IDX_W, IDX_W] += iy
            m0[IDX_W, f] -= iy
            m0[f, IDX_W] -= iy
            m0[f, f] += iy
            m0[7 + i, 7 + i] = self.i_wheel_spin
        self.m_const = m0

        # Body Jacobian rows: [vx, vy] columns are the identity for every point.
        self.jb = np.zeros((2 * self.n_pts, N_NU))
        self.jb[0::2, 0] = 1.0
        self.jb[1::2, 1] = 1.0
        self.jb[0, IDX_W] = -self.p_chassis[1]
        self.jb[1, IDX_W] = self.p_chassis[0]
        self.jc = np.zeros((8, N_NU))                                            # contact points
        self.jc[0::2, 0] = 1.0
        self.jc[1::2, 1] = 1.0
        self._rows_x = 2 * np.arange(1, 9)       # x rows of forks and wheels in jb
        self._phi_cols = 3 + self.wheel_of_pt[1:]
        self._w4 = np.arange(4)
        self.mass = np.zeros((N_NU, N_NU))
        self.pts = np.zeros((self.n_pts, 2))
        self.pts[0] = self.p_chassis
        self.u = np.zeros((4, 2))
        self.n = np.zeros((4, 2))
        self.update(np.zeros(4))

    # ----- configuration-dependent quantities ---------------------------------------------
    def update(self, phi: np.ndarray) -> None:
        """Recompute headings, body points, ``jb``, ``jc`` and ``mass`` at steer angles ``phi``."""
        p = self.params
        psi = self.params.beta - np.asarray(phi, dtype=float)
        cs, sn = np.cos(psi), np.sin(psi)
        u, n = self.u, self.n
        u[:, 0], u[:, 1] = cs, sn
        n[:, 0], n[:, 1] = -sn, cs
        pts = self.pts
        c = self.c_pts[1:, None]
        uu = np.vstack([u, u])
        nn = np.vstack([n, n])
        pts[1:] = np.vstack([self.p_s, self.p_s]) + c * uu
        jb = self.jb
        rx = self._rows_x
        jb[rx, IDX_W] = -pts[1:, 1]
        jb[rx + 1, IDX_W] = pts[1:, 0]
        jb[rx, self._phi_cols] = -c[:, 0] * nn[:, 0]
        jb[rx + 1, self._phi_cols] = -c[:, 0] * nn[:, 1]
        # Contact point of wheel i (material point of the wheel touching the ground):
        # wheel-centre velocity minus r * rhod_i * u_i.
        jc = self.jc
        jc[:, 2:7] = jb[10:18, 2:7]
        w4 = self._w4
        jc[2 * w4, 7 + w4] = -p.r * u[:, 0]
        jc[2 * w4 + 1, 7 + w4] = -p.r * u[:, 1]
        np.matmul(jb.T, self.w_rows[:, None] * jb, out=self.mass)
        self.mass += self.m_const

    def velocity_product(self, nu: np.ndarray) -> np.ndarray:
        """``c(phi, nu) = sum_k m_k Jb_k^T h_k`` at the configuration of the last ``update``."""
        return self.jb.T @ (self.w_rows * self.accel_vp(nu).ravel())

    def accel_vp(self, nu: np.ndarray) -> np.ndarray:
        """Velocity-product part ``h_k`` of each centre's acceleration (9, 2), B components."""
        vx, vy, w = nu[0], nu[1], nu[2]
        phid = nu[3:7]
        k = np.concatenate([[0.0], np.tile(phid * (2.0 * w - phid), 2)]) * self.c_pts
        uu = np.vstack([[0.0, 0.0], self.u, self.u])
        hk = -w * w * self.pts + k[:, None] * uu
        hk[:, 0] -= w * vy
        hk[:, 1] += w * vx
        return hk

    def point_velocities(self, nu: np.ndarray) -> np.ndarray:
        """B-frame velocities of the 9 centres of mass (9, 2)."""
        return (self.jb @ nu).reshape(self.n_pts, 2)

    def contact_velocities(self, nu: np.ndarray) -> np.ndarray:
        """B-frame slip velocity of each wheel's contact point (4, 2)."""
        return (self.jc @ nu).reshape(4, 2)

    def kinetic_energy(self, nu: np.ndarray) -> float:
        return 0.5 * float(nu @ self.mass @ nu)

    def contact_points(self) -> np.ndarray:
        """``p_C,i`` in B (4, 2): the wheel centres' ground projections."""
        return self.pts[5:9].copy()

    # ----- rolling kinematics (for tests and initial conditions) ---------------------------
    def rolling_map(self) -> np.ndarray:
        """``T`` (11x3) with ``nu = T xdot`` when every wheel rolls without slipping.

        Solves ``jc nu = 0`` for the joint rates: per wheel the contact velocity is
        ``V + w perp(p_C) - b n phid - r u rhod``, a 2x2 system in ``(phid, rhod)``.
        """
        p = self.params
        t = np.zeros((N_NU, 3))
        t[0:3, 0:3] = np.eye(3)
        pc = self.pts[5:9]
        for i in range(4):
            # base part of the contact velocity for xdot = e_j: columns of [I2 | perp(p_C)]
            a = np.array([[1.0, 0.0, -pc[i, 1]], [0.0, 1.0, pc[i, 0]]])
            # jc_i nu = a xdot + (-b n) phid + (-r u) rhod = 0
            bmat = np.column_stack([-p.b * self.n[i], -p.r * self.u[i]])
            sol = np.linalg.solve(bmat, -a)
            t[3 + i] = sol[0]
            t[7 + i] = sol[1]
        return t
