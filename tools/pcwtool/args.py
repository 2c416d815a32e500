"""The command-line flags the subcommands share, defined once (imported without python-can, so
`pcwtool --help` stays fast)."""
from __future__ import annotations

import argparse

DEFAULT_INTERFACE = "socketcan"
DEFAULT_CHANNEL = "vcan0"
DEFAULT_BITRATE = 1_000_000
# CtrlInfo comes once a second: wait a bit more than one period for it.
INFO_TIMEOUT_S = 2.5


def _bus_option(text: str) -> tuple[str, object]:
    key, sep, raw = text.partition("=")
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    value: object = raw
    if raw.lower() in ("true", "false"):
        value = raw.lower() == "true"
    else:
        for conv in (int, float):
            try:
                value = conv(raw)
                break
            except ValueError:
                pass
    return key, value


def add_interface_args(parser: argparse.ArgumentParser) -> None:
    """The python-can interface flags every bus-using subcommand takes (one definition)."""
    group = parser.add_argument_group("CAN interface")
    group.add_argument("-i", "--interface", default=DEFAULT_INTERFACE,
                       help=f"python-can interface (default: {DEFAULT_INTERFACE}; e.g. virtual, "
                       "pcan, kvaser, slcan, pcwsim)")
    group.add_argument("-c", "--channel", default=DEFAULT_CHANNEL,
                       help=f"interface channel (default: {DEFAULT_CHANNEL})")
    group.add_argument("-b", "--bitrate", type=int, default=DEFAULT_BITRATE,
                       help=f"bit rate in bit/s, where the interface sets it (default: {DEFAULT_BITRATE})")
    group.add_argument("-O", "--bus-option", action="append", default=[], metavar="KEY=VALUE",
                       type=_bus_option,
                       help="extra keyword argument for can.Bus, repeatable (numbers and "
                       "true/false are converted), e.g. -O realtime_factor=5 for pcwsim, -O fd=true")


def add_session_args(parser: argparse.ArgumentParser) -> None:
    """Interface flags plus the knobs of a commanding session."""
    add_interface_args(parser)
    group = parser.add_argument_group("session")
    group.add_argument("--timeout", type=float, default=2.0,
                       help="seconds to wait for the controller to act on the command (default: 2)")
    group.add_argument("--info-timeout", type=float, default=INFO_TIMEOUT_S,
                       help="seconds to wait for CtrlInfo (sent once a second) to check the "
                       f"protocol version (default: {INFO_TIMEOUT_S})")
