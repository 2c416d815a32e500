"""The HIL harness of the firmware tests: `pcw-fw` as a real process on vcan, stepped in lockstep.

`Firmware` starts and stops the process (`build/host/pcw-fw --can vcan0 --lockstep`) and keeps
its stderr. `Rig` is everything else on the bus, in the test's own thread: four fake drives that
report a fixed state with their own alive counters, the host (heartbeat and commands, with
per-message counters), and the simulator's SimTick. One `Rig.step()` is one control cycle:

    drive states  ->  [heartbeat every 50 ms of sim time]  ->  SimTick  ->  wait for DriveCmd12/34

so time in the firmware is simulated time (ticks x period) and a run gives the same result on
the 20x slower TCG guest as on a bench PC. Every frame the firmware sends is decoded with
pcwproto (CRC, length, ranges, alive counter): a bad frame from the firmware fails the test.
Frames are attributed to the tick during which they were received; telemetry queued after the
tick's DriveCmd34 can land in the next tick (so tick numbers are exact to +-1).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import can

import pcwproto
from pcwsim.hil import ChildProcess

from conftest import REPO, slow

FW_PATH = Path(os.environ.get("PCW_FW", str(REPO / "build" / "host" / "pcw-fw")))
PERIOD_US = int(round(pcwproto.control_period_s() * 1e6))  # the DBC's control cycle
HEARTBEAT_TICKS = int(round(pcwproto.cycle_s("HostHeartbeat") * 1e6)) // PERIOD_US

DRIVE_STATES = ("Drive1State", "Drive2State", "Drive3State", "Drive4State")
TORQUES = ("TorqueRoll1", "TorqueSteer1", "TorqueRoll2", "TorqueSteer2",
           "TorqueRoll3", "TorqueSteer3", "TorqueRoll4", "TorqueSteer4")
DIAG_SIGNALS = ("RejBadCrc", "RejBadCounter", "RejBadLength", "RejUnknownId", "RejOutOfRange",
                "RejNotAllowed", "CounterJumps", "RejTotal")


# Encoding and decoding through pcwproto (cantools) costs 0.1-0.2 ms a frame natively and 20x
# that or more under TCG; a rig cycle has six frames out and two or three in. Both are pure
# functions of their inputs, and the drive states and zero-torque commands repeat with only the
# counter changing, so cache them: the frames on the bus are exactly what pcwproto produces.
@functools.lru_cache(maxsize=4096)
def _encode_data(name: str, items: tuple, counter: int) -> bytes:
    return pcwproto.encode_data(name, dict(items), counter)


@functools.lru_cache(maxsize=8192)
def _decode(frame_id: int, data: bytes) -> pcwproto.Frame:
    return pcwproto.decode(can.Message(arbitration_id=frame_id, data=data, dlc=len(data),
                                       is_extended_id=False))


def encode(name: str, signals: Mapping[str, Any], counter: int) -> can.Message:
    """pcwproto.encode (range checks, Counter, CRC), memoised."""
    data = _encode_data(name, tuple(sorted(signals.items())), counter)
    return can.Message(arbitration_id=pcwproto.message(name).frame_id, data=data, dlc=len(data),
                       is_extended_id=False)


def require_fw() -> None:
    """Skip (or fail, when the build promises the binary) if pcw-fw is not built."""
    import pytest

    if FW_PATH.is_file() and os.access(FW_PATH, os.X_OK):
        return
    msg = f"{FW_PATH} is not built (make {FW_PATH.relative_to(REPO) if FW_PATH.is_relative_to(REPO) else FW_PATH})"
    if os.environ.get("PCW_HIL_REQUIRE_FW") == "1":
        pytest.fail(msg)
    pytest.skip(msg)


class Firmware:
    """`pcw-fw` as a subprocess (pcwsim.hil.ChildProcess); its stderr lines are in `lines`."""

    def __init__(self, channel: str, *, lockstep: bool = True, args: Iterable[str] = ()) -> None:
        self.cmd = [str(FW_PATH), "--can", channel, *(["--lockstep"] if lockstep else []), *args]
        self.child: ChildProcess | None = None
        self.returncode: int | None = None

    @property
    def proc(self) -> subprocess.Popen | None:
        return self.child.proc if self.child is not None else None

    @property
    def lines(self) -> list[str]:
        return self.child.lines if self.child is not None else []

    def start(self) -> "Firmware":
        self.child = ChildProcess(self.cmd, "pcw-fw")
        if not self.wait_line("pcw-fw: ready", slow(2.0)):
            self.stop()
            raise RuntimeError(f"pcw-fw did not get ready: {' '.join(self.cmd)}\n" + self.log())
        return self

    def wait_line(self, text: str, timeout: float) -> bool:
        return self.child is not None and self.child.wait_line(text, timeout)

    def log(self) -> str:
        return self.child.log(prefix=False) if self.child is not None else ""

    def stop(self, sig: int = signal.SIGTERM) -> int:
        """Signal the process and wait; returns its exit status."""
        if self.child is None:
            return -1
        self.returncode = self.child.stop(slow(2.0), sig)
        return self.returncode


@dataclasses.dataclass
class Seen:
    """One decoded frame from the firmware, with the tick it was received in."""
    tick: int
    frame: pcwproto.Frame


class FakeDrives:
    """Four drives that answer each accepted DriveCmd with a fixed state (no physics).

    A DriveCmd is checked as a drive would (pcwproto: length, CRC, range; its alive counter);
    each accepted DriveCmd12 is answered by Drive1State and Drive2State (DriveCmd34: 3 and 4) at
    the start of the next cycle. `silent[i]` stops drive i answering; `status[i]` is its
    DriveStatus; `steer[i]` its SteerAngle.
    """

    def __init__(self, steer: Iterable[float] = (0.0, 0.0, 0.0, 0.0)) -> None:
        self.steer = list(steer)
        self.status = ["OK"] * 4
        self.silent = [False] * 4
        self.rejects = 0
        self._rx = {0x20: pcwproto.CounterReceiver(max_delta=2),
                    0x21: pcwproto.CounterReceiver(max_delta=2)}
        self._counters = {n: pcwproto.CounterSender() for n in DRIVE_STATES}
        self._owed: list[int] = []

    def on_command(self, msg: can.Message) -> None:
        try:
            fr = _decode(msg.arbitration_id, bytes(msg.data))
        except pcwproto.ProtocolError:
            self.rejects += 1
            return
        if not self._rx[fr.frame_id].check_counter(fr.counter).accepted:
            self.rejects += 1
            return
        self._owed.extend((0, 1) if fr.frame_id == 0x20 else (2, 3))

    def advance(self, seconds: float) -> None:
        pass

    def states(self) -> list[can.Message]:
        out = []
        for i in self._owed:
            if self.silent[i]:
                continue
            name = DRIVE_STATES[i]
            out.append(encode(name, {"SteerAngle": self.steer[i], "RollVel": 0.0, "SteerVel": 0.0,
                                     "DriveStatus": self.status[i]}, self._counters[name].next()))
        self._owed = []
        return out


class PlantDrives:
    """The plant (host_sim/pcwsim/plant) as the four drives: DriveCmd in, DriveNState out, the
    plant integrating each control period in between (the SIL order)."""

    def __init__(self, substeps: int = 2, **plant_params: Any) -> None:
        from pcwsim.plant import Plant, PlantParams
        from pcwsim.plant.drives_can import DrivesCan

        self.plant = Plant(PlantParams(**plant_params), dt=PERIOD_US * 1e-6 / substeps)
        self.dc = DrivesCan(self.plant)

    def on_command(self, msg: can.Message) -> None:
        self.dc.rx(msg.arbitration_id, bytes(msg.data))

    def advance(self, seconds: float) -> None:
        self.dc.advance(seconds)

    def states(self) -> list[can.Message]:
        return [can.Message(arbitration_id=i, data=d, dlc=len(d), is_extended_id=False)
                for i, d in self.dc.tx()]


class Rig:
    """Drives, host and simulator around one `pcw-fw --lockstep` on `bus` (see module doc).

    Host frames (`send`, `send_raw`, `command`) are queued and go out in the next `step()`,
    after the drive states and before the SimTick, as the SIL runner orders them.
    """

    def __init__(self, bus: can.BusABC, drives: FakeDrives | PlantDrives | None = None, *,
                 period_us: int = PERIOD_US) -> None:
        self.bus = bus
        self.period_us = period_us
        self.tick = 0
        self.drives = drives if drives is not None else FakeDrives()
        self.heartbeat = True
        self._counters: dict[str, pcwproto.CounterSender] = {}
        self._rx: dict[int, pcwproto.CounterReceiver] = {}
        self._queue: list[can.Message] = []
        self.seen: list[Seen] = []
        self.latest: dict[str, pcwproto.Frame] = {}
        self.diag: dict[str, int] = {}
        self.heartbeat_ticks: list[int] = []
        self.host_sent: list[tuple[int, can.Message]] = []

    def use_plant(self, **options: Any) -> "Rig":
        assert self.period_us == PERIOD_US, "the plant drives run at the default period"
        self.drives = PlantDrives(**options)
        return self

    # ----- sending ----------------------------------------------------------------------
    def next_counter(self, name: str) -> int:
        return self._counters.setdefault(name, pcwproto.CounterSender()).next()

    def send(self, name: str, signals: Mapping[str, Any] | None = None,
             counter: int | None = None) -> can.Message:
        """Queue a valid frame of `name` (its stream's next counter unless `counter` is given)."""
        msg = encode(name, signals or {}, self.next_counter(name) if counter is None else counter)
        self.send_raw(msg)
        return msg

    def send_raw(self, msg: can.Message) -> None:
        """Queue any frame, valid or not, for the next step."""
        self._queue.append(msg)

    def _put(self, msg: can.Message) -> None:
        self.bus.send(msg, timeout=slow(0.2))

    def command(self, command: str, scheme: str = "MIFDC", compensation: int = 1,
                torque_limits: int = 1) -> can.Message:
        return self.send("HostCommand", {"Command": command, "Scheme": scheme,
                                         "Compensation": compensation, "TorqueLimits": torque_limits})

    # ----- stepping ---------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Run `n` control cycles of the firmware (see the module doc for the order)."""
        for _ in range(n):
            self._drain(0.0)
            for msg in self.drives.states():
                self._put(msg)
            if self.heartbeat and (self.tick * self.period_us) % (HEARTBEAT_TICKS * PERIOD_US) < self.period_us:
                self.send("HostHeartbeat")
                self.heartbeat_ticks.append(self.tick)
            for msg in self._queue:
                self._put(msg)
                self.host_sent.append((self.tick, msg))
            self._queue = []
            # SimTime differs every tick: not worth caching.
            self._put(pcwproto.encode("SimTick", {"SimTime": (self.tick * self.period_us) % (1 << 32)},
                                      self.next_counter("SimTick")))
            if not self._drain(slow(0.5), until="DriveCmd34"):
                raise TimeoutError(f"pcw-fw sent no DriveCmd34 for SimTick {self.tick}")
            self.drives.advance(self.period_us * 1e-6)
            self.tick += 1

    def run_until(self, pred: Callable[["Rig"], bool], max_ticks: int) -> int:
        """Step until `pred(self)` holds; returns the ticks it took. AssertionError if never."""
        for n in range(max_ticks + 1):
            if pred(self):
                return n
            self.step()
        raise AssertionError(f"condition not reached in {max_ticks} ticks; last status "
                             f"{self.status_summary()}")

    def _drain(self, timeout: float, until: str | None = None) -> bool:
        """Receive the firmware's frames; with `until`, up to that message (or the timeout)."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            msg = self.bus.recv(timeout=max(left, 0.0))
            if msg is None:
                return until is None
            name = self._record(msg)
            if until is not None and name == until:
                return True

    def _record(self, msg: can.Message) -> str | None:
        if msg.is_error_frame:
            raise AssertionError(f"error frame on the bus: {msg}")
        if msg.arbitration_id < 0x100 and msg.arbitration_id not in (0x20, 0x21, 0xA1):
            return None  # another host on the bus (pcwtool in a test); not ours to judge
        # The firmware's frames must all be valid, with counters in sequence.
        fr = _decode(msg.arbitration_id, bytes(msg.data)) if msg.dlc == len(msg.data) else None
        if fr is None:
            raise AssertionError(f"frame with DLC {msg.dlc} != {len(msg.data)} bytes: {msg}")
        rx = self._rx.setdefault(fr.frame_id, pcwproto.CounterReceiver(max_delta=1))
        check = rx.check_counter(fr.counter)
        if not check.accepted:
            raise AssertionError(f"pcw-fw sent {fr.name} with counter {fr.counter}: {check.name}")
        self.seen.append(Seen(self.tick, fr))
        if fr.name in ("DriveCmd12", "DriveCmd34"):
            self.drives.on_command(msg)
        self.latest[fr.name] = fr
        if fr.name == "CtrlDiag":
            for sig in DIAG_SIGNALS:
                if sig in fr.signals:
                    self.diag[sig] = int(fr.signals[sig])
        return fr.name

    # ----- reading ----------------------------------------------------------------------
    def state(self) -> str | None:
        st = self.latest.get("CtrlStatus")
        return None if st is None else str(st["State"])

    def status_summary(self) -> str:
        st = self.latest.get("CtrlStatus")
        if st is None:
            return "no CtrlStatus yet"
        return (f"State {st['State']} FaultCode {st['FaultCode']} GoalStatus {st['GoalStatus']} "
                f"RxRejects {st['RxRejects']} (tick {self.tick})")

    def frames(self, name: str, since_tick: int = 0) -> list[Seen]:
        return [s for s in self.seen if s.frame.name == name and s.tick >= since_tick]

    def torques(self, since_tick: int = 0) -> list[tuple[int, list[float]]]:
        """(tick, eight torques in MATH.md joint order) per DriveCmd pair received."""
        out: list[tuple[int, list[float]]] = []
        cmd12 = None
        for s in self.seen:
            if s.tick < since_tick:
                continue
            if s.frame.name == "DriveCmd12":
                cmd12 = s.frame
            elif s.frame.name == "DriveCmd34" and cmd12 is not None:
                out.append((s.tick, [float(cmd12[t]) for t in TORQUES[:4]]
                            + [float(s.frame[t]) for t in TORQUES[4:]]))
                cmd12 = None
        return out

    def max_abs_torque(self, since_tick: int = 0) -> float:
        """Largest |torque| commanded on the bus since `since_tick` (DriveCmd12/34 alike)."""
        worst = 0.0
        for s in self.seen:
            if s.tick >= since_tick and s.frame.name in ("DriveCmd12", "DriveCmd34"):
                for t in TORQUES:
                    if t in s.frame.signals:
                        worst = max(worst, abs(float(s.frame[t])))
        return worst

    def fresh_status(self, ticks: int = 30) -> pcwproto.Frame:
        """Step until a CtrlStatus sent after now arrives (CtrlStatus is every 50 ms = 25 ticks)."""
        start = self.tick
        self.run_until(lambda r: bool(r.frames("CtrlStatus", start + 1)), ticks)
        return self.latest["CtrlStatus"]

    def fresh_diag(self, ticks: int = 80) -> dict[str, int]:
        """Step until every CtrlDiag reject page was sent after now (7 pages at 20 ms each)."""
        start = self.tick
        pages = {"REJECTS_1", "REJECTS_2", "REJECTS_3", "REJECTS_4"}

        def have_all(r: "Rig") -> bool:
            got = {str(s.frame["Page"]) for s in r.frames("CtrlDiag", start + 1)}
            return pages <= got

        self.run_until(have_all, ticks)
        return dict(self.diag)

    def boot(self, ticks: int = 10) -> None:
        """Run until IDLE with fresh drives and heartbeat, ready for ENABLE."""
        self.run_until(lambda r: r.state() == "IDLE", 40)
        self.step(ticks)

    def enable(self, scheme: str = "MIFDC", compensation: int = 1, torque_limits: int = 1) -> None:
        self.command("ENABLE", scheme, compensation, torque_limits)
        self.run_until(lambda r: r.state() == "ENABLED", 40)
