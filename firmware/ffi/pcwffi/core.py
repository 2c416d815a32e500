"""ctypes binding of the C control core (build/host/libpcw_core.so, firmware/ffi/pcw_ffi.h).

Everything here evaluates the firmware's float32 code, not the numpy reference: use it to compare
the two, and in tools that must show what the controller computes. Arrays come back as numpy
float64 copies of the float32 results; matrices are row-major as in MATH.md (J_I is 8x3, J_F 3x8).

The library is looked up at ``$PCW_CORE_LIB`` if set, else ``build/host/libpcw_core.so`` relative to
the repository; ``make build/host/libpcw_core.so`` (or ``make``) builds it.

Parameters: every function takes ``params=None`` (the core's defaults), a mapping of descriptor
names to values (``{"payload_mass": 50.0, "kp_x": 80.0}``, names from :func:`param_descriptors`), or
an object with the fields of ``pcw_params_t`` as attributes (e.g. ``pcwsim.reference.params.Params``;
vector fields ``beta``, ``kp``, ``kv``, ``ki``, ``int_limit`` as sequences).
"""
from __future__ import annotations

import ctypes as C
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

REPO = Path(__file__).resolve().parents[3]   # firmware/ffi/pcwffi/core.py
DEFAULT_LIB = REPO / "build" / "host" / "libpcw_core.so"
FFI_VERSION = 2

SCHEMES = {"mtn": 0, "mifdc": 1, "mifdc-eq28": 2}
REQUESTS = {"shortest": 0, "reject": 1, "stretch": 2}
OUTCOMES = {0: "none", 1: "shortest", 2: "accepted", 3: "stretched", 4: "rejected", 5: "infeasible"}
PLAN_FAILS = {0: "none", 1: "torque", 2: "eq12", 3: "circle", 4: "accel", 5: "numeric"}
BODY_KINDS = {0: "base_link", 1: "fork", 2: "wheel", 3: "payload"}
# pcw_dist.h / pcw_ctrl.h flags
FLAG_SCALED = 0x01
FLAG_INFEASIBLE = 0x02
FLAG_EQ28_SINGULAR = 0x04
FLAG_SLIP = 0x08
FLAG_ITER_CAP = 0x10
FLAG_EXCEEDED = 0x20
FLAG_WARM = 0x40
REDISTRIBUTIONS = {"exact": 0, "paper": 1}
# pcw_dist.h limit reasons, 2 bits per joint
REASONS = {0: "none", 1: "actuator", 2: "non-slip", 3: "friction-circle"}
BODY_STRIDE = 31
CTRL_OUT_LEN = 51
CTRL_IOUT_LEN = 4

_F = np.float32
_FP = C.POINTER(C.c_float)
_IP = C.POINTER(C.c_int)
_CP = C.POINTER(C.c_char_p)


class CoreError(RuntimeError):
    """A pcw_status_t other than PCW_OK."""

    def __init__(self, status: int, what: str, reason: str | None = None) -> None:
        self.status = int(status)
        self.name = status_str(self.status)
        msg = f"{what}: {self.name}"
        if reason:
            msg += f" ({reason})"
        super().__init__(msg)


def library_path() -> Path:
    env = os.environ.get("PCW_CORE_LIB")
    return Path(env) if env else DEFAULT_LIB


@lru_cache(maxsize=1)
def lib() -> C.CDLL:
    path = library_path()
    if not path.exists():
        raise FileNotFoundError(
            f"C core library not found at {path}: run `make build/host/libpcw_core.so` (or `make`) "
            "in the repository, or point PCW_CORE_LIB at a built libpcw_core.so"
        )
    so = C.CDLL(str(path))
    sig = {
        "pcw_ffi_version": (C.c_int, []),
        "pcw_ffi_status_str": (C.c_char_p, [C.c_int]),
        "pcw_ffi_params_count": (C.c_int, []),
        "pcw_ffi_params_describe": (C.c_int, [C.c_int, _CP, _CP, _FP, _FP, _FP]),
        "pcw_ffi_params_default": (C.c_int, [_FP]),
        "pcw_ffi_params_validate": (C.c_int, [_FP, _CP]),
        "pcw_ffi_torque_limits": (C.c_int, [_FP, _FP]),
        "pcw_ffi_kin": (C.c_int, [_FP, _FP, _FP, _FP, _FP, _FP]),
        "pcw_ffi_wheel_jacobian": (C.c_int, [_FP, C.c_int, C.c_float, _FP]),
        "pcw_ffi_contact_point": (C.c_int, [_FP, C.c_int, C.c_float, _FP]),
        "pcw_ffi_joint_rates": (C.c_int, [_FP, _FP, _FP, _FP, _FP]),
        "pcw_ffi_twist": (C.c_int, [_FP, _FP, _FP, _FP]),
        "pcw_ffi_slip": (C.c_int, [_FP, _FP, _FP, _FP, _FP]),
        "pcw_ffi_odom_step": (C.c_int, [_FP, _FP, C.c_float]),
        "pcw_ffi_chain_mass": (C.c_int, [_FP, C.c_float, _FP]),
        "pcw_ffi_lambda_i": (C.c_int, [_FP, C.c_int, C.c_float, _FP]),
        "pcw_ffi_lambda_chain_sum": (C.c_int, [_FP, _FP, _FP]),
        "pcw_ffi_actuated_mass": (C.c_int, [_FP, _FP, _FP]),
        "pcw_ffi_bodies": (C.c_int, [_FP, _FP, _FP]),
        "pcw_ffi_model": (C.c_int, [_FP, _FP, _FP, C.c_float, _FP, _FP, _FP, _FP, _FP]),
        "pcw_ffi_ground_coeffs": (C.c_int, [_FP, _FP]),
        "pcw_ffi_fres": (C.c_int, [_FP, _FP, _FP, _FP, C.c_float, C.c_float, C.c_int, _FP]),
        "pcw_ffi_joint_resistance": (C.c_int, [_FP, _FP, _FP, C.c_float, C.c_float, _FP]),
        "pcw_ffi_eq12_limits": (C.c_int, [_FP, _FP]),
        "pcw_ffi_eq12_check": (C.c_int, [_FP, _FP, C.c_float, _IP]),
        "pcw_ffi_circle_check": (C.c_int, [_FP, _FP, C.c_float, _FP, _IP]),
        "pcw_ffi_eq14_bound": (C.c_int, [_FP, C.c_int, C.c_float, _FP, _FP]),
        "pcw_ffi_accel_check": (C.c_int, [_FP, _FP, C.c_float, _IP]),
        "pcw_ffi_particular": (C.c_int, [_FP, _FP, C.c_int, _FP, _FP]),
        "pcw_ffi_projector": (C.c_int, [_FP, _FP, C.c_int, _FP]),
        "pcw_ffi_redistribute": (C.c_int, [_FP, _FP, _FP, C.c_float, _FP, _IP, _IP, _IP, _FP]),
        "pcw_ffi_alloc": (C.c_int, [_FP, _FP, _FP, C.c_int, C.c_int, C.c_int, _FP, C.c_int, C.c_float, _FP, _IP,
                                    _IP, _FP, _FP, _IP, _IP]),
        "pcw_ffi_warm_size": (C.c_int, []),
        "pcw_ffi_max_fraction": (C.c_int, [_FP, _FP, _FP, _FP]),
        "pcw_ffi_exact": (C.c_int, [_FP, _FP, _FP, _FP, _IP, C.c_int, _FP, C.c_float, C.c_float, C.c_float,
                                    C.c_void_p, _FP, _IP, _IP, _FP, _IP, _IP]),
        "pcw_ffi_wheel_loads": (C.c_int, [_FP, _FP, _FP, _FP]),
        "pcw_ffi_nonslip_limits": (C.c_int, [_FP, _FP, _FP, _IP, _FP, _IP]),
        "pcw_ffi_traj_profile": (None, [C.c_float, _FP]),
        "pcw_ffi_traj_eval": (C.c_int, [_FP, _FP, C.c_float, C.c_float, _FP, _FP, _FP]),
        "pcw_ffi_traj_check": (C.c_int, [_FP, C.c_int, _FP, _FP, _FP, C.c_float, _IP, _IP, _FP]),
        "pcw_ffi_traj_plan": (C.c_int, [_FP, C.c_int, _FP, _FP, _FP, C.c_int, C.c_float, _IP, _FP, _IP, _IP]),
        "pcw_ffi_topp_plan": (C.c_int, [_FP, _FP, _FP, _FP, _IP, _IP, _FP, _FP, _FP, _FP, _IP, _IP]),
        "pcw_ffi_topp_max_points": (C.c_int, []),
        "pcw_ffi_ctrl_state_size": (C.c_int, []),
        "pcw_ffi_ctrl_init": (C.c_int, [C.c_void_p]),
        "pcw_ffi_ctrl_set_pose": (C.c_int, [C.c_void_p, _FP]),
        "pcw_ffi_ctrl_reset_integral": (C.c_int, [C.c_void_p]),
        "pcw_ffi_ctrl_step": (
            C.c_int,
            [C.c_void_p, _FP, _FP, _FP, _FP, C.c_int, C.c_int, C.c_int, C.c_float, _FP, _IP],
        ),
        "pcw_ffi_ctrl_get": (C.c_int, [C.c_void_p, _FP, _FP]),
    }
    for name, (res, args) in sig.items():
        fn = getattr(so, name)
        fn.restype = res
        fn.argtypes = args
    if so.pcw_ffi_version() != FFI_VERSION:
        raise RuntimeError(f"{path}: FFI version {so.pcw_ffi_version()}, expected {FFI_VERSION}: rebuild (make)")
    return so


def status_str(status: int) -> str:
    return lib().pcw_ffi_status_str(int(status)).decode()


def _check(status: int, what: str) -> None:
    if status != 0:
        raise CoreError(status, what)


def _vec(x: Any, n: int, what: str) -> np.ndarray:
    a = np.ascontiguousarray(np.asarray(x, dtype=_F).reshape(-1))
    if a.size != n:
        raise ValueError(f"{what}: expected {n} values, got {a.size}")
    return a


def _out(n: int) -> np.ndarray:
    return np.zeros(n, dtype=_F)


def _p(a: np.ndarray | None):
    return None if a is None else a.ctypes.data_as(_FP)


# ---- parameters ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ParamDescriptor:
    index: int
    name: str
    unit: str
    min: float
    max: float
    default: float


def params_count() -> int:
    return int(lib().pcw_ffi_params_count())


def params_describe(index: int) -> ParamDescriptor:
    name, unit = C.c_char_p(), C.c_char_p()
    lo, hi, de = C.c_float(), C.c_float(), C.c_float()
    _check(lib().pcw_ffi_params_describe(int(index), C.byref(name), C.byref(unit), C.byref(lo), C.byref(hi),
                                         C.byref(de)), f"params_describe({index})")
    return ParamDescriptor(int(index), name.value.decode(), unit.value.decode(), lo.value, hi.value, de.value)


@lru_cache(maxsize=1)
def param_descriptors() -> tuple[ParamDescriptor, ...]:
    return tuple(params_describe(i) for i in range(params_count()))


def params_default() -> dict[str, float]:
    return {d.name: float(d.default) for d in param_descriptors()}


_AXES = {"x": 0, "y": 1, "theta": 2}


def _field_of(obj: Any, name: str) -> float:
    if name.startswith("beta") and name[4:].isdigit():
        return float(getattr(obj, "beta")[int(name[4:]) - 1])
    base, _, axis = name.rpartition("_")
    if axis in _AXES and base and hasattr(obj, base) and not hasattr(obj, name):
        return float(getattr(obj, base)[_AXES[axis]])
    return float(getattr(obj, name))


def params_array(params: Any = None) -> np.ndarray | None:
    """float32 array in descriptor order (None for the defaults)."""
    if params is None:
        return None
    if isinstance(params, np.ndarray):
        return _vec(params, params_count(), "params")
    descs = param_descriptors()
    if isinstance(params, Mapping):
        known = {d.name for d in descs}
        unknown = set(params) - known
        if unknown:
            raise KeyError(f"unknown core parameter(s) {sorted(unknown)}; known: {sorted(known)}")
        vals = [float(params.get(d.name, d.default)) for d in descs]
    else:
        vals = [_field_of(params, d.name) for d in descs]
    return np.asarray(vals, dtype=_F)


def params_validate(params: Any) -> tuple[bool, str]:
    """(valid, reason) of a whole parameter set, by the core's own rules."""
    arr = params_array(params)
    if arr is None:
        arr = np.asarray([d.default for d in param_descriptors()], dtype=_F)
    reason = C.c_char_p()
    st = lib().pcw_ffi_params_validate(_p(arr), C.byref(reason))
    return st == 0, (reason.value or b"").decode()


def torque_limits(params: Any = None) -> np.ndarray:
    out = _out(8)
    _check(lib().pcw_ffi_torque_limits(_p(params_array(params)), _p(out)), "torque_limits")
    return out.astype(float)


# ---- kinematics ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Kinematics:
    J_I: np.ndarray  # 8x3
    J_F: np.ndarray  # 3x8
    A: np.ndarray    # 8x3
    B: np.ndarray    # 8x8


def kin(phi: Sequence[float], params: Any = None) -> Kinematics:
    ji, jf, a, b = _out(24), _out(24), _out(24), _out(64)
    _check(lib().pcw_ffi_kin(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(ji), _p(jf), _p(a), _p(b)), "kin")
    return Kinematics(ji.reshape(8, 3).astype(float), jf.reshape(3, 8).astype(float),
                      a.reshape(8, 3).astype(float), b.reshape(8, 8).astype(float))


def wheel_jacobian(wheel: int, phi: float, params: Any = None) -> np.ndarray:
    out = _out(9)
    _check(lib().pcw_ffi_wheel_jacobian(_p(params_array(params)), int(wheel), float(phi), _p(out)), "wheel_jacobian")
    return out.reshape(3, 3).astype(float)


def contact_point(wheel: int, phi: float, params: Any = None) -> np.ndarray:
    out = _out(2)
    _check(lib().pcw_ffi_contact_point(_p(params_array(params)), int(wheel), float(phi), _p(out)), "contact_point")
    return out.astype(float)


def joint_rates(phi: Sequence[float], twist: Sequence[float], params: Any = None) -> tuple[np.ndarray, np.ndarray]:
    qd, sd = _out(8), _out(4)
    _check(lib().pcw_ffi_joint_rates(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(_vec(twist, 3, "twist")),
                                     _p(qd), _p(sd)), "joint_rates")
    return qd.astype(float), sd.astype(float)


def twist(phi: Sequence[float], qa_dot: Sequence[float], params: Any = None) -> np.ndarray:
    out = _out(3)
    _check(lib().pcw_ffi_twist(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(_vec(qa_dot, 8, "qa_dot")),
                               _p(out)), "twist")
    return out.astype(float)


def slip(phi: Sequence[float], qa_dot: Sequence[float], params: Any = None) -> tuple[np.ndarray, np.ndarray]:
    e, s = _out(8), _out(4)
    _check(lib().pcw_ffi_slip(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(_vec(qa_dot, 8, "qa_dot")),
                              _p(e), _p(s)), "slip")
    return e.astype(float), s.astype(float)


def odom_step(pose: Sequence[float], twist_b: Sequence[float], dt: float) -> np.ndarray:
    ps = _vec(pose, 3, "pose").copy()
    _check(lib().pcw_ffi_odom_step(_p(ps), _p(_vec(twist_b, 3, "twist")), float(dt)), "odom_step")
    return ps.astype(float)


# ---- dynamics -----------------------------------------------------------------------------


def chain_mass(phi: float, params: Any = None) -> np.ndarray:
    out = _out(9)
    _check(lib().pcw_ffi_chain_mass(_p(params_array(params)), float(phi), _p(out)), "chain_mass")
    return out.reshape(3, 3).astype(float)


def lambda_i(wheel: int, phi: float, params: Any = None) -> np.ndarray:
    out = _out(9)
    _check(lib().pcw_ffi_lambda_i(_p(params_array(params)), int(wheel), float(phi), _p(out)), "lambda_i")
    return out.reshape(3, 3).astype(float)


def lambda_chain_sum(phi: Sequence[float], params: Any = None) -> np.ndarray:
    out = _out(9)
    _check(lib().pcw_ffi_lambda_chain_sum(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(out)), "lambda_chain_sum")
    return out.reshape(3, 3).astype(float)


def actuated_mass(phi: Sequence[float], params: Any = None) -> np.ndarray:
    out = _out(64)
    _check(lib().pcw_ffi_actuated_mass(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(out)), "actuated_mass")
    return out.reshape(8, 8).astype(float)


def bodies(phi: Sequence[float], params: Any = None) -> list[dict[str, Any]]:
    """The 13 bodies of pcw_dyn_bodies(): mass, inertias, position and velocity Jacobians in B."""
    out = _out(13 * BODY_STRIDE)
    _check(lib().pcw_ffi_bodies(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(out)), "bodies")
    res = []
    for row in out.reshape(13, BODY_STRIDE).astype(float):
        res.append({
            "kind": BODY_KINDS[int(row[0])], "wheel": int(row[1]), "mass": row[2], "izz": row[3], "ispin": row[4],
            "pos": row[5:7].copy(), "jv": row[7:13].reshape(2, 3).copy(), "jw": row[13:16].copy(),
            "js": row[16:19].copy(), "djv": row[19:25].reshape(2, 3).copy(), "djw": row[25:28].copy(),
            "djs": row[28:31].copy(),
        })
    return res


@dataclass(frozen=True)
class Model:
    Lambda: np.ndarray     # 3x3, Lambda* body by body
    mu: np.ndarray         # 3, mu*
    F_res: np.ndarray      # 3, resistances by virtual work with the controller's smooth signs
    qa_dot: np.ndarray     # 8, J_I xdot
    sigma_dot: np.ndarray  # 4, w - phi_dot_i


def model_full(phi: Sequence[float], twist_b: Sequence[float], payload: float | None = None,
               params: Any = None) -> Model:
    lam, mu, fr, qd, sd = _out(9), _out(3), _out(3), _out(8), _out(4)
    pl = -1.0 if payload is None else float(payload)
    _check(lib().pcw_ffi_model(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(_vec(twist_b, 3, "twist")), pl,
                               _p(lam), _p(mu), _p(fr), _p(qd), _p(sd)), "model")
    return Model(lam.reshape(3, 3).astype(float), mu.astype(float), fr.astype(float), qd.astype(float),
                 sd.astype(float))


def model(phi: Sequence[float], twist_b: Sequence[float], payload: float | None = None,
          params: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """(Lambda*, mu*) at steering angles phi and base twist [vx, vy, w]."""
    m = model_full(phi, twist_b, payload, params)
    return m.Lambda, m.mu


# ---- ground and non-slip ------------------------------------------------------------------


def ground_coeffs(params: Any = None) -> dict[str, float]:
    out = _out(5)
    _check(lib().pcw_ffi_ground_coeffs(_p(params_array(params)), _p(out)), "ground_coeffs")
    return dict(zip(("Q", "p", "F_R", "M_R", "M_T"), out.astype(float)))


def fres(phi: Sequence[float], qa_dot: Sequence[float], sigma_dot: Sequence[float], eps_roll: float | None = None,
         eps_twist: float | None = None, form: str = "virtual-work", params: Any = None) -> np.ndarray:
    """F_res; eps None = the parameters' smooth-sign epsilon, 0 = exact sign; form 'eq11' for comparison."""
    forms = {"virtual-work": 0, "eq11": 1}
    out = _out(3)
    _check(lib().pcw_ffi_fres(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(_vec(qa_dot, 8, "qa_dot")),
                              _p(_vec(sigma_dot, 4, "sigma_dot")), -1.0 if eps_roll is None else float(eps_roll),
                              -1.0 if eps_twist is None else float(eps_twist), forms[form], _p(out)), "fres")
    return out.astype(float)


def joint_resistance(qa_dot: Sequence[float], sigma_dot: Sequence[float], eps_roll: float | None = None,
                     eps_twist: float | None = None, params: Any = None) -> np.ndarray:
    out = _out(8)
    _check(lib().pcw_ffi_joint_resistance(_p(params_array(params)), _p(_vec(qa_dot, 8, "qa_dot")),
                                          _p(_vec(sigma_dot, 4, "sigma_dot")),
                                          -1.0 if eps_roll is None else float(eps_roll),
                                          -1.0 if eps_twist is None else float(eps_twist), _p(out)), "joint_resistance")
    return out.astype(float)


def eq12_limits(params: Any = None) -> np.ndarray:
    out = _out(8)
    _check(lib().pcw_ffi_eq12_limits(_p(params_array(params)), _p(out)), "eq12_limits")
    return out.astype(float)


def eq12_check(gamma: Sequence[float], margin: float = 1.0, params: Any = None) -> int:
    v = C.c_int()
    _check(lib().pcw_ffi_eq12_check(_p(params_array(params)), _p(_vec(gamma, 8, "gamma")), float(margin), C.byref(v)),
           "eq12_check")
    return v.value


def circle_check(gamma: Sequence[float], margin: float = 1.0, params: Any = None) -> tuple[np.ndarray, int]:
    util, v = _out(4), C.c_int()
    _check(lib().pcw_ffi_circle_check(_p(params_array(params)), _p(_vec(gamma, 8, "gamma")), float(margin), _p(util),
                                      C.byref(v)), "circle_check")
    return util.astype(float), v.value


def eq14_bound(wheel: int, phi: float, mres: Sequence[float], params: Any = None) -> np.ndarray:
    out = _out(3)
    _check(lib().pcw_ffi_eq14_bound(_p(params_array(params)), int(wheel), float(phi), _p(_vec(mres, 2, "mres")),
                                    _p(out)), "eq14_bound")
    return out.astype(float)


def accel_check(acc: Sequence[float], margin: float = 1.0, params: Any = None) -> bool:
    ok = C.c_int()
    _check(lib().pcw_ffi_accel_check(_p(params_array(params)), _p(_vec(acc, 2, "acc")), float(margin), C.byref(ok)),
           "accel_check")
    return bool(ok.value)


# ---- distribution -------------------------------------------------------------------------


def _scheme(scheme: str | int) -> int:
    if isinstance(scheme, str):
        try:
            return SCHEMES[scheme]
        except KeyError:
            raise ValueError(f"unknown scheme {scheme!r}; one of {sorted(SCHEMES)}") from None
    return int(scheme)


@dataclass(frozen=True)
class Allocation:
    gamma: np.ndarray     # 8 torques, qa order
    limited_mask: int     # bit j = joint j
    flags: int            # FLAG_*
    delivered: float      # fraction of the wrench delivered
    achieved: np.ndarray  # J_I^T gamma (zeros from pcw_ffi_redistribute / exact, which have no J_I)
    status: str           # "PCW_OK" or "PCW_ERR_SINGULAR" (Eq. 28 guard)
    passes: int = -1      # paper: passes; exact: active-set changes of a cold solve
    limit_reason: int = 0 # 2 bits per joint (REASONS)

    @property
    def limited(self) -> list[bool]:
        return [bool(self.limited_mask >> j & 1) for j in range(8)]

    @property
    def scaled(self) -> bool:
        return bool(self.flags & FLAG_SCALED)

    @property
    def reasons(self) -> list[str]:
        return [REASONS[(self.limit_reason >> (2 * j)) & 3] for j in range(8)]


def particular(phi: Sequence[float], force: Sequence[float], scheme: str | int, params: Any = None) -> np.ndarray:
    out = _out(8)
    _check(lib().pcw_ffi_particular(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _scheme(scheme),
                                    _p(_vec(force, 3, "force")), _p(out)), "particular")
    return out.astype(float)


def projector(phi: Sequence[float], scheme: str | int, params: Any = None) -> np.ndarray:
    """Null projector N (8x8); CoreError(PCW_ERR_SINGULAR) when Eq. 28's J_F M_a J_I is singular."""
    out = _out(64)
    _check(lib().pcw_ffi_projector(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _scheme(scheme), _p(out)),
           "projector")
    return out.reshape(8, 8).astype(float)


def redistribute(gp: Sequence[float], N: np.ndarray, t_lim: Sequence[float], reg_fraction: float) -> Allocation:
    g, lim, fl, ps, dl = _out(8), C.c_int(), C.c_int(), C.c_int(), C.c_float()
    n = _vec(N, 64, "N")
    _check(lib().pcw_ffi_redistribute(_p(_vec(gp, 8, "gp")), _p(n), _p(_vec(t_lim, 8, "t_lim")), float(reg_fraction),
                                      _p(g), C.byref(lim), C.byref(fl), C.byref(ps), C.byref(dl)), "redistribute")
    return Allocation(g.astype(float), lim.value, fl.value, float(dl.value), np.zeros(3), "PCW_OK", ps.value)


def _redistribution(r: str | int | None) -> int:
    if r is None:
        return -1
    if isinstance(r, str):
        try:
            return REDISTRIBUTIONS[r]
        except KeyError:
            raise ValueError(f"unknown redistribution {r!r}; one of {sorted(REDISTRIBUTIONS)}") from None
    return int(r)


def alloc(phi: Sequence[float], force: Sequence[float], scheme: str | int = "mifdc", limits: bool = False,
          params: Any = None, redistribution: str | int | None = None, t_lim: Sequence[float] | None = None,
          circle: bool | None = None, backoff: float | None = None) -> Allocation:
    """The distribution as the controller runs it, with the static wheel loads at phi.
    redistribution: None = the parameter set's, "exact" or "paper". t_lim (8): an explicit box
    instead of the parameter set's limits (the friction circle then only with circle=True, and
    the strict problem: back-off 0); circle: None = the parameter set's; backoff: None = the
    parameter set's alloc_backoff (0 with t_lim). Eq. 28's singular case is returned (status
    PCW_ERR_SINGULAR, FLAG_EQ28_SINGULAR, zero torques), every other error raises CoreError."""
    g, lim, fl, dl, ach = _out(8), C.c_int(), C.c_int(), C.c_float(), _out(3)
    rs, ps = C.c_int(), C.c_int()
    tl = None if t_lim is None else _vec(t_lim, 8, "t_lim")
    cc = -1 if circle is None else int(bool(circle))
    st = lib().pcw_ffi_alloc(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(_vec(force, 3, "force")),
                             _scheme(scheme), 1 if limits else 0, _redistribution(redistribution), _p(tl), cc,
                             -1.0 if backoff is None else float(backoff), _p(g), C.byref(lim), C.byref(fl), C.byref(dl), _p(ach), C.byref(rs), C.byref(ps))
    if st not in (0, 4):  # PCW_ERR_SINGULAR = 4 is a reportable outcome here
        raise CoreError(st, "alloc")
    return Allocation(g.astype(float), lim.value, fl.value, float(dl.value), ach.astype(float), status_str(st),
                      ps.value, rs.value)


class WarmStart:
    """A pcw_dist_warm_t buffer: the exact allocation's active set carried from call to call."""

    def __init__(self) -> None:
        self.buf = (C.c_uint8 * int(lib().pcw_ffi_warm_size()))()


def exact(J_I: np.ndarray, gp: Sequence[float], force: Sequence[float], t_lim: Sequence[float],
          reason: Sequence[int] | None = None, circle: bool = False,
          circle_force: Sequence[float] | None = None, r: float = 0.055, b: float = 0.020,
          warm: WarmStart | None = None, backoff: float = 0.0) -> Allocation:
    """pcw_dist_exact on given J_I (8x3), Gp, F and limits (the core's float32 code)."""
    g, lim, fl, dl, rs, ps = _out(8), C.c_int(), C.c_int(), C.c_float(), C.c_int(), C.c_int()
    rr = None if reason is None else np.asarray(reason, dtype=np.int32)
    cf = None if circle_force is None else _vec(circle_force, 4, "circle_force")
    st = lib().pcw_ffi_exact(_p(_vec(J_I, 24, "J_I")), _p(_vec(gp, 8, "gp")), _p(_vec(force, 3, "force")),
                             _p(_vec(t_lim, 8, "t_lim")), None if rr is None else rr.ctypes.data_as(_IP),
                             int(bool(circle)), _p(cf), float(r), float(b), float(backoff),
                             None if warm is None else C.cast(warm.buf, C.c_void_p),
                             _p(g), C.byref(lim), C.byref(fl), C.byref(dl), C.byref(rs), C.byref(ps))
    _check(st, "exact")
    return Allocation(g.astype(float), lim.value, fl.value, float(dl.value), np.zeros(3), "PCW_OK", ps.value,
                      rs.value)


def max_fraction(J_I: np.ndarray, force: Sequence[float], t_lim: Sequence[float]) -> float:
    """pcw_dist_max_fraction: the largest fraction of `force` the box |G_j| <= t_lim delivers in
    its own direction, not capped at 1 (> 1: room to spare; inf for a zero force)."""
    a = C.c_float()
    _check(lib().pcw_ffi_max_fraction(_p(_vec(J_I, 24, "J_I")), _p(_vec(force, 3, "force")),
                                      _p(_vec(t_lim, 8, "t_lim")), C.byref(a)), "max_fraction")
    v = float(a.value)
    return float("inf") if v >= 3.0e38 else v


def wheel_loads(phi: Sequence[float], acc: Sequence[float] | None = None, params: Any = None) -> np.ndarray:
    """Q_i (N) at phi with load transfer for the base-frame acceleration acc (None: static)."""
    q = _out(4)
    a = None if acc is None else _vec(acc, 2, "acc")
    _check(lib().pcw_ffi_wheel_loads(_p(params_array(params)), _p(_vec(phi, 4, "phi")), _p(a), _p(q)),
           "wheel_loads")
    return q.astype(float)


def nonslip_limits(q: Sequence[float] | None = None, params: Any = None) -> dict[str, Any]:
    """The allocation's limit set for wheel loads q (None: static): t_lim, reason, circle_force, circle."""
    t, cf, cc = _out(8), _out(4), C.c_int()
    rs = np.zeros(8, dtype=np.int32)
    qq = None if q is None else _vec(q, 4, "q")
    _check(lib().pcw_ffi_nonslip_limits(_p(params_array(params)), _p(qq), _p(t), rs.ctypes.data_as(_IP), _p(cf),
                                        C.byref(cc)), "nonslip_limits")
    return {"t_lim": t.astype(float), "reason": rs.tolist(), "circle_force": cf.astype(float),
            "circle": bool(cc.value)}


# ---- trajectory and planner ---------------------------------------------------------------


def traj_profile(tau: float) -> np.ndarray:
    out = _out(4)
    lib().pcw_ffi_traj_profile(float(tau), _p(out))
    return out.astype(float)


def traj_eval(start: Sequence[float], goal: Sequence[float], duration: float, t: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x, v, a = _out(3), _out(3), _out(3)
    _check(lib().pcw_ffi_traj_eval(_p(_vec(start, 3, "start")), _p(_vec(goal, 3, "goal")), float(duration), float(t),
                                   _p(x), _p(v), _p(a)), "traj_eval")
    return x.astype(float), v.astype(float), a.astype(float)


def traj_check(start: Sequence[float], goal: Sequence[float], phi0: Sequence[float], duration: float,
               scheme: str | int = "mifdc", params: Any = None) -> tuple[bool, str, float]:
    """(passed, first failing check, worst utilisation) of one duration."""
    ok, fail, util = C.c_int(), C.c_int(), C.c_float()
    _check(lib().pcw_ffi_traj_check(_p(params_array(params)), _scheme(scheme), _p(_vec(start, 3, "start")),
                                    _p(_vec(goal, 3, "goal")), _p(_vec(phi0, 4, "phi0")), float(duration),
                                    C.byref(ok), C.byref(fail), C.byref(util)), "traj_check")
    return bool(ok.value), PLAN_FAILS.get(fail.value, str(fail.value)), float(util.value)


@dataclass(frozen=True)
class Plan:
    outcome: str   # shortest / accepted / stretched / rejected / infeasible
    duration: float
    candidates: int
    iterations: int


def traj_plan(start: Sequence[float], goal: Sequence[float], phi0: Sequence[float] = (0, 0, 0, 0),
              scheme: str | int = "mifdc", request: str = "shortest", t_request: float = 0.0,
              params: Any = None) -> Plan:
    oc, d, nc, ni = C.c_int(), C.c_float(), C.c_int(), C.c_int()
    _check(lib().pcw_ffi_traj_plan(_p(params_array(params)), _scheme(scheme), _p(_vec(start, 3, "start")),
                                   _p(_vec(goal, 3, "goal")), _p(_vec(phi0, 4, "phi0")), REQUESTS[request],
                                   float(t_request), C.byref(oc), C.byref(d), C.byref(nc), C.byref(ni)), "traj_plan")
    return Plan(OUTCOMES.get(oc.value, str(oc.value)), float(d.value), nc.value, ni.value)


TOPP_FAILS = {0: "NONE", 1: "REST", 2: "LP", 3: "NUMERIC", 4: "TIME"}


@dataclass(frozen=True)
class ToppPlan:
    """The firmware's time-optimal plan (pcw_topp.h): grid s, times t, speeds v = s_dot, steering
    angles phi (n, 4) at the grid points; fail names why it failed (then n = 0)."""
    fail: str
    s: np.ndarray
    t: np.ndarray
    v: np.ndarray
    phi: np.ndarray
    units: int
    lp_iterations: int

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if len(self.t) else float("nan")


def topp_plan(start: Sequence[float], goal: Sequence[float], phi0: Sequence[float] = (0, 0, 0, 0),
              params: Any = None) -> ToppPlan:
    nmax = lib().pcw_ffi_topp_max_points()
    s, t, v = (np.zeros(nmax, dtype=np.float32) for _ in range(3))
    phi = np.zeros(4 * nmax, dtype=np.float32)
    fail, n, units, it = C.c_int(), C.c_int(), C.c_int(), C.c_int()
    _check(lib().pcw_ffi_topp_plan(_p(params_array(params)), _p(_vec(start, 3, "start")), _p(_vec(goal, 3, "goal")),
                                   _p(_vec(phi0, 4, "phi0")), C.byref(fail), C.byref(n), _p(s), _p(t), _p(v),
                                   _p(phi), C.byref(units), C.byref(it)), "topp_plan")
    k = n.value
    return ToppPlan(TOPP_FAILS.get(fail.value, str(fail.value)), s[:k].astype(float), t[:k].astype(float),
                    v[:k].astype(float), phi[:4 * k].reshape(k, 4).astype(float), units.value, it.value)


# ---- control step -------------------------------------------------------------------------


@dataclass(frozen=True)
class CtrlOut:
    gamma: np.ndarray
    delivered: float
    achieved: np.ndarray
    f_star: np.ndarray
    f_comp: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    e_p: np.ndarray
    slip_residual: np.ndarray
    slip: np.ndarray
    limited_mask: int
    flags: int
    slip_mask: int
    wheel_load: np.ndarray = None   # Q_i used for the limits, N
    t_lim: np.ndarray = None        # the box limits of the step, N m
    limit_reason: int = 0           # 2 bits per joint (REASONS)


class Controller:
    """pcw_ctrl_state_t in a Python-owned buffer; step() is one pcw_ctrl_step()."""

    def __init__(self, params: Any = None) -> None:
        so = lib()
        size = so.pcw_ffi_ctrl_state_size()
        self._buf = (C.c_double * ((size + 7) // 8))()  # 8-byte aligned
        self._params = params_array(params)
        self._out = _out(CTRL_OUT_LEN)
        self._iout = np.zeros(CTRL_IOUT_LEN, dtype=np.int32)
        _check(so.pcw_ffi_ctrl_init(self._buf), "ctrl_init")

    def set_pose(self, pose: Sequence[float]) -> None:
        _check(lib().pcw_ffi_ctrl_set_pose(self._buf, _p(_vec(pose, 3, "pose"))), "ctrl_set_pose")

    def reset_integral(self) -> None:
        _check(lib().pcw_ffi_ctrl_reset_integral(self._buf), "ctrl_reset_integral")

    @property
    def pose(self) -> np.ndarray:
        p = _out(3)
        lib().pcw_ffi_ctrl_get(self._buf, _p(p), None)
        return p.astype(float)

    @property
    def integral(self) -> np.ndarray:
        i = _out(3)
        lib().pcw_ffi_ctrl_get(self._buf, None, _p(i))
        return i.astype(float)

    def step(self, q: Sequence[float], qd: Sequence[float], x_d: Sequence[float], xd_d: Sequence[float],
             xdd_d: Sequence[float], scheme: str | int = "mifdc", compensation: bool = True, limits: bool = True,
             dt: float = 0.002) -> CtrlOut:
        ref = np.concatenate([_vec(x_d, 3, "x_d"), _vec(xd_d, 3, "xd_d"), _vec(xdd_d, 3, "xdd_d")]).astype(_F)
        st = lib().pcw_ffi_ctrl_step(self._buf, _p(self._params), _p(_vec(q, 8, "q")), _p(_vec(qd, 8, "qd")), _p(ref),
                                     _scheme(scheme), int(bool(compensation)), int(bool(limits)), float(dt),
                                     _p(self._out), self._iout.ctypes.data_as(_IP))
        _check(st, "ctrl_step")
        o = self._out.astype(float)
        return CtrlOut(o[0:8], float(o[8]), o[9:12], o[12:15], o[15:18], o[18:21], o[21:24], o[24:27], o[27:35],
                       o[35:39], int(self._iout[0]), int(self._iout[1]), int(self._iout[2]), o[39:43], o[43:51],
                       int(self._iout[3]))
