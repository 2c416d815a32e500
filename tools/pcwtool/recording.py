"""Record what one command sent and received to a python-can log (`pcwtool move --log FILE`).

A listen-only `pcwtool log` in another process sees every frame on the bus; a commanding command
records its own exchange here: the frames it received (CtrlStatus, CtrlPose, ...) and the frames
it sent (HostCommand, HostMoveGoal, HostHeartbeat). Sent frames carry no bus timestamp, so they
are stamped on the bus's clock, extrapolated from the last received frame (the simulator's
clock, a device's, or the kernel's), which keeps one time base in the file.
"""
from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator

import can

from pcwtool.errors import ToolError, UsageError

class _Tap:
    """Wraps one bus's send and recv (instance attributes, restored on close) into a logger."""

    def __init__(self, bus: can.BusABC, logger: can.Listener) -> None:
        self.bus, self.logger = bus, logger
        self.lock = threading.Lock()
        self.frames = 0
        self._anchor: tuple[float, float] | None = None  # (bus timestamp, monotonic) of last rx
        self._send, self._recv = bus.send, bus.recv
        bus.send, bus.recv = self.send, self.recv

    def _write(self, msg: can.Message) -> None:
        with self.lock:
            self.logger.on_message_received(msg)
            self.frames += 1

    def recv(self, timeout: float | None = None) -> can.Message | None:
        msg = self._recv(timeout)
        if msg is not None:
            self._anchor = (float(msg.timestamp or time.time()), time.monotonic())
            self._write(msg)
        return msg

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._send(msg, timeout)
        anchor = self._anchor
        stamp = (anchor[0] + time.monotonic() - anchor[1]) if anchor else time.time()
        self._write(can.Message(timestamp=stamp, arbitration_id=msg.arbitration_id,
                                is_extended_id=msg.is_extended_id, data=bytes(msg.data),
                                dlc=msg.dlc, channel=msg.channel, is_rx=False))

    def close(self) -> None:
        self.bus.send, self.bus.recv = self._send, self._recv


@contextlib.contextmanager
def recorded(bus: can.BusABC, path: str | None) -> Iterator[_Tap | None]:
    """Record the bus's traffic to ``path`` for the duration of the block (nothing if None).

    Enter it before the Session (so the Session's receive thread and periodic sender use the
    wrapped methods) and leave it after."""
    if path is None:
        yield None
        return
    try:
        logger = can.Logger(path)  # the writer is chosen by the file's suffix
    except (ValueError, ImportError) as exc:
        raise UsageError(f"cannot write {path}: {exc}") from None
    except OSError as exc:
        raise ToolError(f"cannot write {path}: {exc}") from None
    tap = _Tap(bus, logger)
    try:
        yield tap
    finally:
        tap.close()
        logger.stop()
