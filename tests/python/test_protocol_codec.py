"""pcwproto: the DBC's contract names and rules, validated encode/decode, the Decoder's counters."""
from __future__ import annotations

import math

import can
import pytest

import pcwproto
from pcwproto import e2e

DB = pcwproto.load_database()


def test_contract_names_of_issue_3():
    """External tools rely on these names (issue 3); renaming them breaks them."""
    want = {
        "HostHeartbeat": {"Counter", "CRC"},
        "HostCommand": {"Command", "Scheme", "Compensation", "TorqueLimits", "Counter", "CRC"},
        "HostMoveGoal": {"X", "Y", "Theta", "Duration", "Counter", "CRC"},
        "CtrlStatus": {"State", "FaultCode", "LimitedJoints", "SlipWheels", "RxRejects", "Counter"},
        "CtrlPose": {"X", "Y", "Theta"},
    }
    for name, signals in want.items():
        have = {s.name for s in DB.get_message_by_name(name).signals}
        assert signals <= have, (name, signals - have)
    choices = lambda m, s: {str(v) for v in DB.get_message_by_name(m).get_signal_by_name(s).choices.values()}
    assert {"ENABLE", "DISABLE", "ESTOP", "CLEAR_FAULT", "RESET_POSE"} <= choices("HostCommand", "Command")
    assert {"MTN", "MIFDC", "MIFDC_EQ28"} == choices("HostCommand", "Scheme")
    assert {"BOOT", "IDLE", "ENABLED", "MOVING", "STOPPING", "FAULT", "ESTOP"} == choices("CtrlStatus", "State")
    assert DB.get_message_by_name("CtrlStatus").get_signal_by_name("LimitedJoints").length == 8
    assert DB.get_message_by_name("CtrlStatus").get_signal_by_name("SlipWheels").length == 4


def test_dbc_rules():
    """11-bit IDs, classic lengths, cycle times on cyclic messages, units/ranges everywhere,
    value tables on enums, E2E layout on every frame (checked at load)."""
    nodes = {n.name for n in DB.nodes}
    assert nodes == {"HOST", "CTRL", "DRV1", "DRV2", "DRV3", "DRV4", "SIM"}
    for msg in DB.messages:
        assert not msg.is_extended_frame and msg.frame_id <= 0x7FF and msg.length <= 8
        if pcwproto.dbc.send_type(msg) == "Cyclic":
            assert msg.cycle_time and msg.cycle_time > 0, msg.name
        else:
            assert pcwproto.dbc.min_interval_ms(msg) > 0, msg.name
        for sig in msg.signals:
            assert sig.minimum is not None and sig.maximum is not None, (msg.name, sig.name)
            if sig.scale != 1 and sig.name != "Delivered":  # Delivered is a fraction
                assert sig.unit, (msg.name, sig.name)  # a scaled quantity has a unit
        assert msg.get_signal_by_name("CRC").start % 8 == 0  # byte-aligned
    for m in ("DriveCmd12", "DriveCmd34"):
        torques = [s for s in DB.get_message_by_name(m).signals if s.name.startswith("Torque")]
        assert len(torques) == 4 and all(s.length == 13 and s.scale == 0.005 for s in torques)
    drive = DB.get_message_by_name("Drive1State")
    assert drive.get_signal_by_name("SteerVel").maximum >= 50.0  # phi_dot reaches tens of rad/s
    assert {"OK", "FAULT", "DISABLED"} <= {str(v) for v in drive.get_signal_by_name("DriveStatus").choices.values()}
    assert DB.get_message_by_name("HostParamRequest").get_signal_by_name("Value").is_float


def test_encode_sets_counter_and_crc_and_decodes():
    msg = pcwproto.encode("HostMoveGoal", {"X": 2.0, "Y": 1.0, "Theta": 0.0, "Duration": 0}, counter=9)
    assert isinstance(msg, can.Message) and not msg.is_extended_id and msg.arbitration_id == 0x090
    assert pcwproto.frame_counter(msg.data) == 9 and pcwproto.verify(0x090, msg.data)
    frame = pcwproto.decode(msg)
    assert frame.name == "HostMoveGoal" and frame.counter == 9
    assert math.isclose(frame["X"], 2.0) and math.isclose(frame["Y"], 1.0)


@pytest.mark.parametrize("name,signals,match", [
    ("HostMoveGoal", {"X": 16.5, "Y": 0, "Theta": 0, "Duration": 0}, "outside"),
    ("HostMoveGoal", {"X": math.nan, "Y": 0, "Theta": 0, "Duration": 0}, "not finite"),
    ("HostMoveGoal", {"X": 0, "Y": 0, "Theta": 0, "Duration": -0.1}, "outside"),
    ("HostCommand", {"Command": "FLY", "Scheme": "MTN", "Compensation": 0, "TorqueLimits": 0}, "FLY"),
    ("HostCommand", {"Command": 7, "Scheme": "MTN", "Compensation": 0, "TorqueLimits": 0}, "outside"),
    ("HostParamRequest", {"Op": "SET", "Field": "VALUE", "Index": 0, "Value": math.inf}, "finite"),
])
def test_encode_range_checks(name, signals, match):
    with pytest.raises(pcwproto.OutOfRange, match=match):
        pcwproto.encode(name, signals, counter=0)


def test_encode_signal_set_errors():
    with pytest.raises(pcwproto.ProtocolError, match="missing"):
        pcwproto.encode("HostMoveGoal", {"X": 0, "Y": 0, "Theta": 0}, counter=0)
    with pytest.raises(pcwproto.ProtocolError, match="no signal"):
        pcwproto.encode("HostHeartbeat", {"Speed": 1}, counter=0)
    with pytest.raises(pcwproto.ProtocolError, match="set by encode"):
        pcwproto.encode("HostHeartbeat", {"Counter": 1}, counter=0)
    with pytest.raises(pcwproto.OutOfRange):
        pcwproto.encode("HostHeartbeat", {}, counter=16)
    with pytest.raises(pcwproto.UnknownMessage):
        pcwproto.encode("NoSuchMessage", {}, counter=0)


def test_decode_rejects_each_reason():
    good = pcwproto.encode("HostCommand", {"Command": "ENABLE", "Scheme": "MTN",
                                           "Compensation": 0, "TorqueLimits": 0}, counter=1)
    # A plain-CRC message (HostSession): a flipped CRC byte is BAD_CRC. (A session-bound one's
    # CRC covers a session key the decoder does not have: only the controller checks it.)
    sess = pcwproto.encode("HostSession", {"HostNonce": 5, "BootNonce": 77}, counter=1)
    bad_crc = can.Message(arbitration_id=0x0B0, is_extended_id=False,
                          data=bytes(sess.data[:-1]) + bytes([sess.data[-1] ^ 0xFF]))
    with pytest.raises(pcwproto.BadCrc) as err:
        pcwproto.decode(bad_crc)
    assert err.value.reason == "BAD_CRC"
    with pytest.raises(pcwproto.BadLength):
        pcwproto.decode(can.Message(arbitration_id=0x010, is_extended_id=False, data=good.data[:2]))
    with pytest.raises(pcwproto.UnknownMessage):
        pcwproto.decode(can.Message(arbitration_id=0x7AB, is_extended_id=False, data=b"\0\0"))
    with pytest.raises(pcwproto.UnknownMessage):
        pcwproto.decode(can.Message(arbitration_id=0x010, is_extended_id=True, data=good.data))
    # Command raw 7 fits the 4 bits but not the value table: out of range, with a valid CRC.
    data = pcwproto.protect(0x010, bytes([0x07, 0x10, 0x00]), 1)
    with pytest.raises(pcwproto.OutOfRange):
        pcwproto.decode(can.Message(arbitration_id=0x010, is_extended_id=False, data=data))
    # A NaN parameter value.
    nan = bytearray(pcwproto.encode("HostParamRequest", {"Op": "SET", "Field": "VALUE", "Index": 1,
                                                         "Value": 1.0}, counter=0).data)
    nan[2:6] = b"\x00\x00\xc0\x7f"
    nan = pcwproto.protect(0x0A0, nan, 0)
    with pytest.raises(pcwproto.OutOfRange, match="finite"):
        pcwproto.decode(can.Message(arbitration_id=0x0A0, is_extended_id=False, data=nan))
    # An unknown multiplexer page of CtrlDiag.
    page = pcwproto.protect(0x1F0, bytes([0x0F] + [0] * 7), 0)
    with pytest.raises(pcwproto.OutOfRange):
        pcwproto.decode(can.Message(arbitration_id=0x1F0, is_extended_id=False, data=page))


def test_decoder_counts_jumps_and_rejects_repeats():
    dec = pcwproto.Decoder(max_delta=3)
    frames = [pcwproto.encode("HostHeartbeat", {}, counter=c) for c in (0, 1, 1, 3, 9, 10)]
    assert dec.decode(frames[0]).check is e2e.Check.INITIAL
    assert dec.decode(frames[1]).check is e2e.Check.OK
    with pytest.raises(pcwproto.BadCounter):
        dec.decode(frames[2])
    assert dec.decode(frames[3]).check is e2e.Check.JUMP
    with pytest.raises(pcwproto.BadCounter, match="WRONG_SEQUENCE"):
        dec.decode(frames[4])
    assert dec.decode(frames[5]).check is e2e.Check.OK
    assert dec.jumps == {"HostHeartbeat": 1} and dec.rejects == {"BAD_COUNTER": 2}


def test_multiplexed_diag_roundtrip():
    msg = pcwproto.encode("CtrlDiag", {"Page": "TIMING", "CycleOverruns": 4095, "CycleTimeLast": 812,
                                       "CycleTimeMax": 1999}, counter=15)
    frame = pcwproto.decode(msg)
    assert frame["Page"] == "TIMING" and frame["CycleTimeMax"] == 1999 and frame.counter == 15
    with pytest.raises(pcwproto.ProtocolError, match="missing"):
        pcwproto.encode("CtrlDiag", {"Page": "TIMING", "CycleOverruns": 1}, counter=0)


def _physical_values(msg):
    """Strategy: physical values (or choice names) for every signal of one page of msg."""
    from hypothesis import strategies as st

    from pcwproto.codec import raw_limits

    def page_sigs(page):
        out = []
        for node in msg.signal_tree:
            if isinstance(node, str):
                out.append(node)
            else:
                for mux, pages in node.items():
                    out.append(mux)
                    out.extend(pages[page])
        return [s for s in out if s not in ("Counter", "CRC")]

    pages = [None]
    for node in msg.signal_tree:
        if isinstance(node, dict):
            pages = sorted(next(iter(node.values())))

    @st.composite
    def build(draw):
        page = draw(st.sampled_from(pages))
        values = {}
        for name in page_sigs(page):
            sig = msg.get_signal_by_name(name)
            lo, hi = raw_limits(msg.name, name)
            if sig.is_multiplexer:
                values[name] = page
            elif sig.is_float:
                values[name] = draw(st.floats(-1e6, 1e6, width=32))
            elif sig.choices and draw(st.booleans()):
                key = draw(st.sampled_from(sorted(k for k in sig.choices if lo <= k <= hi)))
                values[name] = str(sig.choices[key])  # by name
            else:
                raw = draw(st.integers(int(lo), int(hi)))
                values[name] = raw * sig.scale + sig.offset
        return values

    return build()


@pytest.mark.parametrize("msg", sorted(DB.messages, key=lambda m: m.frame_id), ids=lambda m: m.name)
def test_encode_decode_physical_roundtrip(msg):
    from hypothesis import given, settings
    from hypothesis import strategies as st

    @settings(max_examples=40, deadline=None, database=None)
    @given(_physical_values(msg), st.integers(0, 15))
    def check(values, counter):
        frame = pcwproto.decode(pcwproto.encode(msg.name, values, counter))
        assert frame.counter == counter and frame.name == msg.name
        for name, value in values.items():
            got = frame[name]
            if isinstance(value, str):
                assert got == value
            else:
                sig = msg.get_signal_by_name(name)
                tol = 1e-6 * max(1.0, abs(value)) if sig.is_float else sig.scale / 2 + 1e-9
                assert abs(float(frame.num(name)) - value) <= tol, (name, value, got)

    check()
