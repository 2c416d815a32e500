"""The drive bus: four dual-axis CiA 402 drives on the controller's second CAN interface.

One description for every side, read from `protocol/canopen/drives.toml` and checked against the
drive's EDS `protocol/canopen/pcw_drive.eds` (with the python `canopen` package):
- `DriveBus.boot_sdo()`: the SDO writes the controller makes at boot (the DCF's configured
  values, in a safe order: a PDO is disabled before its mapping changes);
- `DriveBus.dcf(node)`: the DCF of one drive (the EDS with those values as ParameterValue);
- the process data layout (`rpdo`, `tpdo`: byte offsets of each mapped object), the scales from
  joint units to the drive's (per mille of rated torque, encoder increments);
- `bus_load()`: the worst-case load of this layout (the host bus's rules, pcwproto.busload).
`protocol/canopen/gen_dcf.py` writes the DCFs and the C header of the firmware from this module.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from functools import lru_cache
from pathlib import Path

from pcwproto.busload import frame_time_s

CANOPEN_DIR = Path(__file__).resolve().parents[1] / "canopen"
CONFIG = CANOPEN_DIR / "drives.toml"
EDS = CANOPEN_DIR / "pcw_drive.eds"

AXES = ("roll", "steer")        # axis 1, axis 2 (the 0x800 offset) of every drive
CST_MODE = 10                   # 0x6060 modes of operation: cyclic synchronous torque
SYNCHRONOUS = 1                 # PDO transmission type: every SYNC
PDO_DISABLED = 0x80000000       # COB-ID bit 31: PDO not valid
QUICK_STOP_OPTION = 2           # 0x605A: stop on the quick-stop ramp, then SWITCH ON DISABLED

# CANopen function codes (CiA 301 pre-defined connection set)
COB_NMT = 0x000
COB_SYNC = 0x080
COB_EMCY = 0x080                # + node
COB_TIME = 0x100
COB_SDO_TX = 0x580              # server -> client, + node
COB_SDO_RX = 0x600              # client -> server, + node
COB_HEARTBEAT = 0x700           # + node

# The objects the firmware reads or writes in process data, by name (CiA 402 index of axis 1).
PDO_OBJECTS = {0x6040: "controlword", 0x6041: "statusword", 0x6064: "position",
               0x606C: "velocity", 0x6071: "torque"}


@dataclasses.dataclass(frozen=True)
class Axis:
    name: str
    offset: int
    gear: tuple[int, int]          # motor revolutions, shaft revolutions
    rated_torque_mnm: int
    max_torque_permille: int
    encoder_increments: int

    @property
    def gear_ratio(self) -> float:
        return self.gear[0] / self.gear[1]

    @property
    def nm_per_permille(self) -> float:
        """Joint torque of one per mille of the motor's rated torque."""
        return self.rated_torque_mnm / 1e6 * self.gear_ratio

    @property
    def rad_per_increment(self) -> float:
        """Joint angle of one encoder increment at the motor."""
        return 2.0 * math.pi / (self.encoder_increments * self.gear_ratio)

    @property
    def max_torque_nm(self) -> float:
        return self.max_torque_permille * self.nm_per_permille


@dataclasses.dataclass(frozen=True)
class PdoEntry:
    index: int                     # the object of this axis (axis offset applied)
    axis: str
    what: str                      # PDO_OBJECTS name
    bits: int
    offset: int                    # byte offset in the frame


@dataclasses.dataclass(frozen=True)
class Pdo:
    name: str                      # "rpdo1", "tpdo1", ...
    comm_index: int                # 0x1400 + n / 0x1800 + n
    cob_base: int                  # COB-ID = cob_base + node
    entries: tuple[PdoEntry, ...]

    @property
    def map_index(self) -> int:
        return self.comm_index + 0x200

    @property
    def length(self) -> int:
        return sum(e.bits for e in self.entries) // 8

    def entry(self, what: str, axis: str) -> PdoEntry:
        for e in self.entries:
            if e.what == what and e.axis == axis:
                return e
        raise KeyError(f"{self.name} maps no {what} of the {axis} axis")


@dataclasses.dataclass(frozen=True)
class SdoWrite:
    index: int
    sub: int
    size: int                      # bytes (expedited: 1..4)
    value: int                     # for plus_node: the value without the node ID
    plus_node: bool = False        # add the node ID (COB-IDs of the pre-defined set)
    cycle_period: bool = False     # 0x1006: the controller's control period at run time

    def resolved(self, node: int, period_us: int) -> int:
        if self.cycle_period:
            return period_us
        return self.value + node if self.plus_node else self.value


def _int(v) -> int:
    return int(v, 0) if isinstance(v, str) else int(v)


def _cob_base(text: str) -> int:
    base, _, rest = text.replace(" ", "").partition("+")
    if rest != "node":
        raise ValueError(f"COB-ID {text!r}: expected '0xNNN+node'")
    return int(base, 0)


@dataclasses.dataclass(frozen=True)
class DriveBus:
    bitrate: int
    controller_node_id: int
    controller_heartbeat_ms: int
    drive_heartbeat_ms: int
    heartbeat_timeout_ms: int
    sync_window_us: int
    sdo_timeout_ms: int
    sdo_retries: int
    boot_timeout_ms: int
    enable_timeout_ms: int
    emcy_inhibit_100us: int
    node_ids: tuple[int, ...]
    axes: dict[str, Axis]
    rpdo: tuple[Pdo, ...]
    tpdo: tuple[Pdo, ...]

    # ---- the DCF ----
    def boot_sdo(self, control_period_us: int = 2000) -> list[SdoWrite]:
        """The controller's SDO writes at boot, in order (the same for every node; COB-IDs are
        node-relative)."""
        out = [
            SdoWrite(0x1017, 0, 2, self.drive_heartbeat_ms),
            SdoWrite(0x1016, 1, 4, (self.controller_node_id << 16) | self.heartbeat_timeout_ms),
            SdoWrite(0x1005, 0, 4, COB_SYNC),
            SdoWrite(0x1006, 0, 4, control_period_us, cycle_period=True),
            SdoWrite(0x1007, 0, 4, self.sync_window_us),
            SdoWrite(0x1015, 0, 2, self.emcy_inhibit_100us),
        ]
        for pdos, count in ((self.rpdo, 2), (self.tpdo, 3)):
            first = pdos[0].comm_index & 0xFF00
            used = {p.comm_index: p for p in pdos}
            for n in range(count):
                comm = first + n
                p = used.get(comm)
                default_base = (0x200 if first == 0x1400 else 0x180) + 0x100 * n
                base = p.cob_base if p else default_base
                out.append(SdoWrite(comm, 1, 4, PDO_DISABLED | base, plus_node=True))
                if p is None:
                    continue
                out.append(SdoWrite(comm, 2, 1, SYNCHRONOUS))
                out.append(SdoWrite(comm + 0x200, 0, 1, 0))
                for k, e in enumerate(p.entries, start=1):
                    out.append(SdoWrite(comm + 0x200, k, 4, (e.index << 16) | e.bits))
                out.append(SdoWrite(comm + 0x200, 0, 1, len(p.entries)))
                out.append(SdoWrite(comm, 1, 4, base, plus_node=True))
        for ax in self.axes.values():
            o = ax.offset
            out += [
                SdoWrite(0x6060 + o, 0, 1, CST_MODE),
                SdoWrite(0x605A + o, 0, 2, QUICK_STOP_OPTION),
                SdoWrite(0x6091 + o, 1, 4, ax.gear[0]),
                SdoWrite(0x6091 + o, 2, 4, ax.gear[1]),
                SdoWrite(0x608F + o, 1, 4, ax.encoder_increments),
                SdoWrite(0x608F + o, 2, 4, 1),
                SdoWrite(0x6076 + o, 0, 4, ax.rated_torque_mnm),
                SdoWrite(0x6072 + o, 0, 2, ax.max_torque_permille),
            ]
        return out

    def object_dictionary(self, node: int, dcf: bool = True):
        """The drive's object dictionary from the EDS (canopen.ObjectDictionary); with `dcf`, every
        configured object carries its ParameterValue."""
        import canopen

        od = canopen.import_od(str(EDS), node)
        od.node_id = node
        od.bitrate = self.bitrate
        if dcf:
            for w in self.boot_sdo():
                var = od[w.index] if w.sub == 0 and not hasattr(od[w.index], "subindices") \
                    else od[w.index][w.sub]
                value = w.resolved(node, 2000)
                var.value = value
                var.value_raw = f"0x{value:X}"
        return od

    def check_against_eds(self) -> list[str]:
        """Every configured object exists in the EDS, is writable, has the size written, and
        holds the value; every mapped object is PDO-mappable. Returns the problems."""
        import canopen
        from canopen import objectdictionary as odm

        od = canopen.import_od(str(EDS), self.node_ids[0])
        bad = []
        for w in self.boot_sdo():
            try:
                obj = od[w.index]
                var = obj if isinstance(obj, odm.ODVariable) else obj[w.sub]
            except KeyError:
                bad.append(f"0x{w.index:04X}:{w.sub}: not in {EDS.name}")
                continue
            if not var.writable:
                bad.append(f"0x{w.index:04X}:{w.sub}: {var.name} is not writable")
            if len(var) != 8 * w.size:
                bad.append(f"0x{w.index:04X}:{w.sub}: {var.name} is {len(var)} bits, written "
                           f"with {8 * w.size}")
            value = w.resolved(self.node_ids[0], 2000)
            bits = len(var)
            signed = var.data_type in odm.SIGNED_TYPES
            lo = -(1 << (bits - 1)) if signed else 0
            hi = (1 << (bits - 1)) - 1 if signed else (1 << bits) - 1
            if var.min is not None:
                lo = max(lo, var.min)
            if var.max is not None:
                hi = min(hi, var.max)
            if not lo <= value <= hi:
                bad.append(f"0x{w.index:04X}:{w.sub}: {value} outside the object's range "
                           f"{lo}..{hi}")
        for p in (*self.rpdo, *self.tpdo):
            for e in p.entries:
                var = od.get(e.index)
                if var is None or not var.pdo_mappable:
                    bad.append(f"{p.name}: 0x{e.index:04X} is not PDO-mappable in {EDS.name}")
            if p.length > 8:
                bad.append(f"{p.name}: {p.length} bytes do not fit a classic CAN frame")
        return bad

    # ---- units ----
    def torque_to_permille(self, axis: str, torque_nm: float) -> int:
        ax = self.axes[axis]
        pm = round(torque_nm / ax.nm_per_permille)
        return max(-ax.max_torque_permille, min(ax.max_torque_permille, pm))

    # ---- the bus budget ----
    def bus_load(self, control_rate_hz: float = 500.0, bitrate: float | None = None) -> list[dict]:
        """Worst-case load of the drive bus in steady state (the rules of pcwproto.busload: worst
        bit stuffing; events at their shortest spacing). Boot-time SDO and NMT traffic is left
        out: it ends before ENABLE is allowed."""
        bitrate = float(bitrate or self.bitrate)
        period = 1.0 / control_rate_hz
        n = len(self.node_ids)
        rows = [dict(name="SYNC", cob=f"0x{COB_SYNC:03X}", sender="CTRL", count=1, length=0,
                     kind="control", period_s=period)]
        for p in self.rpdo:
            rows.append(dict(name=p.name.upper(), cob=f"0x{p.cob_base:03X}+n", sender="CTRL",
                             count=n, length=p.length, kind="control", period_s=period))
        for p in self.tpdo:
            rows.append(dict(name=p.name.upper(), cob=f"0x{p.cob_base:03X}+n", sender="DRVn",
                             count=n, length=p.length, kind="control", period_s=period))
        rows.append(dict(name="Heartbeat (drives)", cob=f"0x{COB_HEARTBEAT:03X}+n", sender="DRVn",
                         count=n, length=1, kind="cyclic",
                         period_s=self.drive_heartbeat_ms / 1e3))
        rows.append(dict(name="Heartbeat (controller)",
                         cob=f"0x{COB_HEARTBEAT + self.controller_node_id:03X}", sender="CTRL",
                         count=1, length=1, kind="cyclic",
                         period_s=self.controller_heartbeat_ms / 1e3))
        rows.append(dict(name="EMCY", cob=f"0x{COB_EMCY:03X}+n", sender="DRVn", count=n, length=8,
                         kind="event", period_s=self.emcy_inhibit_100us * 1e-4))
        for r in rows:
            r["frame_time_s"] = frame_time_s(r["length"], bitrate)
            r["load"] = r["count"] * r["frame_time_s"] / r["period_s"]
        return rows

    def max_control_rate(self, budget: float = 0.5, bitrate: float | None = None) -> float:
        """The highest control rate whose worst-case drive-bus load stays within `budget`."""
        at1 = self.bus_load(1.0, bitrate)
        per_cycle = sum(r["count"] * r["frame_time_s"] for r in at1 if r["kind"] == "control")
        rest = sum(r["load"] for r in at1 if r["kind"] != "control")
        return max(0.0, (budget - rest) / per_cycle)


def _pdos(cfg: dict, kind: str, axes: dict[str, Axis]) -> tuple[Pdo, ...]:
    out = []
    comm0 = 0x1400 if kind == "rpdo" else 0x1800
    for num in sorted(cfg.get(kind, {}), key=int):
        spec = cfg[kind][num]
        entries, offset = [], 0
        for idx_text, axis in spec["map"]:
            base = _int(idx_text)
            if base not in PDO_OBJECTS:
                raise ValueError(f"{kind}{num}: 0x{base:04X} is not one of the firmware's process "
                                 f"data objects {[hex(i) for i in PDO_OBJECTS]}")
            bits = 32 if base in (0x6064, 0x606C) else 16
            entries.append(PdoEntry(base + axes[axis].offset, axis, PDO_OBJECTS[base], bits,
                                    offset))
            offset += bits // 8
        out.append(Pdo(f"{kind}{num}", comm0 + int(num) - 1, _cob_base(spec["cob_id"]),
                       tuple(entries)))
    return tuple(out)


@lru_cache(maxsize=4)
def load(path: str | None = None) -> DriveBus:
    """The drive bus of `protocol/canopen/drives.toml` (or `path`)."""
    cfg = tomllib.loads(Path(path or CONFIG).read_text())
    b = cfg["bus"]
    axes = {name: Axis(name, _int(a["offset"]), (int(a["gear_motor_revs"]), int(a["gear_shaft_revs"])),
                       int(a["rated_torque_mNm"]), int(a["max_torque_permille"]),
                       int(a["encoder_increments"]))
            for name, a in cfg["axis"].items()}
    if tuple(axes) != AXES or axes["roll"].offset != 0 or axes["steer"].offset != 0x800:
        raise ValueError("axes must be roll (offset 0) then steer (offset 0x800)")
    return DriveBus(
        bitrate=int(b["bitrate"]), controller_node_id=int(b["controller_node_id"]),
        controller_heartbeat_ms=int(b["controller_heartbeat_ms"]),
        drive_heartbeat_ms=int(b["drive_heartbeat_ms"]),
        heartbeat_timeout_ms=int(b["heartbeat_timeout_ms"]),
        sync_window_us=int(b["sync_window_us"]), sdo_timeout_ms=int(b["sdo_timeout_ms"]),
        sdo_retries=int(b["sdo_retries"]), boot_timeout_ms=int(b["boot_timeout_ms"]),
        enable_timeout_ms=int(b["enable_timeout_ms"]),
        emcy_inhibit_100us=int(b["emcy_inhibit_100us"]),
        node_ids=tuple(int(n) for n in cfg["drives"]["node_ids"]), axes=axes,
        rpdo=_pdos(cfg, "rpdo", axes), tpdo=_pdos(cfg, "tpdo", axes))


# ---- CiA 402 drive state machine (statusword decoding, CiA 402 / IEC 61800-7-201 Table 30) ----
STATES = (  # (name, mask, value), first match wins
    ("NOT_READY_TO_SWITCH_ON", 0x4F, 0x00),
    ("SWITCH_ON_DISABLED", 0x4F, 0x40),
    ("READY_TO_SWITCH_ON", 0x6F, 0x21),
    ("SWITCHED_ON", 0x6F, 0x23),
    ("OPERATION_ENABLED", 0x6F, 0x27),
    ("QUICK_STOP_ACTIVE", 0x6F, 0x07),
    ("FAULT_REACTION_ACTIVE", 0x4F, 0x0F),
    ("FAULT", 0x4F, 0x08),
)


def state_of(statusword: int) -> str:
    """The CiA 402 state a statusword shows."""
    for name, mask, value in STATES:
        if statusword & mask == value:
            return name
    return "UNKNOWN"


NMT_STATES = {0x00: "BOOTUP", 0x04: "STOPPED", 0x05: "OPERATIONAL", 0x7F: "PRE-OPERATIONAL"}
