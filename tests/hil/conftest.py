"""Fixtures of the HIL suite: SocketCAN buses on the vcan channels that scripts/vm/run.sh set up.

The suite runs where vcan exists: inside the VM (`make test-hil` boots it once for the whole
suite) or directly on a host with the vcan module. Code inside the TCG VM runs about 20x slower
than natively, so every wait here is sized by `slow()` instead of being a bare number.
"""

from __future__ import annotations

import os
import socket
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))

#: The channels the runner created ("vcan0 vcan1"); the first one is the robot's bus.
CHANNELS = os.environ.get("PCW_CAN_CHANNELS", "vcan0 vcan1").split()
#: "vm" under TCG emulation, "direct" on a host with vcan.
MODE = os.environ.get("PCW_HIL_MODE", "direct")
#: Slow-down factor for wall-clock waits (TCG is ~20x slower; leave headroom on a busy host).
SLOWDOWN = float(os.environ.get("PCW_HIL_SLOWDOWN", "20" if MODE == "vm" else "2"))


def slow(seconds: float) -> float:
    """A wall-clock wait that takes `seconds` natively, stretched for the machine we run on."""
    return seconds * SLOWDOWN


def _vcan_available(channel: str) -> bool:
    if not hasattr(socket, "AF_CAN"):
        return False
    try:
        with socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW) as s:
            s.bind((channel,))
    except OSError:
        return False
    return True


def pytest_configure(config: pytest.Config) -> None:
    # Every test here needs SocketCAN: fail the whole run at once, with the reason, instead of
    # one obscure error per test.
    if not _vcan_available(CHANNELS[0]):
        raise pytest.UsageError(
            f"SocketCAN channel {CHANNELS[0]} is not available. Run the HIL suite with "
            "'make test-hil' (it boots a VM when the host kernel has no CAN), or create it: "
            f"ip link add dev {CHANNELS[0]} type vcan && ip link set up {CHANNELS[0]}"
        )


#: Numbers the tests measured (name -> value), printed at the end and written to
#: $PCW_VM_OUT/hil-measurements.json.
MEASURED: dict[str, float] = {}


@pytest.fixture
def measure():
    """`measure(name, value)`: report a measured number (timings, round trips, errors)."""
    def put(name: str, value: float) -> None:
        MEASURED[name] = value
    return put


def pytest_terminal_summary(terminalreporter) -> None:
    if not MEASURED:
        return
    terminalreporter.section("HIL measurements")
    for name, value in MEASURED.items():
        terminalreporter.write_line(f"{name:40s} {value:.6g}" if isinstance(value, float)
                                    else f"{name:40s} {value}")
    out = os.environ.get("PCW_VM_OUT")
    if out:
        import json

        try:
            with open(os.path.join(out, "hil-measurements.json"), "w", encoding="utf-8") as f:
                json.dump({"mode": MODE, **MEASURED}, f, indent=1)
        except OSError:
            pass


@pytest.fixture
def channel() -> str:
    return CHANNELS[0]


@pytest.fixture
def bus_factory(channel):
    """Open python-can socketcan buses; all are shut down at the end of the test."""
    import can

    opened: list[can.BusABC] = []

    def make(chan: str | None = None, **kwargs) -> can.BusABC:
        bus = can.Bus(interface="socketcan", channel=chan or channel, **kwargs)
        opened.append(bus)
        return bus

    yield make
    for bus in opened:
        bus.shutdown()


@pytest.fixture
def firmware(channel):
    """A fresh `pcw-fw --lockstep` on the robot's channel; stopped (SIGTERM) after the test,
    which must end it cleanly: exit status 0 and zero torque sent."""
    from fwharness import Firmware, require_fw

    require_fw()
    fw = Firmware(channel)
    yield fw
    if fw.proc is not None:
        rc = fw.stop()
        assert rc == 0, f"pcw-fw exited with {rc}:\n{fw.log()}"
        assert "zero torque sent" in fw.log(), fw.log()


@pytest.fixture
def rig(bus_factory, firmware):
    """The lockstep rig (fake drives, host, SimTick) around a started firmware."""
    from fwharness import Rig

    bus = bus_factory()  # opened first, so the firmware's first frames are seen too
    firmware.start()
    return Rig(bus)
