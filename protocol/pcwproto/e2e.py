"""End-to-end protection of the pcw protocol: CRC-8/SAE-J1850 and the 4-bit alive counter.

The rule (protocol/README.md), the same for every frame:
- the CRC is the last payload byte;
- the Counter is the 4 bits just before it (the high nibble of byte ``len - 2``);
- CRC = CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF, not reflected) over the 11-bit ID
  as two bytes little-endian, then every payload byte except the CRC byte.

This mirrors protocol/c/pcw_e2e.[ch]; tests check that both agree.
"""
from __future__ import annotations

import enum

CRC_POLY = 0x1D
CRC_INIT = 0xFF
CRC_XOROUT = 0xFF
COUNTER_MOD = 16
MIN_LEN = 2
MAX_LEN = 8
MAX_ID = 0x7FF


def _make_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ CRC_POLY) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_TABLE = _make_table()


def crc8_j1850_update(crc: int, data: bytes | bytearray | memoryview) -> int:
    """Chain the CRC over ``data`` without init/final XOR (start with CRC_INIT)."""
    for byte in bytes(data):
        crc = _TABLE[crc ^ byte]
    return crc


def crc8_j1850(data: bytes | bytearray | memoryview) -> int:
    """CRC-8/SAE-J1850 of ``data``; ``crc8_j1850(b"123456789") == 0x4B``."""
    return crc8_j1850_update(CRC_INIT, data) ^ CRC_XOROUT


def _check_frame(frame_id: int, data: bytes | bytearray) -> None:
    if not 0 <= frame_id <= MAX_ID:
        raise ValueError(f"E2E covers 11-bit IDs only, got 0x{frame_id:X}")
    if not MIN_LEN <= len(data) <= MAX_LEN:
        raise ValueError(f"E2E frames have {MIN_LEN}..{MAX_LEN} bytes, got {len(data)}")


def frame_crc(frame_id: int, data: bytes | bytearray) -> int:
    """The protocol CRC of a frame: over the ID (2 bytes LE) and data[:-1] (the CRC byte is not)."""
    _check_frame(frame_id, data)
    crc = crc8_j1850_update(CRC_INIT, bytes((frame_id & 0xFF, frame_id >> 8)))
    return crc8_j1850_update(crc, bytes(data[:-1])) ^ CRC_XOROUT


def frame_counter(data: bytes | bytearray) -> int:
    """The Counter nibble of a frame."""
    _check_frame(0, data)
    return data[-2] >> 4


def protect(frame_id: int, data: bytes | bytearray, counter: int) -> bytes:
    """A copy of ``data`` with ``counter`` in the Counter nibble and the CRC in the last byte."""
    if not 0 <= counter < COUNTER_MOD:
        raise ValueError(f"counter must be 0..15, got {counter}")
    out = bytearray(data)
    _check_frame(frame_id, out)
    out[-2] = (out[-2] & 0x0F) | (counter << 4)
    out[-1] = frame_crc(frame_id, out)
    return bytes(out)


def verify(frame_id: int, data: bytes | bytearray) -> bool:
    """Whether the last byte of ``data`` holds the frame's CRC."""
    return frame_crc(frame_id, data) == data[-1]


class Check(enum.IntEnum):
    """Receive check result; the values equal pcw_e2e_check_t of the C helper."""

    OK = 0               # counter advanced by exactly 1
    INITIAL = 1          # first frame after init/reset: accepted
    JUMP = 2             # advanced by 2..max_delta (frames lost): accepted, count it
    REPEATED = 3         # same counter again (stale or duplicated): rejected
    WRONG_SEQUENCE = 4   # advanced by more than max_delta: rejected, receiver resyncs
    SYNC = 5             # in sequence but still resynchronising: rejected
    BAD_CRC = 6          # CRC mismatch: rejected, state unchanged

    @property
    def accepted(self) -> bool:
        return self in (Check.OK, Check.INITIAL, Check.JUMP)


class CounterReceiver:
    """AUTOSAR-E2E-style alive-counter check of one message stream (same rules as pcw_e2e.c).

    ``max_delta`` is the largest accepted counter delta (1 = no lost frame tolerated, 3 = up to
    two lost frames). After a wrong sequence the receiver adopts the new counter, so the sender is
    accepted again with its next frame, after ``sync_count`` further in-sequence frames.
    """

    def __init__(self, max_delta: int = 2, sync_count: int = 0) -> None:
        if not 1 <= max_delta < COUNTER_MOD:
            raise ValueError(f"max_delta must be 1..15, got {max_delta}")
        if not 0 <= sync_count < COUNTER_MOD:
            raise ValueError(f"sync_count must be 0..15, got {sync_count}")
        self.max_delta = max_delta
        self.sync_count = sync_count
        self.reset()

    def reset(self) -> None:
        """Forget the reference: the next frame is INITIAL."""
        self.last: int | None = None
        self._sync_left = 0

    def check_counter(self, counter: int) -> Check:
        if not 0 <= counter < COUNTER_MOD:
            raise ValueError(f"counter must be 0..15, got {counter}")
        if self.last is None:
            self.last = counter
            self._sync_left = 0
            return Check.INITIAL
        delta = (counter - self.last) % COUNTER_MOD
        if delta == 0:
            return Check.REPEATED
        self.last = counter
        if delta > self.max_delta:
            self._sync_left = self.sync_count
            return Check.WRONG_SEQUENCE
        if self._sync_left > 0:
            self._sync_left = self._sync_left - 1 if delta == 1 else self.sync_count
            return Check.SYNC
        return Check.OK if delta == 1 else Check.JUMP

    def check_frame(self, frame_id: int, data: bytes | bytearray) -> Check:
        """CRC first (a bad CRC leaves the state alone), then the counter."""
        if not verify(frame_id, data):
            return Check.BAD_CRC
        return self.check_counter(frame_counter(data))


class CounterSender:
    """The counter of one sending stream: 0, 1, ..., 15, 0, ..."""

    def __init__(self, start: int = 0) -> None:
        if not 0 <= start < COUNTER_MOD:
            raise ValueError(f"start must be 0..15, got {start}")
        self.counter = start

    def next(self) -> int:
        value = self.counter
        self.counter = (self.counter + 1) % COUNTER_MOD
        return value
