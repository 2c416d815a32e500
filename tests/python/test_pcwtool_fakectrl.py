"""A small fake CTRL node for the pcwtool tests, on python-can's `virtual` interface.

It is not the firmware (that one is tested over vcan/SIL elsewhere); it follows the protocol's
host-facing contract closely enough to exercise every pcwtool path: the host session (CtrlSession
with a boot nonce, HostSession granted, session-bound frames checked with pcwproto.fresh, a
sessionless ESTOP), the state machine's host commands, rejection through RxRejects and CtrlDiag's
reject counters, the heartbeat requirement, move goals planned like the firmware's (GoalStatus
ACCEPTED while planning, then ACCEPTED, STRETCHED or REJECTED_UNSAFE) with progress, the
parameter service, the protocol version in CtrlInfo. Its cyclic messages run faster than the real
ones so that the tests stay quick.

The module also tests the fake itself, so the CLI tests stand on something checked.
"""
from __future__ import annotations

import dataclasses
import itertools
import random
import threading
import time

import can
import pytest

import pcwproto
from pcwproto import e2e, fresh
from pcwproto.dbc import is_session_bound

_channels = itertools.count()


def new_channel() -> str:
    # No trailing digits: the BLF writer would take them for a channel number.
    return f"pcwtool-test-{next(_channels)}-{time.monotonic_ns()}-bus"


@dataclasses.dataclass
class Param:
    value: float
    lo: float
    hi: float
    default: float


class FakeCtrl:
    """CTRL on a virtual channel, in a thread. Use as a context manager."""

    def __init__(self, channel: str, *, protocol_version: int | None = None,
                 require_heartbeat: bool = True, move_duration: float = 0.4,
                 fault_during_move: bool = False, status_period: float = 0.02,
                 info_period: float = 0.1, command_delay: float = 0.0,
                 plan_time: float = 0.1) -> None:
        self.channel = channel
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.protocol_version = pcwproto.PROTOCOL_VERSION if protocol_version is None else protocol_version
        self.require_heartbeat = require_heartbeat
        self.move_duration = move_duration
        self.fault_during_move = fault_during_move
        self.status_period = status_period
        self.info_period = info_period
        self.command_delay = command_delay  # a slow controller: commands act this much later
        self.plan_time = plan_time  # GoalStatus stays ACCEPTED (state ENABLED) while planning
        self._plan: tuple[float, pcwproto.Frame] | None = None
        self._pending: list[tuple[float, pcwproto.Frame]] = []
        self.state = "IDLE"
        self.fault = "NONE"
        self.scheme, self.compensation, self.torque_limits = "MTN", 0, 0
        self.goal_status, self.goal_counter, self.progress = "NONE", 0, 0.0
        self.pose = [0.0, 0.0, 0.0]
        self._goal: tuple[float, float, float, float, list[float]] | None = None
        self.rejects: dict[str, int] = {r: 0 for r in
                                        ("BAD_CRC", "BAD_COUNTER", "BAD_LENGTH", "UNKNOWN_ID",
                                         "OUT_OF_RANGE", "NOT_ALLOWED", "NO_SESSION", "TOO_FAST")}
        self.rx_rejects = 0
        self.heartbeats: list[tuple[float, int]] = []  # (time, counter) of valid heartbeats
        self.heartbeat_sent: list[float] = []  # their send times (the virtual bus's timestamps)
        self.commands: list[str] = []
        self.params = [Param(0.055, 0.01, 0.2, 0.055), Param(0.02, 0.005, 0.1, 0.02),
                       Param(100.0, 0.0, 1000.0, 100.0)]
        # A rule over the whole set (values by index -> valid?), as the firmware's cross checks.
        self.cross_rule = None
        self._decoder = pcwproto.Decoder(max_delta=3)
        self._tx = {}
        # the host session, as the firmware keeps it
        self.boot_nonce = random.randrange(1 << 24)
        self.session_seq = 0
        self.session_host = 0
        self._fresh: dict[int, fresh.FreshReceiver] = {}
        self.sessions_opened = 0
        self.sessions_closed = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="fake-ctrl", daemon=True)

    def __enter__(self) -> FakeCtrl:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.bus.shutdown()

    # -- helpers ---------------------------------------------------------------------------
    def _send(self, name: str, signals: dict) -> None:
        sender = self._tx.setdefault(name, e2e.CounterSender())
        self.bus.send(pcwproto.encode(name, signals, sender.next()))

    def _reject(self, reason: str) -> None:
        self.rejects[reason] += 1
        self.rx_rejects = (self.rx_rejects + 1) % 256

    @property
    def real_commands(self) -> list[str]:
        """Accepted-for-processing HostCommands other than pcwtool's counter-sync NOPs."""
        return [c for c in self.commands if c not in ("NOP", "CLOSE_SESSION")]

    def heartbeat_fresh(self, now: float) -> bool:
        return bool(self.heartbeats) and now - self.heartbeats[-1][0] < 0.2

    # -- receive ---------------------------------------------------------------------------
    @property
    def key(self) -> fresh.SessionKey | None:
        return (fresh.SessionKey(self.boot_nonce, self.session_seq, self.session_host)
                if self.session_host else None)

    def _send_session(self) -> None:
        self._send("CtrlSession", {"BootNonce": self.boot_nonce,
                                   "SessionSeq": self.session_seq if self.session_host else 0,
                                   "HostNonce": self.session_host})

    def _session_check(self, msg: can.Message) -> pcwproto.Frame | None:
        """The freshness check of a session-bound frame (pcwproto.fresh, as the firmware does);
        a plain-CRC ESTOP passes without a session."""
        data = bytes(msg.data)
        try:
            frame = pcwproto.decode(msg)
        except pcwproto.ProtocolError as exc:
            self._reject(exc.reason)
            return None
        if self.key is not None:
            rx = self._fresh.setdefault(msg.arbitration_id, fresh.FreshReceiver())
            check = rx.check(msg.arbitration_id, data, self.key)
            if check.accepted:
                return frame
            if check is e2e.Check.REPEATED:
                self._reject("BAD_COUNTER")
                return None
        if e2e.verify(msg.arbitration_id, data):
            if frame.name == "HostCommand" and str(frame["Command"]) == "ESTOP":
                return frame
            self._reject("NO_SESSION")
            return None
        self._reject("BAD_CRC" if self.key is not None else "NO_SESSION")
        return None

    def _on_frame(self, msg: can.Message, now: float) -> None:
        if msg.arbitration_id == pcwproto.message("HostSession").frame_id:
            try:
                frame = pcwproto.decode(msg)
            except pcwproto.ProtocolError as exc:
                self._reject(exc.reason)
                return
            if int(frame["BootNonce"]) != self.boot_nonce:
                self._reject("NO_SESSION")
            elif (self.key is not None and self.state in ("ENABLED", "MOVING")
                  and self.heartbeats and now - self.heartbeats[-1][0] <= 0.1):
                self._reject("NOT_ALLOWED")  # driving under a live host: it keeps the robot
            else:
                self.session_seq += 1
                self.session_host = int(frame["HostNonce"])
                self._fresh = {}
                self.sessions_opened += 1
                self.heartbeats = []
                self._send_session()
            return
        try:
            if is_session_bound(pcwproto.message(int(msg.arbitration_id))):
                frame = self._session_check(msg)
                if frame is None:
                    return
            else:
                frame = self._decoder.decode(msg)
        except pcwproto.ProtocolError as exc:
            self._reject(exc.reason)
            return
        if frame.name == "HostHeartbeat":
            self.heartbeats.append((now, frame.counter))
            self.heartbeat_sent.append(float(msg.timestamp))
        elif frame.name == "HostCommand":
            if self.command_delay:
                self._pending.append((now + self.command_delay, frame))
            else:
                self._command(frame, now)
        elif frame.name == "HostMoveGoal":
            self._move(frame, now)
        elif frame.name == "HostParamRequest":
            self._param(frame)

    def _command(self, frame: pcwproto.Frame, now: float) -> None:
        cmd = str(frame["Command"])
        self.commands.append(cmd)
        if cmd == "ESTOP":
            self.state, self.fault, self._goal = "ESTOP", "ESTOP", None
        elif cmd == "ENABLE" and self.state == "IDLE" and (
                self.heartbeat_fresh(now) or not self.require_heartbeat):
            self.state = "ENABLED"
            self.scheme, self.compensation = str(frame["Scheme"]), int(frame.num("Compensation"))
            self.torque_limits = int(frame.num("TorqueLimits"))
        elif cmd == "DISABLE" and self.state in ("IDLE", "ENABLED", "MOVING"):
            if self._goal is not None or self._plan is not None:
                self.goal_status = "ABORTED"  # as the firmware's abort_move
            self.state, self._goal, self._plan = "IDLE", None, None
        elif cmd == "CLEAR_FAULT" and self.state in ("FAULT", "ESTOP"):
            self.state, self.fault = "IDLE", "NONE"
        elif cmd == "RESET_POSE" and self.state == "IDLE":
            self.pose = [0.0, 0.0, 0.0]
        elif cmd == "NOP":
            pass
        elif cmd == "CLOSE_SESSION" and self.state not in ("ENABLED", "MOVING"):
            self.session_host = 0
            self.sessions_closed += 1
            self._send_session()
        else:
            self._reject("NOT_ALLOWED")

    def _move(self, frame: pcwproto.Frame, now: float) -> None:
        self.goal_counter = frame.counter
        if self.state != "ENABLED":
            self.goal_status = "REJECTED_STATE"
            return
        # As the firmware: ACCEPTED at once, the planner's verdict some cycles later.
        self.goal_status, self._plan = "ACCEPTED", (now + self.plan_time, frame)

    def _planned(self, frame: pcwproto.Frame, now: float) -> None:
        self._plan = None
        if abs(frame["X"]) > 5.0 or abs(frame["Y"]) > 5.0:
            self.goal_status = "REJECTED_UNSAFE"
            return
        duration = float(frame["Duration"])
        self.goal_status = "STRETCHED" if 0 < duration < 0.2 else "ACCEPTED"
        self._goal = (now, frame["X"], frame["Y"], frame["Theta"], list(self.pose))
        self.state, self.progress = "MOVING", 0.0

    def _param(self, frame: pcwproto.Frame) -> None:
        op, field, index = str(frame["Op"]), str(frame["Field"]), int(frame["Index"])
        value, result = 0.0, "OK"
        if op == "COUNT":
            value = float(len(self.params))
        elif index >= len(self.params):
            result = "BAD_INDEX"
        elif op == "GET":
            value = self.params[index].value
        elif op == "DESCRIBE":
            p = self.params[index]
            value = {"VALUE": p.value, "MIN": p.lo, "MAX": p.hi, "DEFAULT": p.default}[field]
        elif op == "SET":
            p, new = self.params[index], float(frame["Value"])
            if self.state != "IDLE":
                result, value = "REJECTED_STATE", p.value
            elif not p.lo <= new <= p.hi:
                result, value = "BAD_VALUE", p.value
            elif self.cross_rule is not None and not self.cross_rule(
                    [new if i == index else q.value for i, q in enumerate(self.params)]):
                result, value = "INVALID_SET", p.value   # the whole set would be invalid
            else:
                p.value = value = new
        self._send("CtrlParamResponse", {"Op": op, "Field": field, "Index": index, "Value": value,
                                         "Result": result})

    # -- the loop --------------------------------------------------------------------------
    def _advance(self, now: float) -> None:
        if self._plan is not None and now >= self._plan[0]:
            if self.state == "ENABLED":
                self._planned(self._plan[1], now)
            else:
                self._plan = None
        if self.state != "MOVING" or self._goal is None:
            return
        t0, x, y, th, start = self._goal
        s = min(1.0, (now - t0) / self.move_duration)
        self.pose = [start[0] + s * (x - start[0]), start[1] + s * (y - start[1]),
                     start[2] + s * (th - start[2])]
        self.progress = 100.0 * s
        if self.fault_during_move and s >= 0.5:
            self.state, self.fault, self.goal_status, self._goal = "FAULT", "DRIVE_TIMEOUT", "ABORTED", None
        elif s >= 1.0:
            self.state, self.goal_status, self._goal = "ENABLED", "DONE", None

    def _send_status(self) -> None:
        self._send("CtrlStatus", {
            "State": self.state, "Scheme": self.scheme, "Compensation": self.compensation,
            "TorqueLimits": self.torque_limits, "FaultCode": self.fault,
            "LimitedJoints": 0b00000010 if self.state == "MOVING" else 0,
            "SlipWheels": 0b0001 if self.state == "MOVING" and self.progress > 50 else 0,
            "GoalStatus": self.goal_status, "MoveProgress": round(self.progress * 2) / 2,
            "RxRejects": self.rx_rejects, "GoalCounter": self.goal_counter})
        self._send("CtrlPose", {"X": self.pose[0], "Y": self.pose[1], "Theta": self.pose[2]})
        moving = self.state == "MOVING"
        self._send("CtrlTorque12", {"TorqueRoll1": 2.5 if moving else 0.0, "TorqueSteer1": -1.0 if moving else 0.0,
                                    "TorqueRoll2": 2.0 if moving else 0.0, "TorqueSteer2": 0.5 if moving else 0.0})
        self._send("CtrlTorque34", {"TorqueRoll3": -2.5 if moving else 0.0, "TorqueSteer3": 0.0,
                                    "TorqueRoll4": -2.0 if moving else 0.0, "TorqueSteer4": 0.0})
        self._send("CtrlSlip", {"Slip1": 0.05 if moving else 0.0, "Slip2": 0.0, "Slip3": 0.0,
                                "Slip4": 0.0, "Delivered": 1.0, "Scaled": 0})

    def _send_diag(self, page: int) -> None:
        r = self.rejects
        pages = [
            {"Page": 0, "RejBadCrc": r["BAD_CRC"], "RejBadCounter": r["BAD_COUNTER"]},
            {"Page": 1, "RejBadLength": r["BAD_LENGTH"], "RejUnknownId": r["UNKNOWN_ID"]},
            {"Page": 2, "RejOutOfRange": r["OUT_OF_RANGE"], "RejNotAllowed": r["NOT_ALLOWED"]},
            {"Page": 3, "CounterJumps": sum(self._decoder.jumps.values()), "RejTotal": self.rx_rejects},
            {"Page": 4, "CanState": "ERROR_ACTIVE", "TxErrCount": 0, "RxErrCount": 0,
             "BusOffCount": 0, "TxDropped": 0},
            {"Page": 5, "CycleOverruns": 0, "CycleTimeLast": 420, "CycleTimeMax": 610},
            {"Page": 6, "DriveMissed1": 0, "DriveMissed2": 0, "DriveMissed3": 0, "DriveMissed4": 0,
             "HostHeartbeatAge": 0},
            {"Page": 7, "RxOverflows": 0, "RejNoSession": r["NO_SESSION"],
             "RejTooFast": r["TOO_FAST"]},
            {"Page": 8, "Masquerades": 0, "Implausible": 0, "HostSup": "VALID",
             "Drive1Sup": "VALID", "Drive2Sup": "VALID", "Drive3Sup": "VALID",
             "Drive4Sup": "VALID", "FaultStream": "NONE", "FaultCheck": "NONE",
             "TorqueRateLimited": 0},
            {"Page": 9, "ParamBusy": 0, "ParamUnanswered": 0, "ParamRefusal": "NONE",
             "ParamRefusalIndex": 0},
        ]
        self._send("CtrlDiag", pages[page % len(pages)])

    def _loop(self) -> None:
        next_status = next_info = next_diag = time.monotonic()
        page = 0
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.002)
            now = time.monotonic()
            if msg is not None:
                self._on_frame(msg, now)
            while self._pending and self._pending[0][0] <= now:
                self._command(self._pending.pop(0)[1], now)
            self._advance(now)
            if now >= next_status:
                self._send_status()
                next_status = now + self.status_period
            if now >= next_diag:
                self._send_diag(page)
                page += 1
                next_diag = now + self.status_period / 4
            if now >= next_info:
                self._send("CtrlInfo", {"ProtocolVersion": self.protocol_version, "FwMajor": 0,
                                        "FwMinor": 1, "FwPatch": 0, "ControlPeriod": 2000,
                                        "Lockstep": 0})
                self._send_session()
                next_info = now + self.info_period


def test_fake_ctrl_answers_with_valid_frames():
    channel = new_channel()
    with FakeCtrl(channel), can.Bus(interface="virtual", channel=channel) as host:
        seen = {}
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline and len(seen) < 8:
            msg = host.recv(0.1)
            if msg is not None:
                frame = pcwproto.decode(msg)  # raises on a bad frame
                seen[frame.name] = frame
        assert {"CtrlStatus", "CtrlPose", "CtrlInfo", "CtrlDiag", "CtrlSlip"} <= set(seen)
        assert seen["CtrlStatus"]["State"] == "IDLE"
        assert int(seen["CtrlInfo"]["ProtocolVersion"]) == pcwproto.PROTOCOL_VERSION


def test_fake_ctrl_rejects_enable_without_session_or_heartbeat():
    from pcwproto.node import HostNode

    channel = new_channel()
    with FakeCtrl(channel) as ctrl, can.Bus(interface="virtual", channel=channel) as host:
        # no session: a plain-CRC ENABLE is refused (only an ESTOP is taken that way)
        host.send(pcwproto.encode("HostCommand", {"Command": "ENABLE", "Scheme": "MTN",
                                                  "Compensation": 0, "TorqueLimits": 0}, 0))
        time.sleep(0.1)
        assert ctrl.state == "IDLE" and ctrl.rejects["NO_SESSION"] == 1 and ctrl.rx_rejects == 1
        # a session, but no heartbeat: refused by the state
        with HostNode(host, heartbeat=False) as node:
            node.connect(timeout=1.0)
            node.send("HostCommand", {"Command": "ENABLE", "Scheme": "MTN", "Compensation": 0,
                                      "TorqueLimits": 0})
            time.sleep(0.1)
        assert ctrl.state == "IDLE" and ctrl.rejects["NOT_ALLOWED"] == 1 and ctrl.rx_rejects == 2
        # given back at exit (CLOSE_SESSION; the fake controller's thread takes it a moment later)
        deadline = time.monotonic() + 1.0
        while ctrl.sessions_closed == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert ctrl.sessions_opened == 1 and ctrl.sessions_closed == 1


def test_a_command_that_reaches_its_state_is_not_taken_for_another_frames_reject():
    """A frame rejected between the node's status read and its command (another sender's, or an
    earlier ENABLE try whose reject was counted late: the HIL CiA 402 move, where ENABLE is
    retried while the drives boot) must not turn the command's success into a refusal. Failed
    before: "ENABLE rejected by the controller in state ENABLED"."""
    from pcwproto.node import HostNode

    channel = new_channel()
    flags = {"Scheme": "MTN", "Compensation": 0, "TorqueLimits": 0}
    with FakeCtrl(channel) as ctrl, can.Bus(interface="virtual", channel=channel) as host, \
            HostNode(host) as node:
        node.connect(timeout=1.0)
        send = node.send

        def foreign_frame_first(name, signals=None, **kw):
            if name == "HostCommand":   # a sessionless ENABLE just before ours: NO_SESSION
                host.send(pcwproto.encode("HostCommand", {"Command": "ENABLE", **flags}, 0))
            return send(name, signals, **kw)

        node.send = foreign_frame_first
        st = node.command("ENABLE", ("ENABLED",), timeout=1.0, extra=flags)
        assert st["State"] == "ENABLED"
        assert ctrl.rejects["NO_SESSION"] == 1
        # a command that is refused is still reported as refused, with its reason (once the
        # NO_SESSION above is on the reject pages, so that only NOT_ALLOWED changes)
        node.send = send
        assert node.wait_for(lambda: node._reject_counts_locked().get("NO_SESSION") == 1, 2.0)
        with pytest.raises(node.Refused, match="NOT_ALLOWED"):
            node.command("ENABLE", ("ENABLED",), timeout=1.0, extra=flags)
        node.command("DISABLE", ("IDLE",), timeout=1.0, extra=flags)


def test_a_later_grant_of_the_hosts_own_nonce_is_adopted():
    """A slow controller may grant a retried HostSession after the first: both carry this host's
    nonce, the controller holds the later session, and the host must follow it (it kept the
    first key and its frames failed the CRC: 'ENABLE rejected ... (BAD_CRC)' in the HIL VM).
    A grant naming another nonce is still a takeover."""
    from pcwproto import codec
    from pcwproto.node import HostProtocol

    proto = HostProtocol(0x123)
    sid = codec.message("CtrlSession").frame_id

    def ctrl_session(seq, nonce, counter):
        proto.on_frame(sid, codec.encode_data("CtrlSession", {"BootNonce": 0x51A51A,
                                                              "SessionSeq": seq,
                                                              "HostNonce": nonce}, counter))

    ctrl_session(0, 0, 0)
    proto.open_request()
    proto.open_request()                     # retried before the first grant arrived
    ctrl_session(1, 0x123, 1)
    assert proto.session.key.seq == 1
    proto.encode("HostHeartbeat")
    ctrl_session(2, 0x123, 2)                # the retry's grant
    assert proto.session.key.seq == 2 and proto.session.lost is None
    assert proto._fresh == {}                # its streams start at FV 0 again
    ctrl_session(3, 0x456, 3)                # another host
    assert proto.session.key is None and "another host" in proto.session.lost
