"""Encode and decode pcw frames with cantools, with the E2E rule and range checks applied.

Every Python encode/decode of the project goes through here (ARCHITECTURE.md):

    msg = encode("HostCommand", {"Command": "ENABLE", "Scheme": "MIFDC",
                                 "Compensation": 1, "TorqueLimits": 1}, counter=3)
    frame = decode(msg)            # raises a ProtocolError subclass on a bad frame
    frame.signals["Command"] == "ENABLE"
"""
from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from typing import Any

import can
from cantools.database.can import Message as DbcMessage
from cantools.database.can import Signal

from pcwproto import e2e, fresh
from pcwproto.dbc import is_session_bound, load_database

E2E_SIGNALS = ("Counter", "CRC")


class ProtocolError(ValueError):
    """A frame or a value the protocol does not allow. ``reason`` names the reject reason
    (the firmware's reject counters use the same names)."""

    reason = "PROTOCOL"


class UnknownMessage(ProtocolError):
    reason = "UNKNOWN_ID"


class BadLength(ProtocolError):
    reason = "BAD_LENGTH"


class BadCrc(ProtocolError):
    reason = "BAD_CRC"


class BadCounter(ProtocolError):
    reason = "BAD_COUNTER"


class OutOfRange(ProtocolError):
    reason = "OUT_OF_RANGE"


@dataclasses.dataclass(frozen=True)
class Frame:
    """A decoded, validated frame. Enum signals are cantools NamedSignalValue objects, which
    compare equal to their name (``frame.signals["State"] == "IDLE"``); ``frame.num("State")``
    gives the number."""

    name: str
    frame_id: int
    signals: dict[str, Any]
    counter: int
    timestamp: float = 0.0
    check: e2e.Check | None = None  # the counter check, when decoded by a Decoder

    def __getitem__(self, key: str) -> Any:
        return self.signals[key]

    def num(self, key: str) -> float | int:
        """The signal's number, also for an enum signal (whose value is a NamedSignalValue)."""
        value = self.signals[key]
        return value.value if hasattr(value, "name") and hasattr(value, "value") else value


def message(name_or_id: str | int) -> DbcMessage:
    """The DBC message by name or frame ID; UnknownMessage if there is none."""
    db = load_database()
    try:
        if isinstance(name_or_id, str):
            return db.get_message_by_name(name_or_id)
        return db.get_message_by_frame_id(name_or_id)
    except KeyError:
        what = name_or_id if isinstance(name_or_id, str) else f"0x{name_or_id:03X}"
        raise UnknownMessage(f"no message {what} in the protocol") from None


@functools.lru_cache(maxsize=None)
def raw_limits(msg_name: str, sig_name: str) -> tuple[float, float]:
    """The raw-value range [lo, hi] of a signal, from its DBC minimum/maximum."""
    sig = message(msg_name).get_signal_by_name(sig_name)
    if sig.is_float:
        lo = -math.inf if sig.minimum is None else sig.minimum
        hi = math.inf if sig.maximum is None else sig.maximum
        return float(lo), float(hi)
    bits_lo = -(1 << (sig.length - 1)) if sig.is_signed else 0
    bits_hi = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    lo = bits_lo if sig.minimum is None else math.ceil(round((sig.minimum - sig.offset) / sig.scale, 6))
    hi = bits_hi if sig.maximum is None else math.floor(round((sig.maximum - sig.offset) / sig.scale, 6))
    return float(max(lo, bits_lo)), float(min(hi, bits_hi))


def _physical(sig: Signal, value: Any) -> float:
    """A number for ``value``: a choice name becomes its raw value."""
    if isinstance(value, str):
        for raw, name in (sig.choices or {}).items():
            if str(name) == value:
                return float(raw) * sig.scale + sig.offset
        names = ", ".join(str(n) for n in (sig.choices or {}).values()) or "none"
        raise OutOfRange(f"{sig.name}: {value!r} is not one of its values ({names})")
    if hasattr(value, "value") and hasattr(value, "name"):  # NamedSignalValue
        return float(value.value) * sig.scale + sig.offset
    try:
        return float(value)
    except (TypeError, ValueError):
        raise OutOfRange(f"{sig.name}: {value!r} is not a number") from None


def check_value(msg: DbcMessage, sig: Signal, value: Any) -> float:
    """Range-check one physical value the way the firmware will (finite, within min/max)."""
    phys = _physical(sig, value)
    if not math.isfinite(phys):
        raise OutOfRange(f"{msg.name}.{sig.name}: {phys} is not finite")
    lo, hi = raw_limits(msg.name, sig.name)
    raw = phys if sig.is_float else round((phys - sig.offset) / sig.scale)
    if not lo <= raw <= hi:
        unit = f" {sig.unit}" if sig.unit else ""
        if not sig.is_float:
            lo, hi = lo * sig.scale + sig.offset, hi * sig.scale + sig.offset
        raise OutOfRange(f"{msg.name}.{sig.name}: {phys:g}{unit} is outside [{lo:g}, {hi:g}]{unit}")
    return phys


def _expected_signals(msg: DbcMessage, values: Mapping[str, Any]) -> list[Signal]:
    """The signals an encode of ``values`` must contain (the page's signals for a multiplexed
    message)."""
    wanted: list[Signal] = []

    def walk(nodes: list) -> None:
        for node in nodes:
            if isinstance(node, str):
                wanted.append(msg.get_signal_by_name(node))
                continue
            for mux_name, pages in node.items():
                mux = msg.get_signal_by_name(mux_name)
                wanted.append(mux)
                if mux_name not in values:
                    return
                page = int(round(_physical(mux, values[mux_name])))
                if page not in pages:
                    raise OutOfRange(f"{msg.name}.{mux_name}: no page {page}")
                walk(pages[page])

    walk(msg.signal_tree)
    return wanted


def encode_data(name: str, signals: Mapping[str, Any], counter: int, *,
                key: fresh.SessionKey | None = None) -> bytes:
    """Payload bytes of message ``name``: range-checked, Counter set, CRC computed.

    With ``key``, ``counter`` is the stream's freshness value in that host session (any 32-bit
    value; its low 4 bits go into Counter) and the CRC is the freshness-bound one (pcwproto.fresh);
    without it the plain E2E CRC (the controller takes such a HostCommand only as an ESTOP).
    """
    msg = message(name)
    if key is not None:
        if not 0 <= int(counter) <= 0xFFFFFFFF:
            raise OutOfRange(f"{name}: freshness value {counter} is not 32 bits")
    elif not 0 <= int(counter) < e2e.COUNTER_MOD:
        raise OutOfRange(f"{name}: counter {counter} is not 0..15")
    for e2e_signal in E2E_SIGNALS:
        if e2e_signal in signals:
            raise ProtocolError(f"{name}: {e2e_signal} is set by encode(), do not pass it")
    expected = _expected_signals(msg, signals)
    expected_names = {s.name for s in expected}
    unknown = sorted(set(signals) - expected_names)
    if unknown:
        raise ProtocolError(f"{name}: no signal(s) {', '.join(unknown)} here "
                            f"(signals: {', '.join(sorted(expected_names - set(E2E_SIGNALS)))})")
    missing = sorted(expected_names - set(signals) - set(E2E_SIGNALS))
    if missing:
        raise ProtocolError(f"{name}: missing signal(s) {', '.join(missing)}")
    physical: dict[str, float] = {}
    for sig in expected:
        if sig.name in E2E_SIGNALS:
            continue
        physical[sig.name] = check_value(msg, sig, signals[sig.name])
    physical["Counter"] = int(counter) & 0x0F
    physical["CRC"] = 0
    data = msg.encode(physical, scaling=True, strict=True, padding=False)
    if key is not None:
        return fresh.fresh_protect(msg.frame_id, data, key, int(counter))
    return e2e.protect(msg.frame_id, data, int(counter))


def encode(name: str, signals: Mapping[str, Any], counter: int, *,
           key: fresh.SessionKey | None = None, timestamp: float = 0.0,
           channel: Any = None) -> can.Message:
    """A python-can Message of ``name`` with ``signals`` (physical values or choice names).

    Raises OutOfRange for a value outside the DBC range, a non-finite value or an unknown choice,
    ProtocolError for missing or unknown signals. Counter and CRC are filled in here (``key``:
    see encode_data).
    """
    msg = message(name)
    data = encode_data(name, signals, counter, key=key)
    return can.Message(arbitration_id=msg.frame_id, is_extended_id=False, data=data,
                       dlc=len(data), timestamp=timestamp, channel=channel)


def decode(frame: can.Message, *, check_crc: bool = True, check_range: bool = True,
           choices: bool = True) -> Frame:
    """Decode and validate a received python-can Message.

    Raises UnknownMessage (unknown or extended ID, remote or error frame), BadLength (DLC differs
    from the DBC), BadCrc, OutOfRange (a raw value outside its signal's range, a non-finite float,
    an unknown multiplexer page). The counter is not judged here: use a Decoder for that.
    The CRC of a session-bound message (the host's, PcwFreshness) covers its session's key, which
    a passive listener does not hold: it is not checked here (a plain-CRC frame, a sessionless
    ESTOP, passes either way); the controller and pcwproto.node check it.
    """
    if frame.is_extended_id or frame.is_remote_frame or frame.is_error_frame:
        raise UnknownMessage(f"0x{frame.arbitration_id:X}: not a protocol frame "
                             "(extended, remote or error frame)")
    msg = message(int(frame.arbitration_id))
    data = bytes(frame.data)
    if len(data) != msg.length or frame.dlc != msg.length:
        raise BadLength(f"{msg.name}: {len(data)} bytes, the protocol has {msg.length}")
    if check_crc and not is_session_bound(msg) and not e2e.verify(msg.frame_id, data):
        raise BadCrc(f"{msg.name}: CRC 0x{data[-1]:02X}, expected "
                     f"0x{e2e.frame_crc(msg.frame_id, data):02X}")
    try:
        raw = msg.decode(data, decode_choices=False, scaling=False)
        values = msg.decode(data, decode_choices=choices, scaling=True)
    except Exception as exc:  # cantools raises DecodeError for an unknown multiplexer value
        raise OutOfRange(f"{msg.name}: {exc}") from None
    if check_range:
        for sig_name, raw_value in raw.items():
            lo, hi = raw_limits(msg.name, sig_name)
            if isinstance(raw_value, float) and not math.isfinite(raw_value):
                raise OutOfRange(f"{msg.name}.{sig_name}: {raw_value} is not finite")
            if not lo <= raw_value <= hi:
                raise OutOfRange(f"{msg.name}.{sig_name}: raw {raw_value} outside [{lo:g}, {hi:g}]")
    return Frame(name=msg.name, frame_id=msg.frame_id, signals=dict(values),
                 counter=data[-2] >> 4, timestamp=float(frame.timestamp or 0.0))


class Decoder:
    """Decode with a CounterReceiver per message, as a receiving node would.

    ``decode()`` raises BadCounter for a rejected counter (repeated, wrong sequence, sync);
    accepted frames carry ``check`` (OK, INITIAL or JUMP). ``jumps`` and ``rejects`` count by
    message name.
    """

    def __init__(self, max_delta: int = 2, sync_count: int = 0, *, check_range: bool = True) -> None:
        self.max_delta = max_delta
        self.sync_count = sync_count
        self.check_range = check_range
        self._rx: dict[int, e2e.CounterReceiver] = {}
        self.jumps: dict[str, int] = {}
        self.rejects: dict[str, int] = {}

    def reset(self) -> None:
        for rx in self._rx.values():
            rx.reset()

    def decode(self, frame: can.Message) -> Frame:
        try:
            decoded = decode(frame, check_range=self.check_range)
        except ProtocolError as exc:
            self.rejects[exc.reason] = self.rejects.get(exc.reason, 0) + 1
            raise
        rx = self._rx.setdefault(decoded.frame_id, e2e.CounterReceiver(self.max_delta, self.sync_count))
        check = rx.check_counter(decoded.counter)
        if not check.accepted:
            self.rejects["BAD_COUNTER"] = self.rejects.get("BAD_COUNTER", 0) + 1
            raise BadCounter(f"{decoded.name}: counter {decoded.counter} {check.name}")
        if check is e2e.Check.JUMP:
            self.jumps[decoded.name] = self.jumps.get(decoded.name, 0) + 1
        return dataclasses.replace(decoded, check=check)
