"""Before a bus opens: is the interface there at all? A clear error with a hint instead of
"[Errno 97]", or python-can's socketcand client retrying a refused connection for 10 s."""
from __future__ import annotations

import argparse
import errno
import os
import socket
from pathlib import Path

from pcwtool.errors import ToolError

NO_CAN_HINT = ("without CAN hardware or vcan, run the simulated robot with `pcwsim serve` and use "
               "-i socketcand (or -i pcwsim for a robot inside this one command)")


def check_reachable(args: argparse.Namespace) -> None:
    """Raise ToolError (exit status 1, with a hint) when the interface cannot work at all."""
    if args.interface == "socketcan":
        _check_socketcan(str(args.channel))
    elif args.interface == "socketcand":
        opts = dict(args.bus_option)
        _check_socketcand(str(opts.get("host")), int(opts.get("port", 0)), str(args.channel))


def _check_socketcan(channel: str) -> None:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    except (AttributeError, OSError) as exc:
        code = getattr(exc, "errno", None)
        if code in (errno.EAFNOSUPPORT, errno.EPROTONOSUPPORT, None):
            raise ToolError(f"cannot open socketcan channel {channel}: this kernel has no "
                            f"SocketCAN ({exc})",
                            hint=f"`sudo modprobe can_raw vcan` where the kernel has CAN; "
                            f"{NO_CAN_HINT}") from exc
        raise ToolError(f"cannot open socketcan channel {channel}: {exc}") from exc
    net = Path("/sys/class/net")
    if net.is_dir() and not (net / channel).exists():
        cans = sorted(p.name for p in net.iterdir() if (p / "type").is_file()
                      and (p / "type").read_text().strip() == "280")  # ARPHRD_CAN
        have = f" (CAN interfaces here: {', '.join(cans)})" if cans else " (no CAN interface here)"
        raise ToolError(f"cannot open socketcan channel {channel}: no such network interface{have}",
                        hint=f"a virtual one: `sudo ip link add dev {channel} type vcan && "
                        f"sudo ip link set up {channel}`; {NO_CAN_HINT}")
    state = net / channel / "operstate"
    flags = net / channel / "flags"
    if flags.is_file() and not int(flags.read_text(), 16) & 0x1:  # IFF_UP
        raise ToolError(f"cannot open socketcan channel {channel}: the interface is down"
                        f" ({state.read_text().strip() if state.is_file() else 'down'})",
                        hint=f"`sudo ip link set up {channel}`")


def _check_socketcand(host: str, port: int, channel: str) -> None:
    try:
        socket.create_connection((host, port), timeout=2.0).close()
    except OSError as exc:
        reason = os.strerror(exc.errno) if getattr(exc, "errno", None) else str(exc) or "timed out"
        raise ToolError(f"cannot connect to socketcand at {host}:{port}: {reason}",
                        hint="start the simulated robot with `pcwsim serve` (or give the server "
                        "with -O host=HOST -O port=PORT)") from exc


def open_error_hint(args: argparse.Namespace, message: str) -> str | None:
    """A hint for an error raised while opening the bus, by interface."""
    if args.interface == "socketcand" and "could not open bus" in message:
        return "`pcwsim serve` offers the channel pcw0 (-c pcw0, the default)"
    return None
