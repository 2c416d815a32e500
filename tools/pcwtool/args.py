"""The command-line parsing the subcommands share, defined once (imported without python-can, so
`pcwtool --help` stays fast): the parser class, the interface flags, their checks after parsing.
"""
from __future__ import annotations

import argparse
import json
import os
import re

DEFAULT_INTERFACE = "socketcan"
DEFAULT_BITRATE = 1_000_000
# The channel when -c is not given, per interface; others get python-can's own configuration
# (CAN_CHANNEL, can.ini). socketcand's is what `pcwsim serve` offers.
DEFAULT_CHANNELS = {"socketcan": "vcan0", "socketcand": "pcw0", "pcwsim": "pcwsim"}
DEFAULT_CHANNEL = DEFAULT_CHANNELS[DEFAULT_INTERFACE]
# socketcand's default TCP port (also `pcwsim serve`'s); the host is the local machine.
SOCKETCAND_HOST = "127.0.0.1"
SOCKETCAND_PORT = 29536
# CtrlInfo comes once a second: wait a bit more than one period for it.
INFO_TIMEOUT_S = 2.5
# Keyword options python-can's own configuration understands for every interface.
GENERIC_BUS_OPTIONS = frozenset({"bitrate", "data_bitrate", "fd", "timing", "can_filters",
                                 "receive_own_messages"})

# A number, or a comma-separated list of numbers, with a leading minus: a value, not an option.
_NUMBER = r"(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
NEGATIVE_NUMBERS = re.compile(rf"^-{_NUMBER}(?:,\s*[-+]?{_NUMBER})*$")


class PcwArgumentParser(argparse.ArgumentParser):
    """argparse, with negative numbers and comma lists of numbers taken as values in the space
    form (`--force -100,0,0`, `move -1e-3 0 0`), not as unknown options. Subparsers inherit the
    class, so every subcommand parses alike."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)
        # argparse asks this pattern whether "-..." is a negative number (private, stable since
        # Python 2.7; 3.13 loosened its own to the same effect for plain numbers).
        self._negative_number_matcher = NEGATIVE_NUMBERS


def dbc_value(message: str, signal: str):
    """argparse type: a number within the DBC range of message.signal (range and unit from the
    DBC, checked the way pcwproto encodes it)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        import pcwproto
        from pcwproto.codec import check_value

        msg = pcwproto.message(message)
        try:
            check_value(msg, msg.get_signal_by_name(signal), value)
        except pcwproto.ProtocolError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return value

    parse.__name__ = f"{message}.{signal}"
    return parse


def _bus_option(text: str) -> tuple[str, object]:
    """KEY=VALUE, the value converted as python-can converts its own --bus-kwargs."""
    key, sep, raw = text.partition("=")
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    from can.util import cast_from_string

    return key, cast_from_string(raw)


def _interfaces(**_kw) -> list[str]:
    """argcomplete: python-can's interface names (with entry points such as pcwsim)."""
    import can

    return sorted(can.interfaces.VALID_INTERFACES)


def add_interface_args(parser: argparse.ArgumentParser) -> None:
    """The python-can interface flags every bus-using subcommand takes (one definition)."""
    group = parser.add_argument_group("CAN interface")
    group.add_argument("-i", "--interface", default=DEFAULT_INTERFACE,
                       help=f"python-can interface (default: {DEFAULT_INTERFACE}; e.g. socketcand "
                       "for `pcwsim serve`, pcwsim, virtual, pcan, kvaser, slcan)"
                       ).completer = _interfaces
    group.add_argument("-c", "--channel", default=None,
                       help="interface channel (default: vcan0 for socketcan, pcw0 for "
                       "socketcand, pcwsim for pcwsim; else python-can's configuration)")
    group.add_argument("-b", "--bitrate", type=int, default=DEFAULT_BITRATE,
                       help=f"bit rate in bit/s, where the interface sets it (default: {DEFAULT_BITRATE})")
    group.add_argument("-O", "--bus-option", action="append", default=[], metavar="KEY=VALUE",
                       type=_bus_option,
                       help="extra keyword argument for can.Bus, repeatable (numbers and "
                       "true/false are converted; unknown keys are refused), e.g. "
                       "-O realtime_factor=3 for pcwsim, -O port=29537 for socketcand")
    parser.set_defaults(_interface_parser=parser)


def add_session_args(parser: argparse.ArgumentParser) -> None:
    """Interface flags plus the knobs of a commanding session."""
    add_interface_args(parser)
    group = parser.add_argument_group("session")
    group.add_argument("--timeout", type=float, default=2.0,
                       help="seconds to wait for the controller to act on the command (default: 2)")
    group.add_argument("--info-timeout", type=float, default=INFO_TIMEOUT_S,
                       help="seconds to wait for CtrlInfo (sent once a second) to check the "
                       f"protocol version (default: {INFO_TIMEOUT_S})")


def add_json_arg(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--json", action="store_true",
                        help=f"print {what} as one JSON document on stdout instead of the table")


# The writers of python-can that can.Logger picks by the file's suffix.
LOG_FORMATS = (".asc", ".blf", ".log", ".csv", ".txt", ".db", ".mf4", ".trc")


def log_path(text: str) -> str:
    """argparse type: a log file whose suffix names one of python-can's writers."""
    from pathlib import Path

    suffix = Path(text).suffix.lower()
    if suffix not in LOG_FORMATS:
        raise argparse.ArgumentTypeError(
            f"unknown log format {suffix or '(none)'!r} of {text}: use one of {', '.join(LOG_FORMATS)}")
    return text


# -- after parsing ------------------------------------------------------------------------------

def interface_options(interface: str) -> set[str] | None:
    """The keyword options a python-can interface takes, or None when that cannot be told (the
    class does not import, e.g. a vendor library is missing: opening it will say why).

    The named parameters of its __init__ and its bases' up to BusABC; where an __init__ takes
    **kwargs and reads options from it (kvaser, pcan...), the names it looks up there."""
    import inspect

    import can

    try:
        from can.interface import _get_class_for_interface

        cls = _get_class_for_interface(interface)
    except Exception:  # noqa: BLE001 - unknown or not importable: can.Bus will tell
        return None
    names: set[str] = set(GENERIC_BUS_OPTIONS)
    reads_kwargs = []
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is None:
            continue
        try:
            params = inspect.signature(init).parameters.values()
        except (TypeError, ValueError):
            return None
        for p in params:
            if p.kind is p.VAR_KEYWORD:
                if klass is not can.BusABC:
                    reads_kwargs.append(klass)
            elif p.kind is not p.VAR_POSITIONAL and p.name != "self":
                names.add(p.name)
        if klass is can.BusABC:
            break
    pattern = re.compile(r"""kwargs(?:\.get|\.pop|\.setdefault)\(\s*["'](\w+)["']"""
                         r"""|kwargs\[\s*["'](\w+)["']\s*\]|["'](\w+)["']\s+in\s+kwargs""")
    for klass in reads_kwargs:
        try:
            source = inspect.getsource(inspect.getmodule(klass))
        except (OSError, TypeError):
            return None
        for groups in pattern.findall(source):
            names.update(g for g in groups if g)
    return names


def _env_bus_config() -> dict:
    """python-can's CAN_CONFIG environment variable (JSON), which it merges into every Bus."""
    try:
        doc = json.loads(os.environ.get("CAN_CONFIG", "{}"))
    except ValueError:
        return {}
    return doc if isinstance(doc, dict) else {}


def finish_interface_args(args: argparse.Namespace) -> None:
    """Defaults that depend on the interface, and the checks argparse cannot make alone: an
    unknown -O key is a usage error (python-can would ignore it silently)."""
    if not hasattr(args, "interface"):
        return
    parser: argparse.ArgumentParser = args._interface_parser
    if args.channel is None:
        args.channel = DEFAULT_CHANNELS.get(args.interface)
    options = dict(args.bus_option or [])
    import can

    if args.interface not in can.interfaces.VALID_INTERFACES:
        parser.error(f"-i {args.interface}: python-can has no interface {args.interface!r} (it "
                     f"has: {', '.join(sorted(can.interfaces.VALID_INTERFACES))})")
    known = interface_options(args.interface)
    if known is not None:
        unknown = sorted(set(options) - known)
        if unknown:
            takes = ", ".join(sorted(known - GENERIC_BUS_OPTIONS - {"channel"}))
            parser.error(f"-O {unknown[0]}: the {args.interface} interface takes no option "
                         f"{unknown[0]!r} (it takes: {takes})")
    if args.interface == "socketcand":
        env = _env_bus_config()
        for key, value in (("host", SOCKETCAND_HOST), ("port", SOCKETCAND_PORT)):
            if key not in options and key not in env:
                options[key] = value
    args.bus_option = list(options.items())
