"""pcwtool monitor: a live decoded view of the bus, one line per message, or scrolling.

Frames are decoded on python-can's receive thread and printed from the main thread, so a reader
that goes away (`| head`) ends the command cleanly. On a terminal the table is redrawn in place;
into a pipe or a file it is printed once, at the end, without escape codes.
"""
from __future__ import annotations

import argparse


def _message_names() -> list[str]:
    import pcwproto

    return sorted(m.name for m in pcwproto.load_database().messages)


def message_name(text: str) -> str:
    """argparse type: a message of protocol/pcw.dbc."""
    names = _message_names()
    if text in names:
        return text
    import difflib

    close = difflib.get_close_matches(text, names, 3, 0.5)
    raise argparse.ArgumentTypeError(
        f"no message {text!r} in protocol/pcw.dbc" + (f" (did you mean {', '.join(close)}?)" if close else "")
        + f"; messages: {', '.join(names)}")


def _filter_names(**_kw) -> list[str]:
    return _message_names()


def _run(args: argparse.Namespace) -> int:
    import queue
    import sys
    import threading
    import time

    import can

    import pcwproto
    from pcwtool.common import open_bus
    from pcwtool.render import signals_text

    lock = threading.Lock()
    rows: dict[tuple[int, str], tuple[str, int]] = {}
    invalid: dict[str, int] = {}
    lines: queue.Queue[str] = queue.Queue(maxsize=100_000)
    wanted = set(args.filter or [])
    on_terminal = sys.stdout.isatty()

    def on_message(msg: can.Message) -> None:
        if msg.is_error_frame:
            with lock:
                invalid["ERROR_FRAME"] = invalid.get("ERROR_FRAME", 0) + 1
            return
        try:
            frame = pcwproto.decode(msg)
        except pcwproto.ProtocolError as exc:
            with lock:
                invalid[exc.reason] = invalid.get(exc.reason, 0) + 1
            if args.scroll and not wanted:
                lines.put(f"{msg.timestamp:17.6f}  0x{msg.arbitration_id:03X}  {exc.reason}: {exc}")
            return
        if wanted and frame.name not in wanted:
            return
        text = f"{frame.name:<18} {signals_text(frame)}"
        if args.scroll:
            lines.put(f"{msg.timestamp:17.6f}  0x{frame.frame_id:03X}  {text}")
            return
        key = (frame.frame_id, str(frame.signals.get("Page", "")))
        with lock:
            n = rows.get(key, ("", 0))[1]
            rows[key] = (text, n + 1)

    def table(elapsed: float) -> str:
        with lock:
            out = [f"pcwtool monitor  {args.interface}:{args.channel}  {elapsed:6.1f} s"
                   + ("   (Ctrl-C to stop)" if on_terminal else "")]
            for (frame_id, _), (text, n) in sorted(rows.items()):
                out.append(f"0x{frame_id:03X} {n / max(elapsed, 1e-3):7.1f}/s  {text}")
            if invalid:
                out.append("invalid: " + "  ".join(f"{k} {v}" for k, v in sorted(invalid.items())))
        return "\n".join(out)

    def drain() -> None:
        while True:
            try:
                line = lines.get_nowait()
            except queue.Empty:
                return
            print(line)

    with open_bus(args) as bus:
        notifier = can.Notifier(bus, [on_message], timeout=0.05)
        start = time.monotonic()
        try:
            while not args.duration or time.monotonic() - start < args.duration:
                time.sleep(0.05 if args.scroll else args.refresh)
                if args.scroll:
                    drain()
                    sys.stdout.flush()
                elif on_terminal:
                    print("\x1b[H\x1b[J" + table(time.monotonic() - start), flush=True)
        except KeyboardInterrupt:
            pass  # Ctrl-C (or SIGTERM) is how a monitor ends
        finally:
            notifier.stop()
        elapsed = time.monotonic() - start
    if args.scroll:
        drain()
        if invalid:
            print("invalid: " + "  ".join(f"{k} {v}" for k, v in sorted(invalid.items())))
    elif not on_terminal:
        print(table(elapsed))
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "monitor", help="live decoded view of the bus (one line per message, or --scroll)",
        description="Decode every frame with pcwproto (CRC and ranges checked), signals with the "
        "DBC's units. By default one line per message (per page for CtrlDiag) with its rate, "
        "redrawn in place on a terminal, printed once at the end into a pipe or a file; --scroll "
        "prints every frame instead. Invalid frames are counted by reason. Runs until Ctrl-C "
        "(exit status 0) or --duration.")
    p.add_argument("--scroll", action="store_true", help="print every frame, one line each")
    p.add_argument("--filter", nargs="+", metavar="NAME", type=message_name,
                   help="only these messages (names of protocol/pcw.dbc)").completer = _filter_names
    p.add_argument("--refresh", type=float, default=0.2, help="redraw period in s (default: 0.2)")
    p.add_argument("--duration", type=float, default=0.0, help="stop after S seconds")
    from pcwtool.args import add_interface_args

    add_interface_args(p)
    p.set_defaults(func=_run)
