"""pcwtool dbc: the message table of protocol/pcw.dbc."""
from __future__ import annotations

import argparse


def _cycle(msg) -> str:
    from pcwproto import dbc

    if dbc.is_control_cycle(msg):
        return "control"
    if dbc.send_type(msg) == "Spontaneous":
        return f"event>={dbc.min_interval_ms(msg)}ms"
    return f"{msg.cycle_time} ms"


def _signal_line(sig) -> str:
    kind = "float32" if sig.is_float else f"{'s' if sig.is_signed else 'u'}{sig.length}"
    parts = [f"    {sig.name:<18} bit {sig.start:>2} {kind:<7}"]
    if sig.multiplexer_ids:
        parts.append(f"page {','.join(str(i) for i in sig.multiplexer_ids)}")
    if sig.is_multiplexer:
        parts.append("multiplexer")
    parts.append(f"scale {sig.scale:g} offset {sig.offset:g} [{sig.minimum:g}, {sig.maximum:g}]"
                 f" {sig.unit or ''}".rstrip())
    if sig.choices:
        parts.append("{" + ", ".join(f"{k}={v}" for k, v in sig.choices.items()) + "}")
    return "  ".join(parts)


def _run(args: argparse.Namespace) -> int:
    import pcwproto

    db = pcwproto.load_database()
    print(f"protocol/pcw.dbc, protocol version {pcwproto.PROTOCOL_VERSION}; "
          "cycle 'control' = once per control period")
    print(f"{'ID':>5}  {'name':<18} {'sender':<6} {'receivers':<22} {'cycle':<13} {'len':>3}  signals")
    for msg in sorted(db.messages, key=lambda m: m.frame_id):
        receivers = sorted({r for s in msg.signals for r in s.receivers} - set(msg.senders))
        names = ", ".join(s.name for s in msg.signals)
        print(f"0x{msg.frame_id:03X}  {msg.name:<18} {','.join(msg.senders):<6} "
              f"{','.join(receivers):<22} {_cycle(msg):<13} {msg.length:>3}  {names}")
        if args.signals:
            for sig in msg.signals:
                print(_signal_line(sig))
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "dbc", help="print the message table of the protocol (ID, name, sender, receivers, cycle, "
        "length, signals)",
        description="Print protocol/pcw.dbc as a table; --signals adds every signal's position, "
        "type, scale, range, unit and value table.")
    p.add_argument("--signals", action="store_true", help="one line per signal as well")
    p.set_defaults(func=_run)
