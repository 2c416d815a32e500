"""pcwtool log FILE: record the bus to a python-can log file (.asc, .blf, .log, .csv, ...)."""
from __future__ import annotations

import argparse

from pcwtool.args import add_interface_args

FORMATS = (".asc", ".blf", ".log", ".csv", ".txt", ".db", ".mf4", ".trc")


def _run(args: argparse.Namespace) -> int:
    import threading
    import time
    from pathlib import Path

    import can

    from pcwtool.common import open_bus
    from pcwtool.errors import ToolError

    suffix = Path(args.file).suffix.lower()
    if suffix not in FORMATS:
        raise ToolError(f"unknown log format {suffix!r}: use one of {', '.join(FORMATS)}")
    done = threading.Event()
    count = 0

    def counter(msg: can.Message) -> None:
        nonlocal count
        count += 1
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
            pass
        finally:
            notifier.stop()  # also stops (flushes and closes) the logger
        elapsed = time.monotonic() - start
    print(f"{count} frames in {elapsed:.1f} s to {args.file}")
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "log", help="record the bus to FILE (.asc, .blf, .log, .csv) with python-can's writers",
        description="Record every frame (raw, with timestamps) to FILE; python-can picks the "
        "writer from the extension: .asc (Vector ASCII), .blf (Vector binary), .log (candump), "
        ".csv, .txt, .db (SQLite), .mf4, .trc. Stops after --duration seconds, --count frames, "
        "or Ctrl-C. `pcwtool plot FILE` decodes it.")
    p.add_argument("file", metavar="FILE", help="output file; the extension selects the format")
    p.add_argument("--duration", type=float, default=0.0, help="stop after S seconds")
    p.add_argument("--count", type=int, default=0, help="stop after N frames")
    add_interface_args(p)
    p.set_defaults(func=_run)
