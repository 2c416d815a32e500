"""pcwtool log FILE: record the bus to a python-can log file (.asc, .blf, .log, .csv, ...).

At the end it says how much bus time the frames span against the wall-clock time recorded: a
simulator that cannot keep up with real time (or a device whose clock runs off) shows there, as
in "194 frames in 2.0 s" whose timestamps held only 0.6 s of the robot's time.
"""
from __future__ import annotations

import argparse

from pcwtool.args import LOG_FORMATS, add_interface_args, log_path

# Below this ratio of bus time to wall time, the summary says the sender runs behind.
BEHIND_RATIO = 0.9


def bus_time_note(frames: int, wall_s: float, first: float | None, last: float | None,
                  bus=None) -> str:
    """The summary's second half: the timestamps' span, and a note when it falls short."""
    if frames < 2 or first is None or last is None:
        return ""
    span = last - first
    text = f"; the frames' timestamps span {span:.2f} s"
    if wall_s > 0.5 and span < BEHIND_RATIO * wall_s:
        text += (f": the sender ran {span / wall_s:.2f}x real time, behind the wall clock "
                 "(a simulator that cannot keep up?)")
    lag = getattr(bus, "lag_s", None)
    sim = getattr(bus, "sim_time", None)
    if isinstance(sim, float) and isinstance(lag, float):
        text += f"; pcwsim: {sim:.2f} s simulated, {lag:.2f} s behind its pacing"
    return text


def _run(args: argparse.Namespace) -> int:
    import threading
    import time

    import can

    from pcwtool.common import open_bus
    from pcwtool.errors import ToolError

    done = threading.Event()
    count = 0
    stamps: list[float | None] = [None, None]

    def counter(msg: can.Message) -> None:
        nonlocal count
        count += 1
        if stamps[0] is None:
            stamps[0] = msg.timestamp
        stamps[1] = msg.timestamp
        if args.count and count >= args.count:
            done.set()

    with open_bus(args) as bus:
        try:
            logger = can.Logger(args.file)  # the writer is chosen by the file extension
        except (ValueError, ImportError, OSError) as exc:
            raise ToolError(f"cannot write {args.file}: {exc}") from None
        notifier = can.Notifier(bus, [logger, counter], timeout=0.05)
        start = time.monotonic()
        try:
            done.wait(args.duration if args.duration else None)
        except KeyboardInterrupt:
            pass  # Ctrl-C or SIGTERM ends a recording; the file is closed properly below
        finally:
            notifier.stop()  # also stops (flushes and closes) the logger
        elapsed = time.monotonic() - start
        note = bus_time_note(count, elapsed, stamps[0], stamps[1], bus)
    print(f"{count} frames in {elapsed:.1f} s to {args.file}{note}")
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "log", help="record the bus to FILE (.asc, .blf, .log, .csv) with python-can's writers",
        description="Record every frame (raw, with timestamps) to FILE; python-can picks the "
        "writer from the extension: .asc (Vector ASCII), .blf (Vector binary), .log (candump), "
        ".csv, .txt, .db (SQLite), .mf4, .trc. Stops after --duration seconds, --count frames, "
        "or Ctrl-C/SIGTERM (exit status 0, the file complete). The summary compares the bus time "
        "the frames span with the wall-clock time. `pcwtool plot FILE` decodes it.")
    p.add_argument("file", metavar="FILE", type=log_path,
                   help=f"output file; the extension selects the format ({' '.join(LOG_FORMATS)})")
    p.add_argument("--duration", type=float, default=0.0, help="stop after S seconds")
    p.add_argument("--count", type=int, default=0, help="stop after N frames")
    add_interface_args(p)
    p.set_defaults(func=_run)
