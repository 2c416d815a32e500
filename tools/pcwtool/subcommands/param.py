"""pcwtool param list|get|set: the controller's parameter service (HostParamRequest/Response).

Parameters are addressed by index on the bus. Names and units come from the SIL library
(pcw_sil_param_name/unit: the firmware's whole table) or the control core's descriptor table
(pcw_params.h, through pcwsim.native) when those are built; without them pcwtool falls back to
indices. The controller itself
answers the ranges and defaults (DESCRIBE), so those never depend on the host's copy.
"""
from __future__ import annotations

import argparse
import dataclasses
import time

from pcwtool.args import add_session_args



@dataclasses.dataclass(frozen=True)
class Descriptor:
    name: str
    unit: str


def host_descriptors() -> list[Descriptor] | None:
    """Names and units by index, or None when no library that knows them is built.

    First the SIL library (libpcw_sil.so: the firmware's whole parameter service, core parameters
    then app_*), else the core's descriptor table through pcwsim.native (the core parameters
    only, which come first in the service)."""
    return _sil_descriptors() or _core_descriptors()


def _sil_descriptors() -> list[Descriptor] | None:
    import ctypes

    try:
        from pcwsim import sil

        lib = ctypes.CDLL(str(sil.find_library()))
        lib.pcw_sil_param_count.restype = ctypes.c_uint32
        lib.pcw_sil_param_name.restype = ctypes.c_char_p
        lib.pcw_sil_param_name.argtypes = [ctypes.c_uint32]
        lib.pcw_sil_param_unit.restype = ctypes.c_char_p
        lib.pcw_sil_param_unit.argtypes = [ctypes.c_uint32]
        return [Descriptor(lib.pcw_sil_param_name(i).decode(), lib.pcw_sil_param_unit(i).decode())
                for i in range(int(lib.pcw_sil_param_count()))]
    except Exception:  # noqa: BLE001 - not built or not importable: try the next source
        return None


def _core_descriptors() -> list[Descriptor] | None:
    try:
        from pcwsim import native

        return [Descriptor(str(d.name), str(d.unit)) for d in native.param_descriptors()]
    except Exception:  # noqa: BLE001 - not built or not importable: indices only
        return None


class ParamClient:
    """Request/response over a Session, one request in flight, paced at HostParamRequest's
    minimum gap (the DBC's GenMsgDelayTime)."""

    def __init__(self, session, timeout: float) -> None:
        self.session = session
        self.timeout = timeout
        self._last = 0.0

    def request(self, op: str, index: int = 0, field: str = "VALUE", value: float = 0.0):
        from pcwtool.common import choice_name
        from pcwtool.errors import CommandFailed, NoResponse

        import pcwproto

        gap = self._last + pcwproto.min_gap_s("HostParamRequest") - time.monotonic()
        if gap > 0:
            time.sleep(gap)
        s = self.session
        seen = s.frames_received("CtrlParamResponse")
        s.send("HostParamRequest", {"Op": op, "Field": field, "Index": index, "Value": value})
        self._last = time.monotonic()

        def answer():
            if s.received.get("CtrlParamResponse", 0) <= seen:
                return None
            r = s.latest["CtrlParamResponse"]
            if choice_name(r["Op"]) == op and int(r["Index"]) == index and choice_name(r["Field"]) == field:
                return r
            return None

        resp = s.wait_for(answer, self.timeout)
        if resp is None:
            raise NoResponse(f"no CtrlParamResponse to {op} {index} within {self.timeout:g} s")
        result = choice_name(resp["Result"])
        if result != "OK":
            raise CommandFailed(f"{op} of parameter {index} refused: {result}")
        return resp

    def count(self) -> int:
        """The number of parameters. The first request of a run also brings the request counter
        in sequence with the controller (see Session.sync_commands): if the controller drops it
        as a repetition, it is asked again."""
        from pcwtool.errors import NoResponse

        full, self.timeout = self.timeout, min(self.timeout, 0.3)
        try:
            return int(round(float(self.request("COUNT")["Value"])))
        except NoResponse:
            pass
        finally:
            self.timeout = full
        return int(round(float(self.request("COUNT")["Value"])))


def _resolve(key: str, names: list[Descriptor] | None) -> int:
    from pcwtool.errors import ToolError

    if key.isdigit():
        return int(key)
    if names is None:
        raise ToolError(f"no parameter names here (core library not built): use an index, not {key!r}")
    for i, d in enumerate(names):
        if d.name == key:
            return i
    raise ToolError(f"no parameter {key!r}; `pcwtool param list` shows them")


def _label(index: int, names: list[Descriptor] | None) -> tuple[str, str]:
    if names is not None and index < len(names):
        return names[index].name, names[index].unit
    return f"#{index}", ""


def _run(args: argparse.Namespace) -> int:
    import sys

    from pcwtool.common import Session, open_bus
    from pcwtool.errors import CommandFailed

    with open_bus(args) as bus, Session(bus) as session:
        session.check_version(args.info_timeout)
        client = ParamClient(session, args.timeout)
        names = host_descriptors()
        n = client.count()
        if names is not None and len(names) > n:
            # The core parameters come first, so a shorter host table still names a prefix;
            # a longer one belongs to another firmware.
            print(f"pcwtool: warning: the host's descriptor table has {len(names)} parameters, the "
                  f"controller {n}: showing indices only", file=sys.stderr)
            names = None
        if args.action == "list":
            print(f"{'index':>5}  {'name':<20} {'value':>12} {'min':>12} {'max':>12} {'default':>12}  unit")
            for i in range(n):
                name, unit = _label(i, names)
                value = float(client.request("GET", i)["Value"])
                if args.values_only:
                    print(f"{i:>5}  {name:<20} {value:>12.6g}")
                    continue
                lo, hi, de = (float(client.request("DESCRIBE", i, f)["Value"])
                              for f in ("MIN", "MAX", "DEFAULT"))
                print(f"{i:>5}  {name:<20} {value:>12.6g} {lo:>12.6g} {hi:>12.6g} {de:>12.6g}  {unit}")
            return 0
        index = _resolve(args.name, names)
        if index >= n:
            from pcwtool.errors import ToolError
            raise ToolError(f"parameter index {index} out of range: the controller has {n}")
        name, unit = _label(index, names)
        try:
            if args.action == "get":
                value = float(client.request("GET", index)["Value"])
            else:
                value = float(client.request("SET", index, "VALUE", args.value)["Value"])
        except CommandFailed as exc:
            raise CommandFailed(f"{name}: {exc}") from None
        print(f"{name} = {value:.9g} {unit}".rstrip())
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "param", help="list, get or set controller parameters",
        description="The parameter service: list (value, range, default of every parameter), get "
        "or set one, by name (when the core library is built) or index. SET is accepted only in "
        "IDLE and validated with the whole set; a refusal (BAD_VALUE, REJECTED_STATE, "
        "INVALID_SET...) exits non-zero (2).")
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    actions.required = True
    lst = actions.add_parser("list", help="every parameter with value, min, max, default")
    lst.add_argument("--values-only", action="store_true", help="only the values (faster)")
    get = actions.add_parser("get", help="one parameter's value")
    get.add_argument("name", metavar="NAME|INDEX")
    st = actions.add_parser("set", help="set one parameter (controller IDLE)")
    st.add_argument("name", metavar="NAME|INDEX")
    st.add_argument("value", type=float, metavar="VALUE")
    for sp in (lst, get, st):
        add_session_args(sp)
        sp.set_defaults(func=_run)
