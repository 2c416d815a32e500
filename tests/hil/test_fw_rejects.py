"""pcw-fw over vcan: bad frames are rejected, counted by reason, and change nothing."""

from __future__ import annotations

import random

import can

import pcwproto


def raw(frame_id: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=frame_id, data=data, dlc=len(data), is_extended_id=False)


def enabled_rig(rig):
    rig.boot()
    rig.enable()
    before = rig.fresh_diag()
    assert before["RejTotal"] == 0, before
    return before


def check_unchanged(rig, state: str, reason: str, n: int) -> None:
    st = rig.fresh_status()
    assert st["State"] == state, rig.status_summary()
    assert st["RxRejects"] == n, rig.status_summary()
    diag = rig.fresh_diag()
    assert diag[reason] == n, diag
    assert diag["RejTotal"] == n, diag


def test_bad_crc_is_rejected(rig):
    enabled_rig(rig)
    msg = rig.command("DISABLE")
    msg.data[-1] ^= 0x01
    check_unchanged(rig, "ENABLED", "RejBadCrc", 1)


def test_repeated_counter_is_rejected(rig):
    enabled_rig(rig)
    enable = [m for _, m in rig.host_sent if m.arbitration_id == 0x010][-1]
    # DISABLE with the counter of the ENABLE already accepted: a stale/duplicated frame.
    stale = pcwproto.encode("HostCommand", {"Command": "DISABLE", "Scheme": "MIFDC",
                                            "Compensation": 1, "TorqueLimits": 1},
                            counter=pcwproto.frame_counter(bytes(enable.data)))
    rig.send_raw(stale)
    check_unchanged(rig, "ENABLED", "RejBadCounter", 1)
    # The stream is not locked out: the next counter in sequence is accepted.
    rig.command("DISABLE")
    rig.run_until(lambda r: r.state() == "IDLE", 40)


def test_wrong_length_is_rejected(rig):
    enabled_rig(rig)
    good = pcwproto.encode_data("HostCommand", {"Command": "DISABLE", "Scheme": "MIFDC",
                                                "Compensation": 1, "TorqueLimits": 1},
                                rig.next_counter("HostCommand"))
    # One byte longer, with a CRC that is right for its length: only the length is wrong.
    longer = pcwproto.protect(0x010, good[:-1] + b"\x00" + b"\x00", pcwproto.frame_counter(good))
    rig.send_raw(raw(0x010, longer))
    check_unchanged(rig, "ENABLED", "RejBadLength", 1)


def test_unknown_id_is_rejected(rig):
    enabled_rig(rig)
    rig.send_raw(raw(0x555, bytes(8)))
    check_unchanged(rig, "ENABLED", "RejUnknownId", 1)


def test_out_of_range_command_is_rejected(rig):
    enabled_rig(rig)
    counter = rig.next_counter("HostCommand")
    # Command 9 fits the 4 bits but not the value table (0..5); CRC and counter valid.
    data = pcwproto.protect(0x010, bytes([0x09 | (1 << 4), counter << 4, 0]), counter)
    rig.send_raw(raw(0x010, data))
    check_unchanged(rig, "ENABLED", "RejOutOfRange", 1)


def test_command_not_allowed_in_state_is_rejected(rig):
    enabled_rig(rig)
    rig.command("CLEAR_FAULT")  # only in FAULT/ESTOP
    check_unchanged(rig, "ENABLED", "RejNotAllowed", 1)


def test_corrupted_crc_never_moves_the_robot(rig):
    """ENABLE and move goals with corrupted CRCs, many of them: never a nonzero torque on the
    bus, never a state change; every one counted. A valid ENABLE after them works (the frames
    themselves were fine apart from the CRC)."""
    rng = random.Random(3)
    rig.boot()
    start = rig.tick
    n = 0
    for k in range(24):
        name = "HostCommand" if k % 2 == 0 else "HostMoveGoal"
        if name == "HostCommand":
            msg = rig.command("ENABLE")
        else:
            msg = rig.send(name, {"X": 1.0, "Y": 0.5, "Theta": 0.3, "Duration": 0.0})
        # Flip 1..3 random bits anywhere in the payload but keep the old CRC (or flip CRC bits).
        for _ in range(rng.randint(1, 3)):
            bit = rng.randrange(8 * len(msg.data))
            msg.data[bit // 8] ^= 1 << (bit % 8)
        if pcwproto.verify(msg.arbitration_id, bytes(msg.data)):
            msg.data[-1] ^= 0x80  # a flip pattern that kept the CRC valid: corrupt it for sure
        n += 1
        rig.step(3)
    rig.step(30)
    assert rig.max_abs_torque(start) == 0.0
    assert all(s.frame["State"] == "IDLE" for s in rig.frames("CtrlStatus", start))
    diag = rig.fresh_diag()
    assert diag["RejBadCrc"] == n, diag
    # Positive control: the same ENABLE with its CRC intact enables.
    rig.enable()
