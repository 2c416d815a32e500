"""Software-in-the-loop: the firmware application (libpcw_sil.so) against the plant, in lockstep.

One control cycle of `SilRunner` is, in this order:

1. host frames due now (HostHeartbeat at its period in sim time, queued commands, goals, parameter
   requests) go into the firmware;
2. a SimTick frame goes in and the firmware steps: it drains its receive ring, runs exactly one
   control period and queues its transmit frames;
3. the firmware's frames are popped: DriveCmd12/34 go to the drives, everything else is the
   host's telemetry (decoded with pcwproto and recorded);
4. the drives apply the commanded torques and the plant integrates one control period in 5 kHz
   substeps;
5. the drives answer with Drive1State..Drive4State, which the firmware receives at the start of
   the next cycle.

Every frame crossing the firmware boundary is real CAN bytes (the same DBC as the board), and
nothing reads a clock: the same inputs give the same frames, bit for bit.
"""

from __future__ import annotations

import ctypes
import dataclasses
import os
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

import pcwproto

REPO = Path(__file__).resolve().parents[2]
LIB_ENV = "PCW_SIL_LIB"
DEFAULT_LIB = REPO / "build" / "host" / "libpcw_sil.so"

CTRL_PERIOD_S = pcwproto.control_period_s()          # the DBC's control cycle (default period)
HEARTBEAT_PERIOD_S = pcwproto.cycle_s("HostHeartbeat")
PLANT_BACKEND_ENV = "PCW_PLANT_BACKEND"


def default_plant_backend() -> str:
    """The plant the SIL runs on unless told: $PCW_PLANT_BACKEND, else "c" (host_sim/plant_c,
    bit-identical to the Python plant here and ~180x faster per step); "python" runs the oracle."""
    return os.environ.get(PLANT_BACKEND_ENV, "c")


class SilLibraryError(RuntimeError):
    """libpcw_sil.so is missing or does not offer the API this wrapper expects."""


def find_library(path: str | os.PathLike | None = None) -> Path:
    """The SIL library: explicit path, else $PCW_SIL_LIB, else build/host/libpcw_sil.so."""
    cand = Path(path) if path else Path(os.environ.get(LIB_ENV, DEFAULT_LIB))
    if not cand.is_file():
        raise SilLibraryError(
            f"SIL firmware library not found at {cand}. Build it with "
            f"`make build/host/libpcw_sil.so` (or set {LIB_ENV} to its path).")
    return cand


@dataclasses.dataclass(frozen=True)
class Frame:
    """One CAN frame as it crossed a boundary of the simulation, stamped in sim time."""
    t: float          # sim time of the cycle in which it was sent [s]
    can_id: int
    data: bytes
    src: str          # "host", "sim", "ctrl", "drv"

    def key(self) -> tuple:
        """What determinism compares: everything (sim time is part of the simulation)."""
        return (round(self.t * 1e6), self.can_id, self.data, self.src)


# ----- protocol glue (every encode/decode goes through pcwproto) --------------------------------

class Codec:
    """Encoder/decoder of the simulated nodes: pcwproto, with one alive counter per ID."""

    def __init__(self):
        import pcwproto
        self._p = pcwproto
        self._senders: dict[int, "pcwproto.CounterSender"] = {}

    def frame_id(self, name: str) -> int:
        return self._p.message(name).frame_id

    def min_gap_s(self, name: str) -> float:
        return self._p.min_gap_s(name)

    def encode(self, name: str, values: dict | None = None) -> tuple[int, bytes]:
        """(id, payload) with the next alive counter of that ID and its CRC."""
        fid = self.frame_id(name)
        snd = self._senders.setdefault(fid, self._p.CounterSender())
        return fid, self._p.encode_data(name, dict(values or {}), snd.next())

    def decode(self, can_id: int, data: bytes) -> tuple[str, dict]:
        """(name, signals), validated (CRC, length, ranges); raises pcwproto.ProtocolError."""
        import can
        fr = self._p.decode(can.Message(arbitration_id=can_id, is_extended_id=False,
                                        data=data, dlc=len(data)))
        return fr.name, fr.signals


# ----- the firmware instance (firmware/ports/sil/pcw_sil.h) -------------------------------------

SIL_API_VERSION = 2
_U32 = ctypes.c_uint32
_F32 = ctypes.c_float


class SilStatus(ctypes.Structure):
    """pcw_sil_status_t, field for field (size checked against pcw_sil_status_sizeof())."""
    _fields_ = [("state", _U32), ("fault", _U32), ("goal_status", _U32), ("planning", _U32),
                ("plan_outcome", _U32), ("plan_fail", _U32), ("scheme", _U32),
                ("compensation", _U32), ("torque_limits", _U32), ("limited", _U32),
                ("slip_mask", _U32), ("ticks", _U32), ("rx_rejects", _U32),
                ("rejects", _U32 * 7), ("counter_jumps", _U32), ("rx_overflows", _U32),
                ("tx_overflows", _U32), ("torque_clamps", _U32), ("host_age_us", _U32),
                ("now_us_lo", _U32), ("now_us_hi", _U32), ("move_progress", _F32),
                ("move_duration", _F32), ("delivered", _F32), ("pose", _F32 * 3),
                ("twist", _F32 * 3), ("ref_x", _F32 * 3), ("ref_xd", _F32 * 3),
                ("ref_xdd", _F32 * 3), ("torque", _F32 * 8),
                # API 2: the core's output before the application's actuator guard
                ("alloc_gamma", _F32 * 8), ("f_star", _F32 * 3), ("achieved", _F32 * 3),
                ("alloc_flags", _U32), ("limit_reason", _U32), ("out_valid", _U32)]

    # value tables of protocol/pcw.dbc (CtrlStatus.State / GoalStatus)
    STATES = ("BOOT", "IDLE", "ENABLED", "MOVING", "STOPPING", "FAULT", "ESTOP")
    GOALS = ("NONE", "ACCEPTED", "STRETCHED", "DONE", "REJECTED_UNSAFE", "REJECTED_STATE",
             "ABORTED")

    @property
    def state_name(self) -> str:
        return self.STATES[self.state] if self.state < len(self.STATES) else "?"

    @property
    def goal_status_name(self) -> str:
        return self.GOALS[self.goal_status] if self.goal_status < len(self.GOALS) else "?"


class SilDrive(ctypes.Structure):
    """pcw_sil_drive_t: a CiA 402 drive as the firmware's adapter sees it."""
    _fields_ = [("node", _U32), ("phase", _U32), ("fail", _U32), ("sdo_abort", _U32),
                ("nmt_state", _U32), ("hb_lost", _U32), ("hb_losses", _U32), ("state", _U32 * 2),
                ("statusword", _U32 * 2), ("controlword", _U32 * 2), ("emcy_active", _U32),
                ("emcy_code", _U32), ("emcy_count", _U32), ("status", _U32)]
    PHASES = ("RESET", "IDENTIFY", "CONFIGURE", "START", "RUN", "FAILED")
    STATES = ("NOT_READY_TO_SWITCH_ON", "SWITCH_ON_DISABLED", "READY_TO_SWITCH_ON", "SWITCHED_ON",
              "OPERATION_ENABLED", "QUICK_STOP_ACTIVE", "FAULT_REACTION_ACTIVE", "FAULT", "UNKNOWN")

    def as_dict(self) -> dict:
        return {"node": self.node, "phase": self.PHASES[self.phase], "fail": self.fail,
                "sdo_abort": f"0x{self.sdo_abort:08X}", "nmt_state": self.nmt_state,
                "heartbeat_lost": bool(self.hb_lost), "heartbeat_losses": self.hb_losses,
                "state": [self.STATES[s] for s in self.state],
                "statusword": [f"0x{w:04X}" for w in self.statusword],
                "controlword": [f"0x{w:04X}" for w in self.controlword],
                "emcy_active": bool(self.emcy_active), "emcy_code": f"0x{self.emcy_code:04X}",
                "emcy_count": self.emcy_count, "status": self.status}


class Firmware:
    """One firmware instance inside libpcw_sil.so (caller-owned memory, lockstep time)."""

    def __init__(self, lib_path: str | os.PathLike | None = None, period_s: float = CTRL_PERIOD_S,
                 host_timeout_s: float | None = None):
        path = find_library(lib_path)
        lib = ctypes.CDLL(str(path))
        self._bind(lib)
        if lib.pcw_sil_api_version() != SIL_API_VERSION:
            raise SilLibraryError(f"{path}: SIL API version {lib.pcw_sil_api_version()}, this "
                                  f"wrapper speaks {SIL_API_VERSION}; rebuild with make")
        if lib.pcw_sil_status_sizeof() != ctypes.sizeof(SilStatus):
            raise SilLibraryError(f"{path}: pcw_sil_status_t is {lib.pcw_sil_status_sizeof()} "
                                  f"bytes, the mirror {ctypes.sizeof(SilStatus)}")
        self.lib = lib
        self.path = path
        self.period_s = float(period_s)
        size = int(lib.pcw_sil_sizeof())
        self._mem = ctypes.create_string_buffer(size)
        self._inst = ctypes.cast(self._mem, ctypes.c_void_p)
        hto = 0 if host_timeout_s is None else int(round(host_timeout_s * 1e6))
        st = lib.pcw_sil_init(self._inst, size, int(round(period_s * 1e6)), hto)
        if st != 0:
            raise SilLibraryError(f"pcw_sil_init failed with status {st}")
        self._id = ctypes.c_uint32()
        self._len = ctypes.c_uint32()
        self._buf = (ctypes.c_uint8 * 8)()
        self._rxbuf = (ctypes.c_uint8 * 8)()

    @staticmethod
    def _bind(lib) -> None:
        vp = ctypes.c_void_p
        u8p = ctypes.POINTER(ctypes.c_uint8)
        protos = {
            "pcw_sil_sizeof": (ctypes.c_size_t, []),
            "pcw_sil_api_version": (ctypes.c_int, []),
            "pcw_sil_protocol_version": (ctypes.c_int, []),
            "pcw_sil_init": (ctypes.c_int, [vp, ctypes.c_size_t, _U32, _U32]),
            "pcw_sil_rx": (ctypes.c_int, [vp, _U32, u8p, _U32]),
            "pcw_sil_step": (ctypes.c_int, [vp, ctypes.c_uint64]),
            "pcw_sil_tx_pop": (ctypes.c_int, [vp, ctypes.POINTER(_U32), u8p, ctypes.POINTER(_U32)]),
            "pcw_sil_status_sizeof": (ctypes.c_size_t, []),
            "pcw_sil_get_status": (ctypes.c_int, [vp, ctypes.POINTER(SilStatus)]),
            "pcw_sil_param_count": (_U32, []),
            "pcw_sil_rx_bus": (ctypes.c_int, [vp, _U32, _U32, u8p, _U32]),
            "pcw_sil_tx_pop_bus": (ctypes.c_int, [vp, ctypes.POINTER(_U32), ctypes.POINTER(_U32), u8p,
                                                  ctypes.POINTER(_U32)]),
            "pcw_sil_set_drives": (ctypes.c_int, [vp, _U32]),
            "pcw_sil_get_drive": (ctypes.c_int, [vp, _U32, ctypes.c_void_p]),
            "pcw_sil_param_name": (ctypes.c_char_p, [_U32]),
        }
        try:
            for name, (res, args) in protos.items():
                fn = getattr(lib, name)
                fn.restype, fn.argtypes = res, args
        except AttributeError as exc:
            raise SilLibraryError(f"libpcw_sil.so lacks a symbol this wrapper needs: {exc}. "
                                  "Rebuild it with `make build/host/libpcw_sil.so`.") from exc

    def rx(self, can_id: int, data: bytes, bus: int = 0) -> int:
        """Queue one received frame (bus 0: protocol, 1: drive bus); 0, or 6 (BUSY) when the
        firmware's RX ring is full."""
        n = len(data)
        ctypes.memmove(self._rxbuf, data, n)
        return int(self.lib.pcw_sil_rx_bus(self._inst, bus, can_id, self._rxbuf, n))

    def set_drives(self, drives: str) -> None:
        """'native' or 'cia402' (CiA 402 drives on bus 1); before the first step only."""
        st = self.lib.pcw_sil_set_drives(self._inst, {"native": 0, "cia402": 1}[drives])
        if st != 0:
            raise SilLibraryError(f"pcw_sil_set_drives({drives!r}) failed with status {st}")

    def drive_info(self, drive: int) -> "SilDrive":
        """The CiA 402 adapter's view of drive 0..3 (cia402 mode only)."""
        out = SilDrive()
        st = self.lib.pcw_sil_get_drive(self._inst, drive, ctypes.byref(out))
        if st != 0:
            raise SilLibraryError(f"pcw_sil_get_drive({drive}) failed with status {st}")
        return out

    def step(self) -> int:
        return int(self.lib.pcw_sil_step(self._inst, 0))

    def status(self) -> SilStatus:
        """A fresh snapshot of the firmware's read-only state."""
        out = SilStatus()
        st = self.lib.pcw_sil_get_status(self._inst, ctypes.byref(out))
        if st != 0:
            raise SilLibraryError(f"pcw_sil_get_status failed with status {st}")
        return out

    def param_names(self) -> list[str]:
        """Names of the parameter service's indices (core parameters, then app_*)."""
        return [self.lib.pcw_sil_param_name(i).decode()
                for i in range(int(self.lib.pcw_sil_param_count()))]

    def tx(self) -> Iterator[tuple[int, bytes]]:
        """Pop every queued transmit frame, in order."""
        for _, can_id, data in self.tx_bus():
            yield can_id, data

    def tx_bus(self) -> Iterator[tuple[int, int, bytes]]:
        """Pop every queued transmit frame as (bus, id, data), in order."""
        bus = ctypes.c_uint32()
        while self.lib.pcw_sil_tx_pop_bus(self._inst, ctypes.byref(bus), ctypes.byref(self._id),
                                          self._buf, ctypes.byref(self._len)) == 0:
            yield int(bus.value), int(self._id.value), bytes(self._buf[: self._len.value])


# ----- the host node --------------------------------------------------------------------------

class Host:
    """The host side in sim time: HostHeartbeat at its period, queued frames at their spacing.

    Frames are queued by name (encoded when sent, so their alive counters are in send order)
    or raw (bytes as given, for fault-injection tests). The DBC asks for minimum gaps between
    event frames of one kind; the host keeps them, as pcwtool does.
    """


    def __init__(self, codec: Codec, heartbeat: bool = True,
                 heartbeat_period_s: float = HEARTBEAT_PERIOD_S):
        self.codec = codec
        self.heartbeat = heartbeat
        self.heartbeat_period_s = heartbeat_period_s
        self._next_hb = 0.0
        self._queue: list[tuple[str | None, dict | int, bytes | None]] = []
        self._last: dict[str, float] = {}

    def queue(self, name: str, values: dict | None = None) -> None:
        self._queue.append((name, dict(values or {}), None))

    def queue_raw(self, can_id: int, data: bytes) -> None:
        self._queue.append((None, can_id, bytes(data)))

    def pending(self) -> int:
        return len(self._queue)

    def due(self, t: float) -> list[tuple[int, bytes]]:
        out = []
        eps = 1e-9
        if self.heartbeat and t + eps >= self._next_hb:
            out.append(self.codec.encode("HostHeartbeat"))
            self._next_hb += self.heartbeat_period_s
        keep = []
        blocked: set[str] = set()
        for name, val, raw in self._queue:
            if name is None:
                out.append((val, raw))
                continue
            gap = self.codec.min_gap_s(name)
            last = self._last.get(name)
            # one frame of a kind per cycle, and FIFO within a kind
            if name in blocked or (last is not None and t + eps < last + gap):
                blocked.add(name)
                keep.append((name, val, raw))
                continue
            out.append(self.codec.encode(name, val))
            self._last[name] = t
            blocked.add(name)
        self._queue = keep
        return out


# ----- the recording --------------------------------------------------------------------------

class Recording:
    """Everything a run produced: frames, decoded telemetry, plant truth and firmware commands.

    Per-cycle channels (one row per control cycle, sampled after the plant integrated it):
    ``t``, ``pose`` (plant truth, world), ``twist_world``, ``slip_speed`` / ``slipping`` (4,
    truth), ``friction_ratio`` (4), ``internal_norm``, ``gamma`` (8, the torques the drives
    received in that cycle, decoded from DriveCmd12/34); from the firmware's status snapshot after
    its step: ``ref`` (its reference pose), ``odom`` (its odometry pose), ``fw_state``,
    ``limited`` (joint mask), ``delivered``, ``slip_mask``, ``goal_status``, and the core's own
    output of that cycle: ``alloc_gamma`` (8, before the application's actuator guard),
    ``f_star`` / ``achieved`` (3, requested and produced wrench), ``alloc_flags``,
    ``limit_reason`` (2 bits per joint), ``torque_clamps`` (the guard's running count); and the
    plant's steering angles ``phi`` (4) and wheel loads ``wheel_load`` (4).
    ``telemetry[name]`` is a list of ``(t, signals)`` of every host-bound frame.
    """

    CHANNELS = ("t", "pose", "twist_world", "slip_speed", "slipping", "friction_ratio",
                "internal_norm", "gamma", "ref", "odom", "fw_state", "limited", "delivered",
                "slip_mask", "goal_status", "alloc_gamma", "f_star", "achieved", "alloc_flags",
                "limit_reason", "torque_clamps", "phi", "wheel_load")

    def __init__(self, keep_frames: bool = True):
        self.keep_frames = keep_frames
        self.frames: list[Frame] = []
        self.telemetry: dict[str, list[tuple[float, dict]]] = {}
        self._rows: dict[str, list] = {k: [] for k in self.CHANNELS}
        self.rx_status: list[tuple[float, int, int]] = []  # non-OK pcw_sil_rx returns

    def frame(self, fr: Frame) -> None:
        if self.keep_frames:
            self.frames.append(fr)

    def row(self, **values) -> None:
        for k in self.CHANNELS:
            self._rows[k].append(values[k])

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self._rows.items()}

    def series(self, name: str, signal: str) -> tuple[np.ndarray, np.ndarray]:
        """(t, values) of one telemetry signal."""
        rows = self.telemetry.get(name, [])
        return (np.array([t for t, _ in rows]),
                np.array([float(s[signal]) for _, s in rows]))

    def write_log(self, path: str | os.PathLike, t0: float = 0.0) -> int:
        """Write every recorded frame with python-can's writer for the file's suffix (.asc, .blf,
        .log, .csv, ...), stamped t0 + sim time. Returns the number of frames written."""
        import can
        n = 0
        with can.Logger(str(path)) as log:
            for fr in self.frames:
                log.on_message_received(can.Message(
                    timestamp=t0 + fr.t, arbitration_id=fr.can_id, data=fr.data,
                    is_extended_id=False, dlc=len(fr.data), channel=fr.src,
                    is_rx=fr.src != "host"))
                n += 1
        return n

    def last(self, name: str) -> dict | None:
        rows = self.telemetry.get(name)
        return rows[-1][1] if rows else None


# ----- the lockstep runner --------------------------------------------------------------------

DRIVE_CMD_NAMES = ("DriveCmd12", "DriveCmd34")
DRIVE_STATE_NAMES = ("Drive1State", "Drive2State", "Drive3State", "Drive4State")
SIM_TICK = "SimTick"


class SilRunner:
    """Firmware + drives + plant + host, one control cycle per `cycle()`, deterministic.

    ``plant_params``: a ``pcwsim.plant.params.PlantParams`` (default: Table I, mu = 0.6).
    ``substeps``: plant steps per control period (10 = 5 kHz at 2 ms).
    ``host_heartbeat``: send HostHeartbeat every 50 ms of sim time (the interface turns this
    off: there, the user is the host).
    ``on_host_frame(frame)`` is called for every frame the firmware sends to the host,
    ``on_frame(frame)`` for every frame on the simulated bus (host, SimTick, firmware, drives).
    ``decode_telemetry=False`` skips decoding the host-bound frames (the python-can interface
    hands them on as bytes); the parameter helpers need it on. ``record_truth=False`` keeps no
    per-cycle rows (a long-running bus must not grow without bound); with ``keep_frames=False``
    too, memory stays constant. ``plant_backend``: "c" or "python" (``pcwsim.plant.Plant``'s
    backends; default ``default_plant_backend()``).
    """

    def __init__(self, plant_params=None, *, period_s: float = CTRL_PERIOD_S, substeps: int = 10,
                 lib_path=None, host_heartbeat: bool = True, keep_frames: bool = True,
                 on_host_frame: Callable[[Frame], None] | None = None,
                 on_frame: Callable[[Frame], None] | None = None,
                 drive_options: dict | None = None, decode_telemetry: bool = True,
                 record_truth: bool = True, drives: str = "native",
                 plant_backend: str | None = None):
        from .plant.drives_can import DrivesCan
        from .plant.params import PlantParams
        from .plant.plant import Plant

        self.period_s = float(period_s)
        self.substeps = int(substeps)
        self.codec = Codec()
        self.fw = Firmware(lib_path, self.period_s)
        self.plant_params = plant_params if plant_params is not None else PlantParams()
        self.plant_backend = plant_backend or default_plant_backend()
        self.plant = Plant(self.plant_params, dt=self.period_s / self.substeps,
                           backend=self.plant_backend)
        # The drives: pcw's native protocol on the protocol bus, or CiA 402 (CANopen) slaves on the
        # drive bus (pcwsim.cia402, python canopen), selected like the firmware's configuration.
        self.drive_protocol = drives
        if drives == "cia402":
            from .cia402 import Cia402Drives
            self.fw.set_drives("cia402")
            self.drives = Cia402Drives(self.plant, **(drive_options or {}))
        elif drives == "native":
            self.drives = DrivesCan(self.plant, **(drive_options or {}))
        else:
            raise ValueError(f"drives: 'native' or 'cia402', not {drives!r}")
        self.drive_bus = getattr(self.drives, "BUS", 0)
        self.host = Host(self.codec, heartbeat=host_heartbeat)
        self.rec = Recording(keep_frames)
        self.on_host_frame = on_host_frame
        self.on_frame = on_frame
        self.decode_telemetry = decode_telemetry
        self.record_truth = record_truth
        self.tick = 0
        self.drive_cmd_ids = {self.codec.frame_id(n) for n in DRIVE_CMD_NAMES}
        self._pending_drive_states: list[tuple[int, bytes]] = []  # on self.drive_bus
        self._gamma = np.zeros(8)
        self.info = self.fw.status()
        self._param_index = {n: i for i, n in enumerate(self.fw.param_names())}

    @property
    def t(self) -> float:
        """Sim time at the start of the next cycle [s]."""
        return self.tick * self.period_s

    # -- host actions (sent in the next cycle, spaced as the DBC asks) --
    def command(self, command: str, scheme: str = "MTN", compensation: bool = True,
                torque_limits: bool = False) -> None:
        self.host.queue("HostCommand", {"Command": command, "Scheme": scheme,
                                        "Compensation": int(compensation),
                                        "TorqueLimits": int(torque_limits)})

    def move_goal(self, x: float, y: float, theta: float, duration: float = 0.0) -> None:
        self.host.queue("HostMoveGoal", {"X": x, "Y": y, "Theta": theta, "Duration": duration})

    def send_raw(self, can_id: int, data: bytes) -> None:
        self.host.queue_raw(can_id, data)

    # -- one control cycle --
    def cycle(self) -> None:
        t = self.t
        fw, rec = self.fw, self.rec
        # 1. drive states of the last cycle, then host frames, then the tick
        for can_id, data in self._pending_drive_states:
            self._to_fw(t, can_id, data, "drv", self.drive_bus)
        self._pending_drive_states = []
        for can_id, data in self.host.due(t):
            self._to_fw(t, can_id, data, "host")
        sim_us = (self.tick * int(round(self.period_s * 1e6))) & 0xFFFFFFFF
        tick_id, tick = self.codec.encode(SIM_TICK, {"SimTime": sim_us})
        self._to_fw(t, tick_id, tick, "sim")
        # 2. one control period in the firmware
        fw.step()
        self.info = fw.status()
        # 3. route what it sent
        for bus, can_id, data in fw.tx_bus():
            fr = Frame(t, can_id, data, "ctrl" if bus == 0 else "ctrl-drv")
            self._emit(fr)
            if bus == 1:
                self.drives.rx(can_id, data)
            elif can_id in self.drive_cmd_ids and self.drive_bus == 0:
                self.drives.rx(can_id, data)
                if self.record_truth:
                    self._note_gamma(can_id, data)
            else:
                self._telemetry(fr)
        if self.drive_bus == 1 and self.record_truth:
            self._gamma = self.drives.commanded()
        # 4. the plant integrates the control period under the drives' torques
        self.drives.advance(self.period_s)
        # 5. the drives' answers, delivered (and recorded) at the start of the next cycle
        self._pending_drive_states = list(self.drives.tx())
        if self.record_truth:
            self._record_truth(t + self.period_s)
        self.tick += 1

    def run(self, seconds: float, until: Callable[["SilRunner"], bool] | None = None,
            progress: Callable[[int], None] | None = None) -> bool:
        """Run whole cycles for ``seconds`` of sim time, or until ``until(self)`` is true."""
        n = int(round(seconds / self.period_s))
        for k in range(n):
            self.cycle()
            if progress is not None:
                progress(1)
            if until is not None and until(self):
                return True
        return until is None

    # -- internals --
    def _emit(self, fr: Frame) -> None:
        self.rec.frame(fr)
        if self.on_frame is not None:
            self.on_frame(fr)

    def _to_fw(self, t: float, can_id: int, data: bytes, src: str, bus: int = 0) -> None:
        self._emit(Frame(t, can_id, data, src))
        st = self.fw.rx(can_id, data, bus)
        if st != 0:
            self.rec.rx_status.append((t, can_id, st))

    def _note_gamma(self, can_id: int, data: bytes) -> None:
        name, sig = self.codec.decode(can_id, data)
        off = 0 if name == "DriveCmd12" else 4
        w = 1 if name == "DriveCmd12" else 3
        self._gamma[off + 0] = sig[f"TorqueRoll{w}"]
        self._gamma[off + 1] = sig[f"TorqueSteer{w}"]
        self._gamma[off + 2] = sig[f"TorqueRoll{w + 1}"]
        self._gamma[off + 3] = sig[f"TorqueSteer{w + 1}"]

    def _telemetry(self, fr: Frame) -> None:
        if not self.decode_telemetry:
            if self.on_host_frame is not None:
                self.on_host_frame(fr)
            return
        try:
            name, sig = self.codec.decode(fr.can_id, fr.data)
        except Exception as exc:  # a frame we cannot decode is a firmware bug: keep it visible
            name, sig = "UNDECODABLE", {"id": fr.can_id, "data": fr.data.hex(), "error": str(exc)}
        self.rec.telemetry.setdefault(name, []).append((fr.t, sig))
        if self.on_host_frame is not None:
            self.on_host_frame(fr)

    def _record_truth(self, t: float) -> None:
        tr = self.plant.truth()
        inf = self.info
        self.rec.row(t=t, pose=tr["pose"], twist_world=tr["twist_world"],
                     slip_speed=tr["slip_speed"], slipping=tr["slipping"],
                     friction_ratio=tr["friction_ratio"], internal_norm=tr["internal_norm"],
                     gamma=self._gamma.copy(), ref=list(inf.ref_x), odom=list(inf.pose),
                     fw_state=inf.state, limited=inf.limited, delivered=inf.delivered,
                     slip_mask=inf.slip_mask, goal_status=inf.goal_status,
                     alloc_gamma=list(inf.alloc_gamma), f_star=list(inf.f_star),
                     achieved=list(inf.achieved), alloc_flags=inf.alloc_flags,
                     limit_reason=inf.limit_reason, torque_clamps=inf.torque_clamps,
                     phi=tr["q"][1::2].copy(), wheel_load=tr["wheel_load"])

    # -- blocking helpers on top of cycles (sim time only) --
    def wait_for(self, pred: Callable[["SilRunner"], bool], timeout_s: float, what: str) -> None:
        """Cycle until ``pred(self)``; raise TimeoutError naming ``what`` after timeout_s."""
        if pred(self):
            return
        if not self.run(timeout_s, until=pred):
            st = self.rec.last("CtrlStatus")
            raise TimeoutError(f"SIL: no {what} within {timeout_s} s of sim time "
                               f"(t = {self.t:.3f} s, last CtrlStatus {st})")

    def status(self) -> dict | None:
        return self.rec.last("CtrlStatus")

    def param_index(self, name: str) -> int:
        """Index of a parameter-service name (as pcwtool param list shows them)."""
        try:
            return self._param_index[name]
        except KeyError:
            raise KeyError(f"no firmware parameter {name!r}; known: "
                           f"{', '.join(self._param_index)}") from None

    def state(self) -> str | None:
        return self.info.state_name

    def param(self, op: str, index: int, value: float = 0.0, field: str = "VALUE",
              timeout_s: float = 0.5) -> tuple[str, float]:
        """One parameter-service exchange: (Result, Value) of the matching CtrlParamResponse."""
        seen = len(self.rec.telemetry.get("CtrlParamResponse", []))
        self.host.queue("HostParamRequest", {"Op": op, "Field": field, "Index": int(index),
                                             "Value": float(value)})

        def answered(r: "SilRunner") -> bool:
            rows = r.rec.telemetry.get("CtrlParamResponse", [])[seen:]
            return any(int(s["Index"]) == int(index) and str(s["Op"]) == op for _, s in rows)

        self.wait_for(answered, timeout_s, f"CtrlParamResponse to {op} {index}")
        for _, s in self.rec.telemetry["CtrlParamResponse"][seen:]:
            if int(s["Index"]) == int(index) and str(s["Op"]) == op:
                return str(s["Result"]), float(s["Value"])
        raise AssertionError("unreachable")


# ----- benchmark: where a SIL cycle's time goes -----------------------------------------------

def bench(cycles: int = 1000, plant_backend: str | None = None) -> dict:
    """Time `cycles` control cycles of a Fig. 5 move (MIFDC) and split them by part.

    The parts are timed by wrapping the runner's own calls (perf_counter around each); the split
    costs a few microseconds per call, included in the total.
    """
    import time
    r = SilRunner(keep_frames=False, plant_backend=plant_backend)
    r.wait_for(lambda s: s.state() == "IDLE", 1.0, "IDLE")
    r.command("ENABLE", "MIFDC", True, False)
    r.wait_for(lambda s: s.state() == "ENABLED", 1.0, "ENABLED")
    r.move_goal(2.0, 1.0, 0.0, 4.3)
    r.run(0.2)                                     # into the move
    acc: dict[str, float] = {}

    def timed(obj, name, key):
        fn = getattr(obj, name)

        def wrapper(*a, **k):
            t0 = time.perf_counter()
            out = fn(*a, **k)
            acc[key] = acc.get(key, 0.0) + time.perf_counter() - t0
            return out
        setattr(obj, name, wrapper)

    timed(r.drives, "advance", "plant_ms")
    timed(r.drives, "tx", "drive_state_encode_ms")
    timed(r.drives, "rx", "drive_cmd_decode_ms")
    timed(r.fw, "step", "fw_step_ms")
    timed(r, "_record_truth", "record_ms")
    timed(r, "_telemetry", "telemetry_decode_ms")
    t0 = time.perf_counter()
    c0 = time.process_time()
    for _ in range(cycles):
        r.cycle()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    out = {"sil_cycle_ms": 1e3 * wall / cycles,
           "sil_realtime_factor": r.period_s * cycles / wall,
           "sil_realtime_factor_cpu": r.period_s * cycles / cpu}
    for k, v in acc.items():
        out[f"sil_{k}"] = 1e3 * v / cycles
    return out


def main(argv=None) -> int:
    import argparse
    import json
    ap = argparse.ArgumentParser(prog="python -m pcwsim.sil",
                                 description="SIL benchmark: time control cycles of a move and "
                                             "split them by part (plant, drives, firmware, ...).")
    ap.add_argument("--cycles", type=int, default=1000, help="cycles to time (default: %(default)s)")
    ap.add_argument("--json", help="merge the numbers into this JSON file (e.g. out/bench.json)")
    ap.add_argument("--plant", choices=("c", "python"), default=None,
                    help="plant backend (default: $PCW_PLANT_BACKEND or c)")
    args = ap.parse_args(argv)
    res = bench(args.cycles, args.plant)
    for k, v in res.items():
        print(f"{k:32s} {v:10.4f}")
    if args.json:
        p = Path(args.json)
        doc = json.loads(p.read_text()) if p.exists() else {}
        doc.update(res)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(doc, indent=2) + "\n")
        print(f"merged into {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
