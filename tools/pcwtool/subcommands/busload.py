"""pcwtool busload: the worst-case bus load of the protocol, from the DBC, per message and total."""
from __future__ import annotations

import argparse

from pcwtool.args import add_json_arg


def _table(bl) -> list[str]:
    lines = [f"{'ID':>5}  {'message':<18} {'sender':<6} {'len':>3} {'kind':<8} {'period':>9} "
             f"{'frame':>9} {'load':>7}"]
    for r in bl.rows:
        lines.append(f"0x{r.frame_id:03X}  {r.name:<18} {r.sender:<6} {r.length:>3} {r.kind:<8} "
                     f"{r.period_s * 1e3:>6.1f} ms {r.frame_time_s * 1e6:>6.1f} us {r.load * 100:>6.2f}%")
    lines.append(f"{'':5}  {'control cycle':<18} {'':<6} {'':>3} {'':<8} {'':>9} {'':>9} "
                 f"{(bl.by_kind('control') + bl.by_kind('sim')) * 100:>6.2f}%")
    lines.append(f"{'':5}  {'total':<18} {'':<6} {'':>3} {'':<8} {'':>9} {'':>9} {bl.total * 100:>6.2f}%")
    return lines


def _drive_bus(args: argparse.Namespace) -> int:
    """The drive bus of CiA 402 drives (protocol/canopen/drives.toml), same rules."""
    from pcwproto import drivebus

    bus = drivebus.load()
    bitrate = args.bitrate
    rows = bus.bus_load(args.control_rate, bitrate)
    total = sum(r["load"] for r in rows)
    if getattr(args, "json", False):
        import json

        print(json.dumps({"bus": "drive", "bitrate": bitrate, "control_rate_hz": args.control_rate,
                          "rows": rows, "total": total, "budget": args.budget,
                          "max_control_rate_hz": bus.max_control_rate(args.budget, bitrate)},
                         indent=2))
        return 1 if args.check and total > args.budget else 0
    print(f"worst-case drive-bus load, CiA 402 drives, classic CAN {bitrate / 1e6:g} Mbit/s, "
          f"control rate {args.control_rate:g} Hz (protocol/canopen/drives.toml; bit stuffing worst "
          f"case, EMCY at its inhibit time; boot-time SDO/NMT left out)")
    print(f"{'COB-ID':>9}  {'message':<24} {'sender':<6} {'n':>2} {'len':>3} {'kind':<8} "
          f"{'period':>9} {'frame':>9} {'load':>7}")
    for r in rows:
        print(f"{r['cob']:>9}  {r['name']:<24} {r['sender']:<6} {r['count']:>2} {r['length']:>3} "
              f"{r['kind']:<8} {r['period_s'] * 1e3:>6.1f} ms {r['frame_time_s'] * 1e6:>6.1f} us "
              f"{r['load'] * 100:>6.2f}%")
    control = sum(r["load"] for r in rows if r["kind"] == "control")
    total = sum(r["load"] for r in rows)
    print(f"{'':9}  {'control cycle':<24} {'':<6} {'':>2} {'':>3} {'':<8} {'':>9} {'':>9} "
          f"{control * 100:>6.2f}%")
    print(f"{'':9}  {'total':<24} {'':<6} {'':>2} {'':>3} {'':<8} {'':>9} {'':>9} {total * 100:>6.2f}%")
    best = bus.max_control_rate(args.budget, bitrate)
    full = bus.max_control_rate(1.0, bitrate)
    print(f"highest control rate on the drive bus: {best:.0f} Hz at {args.budget * 100:.0f}% load "
          f"({full:.0f} Hz at 100%)")
    verdict = "within" if total <= args.budget else "OVER"
    print(f"total {total * 100:.2f}% is {verdict} the {args.budget * 100:.0f}% budget")
    return 1 if args.check and total > args.budget else 0


def _run(args: argparse.Namespace) -> int:
    import json

    import pcwproto

    if args.drive_bus:
        return _drive_bus(args)

    kw = {"include_sim": args.include_sim}
    bl = pcwproto.bus_load(args.control_rate, args.bitrate, fd=args.fd,
                           data_bitrate=args.data_bitrate if args.fd else None, **kw)
    classic = pcwproto.max_control_rate(args.bitrate, budget=args.budget, **kw)
    classic_full = pcwproto.max_control_rate(args.bitrate, budget=1.0, **kw)
    fd = pcwproto.max_control_rate(args.bitrate, budget=args.budget, fd=True,
                                   data_bitrate=args.data_bitrate, **kw)
    fd_full = pcwproto.max_control_rate(args.bitrate, budget=1.0, fd=True,
                                        data_bitrate=args.data_bitrate, **kw)
    over = bl.total > args.budget
    if args.json:
        print(json.dumps({
            "bitrate": args.bitrate, "fd": bool(args.fd),
            "data_bitrate": args.data_bitrate if args.fd else None,
            "control_rate_hz": args.control_rate, "include_sim": bool(args.include_sim),
            "messages": [{"id": r.frame_id, "name": r.name, "sender": r.sender,
                          "length": r.length, "kind": r.kind, "period_s": r.period_s,
                          "frame_time_s": r.frame_time_s, "load": r.load} for r in bl.rows],
            "control_cycle": bl.by_kind("control") + bl.by_kind("sim"),
            "total": bl.total, "budget": args.budget, "within_budget": not over,
            "max_control_rate_hz": {"classic": classic, "classic_full_load": classic_full,
                                    "fd": fd, "fd_full_load": fd_full},
        }))
        return 1 if args.check and over else 0
    mode = (f"CAN FD {args.bitrate / 1e6:g}/{args.data_bitrate / 1e6:g} Mbit/s" if args.fd
            else f"classic CAN {args.bitrate / 1e6:g} Mbit/s")
    print(f"worst-case bus load, {mode}, control rate {args.control_rate:g} Hz "
          f"(bit stuffing worst case, event messages at their minimum gap)")
    print("\n".join(_table(bl)))
    print(f"highest control rate, classic CAN {args.bitrate / 1e6:g} Mbit/s: {classic:.0f} Hz at "
          f"{args.budget * 100:.0f}% load ({classic_full:.0f} Hz at 100%)")
    print(f"highest control rate, CAN FD {args.bitrate / 1e6:g}/{args.data_bitrate / 1e6:g} Mbit/s: "
          f"{fd:.0f} Hz at {args.budget * 100:.0f}% load ({fd_full:.0f} Hz at 100%)")
    verdict = "OVER" if over else "within"
    print(f"total {bl.total * 100:.2f}% is {verdict} the {args.budget * 100:.0f}% budget")
    return 1 if args.check and over else 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "busload", help="worst-case bus load from the DBC (classic CAN or CAN FD)",
        description="Compute the worst-case bus load of protocol/pcw.dbc: cyclic messages at "
        "their GenMsgCycleTime, drive commands and states once per control period, event messages "
        "at their minimum gap (GenMsgDelayTime), worst-case bit stuffing. Prints one line per "
        "message, the total, and the highest control rate for classic CAN and CAN FD.")
    p.add_argument("--bitrate", type=float, default=1_000_000,
                   help="(nominal) bit rate in bit/s (default: 1000000)")
    p.add_argument("--control-rate", type=float, default=500.0,
                   help="control rate in Hz (default: 500, a 2 ms period)")
    p.add_argument("--fd", action="store_true", help="CAN FD with bit-rate switch")
    p.add_argument("--data-bitrate", type=float, default=5_000_000,
                   help="CAN FD data-phase bit rate (default: 5000000)")
    p.add_argument("--include-sim", action="store_true",
                   help="count SimTick too (simulated buses in lockstep mode)")
    p.add_argument("--budget", type=float, default=0.5,
                   help="load ceiling as a fraction, for the verdict and the highest rate (default: 0.5)")
    p.add_argument("--check", action="store_true", help="exit 1 when the total exceeds the budget")
    p.add_argument("--drive-bus", action="store_true",
                   help="the second bus of CiA 402 drives instead (SYNC, PDOs, heartbeats, EMCY of "
                   "protocol/canopen/drives.toml)")
    add_json_arg(p, "the table, the total and the highest control rates")
    p.set_defaults(func=_run)
