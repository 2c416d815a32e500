"""pcw-fw over vcan: bad frames are rejected, counted by reason, and change nothing.

The host's frames are bound to its host session (pcwproto.fresh); the harness's host node opens
it. A few failed frames are tolerated; more than PCW_APP_SUP_MAX_ERR_VALID (2) in the session's
supervision window end the session at once (firmware/app/README.md), and the host opens a new
one.
"""

from __future__ import annotations

import random

import can

import pcwproto
from pcwproto import fresh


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
    # DISABLE with the freshness value of the ENABLE already accepted: a stale/duplicated frame.
    stale = rig.protect("HostCommand", pcwproto.encode_data(
        "HostCommand", {"Command": "DISABLE", "Scheme": "MIFDC", "Compensation": 1,
                        "TorqueLimits": 1}, 0), fv=rig.last_fv("HostCommand"))
    rig.send_raw(stale)
    check_unchanged(rig, "ENABLED", "RejBadCounter", 1)
    # The stream is not locked out: the next frame in sequence is accepted.
    rig.command("DISABLE")
    rig.run_until(lambda r: r.state() == "IDLE", 40)


def test_wrong_length_is_rejected(rig):
    enabled_rig(rig)
    good = pcwproto.encode_data("HostCommand", {"Command": "DISABLE", "Scheme": "MIFDC",
                                                "Compensation": 1, "TorqueLimits": 1}, 0)
    # One byte longer, with a CRC that is right for its length: only the length is wrong.
    longer = rig.protect("HostCommand", good[:-1] + b"\x00" + b"\x00")
    rig.send_raw(longer)
    check_unchanged(rig, "ENABLED", "RejBadLength", 1)


def test_unknown_id_is_rejected(rig):
    enabled_rig(rig)
    rig.send_raw(raw(0x555, bytes(8)))
    check_unchanged(rig, "ENABLED", "RejUnknownId", 1)


def test_out_of_range_command_is_rejected(rig):
    enabled_rig(rig)
    # Command 9 fits the 4 bits but not the value table (0..6); CRC and freshness valid.
    rig.send_raw(rig.protect("HostCommand", bytes([0x09 | (1 << 4), 0, 0])))
    check_unchanged(rig, "ENABLED", "RejOutOfRange", 1)


def test_command_not_allowed_in_state_is_rejected(rig):
    enabled_rig(rig)
    rig.command("CLEAR_FAULT")  # only in FAULT/ESTOP
    check_unchanged(rig, "ENABLED", "RejNotAllowed", 1)


def test_corrupted_crc_never_moves_the_robot(rig):
    """ENABLE and move goals with corrupted CRCs, many of them: never a nonzero torque on the
    bus, never a state change; every one counted. Every third failed frame in the session's
    window ends the session (the host opens a new one); the failed frames are BAD_CRC while a
    session is usable and NO_SESSION in between. A valid ENABLE after them works (the frames
    themselves were fine apart from the CRC)."""
    rng = random.Random(3)
    rig.boot()
    start = rig.tick
    n = 0
    for k in range(24):
        name = "HostCommand" if k % 2 == 0 else "HostMoveGoal"
        if rig.key is None:
            rig.wait_session()
        if name == "HostCommand":
            msg = rig.command("ENABLE")
        else:
            msg = rig.send(name, {"X": 1.0, "Y": 0.5, "Theta": 0.3, "Duration": 0.0})
        # Flip 1..3 random bits anywhere in the payload but keep the old CRC (or flip CRC bits).
        for _ in range(rng.randint(1, 3)):
            bit = rng.randrange(8 * len(msg.data))
            msg.data[bit // 8] ^= 1 << (bit % 8)
        if fresh.fresh_crc(msg.arbitration_id, rig.key, rig.last_fv(name),
                           bytes(msg.data)) == msg.data[-1]:
            msg.data[-1] ^= 0x80  # a flip pattern that kept the CRC valid: corrupt it for sure
        n += 1
        rig.step(3)
    rig.step(30)
    assert rig.max_abs_torque(start) == 0.0
    assert all(s.frame["State"] == "IDLE" for s in rig.frames("CtrlStatus", start))
    diag = rig.fresh_diag()
    assert diag["RejBadCrc"] + diag["RejNoSession"] == n, diag
    assert diag["RejBadCrc"] >= 3, diag
    sup = rig.fresh_page("SUPERVISION")
    assert int(sup["Masquerades"]) >= 1 and str(sup["FaultCheck"]) == "CRC", sup.signals
    assert rig.sessions_opened >= 2
    # Positive control: the same ENABLE with its CRC intact enables (in the host's new session).
    rig.wait_session()
    rig.enable()
