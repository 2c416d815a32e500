"""The parameter table of the firmware built as a library (libpcw_sil.so: the SIL build of
firmware/app and firmware/core): name and unit of each parameter index of the parameter service.

The library is the one pcwsim's SIL runs (``$PCW_SIL_LIB`` if set, else build/host/libpcw_sil.so
in the repository); only its pcw_sil_param_* functions are bound here.
"""
from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass
from pathlib import Path

from pcwffi.core import REPO

LIB_ENV = "PCW_SIL_LIB"
DEFAULT_LIB = REPO / "build" / "host" / "libpcw_sil.so"


@dataclass(frozen=True)
class ParamName:
    index: int
    name: str
    unit: str


def library_path() -> Path:
    env = os.environ.get(LIB_ENV)
    return Path(env) if env else DEFAULT_LIB


def param_names(path: str | os.PathLike | None = None) -> list[ParamName]:
    """Every parameter of the service in index order. FileNotFoundError when the library is not
    built (`make build/host/libpcw_sil.so`)."""
    lib_path = Path(path) if path else library_path()
    if not lib_path.is_file():
        raise FileNotFoundError(f"SIL firmware library not found at {lib_path}: run "
                                f"`make build/host/libpcw_sil.so` (or set {LIB_ENV})")
    lib = ctypes.CDLL(str(lib_path))
    lib.pcw_sil_param_count.restype = ctypes.c_uint32
    lib.pcw_sil_param_name.restype = ctypes.c_char_p
    lib.pcw_sil_param_name.argtypes = [ctypes.c_uint32]
    lib.pcw_sil_param_unit.restype = ctypes.c_char_p
    lib.pcw_sil_param_unit.argtypes = [ctypes.c_uint32]
    return [ParamName(i, lib.pcw_sil_param_name(i).decode(), lib.pcw_sil_param_unit(i).decode())
            for i in range(int(lib.pcw_sil_param_count()))]
