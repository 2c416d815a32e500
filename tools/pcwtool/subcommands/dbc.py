"""pcwtool dbc: the message table of protocol/pcw.dbc."""
from __future__ import annotations

import argparse

from pcwtool.args import add_json_arg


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


def _message_doc(msg) -> dict:
    from pcwproto import dbc

    receivers = sorted({r for s in msg.signals for r in s.receivers} - set(msg.senders))
    return {
        "id": msg.frame_id, "name": msg.name, "senders": list(msg.senders),
        "receivers": receivers, "length": msg.length,
        "cycle_time_ms": msg.cycle_time, "control_cycle": dbc.is_control_cycle(msg),
        "send_type": dbc.send_type(msg),
        "min_interval_ms": dbc.min_interval_ms(msg) if dbc.send_type(msg) == "Spontaneous" else None,
        "comment": msg.comment,
        "signals": [{
            "name": sig.name, "start": sig.start, "length": sig.length,
            "type": "float32" if sig.is_float else ("signed" if sig.is_signed else "unsigned"),
            "scale": sig.scale, "offset": sig.offset, "minimum": sig.minimum,
            "maximum": sig.maximum, "unit": sig.unit or "",
            "choices": {str(k): str(v) for k, v in (sig.choices or {}).items()} or None,
            "multiplexer": bool(sig.is_multiplexer),
            "pages": list(sig.multiplexer_ids) if sig.multiplexer_ids else None,
            "comment": sig.comment,
        } for sig in msg.signals],
    }


def _run(args: argparse.Namespace) -> int:
    import json

    import pcwproto

    db = pcwproto.load_database()
    messages = sorted(db.messages, key=lambda m: m.frame_id)
    if args.json:
        print(json.dumps({"protocol_version": pcwproto.PROTOCOL_VERSION,
                          "dbc": str(pcwproto.DBC_PATH),
                          "messages": [_message_doc(m) for m in messages]}))
        return 0
    print(f"protocol/pcw.dbc, protocol version {pcwproto.PROTOCOL_VERSION}; "
          "cycle 'control' = once per control period")
    print(f"{'ID':>5}  {'name':<18} {'sender':<6} {'receivers':<22} {'cycle':<13} {'len':>3}  signals")
    for msg in messages:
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
    add_json_arg(p, "every message with its signals (position, type, scale, range, unit, "
                 "value table, comments)")
    p.set_defaults(func=_run)
