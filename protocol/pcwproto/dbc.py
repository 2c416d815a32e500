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
