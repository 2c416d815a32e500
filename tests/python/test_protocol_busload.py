"""Worst-case bus load from the DBC: the frame-length models and the project's budget."""
from __future__ import annotations

import math

import pytest

import pcwproto
from pcwproto import busload


def test_classic_frame_bits_formula():
    # 8n + 44 + floor((34 + 8n - 1) / 4) + 3 IFS: the textbook worst cases (Davis et al. 2007).
    assert busload.classic_frame_bits(0) == 44 + 8 + 3
    assert busload.classic_frame_bits(8) == 64 + 44 + 24 + 3 == 135
    assert [busload.classic_frame_bits(n) for n in range(9)] == [
        8 * n + 44 + (34 + 8 * n - 1) // 4 + 3 for n in range(9)]
    with pytest.raises(ValueError):
        busload.classic_frame_bits(9)


def test_fd_frame_model():
    nominal, data = busload.fd_frame_bits(8)
    assert nominal == 17 + 4 + 12
    # ESI+DLC 5, data 64, dynamic stuff 21-4, SBC 4, CRC-17, 6 fixed stuff bits, CRC delimiter.
    assert data == 5 + 64 + 17 + 4 + 17 + 6 + 1
    _, data16 = busload.fd_frame_bits(16)
    _, data20 = busload.fd_frame_bits(20)
    assert data20 - data16 == 32 + (8 * 4) // 4 + 4 + 1  # 4 more bytes, their stuff bits, CRC-21
    assert busload.fd_payload_size(9) == 12 and busload.fd_payload_size(64) == 64
    # Same bit rate in both phases: FD is never shorter than... its own bit count.
    assert math.isclose(busload.frame_time_s(8, 1e6, fd=True, data_bitrate=1e6), (nominal + data) / 1e6)
    # With a faster data phase an 8-byte frame takes less than the classic one.
    assert busload.frame_time_s(8, 1e6, fd=True, data_bitrate=5e6) < busload.frame_time_s(8, 1e6)


def test_default_budget_classic_500hz_1mbit():
    bl = pcwproto.bus_load(500.0, 1_000_000)
    assert bl.total <= 0.50, bl.total
    names = {r.name for r in bl.rows}
    assert "SimTick" not in names and "DriveCmd12" in names
    drive = [r for r in bl.rows if r.kind == "control"]
    assert len(drive) == 6 and all(math.isclose(r.period_s, 0.002) for r in drive)
    assert math.isclose(bl.by_kind("control"), 6 * 135 / 1e6 / 0.002)
    # Hand count of the rest: 5 telemetry + diag at 20 ms, status and heartbeat at 50 ms,
    # CtrlSession at 100 ms, CtrlInfo at 1 s, events at their minimum gaps (HostSession's 6
    # bytes: 115 bits at 50 ms).
    rest = (6 * 135 / 0.020 + 135 / 0.050 + 75 / 0.050 + 135 / 0.100 + 135 / 1.0
            + 85 / 0.050 + 135 / 0.050 + 2 * 135 / 0.020 + 115 / 0.050) / 1e6
    assert math.isclose(bl.total - bl.by_kind("control"), rest)
    with_sim = pcwproto.bus_load(500.0, 1_000_000, include_sim=True)
    assert with_sim.total > bl.total


def test_max_control_rate_is_where_the_budget_is_hit():
    for fd in (False, True):
        f = pcwproto.max_control_rate(1_000_000, fd=fd)
        assert math.isclose(pcwproto.bus_load(f, 1_000_000, fd=fd).total, busload.LOAD_BUDGET)
        assert pcwproto.bus_load(f * 1.01, 1_000_000, fd=fd).total > busload.LOAD_BUDGET
    classic = pcwproto.max_control_rate(1_000_000)
    fd = pcwproto.max_control_rate(1_000_000, fd=True, data_bitrate=5_000_000)
    assert 500 <= classic < fd
    assert pcwproto.max_control_rate(1_000_000, budget=1.0) > 2 * classic
