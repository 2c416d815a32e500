"""Freshness of the host's frames: the host session and the freshness-bound CRC.

The rule (protocol/README.md, "Host session and freshness"), the same in C (protocol/c/pcw_fresh.c):
- The controller draws a BootNonce (24 bits) at every boot and sends it in CtrlSession.
- A host opens a session with HostSession (its own HostNonce, 12 bits, and the BootNonce it saw);
  the controller grants it by sending CtrlSession with a new SessionSeq (16 bits, +1 per session,
  never wrapping within a boot) and the host's nonce.
- The session key is the 52-bit number BootNonce | SessionSeq << 24 | HostNonce << 40, as 7 bytes
  little-endian. Every frame of a message with the DBC attribute PcwFreshness = 1 (the host's
  commands, heartbeat, goals and parameter requests) carries the low 4 bits of its stream's
  freshness value FV (a 32-bit count of that message's frames in the session, from 0) in its
  Counter, and its CRC covers, in order: the ID (2 bytes LE), the key (7 bytes), the FV (4 bytes
  LE), then the payload bytes but the CRC. Neither the key nor the high bits of the FV are on the
  wire: a frame of another session, or of this session but older than its stream's last accepted
  frame, fails the CRC (AUTOSAR E2E's implicit Data ID, SecOC's truncated freshness value).
- The receiver keeps the next expected FV per stream. A frame whose counter is d ahead (0..14) is
  checked against FV = next + d: accepted (d > 0 means d frames were lost, counted), and the next
  expected FV becomes that + 1. Counter next - 1 is checked against FV = next - 1: a duplicate
  (REPEATED). Everything else fails the CRC. The receiver never resynchronises on its own: a new
  session starts every stream at FV 0.
"""
from __future__ import annotations

import dataclasses

from pcwproto import e2e

KEY_LEN = 7
BOOT_NONCE_BITS = 24
SEQ_BITS = 16
HOST_NONCE_BITS = 12
MAX_AHEAD = 14  # counter deltas 0..14 are "ahead"; 15 is the last accepted frame again


@dataclasses.dataclass(frozen=True)
class SessionKey:
    boot_nonce: int
    seq: int
    host_nonce: int

    def __post_init__(self) -> None:
        for name, bits in (("boot_nonce", BOOT_NONCE_BITS), ("seq", SEQ_BITS),
                           ("host_nonce", HOST_NONCE_BITS)):
            v = getattr(self, name)
            if not 0 <= v < (1 << bits):
                raise ValueError(f"{name} {v} does not fit {bits} bits")

    def to_bytes(self) -> bytes:
        value = self.boot_nonce | (self.seq << BOOT_NONCE_BITS) | (
            self.host_nonce << (BOOT_NONCE_BITS + SEQ_BITS))
        return value.to_bytes(KEY_LEN, "little")


def fresh_crc(frame_id: int, key: SessionKey, fv: int, data: bytes | bytearray) -> int:
    """The freshness-bound CRC of a frame (its last byte is not covered)."""
    e2e._check_frame(frame_id, data)
    crc = e2e.crc8_j1850_update(e2e.CRC_INIT, bytes((frame_id & 0xFF, frame_id >> 8)))
    crc = e2e.crc8_j1850_update(crc, key.to_bytes())
    crc = e2e.crc8_j1850_update(crc, (fv & 0xFFFFFFFF).to_bytes(4, "little"))
    return e2e.crc8_j1850_update(crc, bytes(data[:-1])) ^ e2e.CRC_XOROUT


def fresh_protect(frame_id: int, data: bytes | bytearray, key: SessionKey, fv: int) -> bytes:
    """A copy of ``data`` with FV's low 4 bits in the Counter nibble and the bound CRC last."""
    out = bytearray(data)
    e2e._check_frame(frame_id, out)
    out[-2] = (out[-2] & 0x0F) | ((fv & 0x0F) << 4)
    out[-1] = fresh_crc(frame_id, key, fv, out)
    return bytes(out)


class FreshSender:
    """The FV of one sending stream in a session: 0, 1, 2, ..."""

    def __init__(self) -> None:
        self.fv = 0

    def protect(self, frame_id: int, data: bytes, key: SessionKey) -> bytes:
        out = fresh_protect(frame_id, data, key, self.fv)
        self.fv = (self.fv + 1) & 0xFFFFFFFF
        return out


class FreshReceiver:
    """The receiving side of one stream (the same rules as pcw_fresh_rx_check in C)."""

    def __init__(self) -> None:
        self.next_fv = 0
        self.lost = 0

    def check(self, frame_id: int, data: bytes | bytearray, key: SessionKey) -> e2e.Check:
        counter = e2e.frame_counter(data)
        d = (counter - self.next_fv) % e2e.COUNTER_MOD
        if d <= MAX_AHEAD:
            fv = (self.next_fv + d) & 0xFFFFFFFF
            if fresh_crc(frame_id, key, fv, data) == data[-1]:
                self.next_fv = (fv + 1) & 0xFFFFFFFF
                self.lost += d
                return e2e.Check.OK if d == 0 else e2e.Check.JUMP
            return e2e.Check.BAD_CRC
        if self.next_fv > 0 and fresh_crc(frame_id, key, self.next_fv - 1, data) == data[-1]:
            return e2e.Check.REPEATED
        return e2e.Check.BAD_CRC
