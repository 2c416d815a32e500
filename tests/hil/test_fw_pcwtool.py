"""pcwtool against pcw-fw over vcan: `status` and `enable`, as a bench engineer runs them.

pcwtool is a real-time host (heartbeat every 50 ms of wall time, timeouts in seconds); the
firmware runs in lockstep with a 50 ms control period, ticked no faster than real time by a
background thread, so one tick carries about one heartbeat on any machine speed, and CtrlInfo
(once a second of sim time) comes every 20 ticks.
"""

from __future__ import annotations

import subprocess
import threading
import time

from conftest import REPO, slow
from fwharness import Rig

PERIOD_US = 50_000
PCWTOOL = str(REPO / ".venv" / "bin" / "pcwtool")


class Ticker:
    """Steps the rig in a thread, at most one tick per period of wall time."""

    def __init__(self, rig: Rig) -> None:
        self.rig = rig
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ticker", daemon=True)

    def _run(self) -> None:
        t0 = time.monotonic()
        try:
            while not self._stop.is_set():
                self.rig.step()
                ahead = t0 + self.rig.tick * PERIOD_US * 1e-6 - time.monotonic()
                if ahead > 0:
                    self._stop.wait(ahead)
                else:
                    # Behind (pcwtool's start-up in the TCG guest): give the lag up. Catching
                    # it up ran the robot's clock faster than the wall clock, so the host
                    # timeout (250 ms = 5 ticks) could expire between two wall-clock heartbeats
                    # ("the host session ended at once" in pcwtool enable).
                    t0 -= ahead
        except BaseException as exc:  # reported by stop(); the test must not hang on it
            self.error = exc

    def __enter__(self) -> "Ticker":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(timeout=slow(2.0))
        if self.error is not None:
            raise self.error


def pcwtool(*args: str, channel: str) -> subprocess.CompletedProcess:
    cmd = [PCWTOOL, *args, "--interface", "socketcan", "--channel", channel]
    # Python start-up with cantools takes tens of seconds in the loaded TCG guest.
    return subprocess.run(cmd, capture_output=True, text=True, timeout=slow(30.0))


def test_pcwtool_status_and_enable(bus_factory, firmware, channel, measure):
    firmware.cmd += ["--period-us", str(PERIOD_US)]
    bus = bus_factory()
    firmware.start()
    rig = Rig(bus, period_us=PERIOD_US, host=False)  # pcwtool is the host here
    with Ticker(rig):
        t0 = time.monotonic()
        out = pcwtool("status", "--timeout", f"{slow(1.0):g}", "--info-timeout", f"{slow(2.0):g}",
                      channel=channel)
        assert out.returncode == 0, out.stdout + out.stderr
        assert "IDLE" in out.stdout, out.stdout
        measure("pcwtool_status_wall_s", round(time.monotonic() - t0, 2))
        enable_from = rig.tick
        t0 = time.monotonic()
        out = pcwtool("enable", "--scheme", "MTN", "--timeout", f"{slow(2.0):g}",
                      "--info-timeout", f"{slow(2.5):g}", channel=channel)
        assert out.returncode == 0, out.stdout + out.stderr
        measure("pcwtool_enable_wall_s", round(time.monotonic() - t0, 2))
        # pcwtool enable without --hold ends its heartbeat: the watchdog then faults the robot,
        # standing still (documented in `pcwtool enable --help`).
        deadline = time.monotonic() + slow(3.0)
        while rig.state() != "FAULT" and time.monotonic() < deadline:
            time.sleep(0.05)
    states = [str(s.frame["State"]) for s in rig.frames("CtrlStatus", enable_from)]
    assert "ENABLED" in states, states
    assert rig.latest["CtrlStatus"]["Scheme"] == "MTN"
    assert rig.state() == "FAULT" and rig.latest["CtrlStatus"]["FaultCode"] == "HOST_TIMEOUT"
    assert "IDLE -> ENABLED" in firmware.log()
