"""The four drives as CiA 402 CANopen slaves: python `canopen` LocalNodes from the project's EDS.

Each drive is a `canopen.LocalNode` built from `protocol/canopen/pcw_drive.eds` (the object
dictionary, its SDO server, NMT slave and EMCY producer are canopen's), plus the glue the
package's slave side does not have, written here:
- a `SimNetwork`: canopen's `Network` on no real bus (frames out go to a list, periodic frames such
  as the heartbeat are sent in simulated time, not by a thread), so the same drives run in lockstep
  SIL and, behind a python-can bus, over vcan in HIL;
- NMT: boot-up message and PRE-OPERATIONAL after a reset (canopen's slave only changes state);
  communication objects reset on "reset communication";
- process data on SYNC: the synchronous RPDO received since the last SYNC is applied, the CiA 402
  state machine steps, and the synchronous TPDOs are sampled and sent, each laid out by the PDO
  mapping the controller wrote over SDO (read from the node's data store, not from the EDS);
- the CiA 402 drive state machine per axis (controlword -> statusword, CiA 402 Fig. 13), cyclic
  synchronous torque: torque only in OPERATION ENABLED, as per mille of the rated torque (0x6076)
  times the gear ratio (0x6091), within 0x6072; position and velocity actual values in encoder
  increments (0x608F, 0x6091), the steer encoder homed at phi = 0;
- heartbeat consumer (0x1016): the controller's heartbeat lost -> EMCY 0x8130 and FAULT;
- fault injection for tests: `emcy(code)`, `stuck_disabled` (the drive stays in SWITCH ON
  DISABLED, as with its STO input open), `heartbeat_silent`.

The plant side is `pcwsim.plant.drives.Drives` (torque hold, the drive-side command watchdog) on
the plant: the same physics as the native drives.
"""
from __future__ import annotations

import struct

import numpy as np

from pcwproto import drivebus

CW_FAULT_RESET = 0x80
EMCY_HEARTBEAT = 0x8130     # CiA 301: life guard error or heartbeat error
EMCY_RESET = 0x0000

# statuswords the emulated axis shows (bit 9 "remote" set: controlled over CAN)
SW = {"NOT_READY_TO_SWITCH_ON": 0x0200, "SWITCH_ON_DISABLED": 0x0240,
      "READY_TO_SWITCH_ON": 0x0231, "SWITCHED_ON": 0x0233, "OPERATION_ENABLED": 0x0237,
      "QUICK_STOP_ACTIVE": 0x0217, "FAULT_REACTION_ACTIVE": 0x021F, "FAULT": 0x0218}


# objects the process data writes (no reason to re-read the configuration)
_PROCESS_DATA = frozenset({0x6040, 0x6071, 0x6840, 0x6871})


class _SimPeriodic:
    """canopen's PeriodicMessageTask, in simulated time (see SimNetwork.advance_to)."""

    def __init__(self, net: "SimNetwork", can_id: int, data, period: float):
        self.net, self.can_id, self.data, self.period = net, can_id, bytes(data), float(period)
        self.next = net.now + self.period
        self.stopped = False

    def stop(self) -> None:
        self.stopped = True

    def update(self, data) -> None:
        self.data = bytes(data)


def _network_class():
    import canopen

    class SimNetwork(canopen.Network):
        """canopen's Network without a bus: `outbox` collects what the nodes send; `now` is the
        simulated time; periodic frames are due by it."""

        def __init__(self):
            super().__init__(bus=None)
            self.outbox: list[tuple[int, bytes]] = []
            self.now = 0.0
            self._periodic: list[_SimPeriodic] = []

        def send_message(self, can_id, data, remote=False):
            self.outbox.append((int(can_id), bytes(data)))

        def send_periodic(self, can_id, data, period, remote=False):
            task = _SimPeriodic(self, can_id, data, period)
            self._periodic.append(task)
            return task

        def advance_to(self, t: float) -> None:
            """Send the periodic frames due up to sim time t."""
            self._periodic = [p for p in self._periodic if not p.stopped]
            for p in self._periodic:
                while p.next <= t + 1e-9:
                    self.outbox.append((p.can_id, p.data))
                    p.next += p.period
            self.now = t

    return SimNetwork


class Axis:
    """The CiA 402 state machine of one axis (drive side)."""

    def __init__(self):
        self.state = "SWITCH_ON_DISABLED"
        self.last_cw = 0
        self.quick_stop_cycles = 0

    @property
    def statusword(self) -> int:
        return SW[self.state]

    def fault(self) -> None:
        self.state = "FAULT"

    def on_sync(self, cw: int, stuck_disabled: bool, fault_cause: bool) -> bool:
        """Apply the controlword at SYNC. Returns True on a fault reset (an EMCY 0 follows)."""
        s = self.state
        rising_reset = bool(cw & CW_FAULT_RESET) and not (self.last_cw & CW_FAULT_RESET)
        self.last_cw = cw
        reset = False
        if s == "FAULT":
            if rising_reset and not fault_cause:
                self.state, reset = "SWITCH_ON_DISABLED", True
        elif s == "QUICK_STOP_ACTIVE":
            # The emulation's quick stop removes the torque; after it the drive disables itself
            # (0x605A = 2). Two SYNCs stand for the stop ramp.
            self.quick_stop_cycles += 1
            if self.quick_stop_cycles >= 2:
                self.state = "SWITCH_ON_DISABLED"
        elif cw & 0x82 == 0x00:                                 # disable voltage
            self.state = "SWITCH_ON_DISABLED"
        elif cw & 0x86 == 0x02:                                 # quick stop
            if s == "OPERATION_ENABLED":
                self.state, self.quick_stop_cycles = "QUICK_STOP_ACTIVE", 0
            else:
                self.state = "SWITCH_ON_DISABLED"
        elif cw & 0x87 == 0x06:                                 # shutdown
            if s in ("SWITCH_ON_DISABLED", "SWITCHED_ON", "OPERATION_ENABLED") and not stuck_disabled:
                self.state = "READY_TO_SWITCH_ON"
        elif cw & 0x8F == 0x07:                                 # switch on / disable operation
            if s in ("READY_TO_SWITCH_ON", "OPERATION_ENABLED"):
                self.state = "SWITCHED_ON"
        elif cw & 0x8F == 0x0F:                                 # enable operation
            if s == "SWITCHED_ON":
                self.state = "OPERATION_ENABLED"
        return reset


class Cia402Drive:
    """One dual-axis drive (wheel `wheel`, 0..3) on a SimNetwork."""

    def __init__(self, network, wheel: int, node_id: int, bus: drivebus.DriveBus):
        import canopen

        self.net = network
        self.wheel = wheel
        self.bus = bus
        self.node = canopen.LocalNode(node_id, bus.object_dictionary(node_id, dcf=False))
        network.add_node(self.node)
        network.subscribe(0, self._on_nmt)              # after canopen's NmtSlave
        self.node.add_read_callback(self._read)
        self.node.add_write_callback(self._on_write)
        self._cfg: dict | None = None
        self._ctrl_hb_cob = drivebus.COB_HEARTBEAT + bus.controller_node_id
        self.axes = [Axis(), Axis()]
        self.rpdo_data: dict[int, bytes] = {}           # COB-ID -> last RPDO since SYNC
        self.joints = (np.zeros(2), np.zeros(2))        # (q, qd) of roll, steer, set by the owner
        self.torque = np.zeros(2)                       # joint torques applied (roll, steer)
        self.ctrl_hb_last: float | None = None
        self.stuck_disabled = False
        self.heartbeat_silent = False
        self.fault_cause = False                        # an injected fault that is still there
        self.emcy_log: list[tuple[float, int]] = []
        self.powered = False

    # ---- helpers on the node's object dictionary ----
    def get(self, index: int, sub: int = 0) -> int:
        obj = self.node._find_object(index, sub)
        return int(obj.decode_raw(self.node.get_data(index, sub)))

    def _axis_of(self, index: int) -> tuple[int, int]:
        """(axis 0/1, index of axis 1) of a CiA 402 object."""
        if 0x6800 <= index < 0x7000:
            return 1, index - 0x800
        return 0, index

    def _axis_cfg(self, a: int) -> tuple[float, float]:
        """(joint rad per increment, joint N·m per per mille) from the configured objects."""
        o = 0x800 * a
        gear = self.get(0x6091 + o, 1) / max(self.get(0x6091 + o, 2), 1)
        inc = self.get(0x608F + o, 1) / max(self.get(0x608F + o, 2), 1)
        rated = self.get(0x6076 + o)
        return 2 * np.pi / (inc * gear), rated / 1e6 * gear

    def _read(self, index, subindex, od):
        a, base = self._axis_of(index)
        if base == 0x6041:
            return self.axes[a].statusword
        if base == 0x6061:
            return self._config()["mode"][a]
        if base in (0x6064, 0x606C):
            rad_per_inc, _ = self._config()["axis"][a]
            q, qd = self.joints  # (roll, steer) = (axis 0, axis 1)
            return int(round((q if base == 0x6064 else qd)[a] / rad_per_inc))
        if base == 0x603F:
            return self.emcy_log[-1][1] if self.emcy_log and self.axes[a].state == "FAULT" else 0
        return None

    # ---- NMT ----
    def power_on(self) -> None:
        """The drive boots: boot-up message, PRE-OPERATIONAL (heartbeat if 0x1017 says so)."""
        self.powered = True
        self.node.nmt.send_command(0x81)   # INITIALISING: canopen sends the boot-up message
        self.node.nmt.send_command(0x80)   # PRE-OPERATIONAL: starts the producer heartbeat

    def _on_nmt(self, can_id, data, timestamp):
        cmd, target = data[0], data[1]
        if target not in (0, self.node.id) or cmd not in (0x81, 0x82):
            return
        # reset node / reset communication: communication objects back to the EDS values
        for idx in list(self.node.data_store):
            if cmd == 0x81 or idx < 0x2000:
                del self.node.data_store[idx]
        self._cfg = None
        self.node.nmt.stop_heartbeat()
        self.axes = [Axis(), Axis()]
        self.ctrl_hb_last = None
        self.power_on()

    # ---- frames ----
    def on_frame(self, can_id: int, data: bytes) -> None:
        """A frame of the drive bus, after canopen's services saw it (the network's notify)."""
        if not self.powered:
            return
        if can_id == self._ctrl_hb_cob:
            self.ctrl_hb_last = self.net.now
        elif self.node.nmt.state == "OPERATIONAL":
            cfg = self._config()
            if can_id == cfg["sync"]:
                self._on_sync()
            elif can_id in cfg["rpdo"]:
                self.rpdo_data[cfg["rpdo"][can_id]] = bytes(data)

    # ---- the configuration as written over SDO, cached until the next configuration write ----
    def _on_write(self, index, subindex, od, data):
        if index not in _PROCESS_DATA:
            self._cfg = None

    def _config(self) -> dict:
        if self._cfg is None:
            rpdo, tpdo = {}, []
            for n in range(2):
                cob = self.get(0x1400 + n, 1)
                if not cob & drivebus.PDO_DISABLED:
                    rpdo[cob & 0x7FF] = 0x1400 + n
            for n in range(3):
                cob = self.get(0x1800 + n, 1)
                if not cob & drivebus.PDO_DISABLED and 1 <= self.get(0x1800 + n, 2) <= 240:
                    tpdo.append((cob & 0x7FF, self._pdo_map(0x1A00 + n)))
            v = self.get(0x1016, 1)
            self._cfg = {
                "sync": self.get(0x1005) & 0x7FF, "rpdo": rpdo, "tpdo": tpdo,
                "rpdo_map": {c: self._pdo_map(c + 0x200) for c in rpdo.values()},
                "axis": [self._axis_cfg(a) for a in range(2)],
                "mode": [self.get(0x6060 + 0x800 * a) for a in range(2)],
                "max_torque": [self.get(0x6072 + 0x800 * a) for a in range(2)],
                "consumer": ((v >> 16) & 0x7F, v & 0xFFFF)}
        return self._cfg

    def _pdo_map(self, map_index: int) -> list[tuple[int, int, int]]:
        out = []
        for k in range(1, self.get(map_index, 0) + 1):
            v = self.get(map_index, k)
            out.append((v >> 16, (v >> 8) & 0xFF, v & 0xFF))
        return out

    def _on_sync(self) -> None:
        cfg = self._config()
        # 1. apply the synchronous RPDOs received since the last SYNC
        for comm, data in self.rpdo_data.items():
            off = 0
            for index, sub, bits in cfg["rpdo_map"][comm]:
                n = bits // 8
                self.node.set_data(index, sub, data[off:off + n])
                off += n
        self.rpdo_data = {}
        # 2. the drive profile: controlwords, then the torque of OPERATION ENABLED axes
        resets = [ax.on_sync(self.get(0x6040 + 0x800 * a), self.stuck_disabled, self.fault_cause)
                  for a, ax in enumerate(self.axes)]
        if any(resets):
            self.node.emcy.send(EMCY_RESET, 0)
        for a, ax in enumerate(self.axes):
            _, nm_per_pm = cfg["axis"][a]
            pm = struct.unpack("<h", self.node.get_data(0x6071 + 0x800 * a, 0))[0]
            lim = cfg["max_torque"][a]
            pm = max(-lim, min(lim, pm))
            on = ax.state == "OPERATION_ENABLED" and cfg["mode"][a] == drivebus.CST_MODE
            self.torque[a] = pm * nm_per_pm if on else 0.0
        # 3. synchronous TPDOs, sampled now
        for cob, mapping in cfg["tpdo"]:
            payload = b"".join(self.node.get_data(i, s)[:b // 8] for i, s, b in mapping)
            self.net.send_message(cob, payload)

    def check_consumer(self) -> None:
        """Heartbeat consumer (0x1016:1): the controller's heartbeat lost -> EMCY, FAULT."""
        node, timeout_ms = self._config()["consumer"]
        if (not timeout_ms or self.ctrl_hb_last is None or node != self.bus.controller_node_id
                or self.node.nmt.state != "OPERATIONAL"):
            return
        if self.net.now - self.ctrl_hb_last > timeout_ms / 1e3:
            self.ctrl_hb_last = None  # once per loss
            self.emcy(EMCY_HEARTBEAT, cause=False)

    # ---- fault injection ----
    def emcy(self, code: int, cause: bool = True) -> None:
        """A drive fault with this CiA 301 error code: both axes FAULT, EMCY sent. With `cause`
        the fault persists (a fault reset does not clear it) until `clear_fault()`."""
        for ax in self.axes:
            ax.fault()
        self.fault_cause = cause
        self.emcy_log.append((self.net.now, code))
        self.node.emcy.send(code, 0x01)

    def clear_fault(self) -> None:
        self.fault_cause = False

    def silence_heartbeat(self, silent: bool = True) -> None:
        self.heartbeat_silent = silent
        if silent:
            self.node.nmt.stop_heartbeat()
        else:
            self.node.nmt.start_heartbeat(self.get(0x1017))


class Cia402Drives:
    """The four drives on the drive bus around one plant: the interface of `DrivesCan`
    (rx, advance, tx), for the drive bus (`BUS` = 1) instead of the protocol bus."""

    BUS = 1

    def __init__(self, plant, *, power_on: bool = True, **drive_options):
        from .plant.drives import Drives

        self.plant = plant
        self.bus = drivebus.load()
        self.net = _network_class()()
        self.drives = Drives(plant, **drive_options)
        self.nodes = [Cia402Drive(self.net, w, n, self.bus) for w, n in enumerate(self.bus.node_ids)]
        self.rejects: dict[str, int] = {}
        self.accepted = 0
        self._sample()
        if power_on:
            for d in self.nodes:
                d.power_on()

    def _sample(self) -> None:
        q, qd = self.plant.joint_state()
        for w, d in enumerate(self.nodes):
            d.joints = (q[2 * w:2 * w + 2].copy(), qd[2 * w:2 * w + 2].copy())

    def rx(self, can_id: int, data: bytes) -> bool:
        """One frame of the drive bus, seen by every drive (a bus is a broadcast medium)."""
        self.net.now = self.plant.t
        self.accepted += 1
        sync = can_id == drivebus.COB_SYNC
        if sync:
            self._sample()
        self.net.notify(int(can_id), bytearray(data), self.net.now)   # canopen's services, once
        for d in self.nodes:
            d.on_frame(int(can_id), bytes(data))
        if sync:
            g = np.concatenate([d.torque for d in self.nodes])
            self.drives.command(g)
        return True

    def commanded(self) -> np.ndarray:
        """The joint torques the drives apply now (8, joint order)."""
        return self.drives.torque()

    def advance(self, duration: float, record=None) -> int:
        n = self.drives.advance(duration, record)
        self.net.now = self.plant.t
        for d in self.nodes:
            d.check_consumer()
        self.net.advance_to(self.plant.t)
        return n

    def tx(self) -> list[tuple[int, bytes]]:
        out, self.net.outbox = self.net.outbox, []
        return out

    def node(self, wheel: int) -> Cia402Drive:
        return self.nodes[wheel]
