"""The plant in C (host_sim/plant_c, build/host/libpcw_plant.so), with the API of ``Plant``/``Drives``.

    from pcwsim.plant import Plant, Drives
    p = Plant(PlantParams(mu=0.2), dt=2e-4, backend="c")     # a CPlant
    d = Drives(p, timeout_s=0.010)                           # a CDrives (follows the plant)

Same model and the same operations as the Python plant (kernel.py, drives.py: the readable
oracle; README.md documents the physics); tests/python/test_plant_c.py runs both on the same
inputs and bounds their difference. What differs:
- speed: a step costs about 1 us instead of about 80 us, and ``Drives.advance`` runs its whole
  interval (watchdog included) in one call;
- the encoder noise comes from the C drives' own seeded generator (xoshiro256**, Box-Muller):
  reproducible per seed, the same distribution, not numpy's draws;
- non-finite torques are refused (ValueError) instead of propagating NaN into the state;
- no ``dense=True`` path (that is the Python plant's definition check).

The library is looked up at ``$PCW_PLANT_LIB`` if set, else ``build/host/libpcw_plant.so``;
``make build/host/libpcw_plant.so`` (or ``make``) builds it.
"""

from __future__ import annotations

import ctypes as C
import dataclasses
import math
import os
from functools import lru_cache
from pathlib import Path

import numpy as np

from .bodies import N_NU, Bodies
from .drives import Drives, bias_per_drive, check_drive_args
from .params import PlantParams

REPO = Path(__file__).resolve().parents[3]
LIB_ENV = "PCW_PLANT_LIB"
DEFAULT_LIB = REPO / "build" / "host" / "libpcw_plant.so"
API_VERSION = 3
MAX_PATCHES = 32

_D = C.c_double
_STATUS = {0: "OK", 1: "ERR_ARG", 2: "ERR_NONFINITE", 3: "ERR_RANGE"}


class PlantLibraryError(RuntimeError):
    """libpcw_plant.so is missing or does not match this binding."""


class ParamsC(C.Structure):
    """pcw_plant_params_t."""
    _fields_ = [("r", _D), ("b", _D), ("h", _D), ("beta", _D * 4), ("m_wheel", _D),
                ("m_fork", _D), ("m_base", _D), ("m_payload", _D), ("i_payload", _D),
                ("p_payload", _D * 2), ("mu", _D * 4), ("q_load", _D * 4), ("f_o", _D),
                ("mu_o", _D), ("p_patch", _D), ("eps_slip", _D), ("eps_roll", _D),
                ("eps_turn", _D), ("slip_threshold", _D), ("z_base", _D), ("z_fork", _D),
                ("z_payload", _D), ("load_tau", _D), ("dt", _D), ("max_iter", C.c_uint32),
                ("load_transfer", C.c_uint32), ("tol", _D)]


class PatchC(C.Structure):
    """pcw_plant_patch_t."""
    _fields_ = [("x0", _D), ("y0", _D), ("x1", _D), ("y1", _D), ("mu", _D)]


class PlantC(C.Structure):
    """pcw_plant_t (read here; written only by the library)."""
    _fields_ = [("prm", ParamsC), ("cb", _D * 4), ("sb", _D * 4), ("psx", _D * 4),
                ("psy", _D * 4), ("mt", _D), ("s1", _D), ("s2", _D), ("dphi", _D),
                ("ispin", _D), ("pcx", _D), ("pcy", _D), ("iw0", _D), ("mu_base", _D * 4),
                ("mu", _D * 4), ("q", _D * 4), ("q_static", _D * 4), ("q_step", _D * 4),
                ("transfer", C.c_bool), ("load_lag", _D), ("m_links", _D), ("clx", _D),
                ("cly", _D), ("m_all", _D), ("kmax_c", _D * 4), ("kmax_r", _D * 4),
                ("kmax_t", _D * 4), ("e2c", _D), ("e2r", _D), ("e2t", _D),
                ("n_patches", C.c_uint32), ("patch", PatchC * MAX_PATCHES), ("t", _D),
                ("x", _D), ("y", _D), ("th", _D), ("phi", _D * 4), ("rho", _D * 4),
                ("nu", _D * N_NU), ("cs", _D * 4), ("sn", _D * 4), ("cp", _D * 4),
                ("sp", _D * 4), ("pwx", _D * 4), ("pwy", _D * 4), ("kc", _D * 4),
                ("kr", _D * 4), ("kt", _D * 4), ("has_last", C.c_bool), ("lkc", _D * 4),
                ("lkr", _D * 4), ("lkt", _D * 4), ("lz", _D * 16), ("work_diss", _D),
                ("work_motor", _D), ("gamma", _D * 8), ("n_iter", C.c_uint32),
                ("n_steps", C.c_uint64)]


# pcw_plant_truth_t: all doubles; (key, count, shape) in struct order.
_TRUTH = (("t", 1, None), ("pose", 3, (3,)), ("twist", 3, (3,)), ("twist_world", 3, (3,)),
          ("q", 8, (8,)), ("qd", 8, (8,)), ("gamma", 8, (8,)), ("slip_long", 4, (4,)),
          ("slip_lat", 4, (4,)), ("slip_speed", 4, (4,)), ("slipping", 4, (4,)),
          ("contact_force", 8, (4, 2)), ("contact_force_wheel", 8, (4, 2)),
          ("friction_ratio", 4, (4,)), ("wheel_load", 4, (4,)), ("internal_pairs", 6, (6,)), ("internal_norm", 1, None),
          ("m_roll", 4, (4,)), ("m_turn", 4, (4,)), ("energy", 1, None),
          ("work_motor", 1, None), ("work_diss", 1, None), ("iterations", 1, None),
          ("mu", 4, (4,)))
_TRUTH_LEN = sum(n for _, n, _ in _TRUTH)


class DrivesCfgC(C.Structure):
    """pcw_drives_cfg_t."""
    _fields_ = [("roll_limit", _D), ("steer_limit", _D), ("timeout_s", _D), ("angle_res", _D),
                ("vel_res", _D), ("angle_range", _D), ("vel_range", _D), ("noise_angle", _D),
                ("noise_roll_vel", _D), ("noise_steer_vel", _D), ("bias_angle", _D * 4),
                ("bias_roll_vel", _D * 4), ("bias_steer_vel", _D * 4), ("seed", C.c_uint64)]


class DrivesC(C.Structure):
    """pcw_drives_t."""
    _fields_ = [("cfg", DrivesCfgC), ("limit", _D * 8), ("cmd", _D * 8), ("t_cmd", _D * 4),
                ("fault", C.c_uint8 * 4), ("pad_", C.c_uint8 * 4), ("n_saturated", C.c_uint64),
                ("rng", C.c_uint64 * 4), ("has_spare", C.c_bool), ("spare", _D)]


class MeasC(C.Structure):
    """pcw_drives_meas_t."""
    _fields_ = [("steer_angle", _D * 4), ("roll_vel", _D * 4), ("steer_vel", _D * 4),
                ("status", C.c_uint32 * 4)]


def find_library(path: str | os.PathLike | None = None) -> Path:
    cand = Path(path) if path else Path(os.environ.get(LIB_ENV, DEFAULT_LIB))
    if not cand.is_file():
        raise PlantLibraryError(f"C plant library not found at {cand}. Build it with "
                                f"`make build/host/libpcw_plant.so` (or set {LIB_ENV}).")
    return cand


@lru_cache(maxsize=None)
def load(path: str | None = None) -> C.CDLL:
    """The library, bound and checked against this binding's struct layouts."""
    where = find_library(path)
    lib = C.CDLL(str(where))
    vp = C.c_void_p
    dp = C.POINTER(_D)
    protos = {
        "pcw_plant_api_version": (C.c_int, []),
        "pcw_plant_sizeof": (C.c_size_t, []),
        "pcw_plant_truth_sizeof": (C.c_size_t, []),
        "pcw_plant_params_sizeof": (C.c_size_t, []),
        "pcw_plant_init": (C.c_int, [vp, vp]),
        "pcw_plant_reset": (C.c_int, [vp, dp, dp, dp, dp, _D]),
        "pcw_plant_set_ground": (C.c_int, [vp, dp, dp]),
        "pcw_plant_set_floor": (C.c_int, [vp, vp, C.c_uint32]),
        "pcw_plant_step": (C.c_int, [vp, dp]),
        "pcw_plant_advance": (C.c_int, [vp, dp, C.c_uint32]),
        "pcw_plant_energy": (_D, [vp]),
        "pcw_plant_truth": (C.c_int, [vp, vp]),
        "pcw_drives_sizeof": (C.c_size_t, []),
        "pcw_drives_meas_sizeof": (C.c_size_t, []),
        "pcw_drives_init": (C.c_int, [vp, vp]),
        "pcw_drives_reset": (None, [vp]),
        "pcw_drives_command": (C.c_int, [vp, vp, dp, C.c_uint32]),
        "pcw_drives_torque": (None, [vp, _D, dp]),
        "pcw_drives_advance": (C.c_int, [vp, vp, C.c_uint32]),
        "pcw_drives_measure": (C.c_int, [vp, vp, vp]),
        "pcw_drives_normal": (_D, [vp]),
    }
    try:
        for name, (res, args) in protos.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args
    except AttributeError as exc:
        raise PlantLibraryError(f"{where} lacks {exc}; rebuild it with make") from exc
    if lib.pcw_plant_api_version() != API_VERSION:
        raise PlantLibraryError(f"{where}: API version {lib.pcw_plant_api_version()}, this "
                                f"binding speaks {API_VERSION}; rebuild with make")
    sizes = {"pcw_plant_t": (lib.pcw_plant_sizeof(), C.sizeof(PlantC)),
             "pcw_plant_params_t": (lib.pcw_plant_params_sizeof(), C.sizeof(ParamsC)),
             "pcw_plant_truth_t": (lib.pcw_plant_truth_sizeof(), 8 * _TRUTH_LEN),
             "pcw_drives_t": (lib.pcw_drives_sizeof(), C.sizeof(DrivesC)),
             "pcw_drives_meas_t": (lib.pcw_drives_meas_sizeof(), C.sizeof(MeasC))}
    for name, (c_size, py_size) in sizes.items():
        if c_size != py_size:
            raise PlantLibraryError(f"{where}: {name} is {c_size} bytes, the mirror {py_size}")
    return lib


def _check(st: int, what: str) -> None:
    if st != 0:
        raise ValueError(f"{what}: {_STATUS.get(st, st)}")


def _ptr(arr: np.ndarray):
    return arr.ctypes.data_as(C.POINTER(_D))


class CPlant:
    """``Plant`` with the time step in C. Same constructor, methods, properties and ``truth()``."""

    backend = "c"

    def __init__(self, params: PlantParams | None = None, dt: float = 2e-4,
                 max_iter: int = 16, tol: float = 1e-2, dense: bool = False,
                 lib_path: str | None = None):
        if dense:
            raise ValueError("the C plant has no dense path (use the Python plant)")
        if not dt > 0.0:
            raise ValueError("dt must be > 0")
        if max_iter < 1:
            raise ValueError("max_iter must be >= 1")
        self.params = dataclasses.replace(params) if params is not None else PlantParams()
        self.bodies = Bodies(self.params)          # validates; rolling starts use its map
        self.dt = float(dt)
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.lib = load(lib_path)
        self._c = PlantC()
        self._addr = C.addressof(self._c)
        self._gamma_in = np.zeros(8)
        self._truth = np.zeros(_TRUTH_LEN)
        p = self.params
        mu, self.q = self._mu_q()
        prm = ParamsC(r=p.r, b=p.b, h=p.h, beta=(_D * 4)(*p.beta), m_wheel=p.m_wheel,
                      m_fork=p.m_fork, m_base=p.m_base, m_payload=p.m_payload,
                      i_payload=p.i_payload, p_payload=(_D * 2)(*p.p_payload),
                      mu=(_D * 4)(*mu), q_load=(_D * 4)(*self.q), f_o=p.f_o, mu_o=p.mu_o,
                      p_patch=p.p_patch, eps_slip=p.eps_slip, eps_roll=p.eps_roll,
                      eps_turn=p.eps_turn, slip_threshold=p.slip_threshold, z_base=p.z_base,
                      z_fork=p.z_fork, z_payload=p.z_payload, load_tau=p.load_tau, dt=self.dt,
                      max_iter=self.max_iter,
                      load_transfer=int(bool(p.load_transfer) and p.q_load is None),
                      tol=self.tol)
        _check(self.lib.pcw_plant_init(self._addr, C.addressof(prm)), "pcw_plant_init")
        # views on the C state (read-only use)
        self._nu = np.ctypeslib.as_array(self._c.nu)
        self._phi = np.ctypeslib.as_array(self._c.phi)
        self._rho = np.ctypeslib.as_array(self._c.rho)
        self.floor = None
        self.reset()

    def _mu_q(self):
        p = self.params
        mu_v = np.broadcast_to(np.asarray(p.mu, dtype=float), 4).copy()
        if np.any(mu_v < 0.0):
            raise ValueError("mu must be >= 0")
        return mu_v, p.q

    @property
    def mu(self) -> np.ndarray:
        """Friction coefficient in force per wheel (the base mu, or a floor patch's)."""
        return np.array(self._c.mu)

    @property
    def mu_base(self) -> np.ndarray:
        return np.array(self._c.mu_base)

    # ----- set-up ---------------------------------------------------------------------------
    def set_ground(self, mu=None, q_load=None) -> None:
        """As ``Plant.set_ground``: friction coefficient (scalar or per wheel), vertical loads."""
        p = self.params
        old = (p.mu, p.q_load)
        if mu is not None:
            p.mu = mu if np.isscalar(mu) else tuple(np.asarray(mu, dtype=float).reshape(4))
        if q_load is not None:
            p.q_load = tuple(np.broadcast_to(np.asarray(q_load, dtype=float), 4))
        try:
            mu_c, q_c = self._mu_q()
            # explicit loads replace the current ones (and stop the load transfer); without
            # them the plant keeps its loads (NULL), as Plant.set_ground
            q_arg = _ptr(q_c) if q_load is not None else None
            _check(self.lib.pcw_plant_set_ground(self._addr, _ptr(mu_c), q_arg), "set_ground")
        except ValueError:
            p.mu, p.q_load = old
            raise
        self.q = q_c

    def set_floor(self, floor) -> None:
        """Floor patches (``pcwsim.plant.floor.Floor`` or None): world rectangles with their own
        mu, looked up at every step for each wheel's contact point."""
        patches = [] if floor is None else list(floor.patches)
        if len(patches) > MAX_PATCHES:
            raise ValueError(f"at most {MAX_PATCHES} floor patches")
        arr = (PatchC * max(1, len(patches)))(*[PatchC(*pt) for pt in patches])
        _check(self.lib.pcw_plant_set_floor(self._addr, C.addressof(arr), len(patches)),
               "set_floor")
        self.floor = floor

    def reset(self, pose=(0.0, 0.0, 0.0), phi=(0.0, 0.0, 0.0, 0.0), twist=(0.0, 0.0, 0.0),
              nu=None, t: float = 0.0) -> None:
        """As ``Plant.reset``: pose, steer angles, and a rolling ``twist`` or all of ``nu``."""
        pose = np.array(pose, dtype=float).reshape(3)
        phi = np.array(phi, dtype=float).reshape(4)
        self.bodies.update(phi)
        if nu is not None:
            nu = np.array(nu, dtype=float).reshape(N_NU)
        else:
            nu = self.bodies.rolling_map() @ np.asarray(twist, dtype=float).reshape(3)
        nu = np.ascontiguousarray(nu, dtype=float)
        rho = np.zeros(4)
        _check(self.lib.pcw_plant_reset(self._addr, _ptr(pose), _ptr(phi), _ptr(rho), _ptr(nu),
                                        float(t)), "reset")

    # ----- state ----------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._c.t

    @property
    def n_iter(self) -> int:
        return self._c.n_iter

    @property
    def n_steps(self) -> int:
        return self._c.n_steps

    @property
    def gamma(self) -> np.ndarray:
        return np.ctypeslib.as_array(self._c.gamma).copy()

    @property
    def work_motor(self) -> float:
        return self._c.work_motor

    @property
    def work_diss(self) -> float:
        return self._c.work_diss

    @property
    def pose(self) -> np.ndarray:
        c = self._c
        return np.array([c.x, c.y, c.th])

    @property
    def phi(self) -> np.ndarray:
        return self._phi.copy()

    @property
    def rho(self) -> np.ndarray:
        return self._rho.copy()

    @property
    def nu(self) -> np.ndarray:
        return self._nu.copy()

    @property
    def twist(self) -> np.ndarray:
        return self._nu[0:3].copy()

    def twist_world(self) -> np.ndarray:
        c, s = math.cos(self._c.th), math.sin(self._c.th)
        vx, vy, w = self._nu[0:3]
        return np.array([c * vx - s * vy, s * vx + c * vy, w])

    def joint_state(self):
        q = np.empty(8)
        qd = np.empty(8)
        q[0::2], q[1::2] = self._rho, self._phi
        qd[0::2], qd[1::2] = self._nu[7:11], self._nu[3:7]
        return q, qd

    def energy(self) -> float:
        return self.lib.pcw_plant_energy(self._addr)

    # ----- integration ----------------------------------------------------------------------
    def step(self, gamma) -> None:
        """Advance one time step ``dt`` with joint torques ``gamma`` (8, joint order)."""
        g = self._gamma_in
        try:
            g[:] = gamma
        except ValueError:
            raise ValueError("gamma needs 8 torques") from None
        _check(self.lib.pcw_plant_step(self._addr, _ptr(g)), "step")

    def advance(self, gamma, duration: float, record=None) -> int:
        """Hold ``gamma`` for ``duration`` seconds (whole steps); ``record(plant)`` after each."""
        n = int(round(duration / self.dt))
        if record is None:
            g = self._gamma_in
            try:
                g[:] = gamma
            except ValueError:
                raise ValueError("gamma needs 8 torques") from None
            _check(self.lib.pcw_plant_advance(self._addr, _ptr(g), n), "advance")
            return n
        for _ in range(n):
            self.step(gamma)
            record(self)
        return n

    # ----- outputs --------------------------------------------------------------------------
    def _truth_raw(self) -> np.ndarray:
        self.lib.pcw_plant_truth(self._addr, self._truth.ctypes.data)
        return self._truth

    def contact_forces(self) -> np.ndarray:
        return self.truth()["contact_force"]

    def truth(self) -> dict:
        """``Plant.truth()``, computed in C: the same keys, shapes and types."""
        raw = self._truth_raw()
        out = {}
        k = 0
        for key, n, shape in _TRUTH:
            if shape is None:
                out[key] = float(raw[k])
            else:
                out[key] = raw[k:k + n].reshape(shape).copy()
            k += n
        out["slipping"] = out["slipping"] > 0.5
        out["iterations"] = int(out["iterations"])
        return out


class CDrives(Drives):
    """``Drives`` on a ``CPlant``: saturation, watchdog and encoders in C, the same options.

    ``active()`` and ``status()`` are ``Drives``' own, on views of the C state."""

    def __init__(self, plant: CPlant, *, roll_limit: float = 20.0, steer_limit: float = 10.0,
                 timeout_s: float = 0.010, angle_res: float = 1e-4, vel_res: float = 2e-3,
                 angle_range: float = 3.2767, vel_range: float = 65.534,
                 noise_angle: float = 0.0, noise_roll_vel: float = 0.0,
                 noise_steer_vel: float = 0.0, bias_angle=0.0, bias_roll_vel=0.0,
                 bias_steer_vel=0.0, seed: int | None = None):
        if not isinstance(plant, CPlant):
            raise TypeError("CDrives needs a CPlant (Plant(..., backend='c'))")
        check_drive_args(roll_limit, steer_limit, timeout_s, angle_res, vel_res)
        self.plant = plant
        self.lib = plant.lib
        if seed is None:
            seed = int.from_bytes(os.urandom(8), "little")
        self.seed = int(seed) & 0xFFFFFFFFFFFFFFFF
        self.bias = tuple(bias_per_drive(b) for b in (bias_angle, bias_roll_vel, bias_steer_vel))
        cfg = DrivesCfgC(roll_limit=roll_limit, steer_limit=steer_limit, timeout_s=timeout_s,
                         angle_res=angle_res, vel_res=vel_res, angle_range=angle_range,
                         vel_range=vel_range, noise_angle=noise_angle,
                         noise_roll_vel=noise_roll_vel, noise_steer_vel=noise_steer_vel,
                         bias_angle=(_D * 4)(*self.bias[0]), bias_roll_vel=(_D * 4)(*self.bias[1]),
                         bias_steer_vel=(_D * 4)(*self.bias[2]), seed=self.seed)
        self._c = DrivesC()
        self._addr = C.addressof(self._c)
        _check(self.lib.pcw_drives_init(self._addr, C.addressof(cfg)), "pcw_drives_init")
        self.timeout_s = float(timeout_s)
        self.angle_res, self.vel_res = float(angle_res), float(vel_res)
        self.angle_range, self.vel_range = float(angle_range), float(vel_range)
        self.noise = (float(noise_angle), float(noise_roll_vel), float(noise_steer_vel))
        # views on the C state: writing fault[i] = True injects a fault, as with Drives
        self.limit = np.ctypeslib.as_array(self._c.limit)
        self.cmd = np.ctypeslib.as_array(self._c.cmd)
        self.t_cmd = np.ctypeslib.as_array(self._c.t_cmd)
        self.fault = np.ctypeslib.as_array(self._c.fault).view(bool)
        self._g = np.zeros(8)
        self._out = np.zeros(8)
        self._meas = MeasC()

    def reset(self) -> None:
        self.lib.pcw_drives_reset(self._addr)

    @property
    def n_saturated(self) -> int:
        return self._c.n_saturated

    def command(self, gamma, wheels=(0, 1, 2, 3)) -> np.ndarray:
        g = self._g
        g[:] = np.asarray(gamma, dtype=float).reshape(8)
        mask = 0
        for i in wheels:
            mask |= 1 << int(i)
        st = self.lib.pcw_drives_command(self._addr, self.plant._addr, _ptr(g), mask)
        if st == 2:
            raise ValueError("torque command is not finite")
        _check(st, "command")
        return self.cmd.copy()

    def torque(self, t: float | None = None) -> np.ndarray:
        t = self.plant.t if t is None else t
        self.lib.pcw_drives_torque(self._addr, float(t), _ptr(self._out))
        return self._out.copy()

    def advance(self, duration: float, record=None) -> int:
        p = self.plant
        n = int(round(duration / p.dt))
        if record is None:
            _check(self.lib.pcw_drives_advance(self._addr, p._addr, n), "advance")
            return n
        for _ in range(n):
            _check(self.lib.pcw_drives_advance(self._addr, p._addr, 1), "advance")
            record(p)
        return n

    def measure(self) -> dict:
        m = self._meas
        _check(self.lib.pcw_drives_measure(self._addr, self.plant._addr, C.addressof(m)),
               "measure")
        return {"steer_angle": np.array(m.steer_angle), "roll_vel": np.array(m.roll_vel),
                "steer_vel": np.array(m.steer_vel), "status": np.array(m.status, dtype=int)}
