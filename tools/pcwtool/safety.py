"""Leaving the robot safe when a commanding pcwtool is interrupted or fails.

Without this, Ctrl-C or SIGTERM during a move ended the heartbeat and left the robot to trip its
host watchdog (a FAULT after 250 ms, a stop to fault). `stops_robot(session)` sends DISABLE
first: a moving robot makes its controlled stop (STOPPING, then IDLE) while the heartbeat still
runs, and only then does the command exit (128 + signal number).
"""
from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator

from pcwtool.errors import Interrupted, ToolError

# A stop from full speed with the default deceleration and settle time takes about 1.5 s.
STOP_TIMEOUT_S = 5.0


@contextlib.contextmanager
def signals_to(handler) -> Iterator[None]:
    """SIGINT and SIGTERM go to ``handler`` while the block runs. Handlers can be set in the main
    thread only; elsewhere (pcwtool called in-process by a test's thread) the block runs with the
    process's own."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def _second_signal_abandons() -> Iterator[None]:
    """While the robot is being stopped, one more Ctrl-C only says what is happening; a third
    leaves without waiting for the confirmation."""
    seen = 0

    def handler(signum, frame):
        nonlocal seen
        seen += 1
        if seen >= 2:
            raise Interrupted(signum)
        print("pcwtool: stopping the robot (DISABLE sent); interrupt again to leave without "
              "waiting", file=sys.stderr)

    with signals_to(handler):
        yield


def disable(session, why: str, timeout: float = STOP_TIMEOUT_S) -> None:
    """Send DISABLE and wait for IDLE, with one line on stderr (never raises a ToolError)."""
    from pcwtool.common import choice_name

    st = session.get("CtrlStatus")
    if st is not None and choice_name(st["State"]) in ("FAULT", "ESTOP"):
        return  # stopped already; DISABLE would only be refused
    print(f"pcwtool: {why}: sending DISABLE", file=sys.stderr, flush=True)
    try:
        with _second_signal_abandons():
            st = session.command("DISABLE", ("IDLE",), timeout)
        print(f"pcwtool: DISABLE: state {choice_name(st['State'])}", file=sys.stderr)
    except Interrupted:
        print("pcwtool: DISABLE sent; left without the controller's confirmation", file=sys.stderr)
    except ToolError as exc:
        print(f"pcwtool: DISABLE: {exc}", file=sys.stderr)


@contextlib.contextmanager
def stops_robot(session, timeout: float = STOP_TIMEOUT_S) -> Iterator[None]:
    """DISABLE when the block is interrupted (SIGINT/SIGTERM), then re-raise; ``timeout`` is how
    long to wait for IDLE (at least STOP_TIMEOUT_S)."""
    try:
        yield
    except KeyboardInterrupt as exc:  # Interrupted (SIGINT/SIGTERM) is one
        disable(session, f"interrupted ({getattr(exc, 'name', 'SIGINT')})",
                max(timeout, STOP_TIMEOUT_S))
        raise
