"""What the subcommands share: the interface flags, the bus, and a session with the controller.

A Session is what every command that commands the robot uses:
- it sends HostHeartbeat every 50 ms from python-can's cyclic sender (the 16 frames of a counter
  cycle in turn: the kernel's broadcast manager on SocketCAN, a background thread elsewhere);
- it decodes the controller's frames with pcwproto (a can.Notifier listener) and keeps the latest
  of each message;
- it checks CtrlInfo.ProtocolVersion and refuses a firmware newer than this tool;
- it sends commands with their own alive counters and tells a rejection (RxRejects went up, with
  the reason from CtrlDiag when it arrives) and a fault (State FAULT/ESTOP, FaultCode) apart from
  success.
"""
from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

import can

import pcwproto
from pcwproto import e2e
from pcwtool.errors import CommandFailed, NoResponse, ToolError

from pcwtool.args import (DEFAULT_BITRATE, DEFAULT_CHANNEL, DEFAULT_INTERFACE,  # noqa: F401
                          INFO_TIMEOUT_S, add_interface_args, add_session_args)

HEARTBEAT_PERIOD_S = pcwproto.cycle_s("HostHeartbeat")

REJECT_SIGNALS = {
    "RejBadCrc": "BAD_CRC", "RejBadCounter": "BAD_COUNTER", "RejBadLength": "BAD_LENGTH",
    "RejUnknownId": "UNKNOWN_ID", "RejOutOfRange": "OUT_OF_RANGE", "RejNotAllowed": "NOT_ALLOWED",
}


def open_bus(args: argparse.Namespace) -> can.BusABC:
    """The bus the flags name. Errors become one clear line."""
    kwargs: dict[str, Any] = {"interface": args.interface, "channel": args.channel}
    if args.bitrate:
        kwargs["bitrate"] = args.bitrate
    kwargs.update(dict(getattr(args, "bus_option", []) or []))
    try:
        return can.Bus(**kwargs)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise ToolError(f"cannot open {args.interface} channel {args.channel}: {exc}") from None


def choice_name(value: Any) -> str:
    """The name of an enum signal value (cantools NamedSignalValue) or the number."""
    return str(getattr(value, "name", value))


class Session:
    """A commanding session with the controller over one bus. Use as a context manager."""

    def __init__(self, bus: can.BusABC, *, heartbeat: bool = True,
                 heartbeat_period: float = HEARTBEAT_PERIOD_S) -> None:
        self.bus = bus
        self._lock = threading.Condition()
        self.latest: dict[str, pcwproto.Frame] = {}
        self.received: dict[str, int] = {}
        self.bad_frames = 0
        self._senders: dict[str, e2e.CounterSender] = {}
        self._heartbeat_period = heartbeat_period
        self._heartbeat_task: can.broadcastmanager.CyclicSendTaskABC | None = None
        self._want_heartbeat = heartbeat
        self._notifier: can.Notifier | None = None
        self._heartbeat_started = 0.0
        self._commands_synced = False
        self._status_since_mark = 0

    # -- life cycle -------------------------------------------------------------------------
    def __enter__(self) -> Session:
        self._notifier = can.Notifier(self.bus, [self._on_message], timeout=0.05)
        if self._want_heartbeat:
            self.start_heartbeat()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.stop_heartbeat()
        if self._notifier is not None:
            self._notifier.stop()
            self._notifier = None

    def start_heartbeat(self) -> None:
        """HostHeartbeat every period from python-can's cyclic sender: the 16 frames of one
        counter cycle, each with its Counter and CRC, sent in turn (on SocketCAN the kernel's
        broadcast manager times them; elsewhere python-can's sender thread)."""
        if self._heartbeat_task is not None:
            return
        frames = [pcwproto.encode("HostHeartbeat", {}, counter=c) for c in range(e2e.COUNTER_MOD)]
        self._heartbeat_task = self.bus.send_periodic(frames, self._heartbeat_period)
        self._heartbeat_started = time.monotonic()

    def stop_heartbeat(self) -> None:
        if self._heartbeat_task is not None:
            self._heartbeat_task.stop()
            self._heartbeat_task = None

    # -- receive ----------------------------------------------------------------------------
    def _on_message(self, msg: can.Message) -> None:
        if msg.is_error_frame or msg.is_extended_id:
            return
        try:
            frame = pcwproto.decode(msg)
        except pcwproto.ProtocolError:
            with self._lock:
                self.bad_frames += 1
            return
        with self._lock:
            key = frame.name
            if frame.name == "CtrlDiag":
                key = f"CtrlDiag.{choice_name(frame['Page'])}"
            if key == "CtrlStatus":
                self._status_since_mark += 1
            self.latest[key] = frame
            self.received[key] = self.received.get(key, 0) + 1
            self._lock.notify_all()

    def wait_for(self, predicate: Callable[[], Any], timeout: float) -> Any:
        """Wait until predicate() (called with the lock held) returns something truthy."""
        deadline = time.monotonic() + timeout
        with self._lock:
            while True:
                result = predicate()
                if result:
                    return result
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._lock.wait(min(left, 0.05))

    def wait_new(self, name: str, timeout: float) -> pcwproto.Frame | None:
        """The next frame of ``name`` received after this call."""
        with self._lock:
            start = self.received.get(name, 0)
        return self.wait_for(lambda: self.received.get(name, 0) > start and self.latest[name], timeout)

    def get(self, name: str) -> pcwproto.Frame | None:
        with self._lock:
            return self.latest.get(name)

    # -- version ----------------------------------------------------------------------------
    def check_version(self, timeout: float = INFO_TIMEOUT_S) -> pcwproto.Frame:
        info = self.wait_for(lambda: self.latest.get("CtrlInfo"), timeout)
        if info is None:
            raise NoResponse(f"no CtrlInfo from the controller within {timeout:g} s: is it running "
                             f"and on this channel ({self.bus.channel_info})?")
        fw = int(info["ProtocolVersion"])
        ours = pcwproto.PROTOCOL_VERSION
        if fw > ours:
            raise ToolError(
                f"the firmware speaks protocol version {fw}, this pcwtool only knows version {ours}: "
                "update pcwtool (protocol/pcw.dbc) before commanding this robot")
        if fw < ours:
            print(f"pcwtool: warning: firmware protocol version {fw} is older than pcwtool's {ours}",
                  file=sys.stderr)
        return info

    # -- send -------------------------------------------------------------------------------
    def _sender(self, name: str) -> e2e.CounterSender:
        return self._senders.setdefault(name, e2e.CounterSender())

    def send(self, name: str, signals: Mapping[str, Any]) -> int:
        """Encode (range-checked) and send; returns the Counter used."""
        counter = self._sender(name).next()
        msg = pcwproto.encode(name, signals, counter)
        try:
            self.bus.send(msg, timeout=0.2)
        except can.CanError as exc:
            raise ToolError(f"cannot send {name}: {exc}") from None
        return counter

    def status(self, timeout: float = 0.5) -> pcwproto.Frame:
        st = self.wait_for(lambda: self.latest.get("CtrlStatus"), timeout)
        if st is None:
            raise NoResponse(f"no CtrlStatus from the controller within {timeout:g} s")
        return st

    def mark_status(self) -> None:
        """Start counting the CtrlStatus frames that arrive from now on."""
        with self._lock:
            self._status_since_mark = 0

    def seed_counter(self, name: str, start: int) -> None:
        """Start the counter of stream ``name`` at ``start`` (e.g. after what the controller saw)."""
        self._senders[name] = e2e.CounterSender(start % e2e.COUNTER_MOD)

    def frames_received(self, name: str) -> int:
        with self._lock:
            return self.received.get(name, 0)

    def wait_heartbeat_established(self, beats: int = 3) -> None:
        """Let a few heartbeats go out first: the controller enables only with a fresh heartbeat,
        and its receiver may drop the first one of a new run as out of sequence."""
        if self._heartbeat_task is None:
            return
        left = self._heartbeat_started + beats * self._heartbeat_period - time.monotonic()
        if left > 0:
            time.sleep(left)

    def sync_commands(self) -> None:
        """Bring the HostCommand counter in sequence with the controller's receiver.

        Each pcwtool run starts its counters at 0, and the controller still remembers the last
        counter of the previous run: a first command could be taken as a repetition (or a wrong
        sequence) and be rejected. A NOP first fixes that whatever the controller remembers:
        accepted, or rejected as REPEATED (the reference stays, so the next counter is in
        sequence) or WRONG_SEQUENCE (the receiver adopts it). The next status is awaited so that a
        rejected NOP is not mistaken for a rejection of the real command.
        """
        if self._commands_synced:
            return
        st = self.status()
        self.mark_status()
        self.send("HostCommand", {"Command": "NOP", "Scheme": choice_name(st["Scheme"]),
                                  "Compensation": int(st.num("Compensation")),
                                  "TorqueLimits": int(st.num("TorqueLimits"))})
        # As for a command: the second status after it includes its reject, if any.
        self.wait_for(lambda: self._status_since_mark >= 2, 1.0)
        self._commands_synced = True

    def reject_counts(self) -> dict[str, int]:
        """CtrlDiag's reject counters by reason, as last received."""
        with self._lock:
            return self._reject_counts_locked()

    def _reject_counts_locked(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for frame in self.latest.values():
            if frame.name == "CtrlDiag":
                for sig, reason in REJECT_SIGNALS.items():
                    if sig in frame.signals:
                        out[reason] = int(frame[sig])
        return out

    def command(self, command: str, want_states: tuple[str, ...], timeout: float,
                extra: Mapping[str, Any] | None = None) -> pcwproto.Frame:
        """Send HostCommand and wait for CtrlStatus.State in want_states.

        CommandFailed when RxRejects goes up before that (rejected; the reason from CtrlDiag's
        reject counters when they arrive), when the state becomes FAULT or ESTOP unasked, or when
        nothing happens within the timeout.
        """
        self.status(timeout=max(timeout, 0.5))
        self.wait_heartbeat_established()
        self.sync_commands()
        before = self.status(timeout=max(timeout, 0.5))
        rejects_before = int(before["RxRejects"])
        # The reject pages of CtrlDiag come in turn; with them a rejection can say why.
        self.wait_for(lambda: all(f"CtrlDiag.REJECTS_{i}" in self.latest for i in range(1, 5)),
                      0.3)
        diag_before = self.reject_counts()
        signals = {"Command": command, "Scheme": choice_name(before["Scheme"]),
                   "Compensation": int(before.num("Compensation")),
                   "TorqueLimits": int(before.num("TorqueLimits"))}
        signals.update(extra or {})
        state_before = choice_name(before["State"])
        self.mark_status()
        self.send("HostCommand", signals)

        def settled():
            st = self.latest.get("CtrlStatus")
            # The first status after sending may predate the command's processing: judge from
            # the second one on (the controller acts within a control cycle, status is slower).
            # A command whose target is the current state (DISABLE in IDLE, RESET_POSE) is
            # taken as done when no reject shows in those statuses.
            if st is None or self._status_since_mark < 2:
                return None
            state = choice_name(st["State"])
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
            raise CommandFailed(f"{command}: the controller did not reach "
                                f"{'/'.join(want_states)} within {timeout:g} s "
                                f"(state {choice_name(st['State'])})")
        kind, st = outcome
        if kind == "ok":
            return st
        if kind == "rejected":
            reason = self._reject_reason(diag_before)
            raise CommandFailed(f"{command} rejected by the controller in state "
                                f"{choice_name(st['State'])}{reason}")
        raise CommandFailed(f"{command}: the controller is in {choice_name(st['State'])}, "
                            f"fault {choice_name(st['FaultCode'])}")

    def _reject_reason(self, diag_before: dict[str, int], wait: float = 0.3) -> str:
        """Which reject counter of CtrlDiag went up (waits briefly for the pages)."""
        def changed():
            now = self._reject_counts_locked()
            return [r for r, n in now.items() if n != diag_before.get(r, n)]

        reasons = self.wait_for(changed, wait)
        return f" ({', '.join(reasons)})" if reasons else ""


def run_command(args: argparse.Namespace, command: str, want_states: tuple[str, ...],
                extra: Mapping[str, Any] | None = None, check_version: bool = True) -> int:
    """The body of enable/disable/clear: session, version check, command, report."""
    with open_bus(args) as bus, Session(bus) as session:
        if check_version:
            session.check_version(args.info_timeout)
        st = session.command(command, want_states, args.timeout, extra)
        print(f"{command}: state {choice_name(st['State'])}")
    return 0
