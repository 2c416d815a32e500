"""Decoded frames as text: signal=value with the DBC's unit, enum values by name."""
from __future__ import annotations

import functools
from typing import Any

SKIP = ("CRC",)


@functools.lru_cache(maxsize=None)
def unit(message: str, signal: str) -> str:
    """The DBC's unit of message.signal ('' when it has none)."""
    import pcwproto

    return pcwproto.message(message).get_signal_by_name(signal).unit or ""


def value_text(value: Any) -> str:
    if hasattr(value, "name"):  # cantools NamedSignalValue
        return str(value.name)
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def signals_text(frame, skip: tuple[str, ...] = SKIP) -> str:
    """``X=1.25 m Y=-0.5 m Theta=0.1 rad Counter=3``: every signal with its unit."""
    parts = []
    for key, value in frame.signals.items():
        if key in skip:
            continue
        u = "" if hasattr(value, "name") else unit(frame.name, key)
        parts.append(f"{key}={value_text(value)}{' ' + u if u else ''}")
    return " ".join(parts)
