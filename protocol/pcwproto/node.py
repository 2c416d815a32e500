"""pcwproto.node: the one host node of the project.

Everything a host does on the bus, in one place, used by pcwtool, the SIL host (pcwsim.sil), the
HIL harness (pcwsim.hil, tests/hil) and the tests:

- the host session (protocol/README.md): learn the controller's BootNonce from CtrlSession, send
  HostSession with this run's HostNonce, take the session the controller grants, notice when it
  is closed or taken over, and leave it with CLOSE_SESSION;
- the freshness value of every session-bound stream (HostCommand, HostHeartbeat, HostMoveGoal,
  HostParamRequest) and the plain counters of the rest; the sessionless ESTOP;
- the heartbeat;
- decoding the controller's frames with their E2E checks (pcwproto.Decoder), the latest of each,
  and the protocol version check (a firmware that speaks another version is refused, with what
  to do about it).

Two layers:

    HostProtocol   sans-I/O: frames in, frames out, no clock, no thread. The SIL host and the
                   lockstep HIL rig drive it in simulated time.
    HostNode       HostProtocol on a python-can bus, in real time: a can.Notifier listener, a
                   heartbeat thread, blocking waits (stretched by ``slowdown`` on slow machines),
                   commands with their outcome, the parameter service with its minimum gap and
                   BUSY retries.

    with can.Bus(interface="socketcan", channel="vcan0") as bus, HostNode(bus) as node:
        node.check_version()
        node.command("ENABLE", ("ENABLED",), timeout=2.0,
                     extra={"Scheme": "MIFDC", "Compensation": 1, "TorqueLimits": 1})

Errors are raised as ``node.Refused`` (the controller refused or faulted), ``node.NoAnswer``
(nothing came in time) and ``node.Failed`` (anything else: version, bus); a tool maps them to its
own exception classes by overriding these attributes (pcwtool.common.Session does).
"""
from __future__ import annotations

import dataclasses
import random
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

import can

from pcwproto import codec, e2e, fresh
from pcwproto.dbc import (cycle_s, is_session_bound, load_database, min_gap_s, mux_pages,
                          protocol_version)

PROTOCOL_VERSION = protocol_version()


class NodeError(Exception):
    """The host node cannot do what was asked (version, bus, session)."""


class Refused(NodeError):
    """The controller refused a command or a parameter request, or faulted."""


class NoAnswer(NodeError):
    """The controller did not answer in time."""


# CtrlDiag reject counters by reason (the firmware's reject names).
REJECT_SIGNALS = {
    "RejBadCrc": "BAD_CRC", "RejBadCounter": "BAD_COUNTER", "RejBadLength": "BAD_LENGTH",
    "RejUnknownId": "UNKNOWN_ID", "RejOutOfRange": "OUT_OF_RANGE", "RejNotAllowed": "NOT_ALLOWED",
    "RejNoSession": "NO_SESSION", "RejTooFast": "TOO_FAST",
}


def choice_name(value: Any) -> str:
    """The name of an enum signal value (cantools NamedSignalValue) or the number."""
    return str(getattr(value, "name", value))


def version_problem(fw: int, ours: int = PROTOCOL_VERSION, tool: str = "this host") -> str | None:
    """Why a controller of protocol version ``fw`` cannot be used, or None (moteus-style: both
    directions are refused, each with what to update)."""
    if fw == ours:
        return None
    if fw > ours:
        return (f"the firmware speaks protocol version {fw}, {tool} only knows version {ours}: "
                "update pcwtool (protocol/pcw.dbc) before commanding this robot")
    return (f"the firmware speaks protocol version {fw}, {tool} speaks version {ours}: "
            "flash a firmware of protocol version "
            f"{ours} (make firmware && make flash), or use the pcwtool of version {fw}")


@dataclasses.dataclass
class SessionState:
    boot_nonce: int | None = None
    key: fresh.SessionKey | None = None
    requested: bool = False
    lost: str | None = None       # why a granted session ended

    @property
    def granted(self) -> bool:
        return self.key is not None


class HostProtocol:
    """The host's side of the protocol without I/O: feed it the controller's frames, ask it for
    the frames to send. Not thread-safe by itself (HostNode holds a lock around it)."""

    def __init__(self, host_nonce: int | None = None, *, rng: random.Random | None = None,
                 max_delta: int = 3, drive_traffic: bool = False) -> None:
        rng = rng or random.SystemRandom()
        self.host_nonce = int(host_nonce) if host_nonce else rng.randrange(1, 1 << fresh.HOST_NONCE_BITS)
        if not 1 <= self.host_nonce < (1 << fresh.HOST_NONCE_BITS):
            raise ValueError(f"host_nonce must be 1..{(1 << fresh.HOST_NONCE_BITS) - 1}")
        self.session = SessionState()
        self.decoder = codec.Decoder(max_delta=max_delta)
        self._fresh: dict[str, fresh.FreshSender] = {}
        self._plain: dict[str, e2e.CounterSender] = {}
        # Frames this node does not decode: the hosts' own, and unless ``drive_traffic`` the
        # drive bus's (DriveCmd, DriveNState, SimTick: a host does not need them).
        self._skip_ids = {m.frame_id for m in load_database().messages
                          if "HOST" in m.senders or (not drive_traffic and (
                              "CTRL" not in m.senders
                              or any(r.startswith("DRV") for r in m.receivers)))}
        self.latest: dict[str, codec.Frame] = {}
        self.received: dict[str, int] = {}
        self.bad_frames = 0

    # -- receive --------------------------------------------------------------------------
    def on_frame(self, can_id: int, data: bytes, timestamp: float = 0.0) -> codec.Frame | None:
        """One frame from the bus. Returns the decoded controller frame, or None (a host's or,
        unless ``drive_traffic``, the drive bus's frame; or one that fails its checks: counted in
        ``bad_frames``)."""
        if can_id in self._skip_ids:
            return None
        msg = can.Message(arbitration_id=can_id, data=bytes(data), dlc=len(data),
                          is_extended_id=False, timestamp=timestamp)
        try:
            frame = self.decoder.decode(msg)
        except codec.ProtocolError:
            self.bad_frames += 1
            return None
        return self.on_decoded(frame)

    def on_decoded(self, frame: codec.Frame) -> codec.Frame:
        """A controller frame its caller has already decoded and checked (a harness that judges
        the controller's frames itself, tests/hil/fwharness.py)."""
        key = frame.name
        if frame.name == "CtrlDiag":
            key = f"CtrlDiag.{choice_name(frame['Page'])}"
        elif frame.name == "CtrlSession":
            self._on_session(frame)
        self.latest[key] = frame
        self.received[key] = self.received.get(key, 0) + 1
        return frame

    def _on_session(self, fr: codec.Frame) -> None:
        s = self.session
        boot, seq, nonce = int(fr["BootNonce"]), int(fr["SessionSeq"]), int(fr["HostNonce"])
        if s.granted:
            k = s.key
            if boot == k.boot_nonce and seq > k.seq and nonce == self.host_nonce:
                # a later grant of our own nonce: one of our retried requests (or a replay of
                # one) was granted after the first; the controller holds that session now
                s.key = fresh.SessionKey(boot, seq, nonce)
                self._fresh = {}
            elif (boot, seq, nonce) != (k.boot_nonce, k.seq, k.host_nonce):
                if boot != k.boot_nonce:
                    s.lost = "the controller rebooted"
                elif seq == 0:
                    s.lost = "the controller closed the session (host timeout or a fault of its supervision)"
                else:
                    s.lost = f"another host (nonce 0x{nonce:03X}) took the session over"
                s.key = None
                s.requested = False
        elif s.requested and seq != 0 and nonce == self.host_nonce and boot == s.boot_nonce:
            s.key = fresh.SessionKey(boot, seq, nonce)
            s.lost = None
            self._fresh = {}
        s.boot_nonce = boot

    # -- send -----------------------------------------------------------------------------
    def _counter(self, name: str) -> int:
        return self._plain.setdefault(name, e2e.CounterSender()).next()

    def open_request(self) -> tuple[int, bytes]:
        """HostSession for the boot nonce seen in CtrlSession (NodeError before one was seen)."""
        if self.session.boot_nonce is None:
            raise NodeError("no CtrlSession from the controller yet: its boot nonce is unknown")
        self.session.requested = True
        data = codec.encode_data("HostSession", {"HostNonce": self.host_nonce,
                                                 "BootNonce": self.session.boot_nonce},
                                 self._counter("HostSession"))
        return codec.message("HostSession").frame_id, data

    def encode(self, name: str, signals: Mapping[str, Any] | None = None, *,
               avoid_counter: int | None = None) -> tuple[int, bytes, int]:
        """(id, payload, counter) of the next frame of ``name``: bound to the session for a
        session-bound message (NodeError without a granted session), else with its own alive
        counter. ``avoid_counter``: skip one freshness value if the frame would carry this
        Counter (a goal must not share its counter with the one CtrlStatus.GoalCounter still
        names); the controller counts the skip as a jump."""
        msg = codec.message(name)
        if is_session_bound(msg):
            key = self.session.key
            if key is None:
                raise NodeError(f"{name} needs a host session; none is open"
                                + (f" ({self.session.lost})" if self.session.lost else ""))
            sender = self._fresh.setdefault(name, fresh.FreshSender())
            if avoid_counter is not None and (sender.fv & 0x0F) == (int(avoid_counter) & 0x0F):
                sender.fv += 1
            fv = sender.fv
            data = codec.encode_data(name, dict(signals or {}), fv, key=key)
            sender.fv += 1
            return msg.frame_id, data, fv & 0x0F
        counter = self._counter(name)
        return msg.frame_id, codec.encode_data(name, dict(signals or {}), counter), counter

    def estop(self) -> tuple[int, bytes]:
        """A sessionless ESTOP (plain CRC): taken from any host at any time."""
        data = codec.encode_data("HostCommand", {"Command": "ESTOP", "Scheme": "MTN",
                                                 "Compensation": 0, "TorqueLimits": 0},
                                 self._counter("HostCommand.sessionless"))
        return codec.message("HostCommand").frame_id, data

    def close_request(self) -> tuple[int, bytes] | None:
        """CLOSE_SESSION in the session, or None without one."""
        if not self.session.granted:
            return None
        st = self.latest.get("CtrlStatus")
        flags = {"Scheme": choice_name(st["Scheme"]) if st else "MTN",
                 "Compensation": int(st.num("Compensation")) if st else 0,
                 "TorqueLimits": int(st.num("TorqueLimits")) if st else 0}
        can_id, data, _ = self.encode("HostCommand", {"Command": "CLOSE_SESSION", **flags})
        self.session.key = None
        self.session.requested = False
        return can_id, data


# ---------------------------------------------------------------------------------------------

class HostNode:
    """HostProtocol on a python-can bus, in real time. Use as a context manager.

    ``heartbeat``: send HostHeartbeat at its DBC period once a session is open (off for tools
    that only listen). ``slowdown`` stretches every wait (the TCG VM runs code ~20x slower).
    """

    Refused: type[Exception] = Refused
    NoAnswer: type[Exception] = NoAnswer
    Failed: type[Exception] = NodeError

    def __init__(self, bus: can.BusABC, *, heartbeat: bool = True,
                 heartbeat_period: float | None = None, host_nonce: int | None = None,
                 slowdown: float = 1.0, rng: random.Random | None = None,
                 drive_traffic: bool = False) -> None:
        self.bus = bus
        self.proto = HostProtocol(host_nonce, rng=rng, drive_traffic=drive_traffic)
        self.slowdown = float(slowdown)
        self._cv = threading.Condition()
        self._want_heartbeat = heartbeat
        self._period = heartbeat_period or cycle_s("HostHeartbeat")
        self._hb_thread: threading.Thread | None = None
        self._hb_stop = threading.Event()
        self._hb_sent = 0
        self._notifier: can.Notifier | None = None
        self._status_since_mark = 0
        self._param_last = 0.0
        self.heartbeat_gaps: list[float] = []   # for tests: the gaps between heartbeats sent

    # -- life cycle ---------------------------------------------------------------------------
    def __enter__(self):
        self._notifier = can.Notifier(self.bus, [self._on_message], timeout=0.05)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Leave: stop the heartbeat, give the session back when not driving (a driving robot
        keeps its session until its host timeout stops it), stop listening."""
        self._stop_heartbeat()
        with self._cv:
            st = self.proto.latest.get("CtrlStatus")
            driving = st is not None and choice_name(st["State"]) in ("ENABLED", "MOVING", "STOPPING")
            frame = None if driving else self.proto.close_request()
        if frame is not None:
            self._put(*frame)
        if self._notifier is not None:
            self._notifier.stop()
            self._notifier = None

    # -- receive ------------------------------------------------------------------------------
    def _on_message(self, msg: can.Message) -> None:
        if msg.is_error_frame or msg.is_extended_id or msg.is_remote_frame:
            return
        with self._cv:
            fr = self.proto.on_frame(int(msg.arbitration_id), bytes(msg.data),
                                     float(msg.timestamp or 0.0))
            if fr is None:
                return
            if fr.name == "CtrlStatus":
                self._status_since_mark += 1
            self._cv.notify_all()

    @property
    def latest(self) -> dict[str, codec.Frame]:
        return self.proto.latest

    @property
    def received(self) -> dict[str, int]:
        return self.proto.received

    @property
    def bad_frames(self) -> int:
        return self.proto.bad_frames

    def wait_for(self, predicate: Callable[[], Any], timeout: float) -> Any:
        """Wait (``timeout`` x slowdown) until predicate() (called with the lock held) is
        truthy; returns it, or None."""
        deadline = time.monotonic() + timeout * self.slowdown
        with self._cv:
            while True:
                result = predicate()
                if result:
                    return result
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cv.wait(min(left, 0.05))

    def wait_new(self, name: str, timeout: float) -> codec.Frame | None:
        """The next frame of ``name`` received after this call."""
        with self._cv:
            start = self.proto.received.get(name, 0)
        return self.wait_for(lambda: self.proto.received.get(name, 0) > start
                             and self.proto.latest[name], timeout)

    def get(self, name: str) -> codec.Frame | None:
        with self._cv:
            return self.proto.latest.get(name)

    def frames_received(self, name: str) -> int:
        with self._cv:
            return self.proto.received.get(name, 0)

    def status(self, timeout: float = 0.5) -> codec.Frame:
        st = self.wait_for(lambda: self.proto.latest.get("CtrlStatus"), timeout)
        if st is None:
            raise self.NoAnswer(f"no CtrlStatus from the controller within {timeout * self.slowdown:g} s")
        return st

    def mark_status(self) -> None:
        """Start counting the CtrlStatus frames that arrive from now on."""
        with self._cv:
            self._status_since_mark = 0

    def reject_counts(self) -> dict[str, int]:
        """CtrlDiag's reject counters by reason, as last received."""
        with self._cv:
            return self._reject_counts_locked()

    def _reject_counts_locked(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for frame in self.proto.latest.values():
            if frame.name == "CtrlDiag":
                for sig, reason in REJECT_SIGNALS.items():
                    if sig in frame.signals:
                        out[reason] = int(frame[sig])
        return out

    # -- version and session --------------------------------------------------------------------
    def check_version(self, timeout: float = 2.5, tool: str = "this host") -> codec.Frame:
        """Wait for CtrlInfo and refuse a controller of another protocol version."""
        info = self.wait_for(lambda: self.proto.latest.get("CtrlInfo"), timeout)
        if info is None:
            raise self.NoAnswer(f"no CtrlInfo from the controller within {timeout * self.slowdown:g} s: "
                                f"is it running and on this channel ({self.bus.channel_info})?")
        problem = version_problem(int(info["ProtocolVersion"]), tool=tool)
        if problem is not None:
            raise self.Failed(problem)
        return info

    @property
    def session_open(self) -> bool:
        with self._cv:
            return self.proto.session.granted

    def connect(self, timeout: float = 2.0, attempts: int = 3) -> fresh.SessionKey:
        """Open the host session (once; again when the controller closed it), start the
        heartbeat and let it be established (three periods: the controller enables only with a
        heartbeat of the session, and tells the previous session's late frames apart for two)."""
        with self._cv:
            if self.proto.session.granted:
                return self.proto.session.key
        if self.wait_for(lambda: self.proto.session.boot_nonce is not None, timeout) is None:
            raise self.NoAnswer(f"no CtrlSession from the controller within "
                                f"{timeout * self.slowdown:g} s (is it running a protocol "
                                f"{PROTOCOL_VERSION} firmware on {self.bus.channel_info}?)")
        gap = min_gap_s("HostSession")
        for attempt in range(attempts):
            with self._cv:
                if self.proto.session.granted:  # the last try's grant came during the pause:
                    break                         # another request would replace it
                can_id, data = self.proto.open_request()
            self._put(can_id, data)
            if self.wait_for(lambda: self.proto.session.key, max(timeout / attempts, 4 * gap)):
                break
            time.sleep(gap * self.slowdown)
        else:
            st = self.get("CtrlStatus")
            state = choice_name(st["State"]) if st is not None else "unknown"
            raise self.Refused(f"the controller did not grant a host session (state {state}: "
                               "another host holds it while the robot is driving?)")
        self._start_heartbeat()
        time.sleep(3 * self._period * self.slowdown)
        with self._cv:
            if self.proto.session.granted:
                return self.proto.session.key
            lost = self.proto.session.lost
        raise self.Refused(f"the host session ended at once: {lost}{self._supervision_note()}")

    def _supervision_note(self, wait: float = 0.5) -> str:
        """What CtrlDiag's SUPERVISION and DRIVES pages say about the host (the next pages)."""
        sup = self.wait_new("CtrlDiag.SUPERVISION", wait)
        drives = self.get("CtrlDiag.DRIVES")
        if sup is None:
            return ""
        note = (f" (controller: host supervision {choice_name(sup['HostSup'])}, last finding "
                f"{choice_name(sup['FaultStream'])}/{choice_name(sup['FaultCheck'])}, "
                f"{int(sup['Masquerades'])} masquerades")
        if drives is not None:
            note += f", heartbeat age {int(drives['HostHeartbeatAge'])} ms"
        return note + ")"

    # -- send -----------------------------------------------------------------------------------
    def _put(self, can_id: int, data: bytes) -> None:
        msg = can.Message(arbitration_id=can_id, data=data, dlc=len(data), is_extended_id=False)
        try:
            self.bus.send(msg, timeout=0.2 * self.slowdown)
        except can.CanError as exc:
            raise self.Failed(f"cannot send 0x{can_id:03X}: {exc}") from None

    def send(self, name: str, signals: Mapping[str, Any] | None = None, *,
             avoid_counter: int | None = None) -> int:
        """Encode (range-checked) and send; a session-bound message opens the session first.
        Returns the Counter used."""
        if is_session_bound(codec.message(name)) and not self.session_open:
            self.connect()
        with self._cv:
            try:
                can_id, data, counter = self.proto.encode(name, signals,
                                                          avoid_counter=avoid_counter)
            except NodeError as exc:
                raise self.Failed(str(exc)) from None
        self._put(can_id, data)
        return counter

    def send_raw(self, can_id: int, data: bytes) -> None:
        """Any bytes (fault injection in tests)."""
        self._put(can_id, data)

    def send_estop(self, repeat: int = 2) -> None:
        """ESTOP without a session (plain CRC), ``repeat`` times: an emergency stop goes out at
        once, whatever this host's session is."""
        for _ in range(repeat):
            with self._cv:
                can_id, data = self.proto.estop()
            self._put(can_id, data)

    # -- heartbeat ------------------------------------------------------------------------------
    def _start_heartbeat(self) -> None:
        if not self._want_heartbeat or self._hb_thread is not None:
            return
        self._hb_stop.clear()
        self._hb_thread = threading.Thread(target=self._heartbeat_loop, name="pcw-heartbeat",
                                           daemon=True)
        self._hb_thread.start()

    def _stop_heartbeat(self) -> None:
        if self._hb_thread is not None:
            self._hb_stop.set()
            self._hb_thread.join(timeout=2.0)
            self._hb_thread = None

    def _robot_clock(self) -> Callable[[], float] | None:
        """The robot's clock when the bus is a simulation with its own (pcwsim's ``sim_time``,
        seconds), else None (a real robot: the wall clock is its clock)."""
        if isinstance(getattr(type(self.bus), "sim_time", None), property):
            return lambda: float(self.bus.sim_time)
        return None

    def _heartbeat_loop(self) -> None:
        # At its period, never faster: a late beat is not made up by a burst (the controller's
        # supervision counts frames per period). On a simulated robot the period is kept in the
        # robot's clock: at realtime_factor 4, or catching up a lag, a wall-clock period would
        # leave the controller's host timeout without heartbeats.
        clock = self._robot_clock()
        next_t = time.monotonic() if clock is None else clock()
        last = None
        while not self._hb_stop.is_set():
            with self._cv:
                frame = None
                if self.proto.session.granted:
                    frame = self.proto.encode("HostHeartbeat")
            if frame is not None:
                try:
                    self._put(frame[0], frame[1])
                    now = time.monotonic()
                    if last is not None:
                        self.heartbeat_gaps.append(now - last)
                    last = now
                    self._hb_sent += 1
                except Exception:  # noqa: BLE001 - a full TX queue must not end the heartbeat
                    pass
            if clock is not None:
                # a period after this beat in the robot's clock (polled: its steps are control
                # cycles, and the thread may wake late on a loaded machine)
                next_t = clock() + self._period
                while not self._hb_stop.is_set() and clock() < next_t:
                    self._hb_stop.wait(min(0.002, self._period / 8))
                continue
            next_t += self._period
            now = time.monotonic()
            if next_t < now:
                next_t = now + self._period
            self._hb_stop.wait(next_t - now)

    # -- commands -------------------------------------------------------------------------------
    def command(self, command: str, want_states: tuple[str, ...], timeout: float,
                extra: Mapping[str, Any] | None = None) -> codec.Frame:
        """Send HostCommand and wait for CtrlStatus.State in want_states.

        Refused when RxRejects goes up before that (rejected; the reason from CtrlDiag's reject
        counters when they arrive), when the state becomes FAULT or ESTOP unasked, or NoAnswer
        when nothing happens within the timeout.
        """
        self.status(timeout=max(timeout, 0.5))
        self.connect()
        before = self.status(timeout=max(timeout, 0.5))
        rejects_before = int(before["RxRejects"])
        # The reject pages of CtrlDiag come in turn; with them a rejection can say why.
        self.wait_for(lambda: all(f"CtrlDiag.REJECTS_{i}" in self.proto.latest for i in range(1, 5))
                      and "CtrlDiag.RX" in self.proto.latest, 0.5)
        diag_before = self.reject_counts()
        signals = {"Command": command, "Scheme": choice_name(before["Scheme"]),
                   "Compensation": int(before.num("Compensation")),
                   "TorqueLimits": int(before.num("TorqueLimits"))}
        signals.update(extra or {})
        state_before = choice_name(before["State"])
        self.mark_status()
        self.send("HostCommand", signals)

        def settled():
            st = self.proto.latest.get("CtrlStatus")
            # The first status after sending may predate the command's processing: judge from
            # the second one on (the controller acts within a control cycle, status is slower).
            # A command whose target is the current state (DISABLE in IDLE, RESET_POSE) is
            # taken as done when no reject shows in those statuses.
            if st is None or self._status_since_mark < 2:
                return None
            state = choice_name(st["State"])
            # Reaching the wanted state from another one is this command's doing (only frames of
            # our session change the state), whatever else was rejected meanwhile: a status read
            # before may not yet count an earlier rejected frame (a retried ENABLE whose first
            # try was refused while the CiA 402 drives were booting).
            if state in want_states and state != state_before:
                return ("ok", st)
            if int(st["RxRejects"]) != rejects_before:
                return ("rejected", st)
            if state in want_states:
                return ("ok", st)
            if state in ("FAULT", "ESTOP") and state != state_before:
                return ("fault", st)
            return None

        outcome = self.wait_for(settled, timeout)
        if outcome is None:
            st = self.get("CtrlStatus") or before
            raise self.NoAnswer(f"{command}: the controller did not reach "
                                f"{'/'.join(want_states)} within {timeout * self.slowdown:g} s "
                                f"(state {choice_name(st['State'])})")
        kind, st = outcome
        if kind == "ok":
            return st
        if kind == "rejected":
            reason = self._reject_reason(diag_before)
            raise self.Refused(f"{command} rejected by the controller in state "
                               f"{choice_name(st['State'])}{reason}")
        raise self.Refused(f"{command}: the controller is in {choice_name(st['State'])}, "
                           f"fault {choice_name(st['FaultCode'])}")

    def _reject_reason(self, diag_before: dict[str, int], wait: float = 0.5) -> str:
        """Which reject counter of CtrlDiag went up (waits briefly for the pages)."""
        def changed():
            now = self._reject_counts_locked()
            return [r for r, n in now.items() if n != diag_before.get(r, n)]

        reasons = self.wait_for(changed, wait)
        return f" ({', '.join(reasons)})" if reasons else ""

    # -- parameter service ----------------------------------------------------------------------
    def param(self, op: str, index: int = 0, field: str = "VALUE", value: float = 0.0, *,
              timeout: float = 2.0, busy_retries: int = 5) -> codec.Frame:
        """One request/response of the parameter service: paced at HostParamRequest's minimum
        gap, retried on BUSY. Returns the CtrlParamResponse (any Result: the caller judges)."""
        gap = min_gap_s("HostParamRequest")
        resp = None
        for _ in range(busy_retries + 1):
            wait = self._param_last + gap * self.slowdown - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            seen = self.frames_received("CtrlParamResponse")
            self.send("HostParamRequest", {"Op": op, "Field": field, "Index": int(index),
                                           "Value": float(value)})
            self._param_last = time.monotonic()

            def answer():
                if self.proto.received.get("CtrlParamResponse", 0) <= seen:
                    return None
                r = self.proto.latest["CtrlParamResponse"]
                if (choice_name(r["Op"]) == op and int(r["Index"]) == int(index)
                        and choice_name(r["Field"]) == field):
                    return r
                return None

            resp = self.wait_for(answer, timeout)
            if resp is None:
                raise self.NoAnswer(f"no CtrlParamResponse to {op} {index} within "
                                    f"{timeout * self.slowdown:g} s")
            if choice_name(resp["Result"]) != "BUSY":
                return resp
            time.sleep(gap * self.slowdown)
        return resp

    def refusal(self, index: int, wait: float = 0.5) -> str | None:
        """The reason of the last refused SET of ``index``, from CtrlDiag's PARAM page (waits
        for a page that arrives after this call)."""
        page = self.wait_new("CtrlDiag.PARAM", wait)
        if page is None or int(page["ParamRefusalIndex"]) != int(index):
            return None
        name = choice_name(page["ParamRefusal"])
        return None if name == "NONE" else name


# CtrlDiag pages the control firmware does not send (the DBC's comment on CtrlDiag: only the
# board's bench image sends STEP_CYCLES).
BENCH_ONLY_PAGES = ("STEP_CYCLES",)


def diag_pages() -> dict[int, str]:
    """The CtrlDiag pages the control firmware sends in turn (what a tool waits for)."""
    return {k: v for k, v in mux_pages("CtrlDiag").items() if v not in BENCH_ONLY_PAGES}


__all__ = ["HostNode", "HostProtocol", "NoAnswer", "NodeError", "PROTOCOL_VERSION", "REJECT_SIGNALS",
           "Refused", "choice_name", "diag_pages", "version_problem"]
