"""What the subcommands share: the interface flags, the bus, and a session with the controller.

A Session is the project's one host node (pcwproto.node.HostNode) with pcwtool's errors: it
opens the host session (the controller's boot nonce from CtrlSession, HostSession with this
run's nonce), sends HostHeartbeat at its DBC period from a thread, decodes the controller's
frames with pcwproto (a can.Notifier listener) and keeps the latest of each, checks
CtrlInfo.ProtocolVersion and refuses a firmware of another version, sends commands in the
session and tells a rejection (RxRejects went up, with the reason from CtrlDiag when it arrives)
and a fault (State FAULT/ESTOP, FaultCode) apart from success, and gives the session back when
it ends. The plumbing lives in pcwproto.node; this module only maps its errors to pcwtool's.
"""
from __future__ import annotations

import argparse
from collections.abc import Mapping
from typing import Any

import can

import pcwproto
from pcwproto.node import REJECT_SIGNALS, HostNode, choice_name  # noqa: F401 (re-exported)
from pcwtool.errors import CommandFailed, NoResponse, ToolError

from pcwtool.args import (DEFAULT_BITRATE, DEFAULT_CHANNEL, DEFAULT_INTERFACE,  # noqa: F401
                          INFO_TIMEOUT_S, add_interface_args, add_session_args)

HEARTBEAT_PERIOD_S = pcwproto.cycle_s("HostHeartbeat")


def open_bus(args: argparse.Namespace) -> can.BusABC:
    """The bus the flags name. Errors become one clear line."""
    kwargs: dict[str, Any] = {"interface": args.interface, "channel": args.channel}
    if args.bitrate:
        kwargs["bitrate"] = args.bitrate
    kwargs.update(dict(getattr(args, "bus_option", []) or []))
    try:
        return can.Bus(**kwargs)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise ToolError(f"cannot open {args.interface} channel {args.channel}: {exc}") from None


class Session(HostNode):
    """A commanding session with the controller over one bus (pcwproto.node.HostNode), raising
    pcwtool's errors. Use as a context manager."""

    Refused = CommandFailed
    NoAnswer = NoResponse
    Failed = ToolError

    def __init__(self, bus: can.BusABC, *, heartbeat: bool = True,
                 heartbeat_period: float = HEARTBEAT_PERIOD_S) -> None:
        super().__init__(bus, heartbeat=heartbeat, heartbeat_period=heartbeat_period)

    def check_version(self, timeout: float = INFO_TIMEOUT_S, tool: str = "this pcwtool"):
        return super().check_version(timeout, tool=tool)


def run_command(args: argparse.Namespace, command: str, want_states: tuple[str, ...],
                extra: Mapping[str, Any] | None = None, check_version: bool = True) -> int:
    """The body of enable/disable/clear: session, version check, command, report."""
    with open_bus(args) as bus, Session(bus) as session:
        if check_version:
            session.check_version(args.info_timeout)
        st = session.command(command, want_states, args.timeout, extra)
        print(f"{command}: state {choice_name(st['State'])}")
    return 0
