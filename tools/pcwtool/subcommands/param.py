"""pcwtool param list|get|set|dump|load: the controller's parameter service
(HostParamRequest/CtrlParamResponse).

Parameters are addressed by index on the bus. Names and units come from the SIL library
(pcw_sil_param_name/unit: the firmware's whole table) or the control core's descriptor table
(pcw_params.h), both through pcwffi, when those are built; without them pcwtool falls back to
indices. The controller itself answers the ranges and defaults (DESCRIBE), so those never depend
on the host's copy. Values travel as IEEE-754 single precision and are shown as the shortest
decimal that is the same single (0.055, not 0.0549999997).

`param dump FILE` writes every parameter (value, range, default, unit) as JSON; `param load FILE`
sets the values of such a file (or any {"parameters": [{"name"|"index", "value"}...]}) all or
nothing: everything is checked against the controller's ranges before the first SET, and when
the controller refuses one part-way (its whole-set cross rules), the ones already set are put
back.
"""
from __future__ import annotations

import argparse
import dataclasses
import time

from pcwtool.args import add_json_arg, add_session_args


@dataclasses.dataclass(frozen=True)
class Descriptor:
    name: str
    unit: str


def host_descriptors() -> list[Descriptor] | None:
    """Names and units by index, or None when no library that knows them is built.

    First the SIL library (libpcw_sil.so: the firmware's whole parameter service, core parameters
    then app_*), else the core's descriptor table through pcwffi.core (the core parameters
    only, which come first in the service)."""
    return _sil_descriptors() or _core_descriptors()


def _sil_descriptors() -> list[Descriptor] | None:
    try:
        from pcwffi import sil

        return [Descriptor(p.name, p.unit) for p in sil.param_names()]
    except Exception:  # noqa: BLE001 - not built or not loadable: try the next source
        return None


def _core_descriptors() -> list[Descriptor] | None:
    try:
        from pcwffi import core

        return [Descriptor(str(d.name), str(d.unit)) for d in core.param_descriptors()]
    except Exception:  # noqa: BLE001 - not built or not loadable: indices only
        return None


def _names(**_kw) -> list[str]:
    """argcomplete: the parameter names the host knows."""
    return [d.name for d in host_descriptors() or []]


def single(value: float) -> float:
    """The shortest decimal that is the same IEEE-754 single as ``value`` (0.055, not
    0.054999999701976776): what the controller stores, written as a person would."""
    import numpy as np

    return float(str(np.float32(value)))


def _same_single(a: float, b: float) -> bool:
    import struct

    return struct.pack("<f", a) == struct.pack("<f", b)


class Refused(Exception):
    """The controller answered a request with a Result other than OK."""

    def __init__(self, op: str, index: int, result: str, value: float) -> None:
        super().__init__(f"{op} of parameter {index} refused: {result}")
        self.op, self.index, self.result, self.value = op, index, result, value


class ParamClient:
    """Request/response over a Session, one request in flight, paced at HostParamRequest's
    minimum gap (the DBC's GenMsgDelayTime)."""

    def __init__(self, session, timeout: float) -> None:
        self.session = session
        self.timeout = timeout
        self._last = 0.0

    def request(self, op: str, index: int = 0, field: str = "VALUE", value: float = 0.0):
        import pcwproto
        from pcwtool.common import choice_name
        from pcwtool.errors import NoResponse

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
            raise Refused(op, index, result, float(resp["Value"]))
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

    def get(self, index: int) -> float:
        return float(self.request("GET", index)["Value"])

    def set(self, index: int, value: float) -> float:
        return float(self.request("SET", index, "VALUE", value)["Value"])

    def describe(self, index: int) -> tuple[float, float, float]:
        """(min, max, default) as the controller has them."""
        lo, hi, de = (float(self.request("DESCRIBE", index, f)["Value"]) for f in ("MIN", "MAX", "DEFAULT"))
        return lo, hi, de


class Table:
    """The controller's parameters with the host's names: resolve names, label indices."""

    def __init__(self, client: ParamClient, count: int, names: list[Descriptor] | None) -> None:
        self.client, self.count, self.names = client, count, names

    def resolve(self, key: str) -> int:
        from pcwtool.errors import UsageError

        if key.isdigit():
            index = int(key)
        elif self.names is None:
            raise UsageError(f"no parameter names here (the SIL or core library is not built): "
                             f"use an index, not {key!r}")
        else:
            index = next((i for i, d in enumerate(self.names) if d.name == key), -1)
            if index < 0:
                import difflib

                close = difflib.get_close_matches(key, [d.name for d in self.names], 3)
                also = f" (did you mean {', '.join(close)}?)" if close else ""
                raise UsageError(f"no parameter {key!r}{also}; `pcwtool param list` shows them")
        if index >= self.count:
            raise UsageError(f"parameter index {index} out of range: the controller has {self.count}")
        return index

    def label(self, index: int) -> tuple[str, str]:
        if self.names is not None and index < len(self.names):
            return self.names[index].name, self.names[index].unit
        return f"#{index}", ""

    def row(self, index: int, ranges: bool = True) -> dict:
        name, unit = self.label(index)
        row = {"index": index, "name": name, "value": single(self.client.get(index))}
        if ranges:
            lo, hi, de = self.client.describe(index)
            row.update(min=single(lo), max=single(hi), default=single(de))
        row["unit"] = unit
        return row

    def refusal(self, exc: Refused, value: float | None = None) -> str:
        """The refusal as a person needs it: what, why, and the range or the rule."""
        name, unit = self.label(exc.index)
        u = f" {unit}" if unit else ""
        what = f"{name} = {single(value):g}{u}" if value is not None else name
        why = ""
        if exc.result == "BAD_VALUE":
            try:
                lo, hi, _ = self.client.describe(exc.index)
                span = f"{single(lo):g} to {single(hi):g}{u}"
                if value is not None and lo <= value <= hi:
                    why = f" (within {span}: this parameter takes whole numbers only)"
                else:
                    why = f" (the controller allows {span})"
            except Exception:  # noqa: BLE001 - the refusal is the news; the range is a bonus
                why = ""
        elif exc.result == "REJECTED_STATE":
            why = " (parameters are set only while the controller is IDLE: `pcwtool disable`)"
        elif exc.result == "INVALID_SET":
            why = (" (in range, but the whole set would break one of the controller's cross "
                   "rules with the other values)")
        elif exc.result == "BAD_INDEX":
            why = f" (the controller has {self.count} parameters)"
        return f"{what} refused: {exc.result}{why}"


def _fmt(value: float) -> str:
    return f"{value:g}" if abs(value) < 1e6 else f"{value:.7g}"


def _print_rows(rows: list[dict], values_only: bool) -> None:
    if values_only:
        print(f"{'index':>5}  {'name':<20} {'value':>12}  unit")
        for r in rows:
            print(f"{r['index']:>5}  {r['name']:<20} {_fmt(r['value']):>12}  {r['unit']}".rstrip())
        return
    print(f"{'index':>5}  {'name':<20} {'value':>12} {'min':>12} {'max':>12} {'default':>12}  unit")
    for r in rows:
        print(f"{r['index']:>5}  {r['name']:<20} {_fmt(r['value']):>12} {_fmt(r['min']):>12} "
              f"{_fmt(r['max']):>12} {_fmt(r['default']):>12}  {r['unit']}".rstrip())


def _dump(args, table: Table, session) -> int:
    import json
    import sys
    from pathlib import Path

    import pcwproto
    from pcwtool.errors import ToolError

    rows = [table.row(i) for i in range(table.count)]
    info = session.get("CtrlInfo")
    doc = {"format": "pcw parameters", "protocol_version": pcwproto.PROTOCOL_VERSION,
           "firmware": (f"{int(info['FwMajor'])}.{int(info['FwMinor'])}.{int(info['FwPatch'])}"
                        if info is not None else None),
           "parameters": rows}
    text = json.dumps(doc, indent=1) + "\n"
    if args.file == "-":
        sys.stdout.write(text)
        return 0
    try:
        Path(args.file).write_text(text)
    except OSError as exc:
        raise ToolError(f"cannot write {args.file}: {exc}") from None
    print(f"wrote {len(rows)} parameters to {args.file}")
    return 0


def _read_load_file(path: str) -> list[dict]:
    import json
    import sys

    from pcwtool.errors import ToolError

    try:
        text = sys.stdin.read() if path == "-" else open(path, encoding="utf-8").read()
        doc = json.loads(text)
    except OSError as exc:
        raise ToolError(f"cannot read {path}: {exc}") from None
    except ValueError as exc:
        raise ToolError(f"{path}: not JSON ({exc}); `pcwtool param dump FILE` writes the format") from None
    entries = doc.get("parameters") if isinstance(doc, dict) else None
    if not isinstance(entries, list) or not entries:
        raise ToolError(f"{path}: no \"parameters\" list; `pcwtool param dump FILE` writes the format")
    for k, e in enumerate(entries):
        if not isinstance(e, dict) or ("name" not in e and "index" not in e) or "value" not in e:
            raise ToolError(f"{path}: parameters[{k}] needs \"name\" (or \"index\") and \"value\"")
    return entries


def _load(args, table: Table, session) -> int:
    import math

    from pcwtool.common import choice_name
    from pcwtool.errors import CommandFailed, ToolError, UsageError

    nothing = "nothing was changed"
    entries = _read_load_file(args.file)
    st = session.status(args.timeout)
    if choice_name(st["State"]) != "IDLE":
        raise CommandFailed(f"the controller is {choice_name(st['State'])}: parameters are set "
                            f"only in IDLE; {nothing}", hint="`pcwtool disable` first")
    # 1. everything resolved and inside the controller's ranges before the first SET
    plan: dict[int, float] = {}
    problems: list[str] = []
    for e in entries:
        key = str(e["name"]) if "name" in e and table.names is not None else str(e.get("index", e.get("name")))
        try:
            index = table.resolve(key)
        except UsageError as exc:
            problems.append(str(exc).split(";")[0])
            continue
        name, unit = table.label(index)
        if "index" in e and "name" in e and table.names is not None and int(e["index"]) != index:
            problems.append(f"{name}: index {e['index']} in the file, {index} on this controller "
                            "(another firmware's table? the name is used)")
        try:
            value = float(e["value"])
        except (TypeError, ValueError):
            problems.append(f"{name}: value {e['value']!r} is not a number")
            continue
        lo, hi, _ = table.client.describe(index)
        if not math.isfinite(value) or not lo <= value <= hi:
            u = f" {unit}" if unit else ""
            problems.append(f"{name} = {value:g}{u} is outside {single(lo):g} to {single(hi):g}{u}")
            continue
        if index in plan and not _same_single(plan[index], value):
            problems.append(f"{name} appears twice with different values")
        plan[index] = value
    if problems:
        raise CommandFailed(f"{args.file}: {'; '.join(problems)}; {nothing}")
    current = {i: table.client.get(i) for i in plan}
    todo = [i for i in plan if not _same_single(current[i], plan[i])]
    if args.dry_run:
        print(f"{args.file}: {len(plan)} parameters valid, {len(todo)} would change (dry run)")
        return 0
    # 2. SET what differs; one a cross rule refuses (INVALID_SET) is tried again after the
    # others, as long as each pass gets at least one more in
    done: list[int] = []
    refused: dict[int, Refused] = {}
    pending = todo
    while pending:
        refused = {}
        for i in pending:
            try:
                table.client.set(i, plan[i])
                done.append(i)
            except Refused as exc:
                refused[i] = exc
                if exc.result != "INVALID_SET":
                    break  # refused for good: stop and put back
        hard = any(exc.result != "INVALID_SET" for exc in refused.values())
        if hard or len(refused) == len(pending):
            break
        pending = list(refused)
    if not refused:
        print(f"loaded {len(plan)} parameters from {args.file}: {len(done)} changed, "
              f"{len(plan) - len(done)} already had that value")
        return 0
    # 3. all or nothing: put back what was set, last first
    why = "; ".join(table.refusal(exc, plan[i]) for i, exc in refused.items())
    failed_back = []
    for i in reversed(done):
        try:
            table.client.set(i, current[i])
        except (Refused, ToolError) as exc:
            failed_back.append(f"{table.label(i)[0]} ({exc})")
    if failed_back:
        raise CommandFailed(f"{why}; restoring the previous values failed for: "
                            f"{', '.join(failed_back)}: the controller holds a mix",
                            hint="`pcwtool param list` shows what it holds now")
    raise CommandFailed(f"{why}; {len(done)} already set were restored, {nothing}")


def _run(args: argparse.Namespace) -> int:
    import json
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
        table = Table(client, n, names)
        if args.action == "list":
            rows = [table.row(i, ranges=not args.values_only) for i in range(n)]
            if args.json:
                print(json.dumps(rows))
            else:
                _print_rows(rows, args.values_only)
            return 0
        if args.action == "dump":
            return _dump(args, table, session)
        if args.action == "load":
            return _load(args, table, session)
        index = table.resolve(args.name)
        name, unit = table.label(index)
        try:
            if args.action == "get":
                value = client.get(index)
            else:
                value = client.set(index, args.value)
        except Refused as exc:
            raise CommandFailed(table.refusal(exc, getattr(args, "value", None))) from None
        value = single(value)
        if args.json:
            print(json.dumps({"index": index, "name": name, "value": value, "unit": unit}))
        else:
            print(f"{name} = {value:g} {unit}".rstrip())
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "param", help="list, get, set, dump or load controller parameters",
        description="The parameter service: list (value, range, default of every parameter), get "
        "or set one, by name (when the SIL or core library is built) or index; dump all to a "
        "JSON file and load such a file back, all or nothing. SET is accepted only in IDLE and "
        "validated with the whole set; a refusal (BAD_VALUE with the allowed range, "
        "REJECTED_STATE, INVALID_SET...) exits 1.")
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    actions.required = True
    lst = actions.add_parser("list", help="every parameter with value, min, max, default")
    lst.add_argument("--values-only", action="store_true", help="only the values (faster)")
    add_json_arg(lst, "a list of {index, name, value, min, max, default, unit}")
    get = actions.add_parser("get", help="one parameter's value")
    get.add_argument("name", metavar="NAME|INDEX").completer = _names
    add_json_arg(get, "{index, name, value, unit}")
    st = actions.add_parser("set", help="set one parameter (controller IDLE)")
    st.add_argument("name", metavar="NAME|INDEX").completer = _names
    st.add_argument("value", type=float, metavar="VALUE")
    add_json_arg(st, "{index, name, value, unit} of the value the controller committed")
    dump = actions.add_parser(
        "dump", help="write every parameter (value, range, default, unit) to a JSON file",
        description="Write {\"parameters\": [{index, name, value, min, max, default, unit}...]} "
        "with the protocol and firmware versions; `param load` reads it back. FILE - is stdout.")
    dump.add_argument("file", metavar="FILE")
    load = actions.add_parser(
        "load", help="set the values of a JSON file (as `param dump` writes), all or nothing",
        description="Set every parameter the file names (by name, or by index where the host "
        "has no names) to its value. All or nothing: the controller must be IDLE, every value is "
        "checked against the controller's own range before the first SET, SETs a cross rule "
        "refuses are retried after the others, and if one is still refused the values already "
        "set are put back. Only values that differ are written. FILE - is stdin.")
    load.add_argument("file", metavar="FILE")
    load.add_argument("--dry-run", action="store_true",
                      help="check the file against the controller, set nothing")
    for sp in (lst, get, st, dump, load):
        add_session_args(sp)
        sp.set_defaults(func=_run)
