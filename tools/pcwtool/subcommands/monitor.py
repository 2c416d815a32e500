"""pcwtool monitor: a live decoded view of the bus, one line per message, or scrolling."""
from __future__ import annotations

import argparse


def _run(args: argparse.Namespace) -> int:
    import threading
    import time

    import can

    import pcwproto
    from pcwtool.common import format_signals, open_bus

    lock = threading.Lock()
    rows: dict[tuple[int, str], tuple[float, str, int]] = {}
    rejects: dict[str, int] = {}
    wanted = set(args.filter or [])

    def on_message(msg: can.Message) -> None:
        if msg.is_error_frame:
            with lock:
                rejects["ERROR_FRAME"] = rejects.get("ERROR_FRAME", 0) + 1
            return
        try:
            frame = pcwproto.decode(msg)
        except pcwproto.ProtocolError as exc:
            with lock:
                rejects[exc.reason] = rejects.get(exc.reason, 0) + 1
            if args.scroll and not wanted:
                print(f"{msg.timestamp:17.6f}  0x{msg.arbitration_id:03X}  {exc.reason}: {exc}",
                      flush=True)
            return
        if wanted and frame.name not in wanted:
            return
        text = format_signals(frame)
        if args.scroll:
            print(f"{msg.timestamp:17.6f}  0x{frame.frame_id:03X}  {frame.name:<18} {text}", flush=True)
            return
        key = (frame.frame_id, str(frame.signals.get("Page", "")))
        with lock:
            _, _, n = rows.get(key, (0.0, "", 0))
            rows[key] = (msg.timestamp, f"{frame.name:<18} {text}", n + 1)

    def draw(elapsed: float) -> None:
        with lock:
            lines = [f"pcwtool monitor  {args.interface}:{args.channel}  {elapsed:6.1f} s   "
                     f"(Ctrl-C to stop)"]
            for (frame_id, _), (_, text, n) in sorted(rows.items()):
                lines.append(f"0x{frame_id:03X} {n / max(elapsed, 1e-3):7.1f}/s  {text}")
            if rejects:
                lines.append("invalid: " + "  ".join(f"{k} {v}" for k, v in sorted(rejects.items())))
        print("\x1b[H\x1b[J" + "\n".join(lines), flush=True)

    with open_bus(args) as bus:
        notifier = can.Notifier(bus, [on_message], timeout=0.05)
        start = time.monotonic()
        try:
            while not args.duration or time.monotonic() - start < args.duration:
                time.sleep(args.refresh if not args.scroll else 0.05)
                if not args.scroll:
                    draw(time.monotonic() - start)
        except KeyboardInterrupt:
            pass
        finally:
            notifier.stop()
    if rejects and args.scroll:
        print("invalid: " + "  ".join(f"{k} {v}" for k, v in sorted(rejects.items())))
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "monitor", help="live decoded view of the bus (one line per message, or --scroll)",
        description="Decode every frame with pcwproto (CRC and ranges checked). By default one "
        "line per message (per page for CtrlDiag), updated in place, with its rate; --scroll "
        "prints every frame instead. Invalid frames are counted by reason.")
    p.add_argument("--scroll", action="store_true", help="print every frame, one line each")
    p.add_argument("--filter", nargs="+", metavar="NAME", help="only these messages")
    p.add_argument("--refresh", type=float, default=0.2, help="redraw period in s (default: 0.2)")
    p.add_argument("--duration", type=float, default=0.0, help="stop after S seconds")
    from pcwtool.args import add_interface_args

    add_interface_args(p)
    p.set_defaults(func=_run)
