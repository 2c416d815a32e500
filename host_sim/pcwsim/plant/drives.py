"""The four motor drives as the firmware sees them: torque in, encoder states out.

No CAN here (``drives_can.py`` adds the frames). What a drive does to the numbers:
- Command: the torques are saturated at the actuator limits (per joint) and held until the next
  command. When none arrives for ``timeout_s`` the drive disables itself: zero torque and
  ``DriveStatus = DISABLED`` until the next command (a drive-side watchdog, as on real servo
  drives; the firmware has its own drive timeout on top).
- Measurement: steer angle ``phi`` wrapped to (-pi, pi], roll rate ``rho_dot`` and steer rate
  ``phi_dot``, each with an optional constant bias per drive (an encoder offset, a miscalibrated
  velocity scale at constant speed) and optional Gaussian noise (seeded, reproducible), then quantised to the
  resolution of its CAN signal (round to nearest; the defaults are protocol/pcw.dbc's scales:
  1e-4 rad, 2e-3 rad/s, 2e-3 rad/s) and clipped to the signal's range.
Defaults of the actuator limits (20 N m roll, 10 N m steer) follow the reference parameters; the
paper gives none. All of these are per-instance options.
"""

from __future__ import annotations

import math

import numpy as np

STATUS_OK = 0
STATUS_DISABLED = 1
STATUS_FAULT = 2


def wrap_angle(a):
    """Wrap to (-pi, pi] (the convention of the SteerAngle signal)."""
    w = np.mod(np.asarray(a, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
    return np.where(w <= -math.pi, w + 2.0 * math.pi, w)


def bias_per_drive(b) -> np.ndarray:
    """An encoder bias, scalar or one per drive, as (4,) finite floats."""
    v = np.broadcast_to(np.asarray(b, dtype=float), 4).copy()
    if not np.all(np.isfinite(v)):
        raise ValueError("encoder bias must be finite")
    return v


def quantise(x, step: float, lo: float, hi: float):
    """Round to the nearest multiple of ``step`` and clip to ``[lo, hi]``."""
    q = np.round(np.asarray(x, dtype=float) / step) * step
    return np.clip(q, lo, hi)


def check_drive_args(roll_limit, steer_limit, timeout_s, angle_res, vel_res) -> None:
    """The drives' arguments both backends (Drives, CDrives) refuse alike."""
    if not (roll_limit > 0.0 and steer_limit > 0.0):
        raise ValueError("actuator limits must be > 0")
    if not timeout_s > 0.0:
        raise ValueError("timeout_s must be > 0")
    if not (angle_res > 0.0 and vel_res > 0.0):
        raise ValueError("resolutions must be > 0")


class Drives:
    """Saturation, watchdog and encoders of the four drives around one ``Plant``.

    Joint order of every 8-vector: ``[rho_1, phi_1, ..., rho_4, phi_4]``. Per-wheel outputs
    (4-vectors) are indexed by wheel. Time is the plant's time ``plant.t``.
    """

    def __new__(cls, plant, **options):
        """Drives follow their plant: on a C plant (``Plant(..., backend="c")``) a
        ``cplant.CDrives``, the same API in C."""
        if cls is Drives and getattr(plant, "backend", "python") == "c":
            from .cplant import CDrives
            return CDrives(plant, **options)
        return super().__new__(cls)

    def __init__(self, plant, *, roll_limit: float = 20.0, steer_limit: float = 10.0,
                 timeout_s: float = 0.010, angle_res: float = 1e-4, vel_res: float = 2e-3,
                 angle_range: float = 3.2767, vel_range: float = 65.534,
                 noise_angle: float = 0.0, noise_roll_vel: float = 0.0,
                 noise_steer_vel: float = 0.0, bias_angle=0.0, bias_roll_vel=0.0,
                 bias_steer_vel=0.0, seed: int | None = None):
        check_drive_args(roll_limit, steer_limit, timeout_s, angle_res, vel_res)
        self.plant = plant
        self.limit = np.tile([float(roll_limit), float(steer_limit)], 4)
        self.timeout_s = float(timeout_s)
        self.angle_res, self.vel_res = float(angle_res), float(vel_res)
        self.angle_range, self.vel_range = float(angle_range), float(vel_range)
        self.noise = (float(noise_angle), float(noise_roll_vel), float(noise_steer_vel))
        self.bias = tuple(bias_per_drive(b) for b in (bias_angle, bias_roll_vel, bias_steer_vel))
        self.rng = np.random.default_rng(seed)
        self.fault = np.zeros(4, dtype=bool)        # injected faults (tests, scenarios)
        self.reset()

    def reset(self) -> None:
        """Forget every command: the drives start disabled (zero torque)."""
        self.cmd = np.zeros(8)
        self.t_cmd = np.full(4, -math.inf)          # time of the last command per drive
        self.n_saturated = 0

    # ----- commands ---------------------------------------------------------------------
    def command(self, gamma, wheels=(0, 1, 2, 3)) -> np.ndarray:
        """A torque command (8, joint order) for the drives of ``wheels``, at ``plant.t``.

        Only the two joints of each listed wheel are taken from ``gamma`` (a DriveCmd12 frame
        commands wheels 0 and 1). Returns the saturated command as stored.
        """
        g = np.asarray(gamma, dtype=float).reshape(8)
        if not np.all(np.isfinite(g)):
            raise ValueError("torque command is not finite")
        for i in wheels:
            j = slice(2 * i, 2 * i + 2)
            sat = np.clip(g[j], -self.limit[j], self.limit[j])
            self.n_saturated += int(np.count_nonzero(sat != g[j]))
            self.cmd[j] = sat
            self.t_cmd[i] = self.plant.t
        return self.cmd.copy()

    def active(self, t: float | None = None) -> np.ndarray:
        """Which drives (4) apply torque at time ``t`` (default now): commanded recently, no fault."""
        t = self.plant.t if t is None else t
        # A small slack so that a command exactly timeout_s old still counts (float time).
        return ((t - self.t_cmd) <= self.timeout_s + 1e-9) & ~self.fault

    def torque(self, t: float | None = None) -> np.ndarray:
        """The torques (8) the motors produce at time ``t``."""
        return self.cmd * np.repeat(self.active(t), 2)

    def advance(self, duration: float, record=None) -> int:
        """Integrate the plant for ``duration`` under the drives' torques; returns the steps.

        The watchdog is checked at every plant step, so a timeout inside the interval cuts
        the torque at the right step.
        """
        p = self.plant
        n = int(round(duration / p.dt))
        # The torques only change when a drive's watchdog expires inside the interval.
        expiry = self.t_cmd + self.timeout_s + 1e-9
        gamma = self.torque(p.t).tolist()
        next_expiry = min((e for e in expiry if e >= p.t), default=np.inf)
        for _ in range(n):
            if p.t > next_expiry:
                gamma = self.torque(p.t).tolist()
                next_expiry = min((e for e in expiry if e >= p.t), default=np.inf)
            p.step(gamma)
            if record is not None:
                record(p)
        return n

    # ----- measurements -------------------------------------------------------------------
    def status(self) -> np.ndarray:
        """DriveStatus per drive: FAULT if injected, DISABLED if timed out, else OK."""
        act = self.active()
        return np.where(self.fault, STATUS_FAULT, np.where(act, STATUS_OK, STATUS_DISABLED))

    def measure(self) -> dict:
        """Encoder readings now, as the CAN signals carry them (quantised, noisy if set)."""
        q, qd = self.plant.joint_state()
        phi, rho_d, phi_d = q[1::2], qd[0::2], qd[1::2]
        ba, br, bs = self.bias
        if np.any(ba):
            phi = phi + ba
        if np.any(br):
            rho_d = rho_d + br
        if np.any(bs):
            phi_d = phi_d + bs
        na, nr, ns = self.noise
        if na > 0.0:
            phi = phi + self.rng.normal(0.0, na, 4)
        if nr > 0.0:
            rho_d = rho_d + self.rng.normal(0.0, nr, 4)
        if ns > 0.0:
            phi_d = phi_d + self.rng.normal(0.0, ns, 4)
        return {
            "steer_angle": quantise(wrap_angle(phi), self.angle_res, -self.angle_range, self.angle_range),
            "roll_vel": quantise(rho_d, self.vel_res, -self.vel_range, self.vel_range),
            "steer_vel": quantise(phi_d, self.vel_res, -self.vel_range, self.vel_range),
            "status": self.status(),
        }
