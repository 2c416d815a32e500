"""The plant: the robot's bodies on slipping wheel-ground contacts, integrated at 5 kHz.

Physics (README.md has the derivation):
- ``Bodies`` gives ``M(phi) nu_dot + c(phi, nu) = Q_gen`` in the generalised speeds
  ``nu = [vx, vy, w, phid_1..4, rhod_1..4]``.
- Motor torques enter as generalised forces on their own joints: the steer motor acts between
  chassis and fork (power ``Gamma_phi phid``), the roll motor between fork and wheel (power
  ``Gamma_rho rhod``).
- Every dissipative effect is a regularised Coulomb law with a convex potential
  ``R = sum_j K_j sqrt(z_j^2 + eps_j^2)`` of a dissipative velocity ``z = Jd nu``:
  the 4 contact-point slip velocities (2 each, ``K = mu Q``), the 4 wheel spins (``K = M_R``,
  rolling resistance) and the 4 wheel yaw rates relative to the ground ``sigma_dot = w - phid``
  (``K = M_T``, turning resistance). Its force is ``-Jd^T k(z) z``, ``k_j = K_j / sqrt(z_j^2+eps_j^2)``.
- Integrator: the dissipative force is implicit, the rest explicit (symplectic Euler on the
  configuration). The implicit step ``argmin (nu - nu*)^T M (nu - nu*) / (2 dt) + R(nu)`` is
  solved by iteratively reweighted least squares: each iterate is one SPD solve
  ``(M + dt Jd^T diag(k) Jd) nu = M nu_n + dt (Q_motor - c)``, with ``k`` taken from the previous
  iterate (the first from the last step). Each iterate is a majorise-minimise step (monotone in
  the objective) and applies a force ``-Jd^T diag(k) Jd nu`` whose power is never positive, so the
  step is stable for any contact stiffness and never creates energy through friction.
- ``Kernel`` (kernel.py) is this step in closed form on floats, the default; ``dense=True`` runs
  the same step with the matrices of ``Bodies`` (slow, the definition the kernel is tested against).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .bodies import N_NU, Bodies
from .kernel import Kernel
from .params import PlantParams

PAIRS = [(i, j) for i in range(4) for j in range(i + 1, 4)]


class Plant:
    """Simulated robot. ``step(gamma)`` advances one ``dt`` under joint torques ``gamma``.

    ``gamma`` and every joint vector use the project's order
    ``[rho_1, phi_1, rho_2, phi_2, rho_3, phi_3, rho_4, phi_4]``. The motor torques are applied
    as given: saturation, timeouts and encoders are the business of ``Drives``.
    """

    backend = "python"

    def __new__(cls, *args, backend: str = "python", **kwargs):
        """``backend="c"`` gives a ``cplant.CPlant``: the same API, the time step in C."""
        if backend == "c":
            from .cplant import CPlant
            return CPlant(*args, **kwargs)
        if backend != "python":
            raise ValueError(f"unknown plant backend {backend!r} (python, c)")
        return super().__new__(cls)

    def __init__(self, params: PlantParams | None = None, dt: float = 2e-4,
                 max_iter: int = 16, tol: float = 1e-2, dense: bool = False,
                 backend: str = "python"):
        if not dt > 0.0:
            raise ValueError("dt must be > 0")
        if max_iter < 1:
            raise ValueError("max_iter must be >= 1")
        # A private copy: the bodies are built from it once, and set_ground changes it.
        self.params = dataclasses.replace(params) if params is not None else PlantParams()
        self.bodies = Bodies(self.params)
        self.dt = float(dt)
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.dense = bool(dense)
        self.kernel = Kernel(self.bodies, self.dt, self.max_iter, self.tol)
        # Dissipation Jacobian: 8 contact rows (updated with phi), 4 spin rows, 4 turn rows.
        self.jd = np.zeros((16, N_NU))
        for i in range(4):
            self.jd[8 + i, 7 + i] = 1.0
            self.jd[12 + i, 2] = 1.0
            self.jd[12 + i, 3 + i] = -1.0
        self.floor = None
        self.set_ground()
        self.reset()

    # ----- set-up ---------------------------------------------------------------------------
    def set_ground(self, mu=None, q_load=None) -> None:
        """Change the friction coefficient (scalar or per wheel) or the vertical loads.

        Recomputes the Coulomb magnitudes ``K`` of the contact, rolling and turning laws; the
        motion state is kept, so this can be called mid-run (a patch of ice).
        """
        p = self.params
        if mu is not None:
            p.mu = mu if np.isscalar(mu) else tuple(np.asarray(mu, dtype=float).reshape(4))
        if q_load is not None:
            p.q_load = tuple(np.broadcast_to(np.asarray(q_load, dtype=float), 4))
        mu_v = np.broadcast_to(np.asarray(p.mu, dtype=float), 4).copy()
        if np.any(mu_v < 0.0):
            raise ValueError("mu must be >= 0")
        self.mu_base = mu_v
        self.mu = mu_v if self.floor is None else self._floor_mu()
        self.q = p.q
        # explicit loads replace the current ones (and stop the load transfer); a change of mu
        # alone keeps the loads the robot has now
        self._ground_changed(reset_loads=q_load is not None)

    def set_floor(self, floor) -> None:
        """Floor patches (``floor.Floor``, or None to remove): world rectangles with their own
        mu, looked up for each wheel's contact point at the start of every step."""
        self.floor = floor
        self.mu = self.mu_base.copy() if floor is None else self._floor_mu()
        self._ground_changed()

    def _floor_mu(self) -> np.ndarray:
        kn = self.kernel
        return self.floor.wheel_mu((kn.x, kn.y, kn.th), kn.pwx, kn.pwy, self.mu_base)

    def _ground_changed(self, reset_loads: bool = False) -> None:
        """The Coulomb magnitudes and the IRLS warm start after ``mu`` or ``q`` changed.

        ``reset_loads``: the wheel loads become ``self.q`` (the static or explicit loads); else
        they stay what the load transfer made them (without load transfer they are ``self.q``).
        """
        p = self.params
        kn = self.kernel
        kn.transfer = bool(p.load_transfer) and p.q_load is None
        if reset_loads or not kn.transfer:
            kn.q = [float(v) for v in self.q]
            kn.q_step = kn.q
        kn.set_eps(p.eps_slip, p.eps_roll, p.eps_turn)
        kn.set_loads(kn.q, self.mu)
        self.k_max = np.concatenate([np.repeat(kn.kmax_c, 2), kn.kmax_r, kn.kmax_t])
        self.eps2 = np.concatenate([np.full(8, p.eps_slip ** 2), np.full(4, p.eps_roll ** 2),
                                    np.full(4, p.eps_turn ** 2)])
        kn.kc, kn.kr, kn.kt = kn._weights(kn.nu)      # the IRLS warm start under the new law

    def reset(self, pose=(0.0, 0.0, 0.0), phi=(0.0, 0.0, 0.0, 0.0), twist=(0.0, 0.0, 0.0),
              nu=None, t: float = 0.0) -> None:
        """Place the robot at ``pose`` with steer angles ``phi``.

        ``twist = [vx, vy, w]`` (B frame) starts it moving with every wheel rolling (joint
        rates from the rolling kinematics); ``nu`` (11) sets all generalised speeds instead.
        """
        pose = np.array(pose, dtype=float).reshape(3)
        phi = np.array(phi, dtype=float).reshape(4)
        self.bodies.update(phi)
        if nu is not None:
            nu = np.array(nu, dtype=float).reshape(N_NU)
        else:
            nu = self.bodies.rolling_map() @ np.asarray(twist, dtype=float).reshape(3)
        self.kernel.set_state(pose, phi, np.zeros(4), nu)
        if self.floor is not None:
            self.mu = self._floor_mu()
        self._ground_changed(reset_loads=True)      # a placed robot starts from its static loads
        self.t = float(t)
        self._gamma = [0.0] * 8
        self.n_iter = 0
        self.n_steps = 0

    # ----- state ----------------------------------------------------------------------------
    @property
    def gamma(self) -> np.ndarray:
        """The joint torques of the last step."""
        return np.array(self._gamma)

    @property
    def work_motor(self) -> float:
        """Work done by the motors since ``reset`` [J]."""
        return self.kernel.work_motor

    @property
    def work_diss(self) -> float:
        """Energy dissipated by friction and the resistances since ``reset`` [J] (>= 0)."""
        return self.kernel.work_diss

    @property
    def pose(self) -> np.ndarray:
        """``[X, Y, theta]`` in the world frame."""
        k = self.kernel
        return np.array([k.x, k.y, k.th])

    @property
    def phi(self) -> np.ndarray:
        return np.array(self.kernel.phi)

    @property
    def rho(self) -> np.ndarray:
        return np.array(self.kernel.rho)

    @property
    def nu(self) -> np.ndarray:
        """Generalised speeds ``[vx, vy, w, phid_1..4, rhod_1..4]``."""
        return np.array(self.kernel.nu)

    # ----- integration ----------------------------------------------------------------------
    def step(self, gamma) -> None:
        """Advance one time step ``dt`` with joint torques ``gamma`` (8, joint order)."""
        g = gamma.tolist() if isinstance(gamma, np.ndarray) else [float(v) for v in gamma]
        if len(g) != 8:
            raise ValueError("gamma needs 8 torques")
        g_rho, g_phi = g[0::2], g[1::2]
        if self.floor is not None:
            mu = self._floor_mu()
            if np.any(mu != self.mu):
                self.mu = mu
                self._ground_changed()
        if self.dense:
            self._step_dense(g_rho, g_phi)
        else:
            self.n_iter = self.kernel.step(g_rho, g_phi)
        self._gamma = g
        self.t += self.dt
        self.n_steps += 1

    def _step_dense(self, g_rho, g_phi) -> None:
        """The step with the dense matrices of ``Bodies`` (the definition; slow)."""
        kn = self.kernel
        dt = self.dt
        b = self.bodies
        phi0 = np.array(kn.phi)
        nu0 = np.array(kn.nu)
        b.update(phi0)
        self.jd[:8] = b.jc
        jd = self.jd
        m = b.mass
        gen = np.zeros(N_NU)
        gen[3:7] = g_phi
        gen[7:11] = g_rho
        rhs = m @ nu0 + dt * (gen - b.velocity_product(nu0))
        # the Coulomb magnitudes of the current loads (they follow the load transfer)
        self.k_max = np.concatenate([np.repeat(kn.kmax_c, 2), kn.kmax_r, kn.kmax_t])
        q_step = kn.q
        # Start from the kernel's lagged weights so that both paths take the same iterates.
        k = np.concatenate([np.repeat(kn.kc, 2), kn.kr, kn.kt])
        for it in range(self.max_iter):
            nu = np.linalg.solve(m + dt * (jd.T @ (k[:, None] * jd)), rhs)
            z = jd @ nu
            k_new = self._weights_z(z)
            if not np.any(np.abs(k_new - k) > self.tol * k) or it + 1 >= self.max_iter:
                break
            k = k_new
        self.n_iter = it + 1
        th0 = kn.th
        thm = th0 + 0.5 * dt * nu[2]
        c, s = math.cos(thm), math.sin(thm)
        pose = [kn.x + dt * (c * nu[0] - s * nu[1]), kn.y + dt * (s * nu[0] + c * nu[1]),
                th0 + dt * nu[2]]
        wd, wm = kn.work_diss, kn.work_motor
        kn.set_state(pose, phi0 + dt * nu[3:7], np.array(kn.rho) + dt * nu[7:11], nu)
        kn.q_step = q_step
        if kn.transfer:
            qs = kn.transfer_loads([float(v) for v in nu0], [float(v) for v in nu])
            kn.set_loads([q + kn.load_lag * (qn - q) for q, qn in zip(q_step, qs)], kn.mu_w)
        z0 = jd @ nu0
        kn.work_diss = wd + dt * float(k @ (z * (0.5 * (z + z0))))
        kn.work_motor = wm + dt * float(gen @ (0.5 * (nu + nu0)))
        kn.kc = [float(v) for v in k_new[0:8:2]]
        kn.kr = [float(v) for v in k_new[8:12]]
        kn.kt = [float(v) for v in k_new[12:16]]
        kc = [float(k[2 * i]) for i in range(4)]
        kn.last = (kc, [float(v) for v in k[8:12]], [float(v) for v in k[12:16]],
                   [(float(z[2 * i]), float(z[2 * i + 1]), float(z[8 + i]), float(z[12 + i]))
                    for i in range(4)])

    def _weights_z(self, z: np.ndarray) -> np.ndarray:
        zz = z * z
        # A contact's two rows share one slip speed (isotropic friction circle).
        zz[0:8:2] += zz[1:8:2]
        zz[1:8:2] = zz[0:8:2]
        return self.k_max / np.sqrt(zz + self.eps2)

    def advance(self, gamma, duration: float, record=None) -> int:
        """Hold ``gamma`` for ``duration`` seconds (rounded to whole steps); returns the steps.

        ``record``, if given, is called as ``record(plant)`` after every step.
        """
        n = int(round(duration / self.dt))
        for _ in range(n):
            self.step(gamma)
            if record is not None:
                record(self)
        return n

    # ----- outputs --------------------------------------------------------------------------
    def joint_state(self):
        """``(q, qd)``, each (8,) in joint order ``[rho_1, phi_1, ..., rho_4, phi_4]``."""
        kn = self.kernel
        q = np.empty(8)
        qd = np.empty(8)
        q[0::2], q[1::2] = kn.rho, kn.phi
        qd[0::2], qd[1::2] = kn.nu[7:11], kn.nu[3:7]
        return q, qd

    @property
    def twist(self) -> np.ndarray:
        """``[vx, vy, w]`` in B."""
        return np.array(self.kernel.nu[0:3])

    def twist_world(self) -> np.ndarray:
        kn = self.kernel
        c, s = math.cos(kn.th), math.sin(kn.th)
        vx, vy, w = kn.nu[0:3]
        return np.array([c * vx - s * vy, s * vx + c * vy, w])

    def energy(self) -> float:
        """Kinetic energy [J] (the plant is planar: no potential energy changes)."""
        return self.kernel.energy()

    def contact_forces(self) -> np.ndarray:
        """Horizontal force of the ground on each wheel (4, 2), B components, last step."""
        if self.kernel.last is None:
            return np.zeros((4, 2))
        f, _ = self.kernel.dissipative()
        return np.array(f[:8]).reshape(4, 2)

    def truth(self) -> dict:
        """Ground truth after the last step; see README.md, "Ground truth".

        Computed on the kernel's floats (it is called once per control cycle by the SIL);
        ``test_truth_matches_the_body_model`` checks it against ``Bodies`` and a least-squares
        projection.
        """
        kn = self.kernel
        nu = kn.nu
        vx, vy, w = nu[0], nu[1], nu[2]
        b, r = self.params.b, self.params.r
        cs, sn, pwx, pwy = kn.cs, kn.sn, kn.pwx, kn.pwy
        if kn.last is None:
            f = [0.0] * 16
        else:
            f = kn.dissipative()[0]
        s_long, s_lat, speed, f_u, f_n, ratio = [], [], [], [], [], []
        for i in range(4):
            fd, rd = nu[3 + i], nu[7 + i]
            c, s = cs[i], sn[i]
            zx = vx - w * pwy[i] + b * s * fd - r * c * rd
            zy = vy + w * pwx[i] - b * c * fd - r * s * rd
            s_long.append(c * zx + s * zy)
            s_lat.append(-s * zx + c * zy)
            speed.append(math.hypot(zx, zy))
            fx, fy = f[2 * i], f[2 * i + 1]
            f_u.append(c * fx + s * fy)
            f_n.append(-s * fx + c * fy)
            cap = self.mu[i] * self.kernel.q_step[i]
            ratio.append(math.hypot(fx, fy) / cap if cap > 0.0 else 0.0)
        # Internal forces (MATH.md §6): pairwise along the lines between contact points, and
        # the part of the 8 contact forces outside range(A), |F|^2 - (A^T F)^T (A^T A)^-1 A^T F.
        pairs = []
        for i, j in PAIRS:
            ex, ey = pwx[j] - pwx[i], pwy[j] - pwy[i]
            d = math.hypot(ex, ey)
            pairs.append(0.5 * ((f[2 * i] - f[2 * j]) * ex + (f[2 * i + 1] - f[2 * j + 1]) * ey) / d)
        fx4, fy4 = f[0:8:2], f[1:8:2]
        atf = np.array([sum(fx4), sum(fy4),
                        sum(pwx[i] * fy4[i] - pwy[i] * fx4[i] for i in range(4))])
        sx, sy = sum(pwx), sum(pwy)
        ata = np.array([[4.0, 0.0, -sy], [0.0, 4.0, sx],
                        [-sy, sx, sum(pwx[i] ** 2 + pwy[i] ** 2 for i in range(4))]])
        f2 = sum(v * v for v in f[:8])
        internal2 = f2 - float(atf @ np.linalg.solve(ata, atf))
        q, qd = self.joint_state()
        speed_a = np.array(speed)
        return {
            "t": self.t,
            "pose": self.pose,
            "twist": self.twist,
            "twist_world": self.twist_world(),
            "q": q,
            "qd": qd,
            "gamma": self.gamma,
            "slip_long": np.array(s_long),
            "slip_lat": np.array(s_lat),
            "slip_speed": speed_a,
            "slipping": speed_a > self.params.slip_threshold,
            "contact_force": np.array(f[:8]).reshape(4, 2),
            "contact_force_wheel": np.array([f_u, f_n]).T,
            "friction_ratio": np.array(ratio),
            "wheel_load": np.array(self.kernel.q_step),
            "internal_pairs": np.array(pairs),
            "internal_norm": math.sqrt(max(internal2, 0.0)),
            "m_roll": np.array(f[8:12]),
            "m_turn": np.array(f[12:16]),
            "energy": self.energy(),
            "work_motor": kn.work_motor,
            "work_diss": kn.work_diss,
            "iterations": self.n_iter,
            "mu": self.mu.copy(),
        }
