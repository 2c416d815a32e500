"""python-can interface `pcwsim`: a simulated robot on a bus, no hardware, no vcan.

    import can
    bus = can.Bus(interface="pcwsim", realtime_factor=1.0)
    bus.send(...)            # HostHeartbeat, HostCommand, HostMoveGoal, HostParamRequest ...
    msg = bus.recv(1.0)      # CtrlStatus, CtrlPose, CtrlTwist, ... from the firmware
    bus.shutdown()

Behind the bus, a background thread runs the SIL: the firmware library (libpcw_sil.so, built
from the same sources as the board) in lockstep with the plant as its four drives, one control
period per cycle, paced against the wall clock at `realtime_factor` (1.0 = real time, 10 = ten
times faster, 0 or inf = as fast as the machine allows). The user is the host: nobody else sends
heartbeats, so the firmware's host watchdog works exactly as on the robot.

Options (keyword arguments of `can.Bus`, all optional):
    realtime_factor   float, default 1.0
    drive_traffic     bool, default False: also deliver DriveCmd12/34, Drive1State..4 and SimTick
    receive_own_messages  bool, default False (python-can's usual meaning)
    mu                float: the floor's friction coefficient in the plant (default Table I, 0.6)
    payload_kg        float: a payload on the chassis in the plant, unknown to the firmware
    sil_lib           path of libpcw_sil.so (default: build/host/, or $PCW_SIL_LIB)
    plant_backend     "c" (the plant in C, libpcw_plant.so) or "python" (the oracle, about 1x
                      real time at best); default $PCW_PLANT_BACKEND, else "c"
    timestamps        "wall" (default, time.time() of the simulated instant) or "sim" (sim seconds)
    rx_queue_size     frames kept for recv() before the oldest are dropped (default 100000)
    max_lag_s         float: when the simulation falls this far behind its pacing, it stops
                      trying to catch up (the pacing is re-anchored; `lag_resets` counts it).
                      Default None: always catch up, running faster until the lag is gone.

The channel is "pcwsim" (or "sil"); any other name is refused, so a typo does not go unnoticed.

Every Bus is a fresh robot: it boots at the origin when the bus opens and is gone when it shuts
down, so a sequence of separate `pcwtool -i pcwsim` calls does not share one robot. For one robot
that outlives a command and that several processes share, run `pcwsim serve` (this bus behind the
socketcand protocol) and connect with `-i socketcand`.

If the machine cannot keep up with the requested factor the simulation still runs every cycle,
only slower; `bus.lag_s` says how far behind its pacing it is, `bus.behind_s` how far the robot's
clock is behind the wall clock in all (sim time never skips; `bus_time()` is the robot's clock on
the timestamps' scale).
"""

from __future__ import annotations

import collections
import math
import threading
import time
from typing import Any

import can

from .sil import Frame, SilLibraryError, SilRunner


CHANNELS = ("pcwsim", "sil")


class PcwSimBus(can.BusABC):
    """A python-can bus whose other end is the simulated robot (see the module docstring)."""

    def __init__(self, channel: Any = "pcwsim", can_filters=None, *,
                 realtime_factor: float = 1.0, drive_traffic: bool = False,
                 receive_own_messages: bool = False, mu: float | None = None,
                 payload_kg: float | None = None, sil_lib: str | None = None,
                 timestamps: str = "wall", rx_queue_size: int = 100000,
                 max_lag_s: float | None = None, plant_backend: str | None = None, **kwargs):
        from .plant.params import PlantParams

        if channel in (None, ""):
            channel = CHANNELS[0]
        if channel not in CHANNELS:
            raise can.CanInitializationError(
                f"pcwsim has one channel, {CHANNELS[0]!r} (or {CHANNELS[1]!r}), not {channel!r}")
        factor = float(realtime_factor)
        if not (factor >= 0.0):
            raise ValueError(f"realtime_factor must be >= 0 (0 = as fast as possible), got {factor}")
        if timestamps not in ("wall", "sim"):
            raise ValueError("timestamps must be 'wall' or 'sim'")
        from .plant.cplant import PlantLibraryError
        from .sil import default_plant_backend

        backend = plant_backend or default_plant_backend()
        self.channel_info = (f"pcwsim: SIL firmware + plant ({backend}), realtime_factor "
                             f"{factor:g}")
        self.channel = channel
        self.realtime_factor = factor
        self.drive_traffic = bool(drive_traffic)
        self.receive_own_messages = bool(receive_own_messages)
        self._timestamps = timestamps
        pp = PlantParams()
        if mu is not None:
            pp.mu = float(mu)
        if payload_kg is not None:
            pp.m_payload = float(payload_kg)
        pp.validate()
        try:
            self._runner = SilRunner(pp, lib_path=sil_lib, host_heartbeat=False,
                                     keep_frames=False, on_frame=self._on_frame,
                                     decode_telemetry=False, record_truth=False,
                                     plant_backend=backend)
        except (SilLibraryError, PlantLibraryError) as exc:  # python-can callers catch this
            raise can.CanInitializationError(str(exc)) from exc
        self._rx = collections.deque(maxlen=int(rx_queue_size))
        self._rx_cv = threading.Condition()
        self._tx_lock = threading.Lock()
        self._tx: list[tuple[int, bytes]] = []
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._t0_wall = time.time()
        self._t0_mono = time.monotonic()
        self._pace_mono = self._t0_mono  # the pacing's anchor: moves when a lag is given up
        self.max_lag_s = None if max_lag_s is None else float(max_lag_s)
        self.lag_s = 0.0
        self.lag_resets = 0
        self.rx_dropped = 0
        self.filtered_out = 0   # extended / remote / error frames the controller never sees
        super().__init__(channel=channel, can_filters=can_filters, **kwargs)
        self._thread = threading.Thread(target=self._loop, name="pcwsim", daemon=True)
        self._thread.start()

    # -- python-can API --
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._raise_if_dead()
        if self._stop.is_set():
            raise can.CanOperationError("pcwsim bus is shut down")
        if msg.is_fd:
            raise can.CanOperationError("pcwsim is a classic CAN bus: no FD frames")
        if msg.dlc > 8 or len(msg.data) > 8:
            raise can.CanOperationError(f"DLC {msg.dlc} > 8 on a classic CAN bus")
        if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame:
            # the board's acceptance filters pass only the protocol's 11-bit data frames, so
            # these never reach the application; the SIL's rx has no place for the flags either
            self.filtered_out += 1
            return
        with self._tx_lock:
            self._tx.append((int(msg.arbitration_id), bytes(msg.data)))
        if self.receive_own_messages:
            own = can.Message(arbitration_id=msg.arbitration_id, data=bytes(msg.data),
                              is_extended_id=msg.is_extended_id, dlc=msg.dlc,
                              timestamp=self._stamp(self._runner.t), channel=self.channel,
                              is_rx=False)
            self._push(own)

    def _recv_internal(self, timeout: float | None):
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._rx_cv:
            while not self._rx:
                self._raise_if_dead()
                if self._stop.is_set():
                    return None, False
                remaining = None if deadline is None else deadline - time.monotonic()
                if remaining is not None and remaining <= 0:
                    return None, False
                self._rx_cv.wait(remaining if remaining is not None else 0.5)
            return self._rx.popleft(), False

    def shutdown(self) -> None:
        if not self._stop.is_set():
            self._stop.set()
            with self._rx_cv:
                self._rx_cv.notify_all()
            if self._thread.is_alive() and threading.current_thread() is not self._thread:
                self._thread.join(timeout=5.0)
        super().shutdown()

    @staticmethod
    def _detect_available_configs():
        return [{"interface": "pcwsim", "channel": "pcwsim"}]

    # -- extras for tests and tools --
    @property
    def sim_time(self) -> float:
        """Sim time reached [s] (read without locking: informative only)."""
        return self._runner.t

    @property
    def behind_s(self) -> float:
        """Wall-clock seconds the robot's clock is behind real time since the bus opened (0 when
        it keeps up; grows with every lag given up under max_lag_s)."""
        f = self.realtime_factor
        if not (f > 0.0 and math.isfinite(f)):
            return 0.0
        return max(0.0, time.monotonic() - self._t0_mono - self._runner.t / f)

    def bus_time(self) -> float:
        """The robot's clock now, on the scale of the frames' timestamps."""
        return self._stamp(self._runner.t)

    @property
    def plant(self):
        """The plant (ground truth). Read it only for inspection: the thread keeps stepping it."""
        return self._runner.plant

    # -- the simulation thread --
    def _loop(self) -> None:
        r = self._runner
        try:
            while not self._stop.is_set():
                with self._tx_lock:
                    pending, self._tx = self._tx, []
                for can_id, data in pending:
                    r.send_raw(can_id, data)
                r.cycle()
                if self.realtime_factor > 0.0 and math.isfinite(self.realtime_factor):
                    target = self._pace_mono + r.t / self.realtime_factor
                    ahead = target - time.monotonic()
                    if ahead > 0:
                        self._stop.wait(ahead)
                        self.lag_s = 0.0
                    elif self.max_lag_s is not None and -ahead > self.max_lag_s:
                        # give the lag up rather than run fast to catch it up
                        self._pace_mono -= ahead
                        self.lag_resets += 1
                        self.lag_s = 0.0
                    else:
                        self.lag_s = -ahead
        except BaseException as exc:  # surfaced to the user on the next send/recv
            self._error = exc
            with self._rx_cv:
                self._rx_cv.notify_all()

    def _stamp(self, t_sim: float) -> float:
        if self._timestamps == "sim":
            return t_sim
        f = self.realtime_factor
        scale = 1.0 / f if f > 0.0 and math.isfinite(f) else 1.0
        return self._t0_wall + t_sim * scale

    def _on_frame(self, fr: Frame) -> None:
        if fr.src == "host":
            return  # the user's own frames (receive_own_messages handles those)
        if fr.src != "ctrl" or fr.can_id in self._runner.drive_cmd_ids:
            if not self.drive_traffic:
                return
        msg = can.Message(arbitration_id=fr.can_id, data=fr.data, is_extended_id=False,
                          dlc=len(fr.data), timestamp=self._stamp(fr.t), channel=self.channel,
                          is_rx=True)
        self._push(msg)

    def _push(self, msg: can.Message) -> None:
        with self._rx_cv:
            if len(self._rx) == self._rx.maxlen:
                self.rx_dropped += 1
            self._rx.append(msg)
            self._rx_cv.notify()

    def _raise_if_dead(self) -> None:
        if self._error is not None:
            raise can.CanOperationError(f"pcwsim simulation stopped: {self._error!r}") from self._error
