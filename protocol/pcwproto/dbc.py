"""The one DBC of the project, loaded once."""
from __future__ import annotations

import functools
from pathlib import Path

import cantools
from cantools.database.can import Database, Message

# protocol/pcwproto/ -> protocol/pcw.dbc
DBC_PATH = Path(__file__).resolve().parent.parent / "pcw.dbc"


@functools.lru_cache(maxsize=None)
def load_database(path: str | None = None) -> Database:
    """The parsed DBC (cached). ``path`` overrides protocol/pcw.dbc (tests of other DBCs)."""
    db = cantools.database.load_file(str(path or DBC_PATH), strict=True)
    _check_e2e_layout(db)
    return db


def _check_e2e_layout(db: Database) -> None:
    """Every message must carry Counter and CRC where the E2E rule says (last 12 bits)."""
    for msg in db.messages:
        n = msg.length
        try:
            crc = msg.get_signal_by_name("CRC")
            counter = msg.get_signal_by_name("Counter")
        except KeyError as exc:
            raise ValueError(f"{msg.name}: no Counter/CRC signal") from exc
        if crc.byte_order != "little_endian" or crc.start != 8 * (n - 1) or crc.length != 8:
            raise ValueError(f"{msg.name}: CRC must be the last byte")
        if counter.byte_order != "little_endian" or counter.start != 8 * n - 12 or counter.length != 4:
            raise ValueError(f"{msg.name}: Counter must be the 4 bits before the CRC")


def protocol_version(db: Database | None = None) -> int:
    """The DBC's PcwProtocolVersion (what CtrlInfo.ProtocolVersion of a matching firmware says)."""
    db = db or load_database()
    return int(db.dbc.attributes["PcwProtocolVersion"].value)


def message_attribute(msg: Message, name: str, default: int | str | None = None):
    """A message's DBC attribute value, falling back to the attribute's default."""
    attrs = msg.dbc.attributes if msg.dbc else {}
    if name in attrs:
        return attrs[name].value
    return default


def send_type(msg: Message) -> str:
    """"Cyclic" or "Spontaneous" (GenMsgSendType; the DBC stores the enum's index)."""
    value = message_attribute(msg, "GenMsgSendType", "Cyclic")
    if isinstance(value, int):
        return str(msg.dbc.attributes["GenMsgSendType"].definition.choices[value])
    return str(value)


def is_control_cycle(msg: Message) -> bool:
    """Whether the message is sent once per control period (PcwControlCycle = 1)."""
    return int(message_attribute(msg, "PcwControlCycle", 0) or 0) == 1


def min_interval_ms(msg: Message) -> int:
    """Spontaneous messages: the smallest gap between two of them (GenMsgDelayTime)."""
    return int(message_attribute(msg, "GenMsgDelayTime", 0) or 0)


# ---- the wire numbers for Python: always read from the DBC, never typed again ------------

def _msg(name_or_msg: str | Message) -> Message:
    return load_database().get_message_by_name(name_or_msg) if isinstance(name_or_msg, str) \
        else name_or_msg


def cycle_s(name: str | Message) -> float:
    """A cyclic message's period (GenMsgCycleTime) in seconds; 0 for event messages."""
    msg = _msg(name)
    if send_type(msg) == "Spontaneous":
        return 0.0
    return float(msg.cycle_time or 0) / 1000.0


def min_gap_s(name: str | Message) -> float:
    """An event message's smallest allowed gap (GenMsgDelayTime) in seconds; 0 for cyclic ones."""
    msg = _msg(name)
    return min_interval_ms(msg) / 1000.0 if send_type(msg) == "Spontaneous" else 0.0


def control_period_s() -> float:
    """The default control period: the cycle of the once-per-control-period messages."""
    periods = {cycle_s(m) for m in load_database().messages if is_control_cycle(m)}
    if len(periods) != 1:
        raise ValueError(f"the control-cycle messages disagree on their period: {sorted(periods)}")
    return periods.pop()


def signal_scale(msg_name: str, sig_name: str) -> float:
    """A signal's resolution (DBC factor)."""
    return float(_msg(msg_name).get_signal_by_name(sig_name).scale)


def signal_max(msg_name: str, sig_name: str) -> float:
    """A signal's largest physical value (DBC maximum)."""
    return float(_msg(msg_name).get_signal_by_name(sig_name).maximum)


def mux_pages(msg_name: str, mux_name: str = "Page") -> dict[int, str]:
    """The pages of a multiplexed message: value -> name."""
    sig = _msg(msg_name).get_signal_by_name(mux_name)
    return {int(k): str(v) for k, v in (sig.choices or {}).items()}
