"""Worst-case CAN bus load of the protocol, from the DBC's cycle times.

Classic CAN 2.0A (11-bit ID), n data bytes, worst-case bit stuffing (Davis, Burns, Bril, Lukkien,
"Controller Area Network (CAN) schedulability analysis: refuted, revisited and revised", 2007):

    bits = 8n + 44 + floor((34 + 8n - 1) / 4)   plus 3 bits of interframe space

CAN FD (ISO 11898-1:2015, base format, bit-rate switch on): the arbitration phase (SOF, ID, RRS,
IDE, FDF, res, BRS = 17 bits) and the tail (CRC delimiter... ACK, ACK delimiter, EOF, IFS = 12 bits)
run at the nominal bit rate, the rest (ESI, DLC, data, stuff-bit count, CRC-17 for up to 16 bytes
or CRC-21 above, and the fixed stuff bits of the CRC field) at the data bit rate. Dynamic stuffing
covers SOF .. the end of the data field; its worst case floor((L - 1) / 4) is charged to the
nominal phase for the 17 arbitration bits (4 bits) and to the data phase for the rest.

What is counted (the worst case, not an average):
- cyclic messages at their GenMsgCycleTime;
- the messages with PcwControlCycle = 1 (torque commands and drive states) once per control period;
- spontaneous messages (commands, goals, parameter service) once per GenMsgDelayTime, their
  shortest allowed gap;
- SimTick (sender SIM) only with include_sim: it exists on simulated buses only.
"""
from __future__ import annotations

import dataclasses
import math

from cantools.database.can import Database, Message

from pcwproto.dbc import is_control_cycle, load_database, min_interval_ms, send_type

FD_DLC_SIZES = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
DEFAULT_BITRATE = 1_000_000
DEFAULT_DATA_BITRATE = 5_000_000
DEFAULT_CONTROL_RATE_HZ = 500.0
LOAD_BUDGET = 0.5  # the project's ceiling for the worst case (issue 3)


def classic_frame_bits(n: int) -> int:
    """Worst-case bits of a classic CAN frame with an 11-bit ID and n data bytes, with the 3-bit
    interframe space."""
    if not 0 <= n <= 8:
        raise ValueError(f"classic CAN carries 0..8 bytes, got {n}")
    return 8 * n + 44 + (34 + 8 * n - 1) // 4 + 3


def fd_payload_size(n: int) -> int:
    """The CAN FD frame size that carries n bytes (the next valid DLC size)."""
    for size in FD_DLC_SIZES:
        if size >= n:
            return size
    raise ValueError(f"CAN FD carries at most 64 bytes, got {n}")


def fd_frame_bits(n: int) -> tuple[int, int]:
    """Worst-case (nominal-phase bits, data-phase bits) of a CAN FD frame (11-bit ID, BRS) with
    n data bytes, including the interframe space."""
    size = fd_payload_size(n)
    arbitration = 17                      # SOF, 11-bit ID, RRS, IDE, FDF, res, BRS
    tail = 1 + 1 + 7 + 3                  # ACK slot, ACK delimiter, EOF, IFS
    crc = 17 if size <= 16 else 21
    sbc = 4                               # stuff-bit count: 3 Gray-coded bits + parity
    fixed_stuff = 1 + (sbc + crc) // 4    # one before the SBC, then one after every 4 bits
    stuffed = arbitration + 1 + 4 + 8 * size  # SOF .. end of data (ESI, DLC, data)
    dynamic = (stuffed - 1) // 4
    dynamic_nominal = min(dynamic, (arbitration - 1) // 4)
    dynamic_data = dynamic - dynamic_nominal
    crc_delimiter = 1  # the bit rate switches back at its sample point: charged to the data phase
    nominal = arbitration + dynamic_nominal + tail
    data = 1 + 4 + 8 * size + dynamic_data + sbc + crc + fixed_stuff + crc_delimiter
    return nominal, data


def frame_time_s(n: int, bitrate: float, fd: bool = False, data_bitrate: float | None = None) -> float:
    """Worst-case time a frame of n bytes occupies the bus."""
    if not fd:
        return classic_frame_bits(n) / bitrate
    nominal, data = fd_frame_bits(n)
    return nominal / bitrate + data / (data_bitrate or bitrate)


@dataclasses.dataclass(frozen=True)
class Row:
    name: str
    frame_id: int
    sender: str
    length: int
    kind: str            # "control", "cyclic", "event", "sim"
    period_s: float      # the worst-case period counted
    frame_time_s: float
    load: float          # fraction of the bus

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.period_s


@dataclasses.dataclass(frozen=True)
class BusLoad:
    rows: tuple[Row, ...]
    bitrate: float
    control_rate_hz: float
    fd: bool
    data_bitrate: float | None

    @property
    def total(self) -> float:
        return sum(r.load for r in self.rows)

    def by_kind(self, kind: str) -> float:
        return sum(r.load for r in self.rows if r.kind == kind)


def _period_and_kind(msg: Message, control_period_s: float) -> tuple[float, str] | None:
    sim = "SIM" in msg.senders
    if is_control_cycle(msg):
        return control_period_s, "sim" if sim else "control"
    if send_type(msg) == "Spontaneous":
        gap = min_interval_ms(msg)
        if gap <= 0:
            raise ValueError(f"{msg.name}: spontaneous without GenMsgDelayTime: no worst case")
        return gap / 1000.0, "event"
    if not msg.cycle_time:
        raise ValueError(f"{msg.name}: cyclic without GenMsgCycleTime")
    return msg.cycle_time / 1000.0, "sim" if sim else "cyclic"


def bus_load(control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ, bitrate: float = DEFAULT_BITRATE, *,
             fd: bool = False, data_bitrate: float | None = None, include_sim: bool = False,
             db: Database | None = None) -> BusLoad:
    """The worst-case load of every message of the DBC and the total."""
    if control_rate_hz <= 0 or bitrate <= 0 or (data_bitrate is not None and data_bitrate <= 0):
        raise ValueError("rates must be positive")
    if fd and data_bitrate is None:
        data_bitrate = DEFAULT_DATA_BITRATE
    db = db or load_database()
    rows = []
    for msg in sorted(db.messages, key=lambda m: m.frame_id):
        period, kind = _period_and_kind(msg, 1.0 / control_rate_hz)
        if kind == "sim" and not include_sim:
            continue
        t = frame_time_s(msg.length, bitrate, fd, data_bitrate)
        rows.append(Row(msg.name, msg.frame_id, ",".join(msg.senders), msg.length, kind, period, t,
                        t / period))
    return BusLoad(tuple(rows), bitrate, control_rate_hz, fd, data_bitrate if fd else None)


def max_control_rate(bitrate: float = DEFAULT_BITRATE, *, budget: float = LOAD_BUDGET, fd: bool = False,
                     data_bitrate: float | None = None, include_sim: bool = False,
                     db: Database | None = None) -> float:
    """The highest control rate (Hz) whose worst-case total load stays within ``budget``.

    The load is affine in the control rate f: total(f) = f * C + R, with C the bus time of one
    control cycle's frames and R the load of the rest, so f_max = (budget - R) / C.
    """
    at_1hz = bus_load(1.0, bitrate, fd=fd, data_bitrate=data_bitrate, include_sim=include_sim, db=db)
    per_cycle = sum(r.frame_time_s for r in at_1hz.rows if r.kind in ("control", "sim")
                    and r.period_s == 1.0)
    rest = sum(r.load for r in at_1hz.rows if not (r.kind in ("control", "sim") and r.period_s == 1.0))
    if per_cycle <= 0:
        return math.inf
    return max(0.0, (budget - rest) / per_cycle)
