"""Smoke test of the vcan set-up: the first test of the HIL suite, so a broken VM fails first."""

from __future__ import annotations

import statistics
import time

import can
import pytest

from conftest import CHANNELS, MODE, slow


def test_vcan_frame_round_trip(bus_factory):
    """A frame sent on vcan0 by one socket is received, bit for bit, by another."""
    tx = bus_factory()
    rx = bus_factory()
    msg = can.Message(arbitration_id=0x123, data=bytes([1, 2, 3, 4, 5, 6, 7, 8]), is_extended_id=False)
    tx.send(msg)
    got = rx.recv(timeout=slow(0.5))
    assert got is not None, f"no frame received on {CHANNELS[0]}"
    assert got.arbitration_id == 0x123
    assert not got.is_extended_id
    assert bytes(got.data) == msg.data
    # The sender does not see its own frame (python-can's default), so test sockets stay quiet.
    assert tx.recv(timeout=0.05) is None


def test_vcan_channels_are_separate(bus_factory):
    """Frames on vcan1 do not leak onto vcan0 (tests that use both rely on it)."""
    if len(CHANNELS) < 2:
        pytest.skip("only one vcan channel set up")
    a0 = bus_factory(CHANNELS[0])
    b1 = bus_factory(CHANNELS[1])
    a1 = bus_factory(CHANNELS[1])
    b1.send(can.Message(arbitration_id=0x7FF, data=b"\x55", is_extended_id=False))
    got = a1.recv(timeout=slow(0.5))
    assert got is not None and got.arbitration_id == 0x7FF
    assert a0.recv(timeout=0.05) is None


def test_vcan_round_trip_time(bus_factory, measure):
    """Measure the python-can round trip (send, echo by a second socket, receive) per frame.

    Reported with the HIL measurements (end of the run, $PCW_VM_OUT/hil-measurements.json);
    the bound only catches a broken set-up (natively it is tens of microseconds, under TCG below a millisecond or two).
    """
    a = bus_factory()
    b = bus_factory()
    n = 200
    samples = []
    for i in range(n):
        t0 = time.perf_counter()
        a.send(can.Message(arbitration_id=0x100, data=i.to_bytes(2, "little"), is_extended_id=False))
        req = b.recv(timeout=slow(0.5))
        assert req is not None
        b.send(can.Message(arbitration_id=0x101, data=req.data, is_extended_id=False))
        rep = a.recv(timeout=slow(0.5))
        assert rep is not None and rep.arbitration_id == 0x101 and bytes(rep.data) == bytes(req.data)
        samples.append(time.perf_counter() - t0)
    med = statistics.median(samples)
    result = {
        "mode": MODE,
        "frames": n,
        "round_trip_median_ms": round(med * 1e3, 4),
        "round_trip_p95_ms": round(sorted(samples)[int(0.95 * n)] * 1e3, 4),
        "round_trip_max_ms": round(max(samples) * 1e3, 4),
    }
    for key in ("round_trip_median_ms", "round_trip_p95_ms", "round_trip_max_ms"):
        measure(f"vcan_{key}", result[key])
    assert med < slow(0.5e-3), f"round trip {med * 1e3:.3f} ms: vcan set-up looks broken"
