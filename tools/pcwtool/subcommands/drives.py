"""pcwtool drives: the CiA 402 drives on the drive bus, as python canopen sees them (listen only).

For each drive of protocol/canopen/drives.toml: its NMT state (heartbeat), the CiA 402 state of
both axes (the statuswords of its TPDO, decoded with the PDO mapping of its DCF), the EMCY
history, and per-drive frame counters; for the bus: SYNC rate and the bus state python-can
reports. With --sdo it also reads, over SDO, the error register (0x1001), the pre-defined error
field (0x1003) and the identity (0x1018) - a second SDO client on the bus, so not while the
controller is configuring the drives.
"""
from __future__ import annotations

import argparse

from pcwtool.args import add_interface_args

DEFAULT_DRIVE_CHANNEL = "vcan1"


def collect(bus, duration_s: float, sdo: bool = False) -> dict:
    """Listen `duration_s` on the drive bus (a python-can bus) and summarise every drive."""
    import time

    import can
    import canopen

    from pcwproto import drivebus

    cfg = drivebus.load()
    net = canopen.Network(bus)
    counts: dict[int, dict[str, int]] = {n: {} for n in cfg.node_ids}
    sync_times: list[float] = []
    nodes = {}
    emcy: dict[int, list[dict]] = {n: [] for n in cfg.node_ids}
    for n in cfg.node_ids:
        node = canopen.RemoteNode(n, cfg.object_dictionary(n, dcf=True))
        net.add_node(node)
        node.tpdo.read(from_od=True)          # the mapping the controller writes (the DCF)
        node.emcy.add_callback(lambda e, n=n: emcy[n].append(
            {"code": f"0x{e.code:04X}", "register": e.register, "description": e.get_desc(),
             "t": e.timestamp}))
        nodes[n] = node

    def count(can_id, data, timestamp):
        fn, node = can_id & 0x780, can_id & 0x7F
        if can_id == drivebus.COB_SYNC:
            sync_times.append(timestamp)
        elif node in counts:
            kind = {drivebus.COB_HEARTBEAT: "heartbeat", drivebus.COB_EMCY: "emcy",
                    drivebus.COB_SDO_TX: "sdo", 0x180: "tpdo1", 0x280: "tpdo2", 0x380: "tpdo3",
                    0x200: "rpdo1", 0x300: "rpdo2"}.get(fn, f"0x{fn:03X}")
            counts[node][kind] = counts[node].get(kind, 0) + 1

    listener = canopen.network.MessageListener(net)
    orig = listener.on_message_received

    def on_msg(msg):
        if not msg.is_error_frame and not msg.is_remote_frame:
            count(msg.arbitration_id, msg.data, msg.timestamp)
        orig(msg)
    listener.on_message_received = on_msg
    notifier = can.Notifier(bus, [listener], 0.05)
    try:
        time.sleep(duration_s)
    finally:
        notifier.stop()
    out = {"bus": {"channel": getattr(bus, "channel_info", ""),
                   "state": str(getattr(bus, "state", "?")).split(".")[-1],
                   "sync_frames": len(sync_times),
                   "sync_period_ms": (round(1e3 * (sync_times[-1] - sync_times[0]) /
                                            (len(sync_times) - 1), 3)
                                      if len(sync_times) > 1 else None)},
           "drives": []}
    for wheel, n in enumerate(cfg.node_ids, start=1):
        node = nodes[n]
        states = []
        for axis in ("roll", "steer"):
            sw = None
            for m in node.tpdo.map.values():
                for var in m.map:
                    if var.index == 0x6041 + cfg.axes[axis].offset and m.is_received:
                        sw = int(var.raw)
            states.append({"axis": axis, "statusword": None if sw is None else f"0x{sw:04X}",
                           "state": None if sw is None else drivebus.state_of(sw)})
        hb = counts[n].get("heartbeat", 0)
        d = {"wheel": wheel, "node": n,
             "nmt": node.nmt.state if hb else "SILENT",
             "axes": states, "emcy": emcy[n], "frames": counts[n]}
        if sdo:
            try:
                d["error_register"] = int(node.sdo[0x1001].raw)
                field = node.sdo[0x1003]
                d["error_history"] = [f"0x{int(field[k].raw):08X}"
                                      for k in range(1, int(field[0].raw) + 1)]
                d["identity"] = {"vendor": f"0x{int(node.sdo[0x1018][1].raw):08X}",
                                 "product": f"0x{int(node.sdo[0x1018][2].raw):08X}"}
            except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
                d["sdo_error"] = str(exc)
        out["drives"].append(d)
    return out


def render(doc: dict) -> list[str]:
    b = doc["bus"]
    lines = [f"drive bus  state {b['state']}  SYNC {b['sync_frames']} frames"
             + (f", every {b['sync_period_ms']} ms" if b["sync_period_ms"] else "")]
    lines.append(f"{'wheel':>5} {'node':>4}  {'NMT':<16} {'roll axis':<24} {'steer axis':<24} "
                 f"{'EMCY':<24} frames")
    for d in doc["drives"]:
        ax = [f"{a['state'] or '-'}" for a in d["axes"]]
        last = d["emcy"][-1] if d["emcy"] else None
        em = f"{len(d['emcy'])}x, last {last['code']}" if last else "-"
        fr = " ".join(f"{k} {v}" for k, v in sorted(d["frames"].items())) or "-"
        lines.append(f"{d['wheel']:>5} {d['node']:>4}  {d['nmt']:<16} {ax[0]:<24} {ax[1]:<24} "
                     f"{em:<24} {fr}")
        for e in d["emcy"]:
            lines.append(f"{'':12}EMCY {e['code']} register 0x{e['register']:02X}  {e['description']}")
        if "error_history" in d:
            lines.append(f"{'':12}0x1001 = 0x{d['error_register']:02X}, 0x1003 = "
                         f"{', '.join(d['error_history']) or 'empty'}")
        if "sdo_error" in d:
            lines.append(f"{'':12}SDO: {d['sdo_error']}")
    return lines


def _run(args: argparse.Namespace) -> int:
    import json

    from pcwtool.common import open_bus

    with open_bus(args) as bus:
        doc = collect(bus, args.duration, sdo=args.sdo)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print("\n".join(render(doc)))
    silent = [d for d in doc["drives"] if d["nmt"] == "SILENT"]
    if len(silent) == len(doc["drives"]):
        from pcwtool.errors import NoResponse

        raise NoResponse(f"no drive heard on {args.interface} channel {args.channel} within "
                         f"{args.duration:g} s", hint="is the drive bus powered, and is this its "
                         f"channel? (-c, default {DEFAULT_DRIVE_CHANNEL})")
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "drives", help="the CiA 402 drives on the drive bus: NMT and CiA 402 states, EMCY, counters",
        description="Listen on the drive bus (the controller's second CAN interface with CiA 402 "
        "drives, protocol/canopen/drives.toml) with python canopen and list every drive: NMT state "
        "from its heartbeat, CiA 402 state of both axes from the statuswords in its TPDO, the EMCY "
        "messages seen (code, register, description), frames per kind. Listen only, unless --sdo. "
        "Exit status 1 when no drive was heard (README: exit status).")
    add_interface_args(p)
    p.set_defaults(channel=DEFAULT_DRIVE_CHANNEL)
    p.add_argument("--duration", type=float, default=1.0,
                   help="seconds to listen (default: 1; heartbeats come every 20 ms)")
    p.add_argument("--sdo", action="store_true",
                   help="also read 0x1001, 0x1003 and 0x1018 over SDO (not while the controller "
                   "boots the drives: one SDO server per drive)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_run)
