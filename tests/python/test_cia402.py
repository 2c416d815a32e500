"""Issue 15: CiA 402 drives on the drive bus.

- the project's EDS and drives.toml agree (every configured object exists, is writable, fits; the
  generated DCF carries exactly the SDO boot writes);
- the drive-bus budget (pcwtool busload --drive-bus) from the same description;
- SIL with the drives as python-canopen slaves: the move reaches its goal within 2 mm (plant
  truth), an EMCY faults DRIVE_FAULT with the drive's code, a lost heartbeat faults DRIVE_TIMEOUT,
  ESTOP quick-stops every axis, a drive stuck in SWITCH ON DISABLED refuses ENABLE.
"""
from __future__ import annotations

import io
import json
import subprocess
import sys
from contextlib import redirect_stdout
from pathlib import Path

import pytest

from pcwproto import drivebus

REPO = Path(__file__).resolve().parents[2]


def test_configuration_fits_the_eds():
    bus = drivebus.load()
    assert bus.check_against_eds() == []
    # every process-data object the firmware uses is mapped where gen_dcf says
    assert bus.rpdo[0].entry("torque", "steer").index == 0x6871
    assert bus.tpdo[0].entry("position", "steer").index == 0x6864
    assert all(p.length <= 8 for p in (*bus.rpdo, *bus.tpdo))


def test_generated_dcf_holds_the_boot_writes(tmp_path):
    import canopen

    hdr = tmp_path / "pcw_cia402_cfg.h"
    subprocess.run([sys.executable, str(REPO / "protocol/canopen/gen_dcf.py"), str(tmp_path), str(hdr)],
                   check=True)
    bus = drivebus.load()
    for node in bus.node_ids:
        od = canopen.import_od(str(tmp_path / f"pcw_drive_{node}.dcf"), node)
        final = {(w.index, w.sub): w.resolved(node, 2000) for w in bus.boot_sdo()}  # last write wins
        for (index, sub), value in final.items():
            obj = od[index]
            var = obj if isinstance(obj, canopen.objectdictionary.ODVariable) else obj[sub]
            assert var.value == value, (hex(index), sub)
    text = hdr.read_text()
    assert f"#define PCW_CIA402_BOOT_SDO_LEN {len(bus.boot_sdo())}u" in text
    # the generator refuses a value the EDS cannot hold
    bad = tmp_path / "bad.toml"
    bad.write_text((REPO / "protocol/canopen/drives.toml").read_text()
                   .replace("drive_heartbeat_ms = 20", "drive_heartbeat_ms = 70000"))
    broken = drivebus.load(str(bad))
    problems = broken.check_against_eds()
    assert any("0x1017" in p for p in problems), problems


def test_drive_bus_budget():
    bus = drivebus.load()
    rows = {r["name"]: r for r in bus.bus_load(500.0)}
    assert rows["SYNC"]["frame_time_s"] == pytest.approx(55e-6)       # 0 bytes, worst stuffing
    assert rows["RPDO1"]["load"] == pytest.approx(4 * 135e-6 / 2e-3)
    f50 = bus.max_control_rate(0.5)
    total = sum(r["load"] for r in bus.bus_load(f50))
    assert total == pytest.approx(0.5, rel=1e-9)
    from pcwtool.cli import main

    out = io.StringIO()
    with redirect_stdout(out):
        rc = main(["busload", "--drive-bus", "--check"])
    assert rc == 1 and "OVER the 50% budget" in out.getvalue()   # 500 Hz does not fit (90.8 %)
    with redirect_stdout(io.StringIO()):
        assert main(["busload", "--drive-bus", "--check", "--control-rate", "250"]) == 0


# ----- SIL --------------------------------------------------------------------------------------

def _runner():
    from pcwsim.sil import SilRunner

    r = SilRunner(drives="cia402", keep_frames=False)
    r.wait_for(lambda s: all(s.fw.drive_info(i).phase == 4 and s.fw.drive_info(i).status == 0
                             for i in range(4)), 1.0, "drives started")
    return r


def _enable(r):
    r.command("ENABLE", "MIFDC", True, True)
    r.wait_for(lambda s: s.state() == "ENABLED", 0.5, "ENABLED")
    r.run(0.02)


def test_sil_scenario_reaches_goal_within_2mm():
    from pcwsim import scenario

    out = io.StringIO()
    with redirect_stdout(out):
        rc = scenario.main(["--drives", "cia402", "--goal", "0.5,0.25,0", "--json"])
    doc = json.loads(out.getvalue())
    assert rc == 0 and doc["goal_status"] == "DONE" and doc["fault"] == "NONE"
    assert doc["final_err_mm"] < 2.0
    assert doc["limit_violation_samples"] == 0
    assert [d["phase"] for d in doc["drives"]] == ["RUN"] * 4


def test_sil_emcy_faults_with_the_drive_code():
    r = _runner()
    _enable(r)
    r.drives.node(2).emcy(0x4310)                       # CiA 301: drive temperature too high
    r.wait_for(lambda s: s.state() == "FAULT", 0.02, "FAULT")
    assert r.info.fault == 3                             # DRIVE_FAULT
    d = r.fw.drive_info(2)
    assert d.emcy_code == 0x4310 and d.emcy_active and d.status == 4   # OVERTEMP
    r.run(0.02)
    assert not any(r.drives.commanded())                  # zero torque on every joint
    # the cause goes, the host clears: fault reset, the drive is ready again
    r.drives.node(2).clear_fault()
    r.command("CLEAR_FAULT")
    r.wait_for(lambda s: s.state() == "IDLE" and s.fw.drive_info(2).status == 0, 0.5,
               "IDLE, drive ready")
    _enable(r)


def test_sil_heartbeat_loss_faults_drive_timeout():
    r = _runner()
    _enable(r)
    r.drives.node(1).silence_heartbeat()
    r.wait_for(lambda s: s.state() == "FAULT", 0.2, "FAULT")
    assert r.info.fault == 2                             # DRIVE_TIMEOUT
    assert r.fw.drive_info(1).hb_lost


def test_sil_estop_quick_stops_every_axis():
    r = _runner()
    _enable(r)
    r.command("ESTOP")
    r.wait_for(lambda s: s.state() == "ESTOP", 0.1, "ESTOP")
    r.run(0.02)
    assert all(ax.state == "SWITCH_ON_DISABLED" for d in r.drives.nodes for ax in d.axes)
    assert not any(r.drives.commanded())


def test_sil_drive_stuck_in_switch_on_disabled_refuses_enable():
    from pcwsim.sil import SilRunner

    r = SilRunner(drives="cia402", keep_frames=False)
    r.drives.node(0).stuck_disabled = True
    r.run(0.3)
    d = r.fw.drive_info(0)
    assert d.phase == 4 and d.state[0] == 1 and d.status == 1   # RUN, SWITCH_ON_DISABLED, DISABLED
    r.command("ENABLE", "MIFDC", True, True)
    r.run(0.1)
    assert r.state() == "IDLE"


def test_pcwtool_drives_lists_states_and_emcy():
    """pcwtool drives on a virtual drive bus with scripted drives: NMT from the heartbeats, the
    CiA 402 state from TPDO2's statuswords (decoded by the DCF's mapping), the EMCY history."""
    import threading
    import time

    import can
    from pcwtool.cli import main

    bus = drivebus.load()
    stop = threading.Event()

    def drives():
        with can.Bus(interface="virtual", channel="drv-test") as b:
            k = 0
            while not stop.is_set():
                k += 1
                for w, n in enumerate(bus.node_ids[:3]):          # drive 4 is silent
                    b.send(can.Message(arbitration_id=0x700 + n, data=[0x05], is_extended_id=False))
                    sw = (0x0237 if w != 1 else 0x0240).to_bytes(2, "little")
                    b.send(can.Message(arbitration_id=0x280 + n, data=bytes(4) + sw + sw,
                                       is_extended_id=False))
                if k == 10:   # once the tool listens
                    b.send(can.Message(arbitration_id=0x080 + bus.node_ids[2],
                                       data=bytes([0x10, 0x43, 0x08, 0, 0, 0, 0, 0]),
                                       is_extended_id=False))
                b.send(can.Message(arbitration_id=0x080, data=b"", is_extended_id=False))
                time.sleep(0.02)

    t = threading.Thread(target=drives, daemon=True)
    t.start()
    out = io.StringIO()
    try:
        with redirect_stdout(out):
            rc = main(["drives", "-i", "virtual", "-c", "drv-test", "--duration", "0.5", "--json"])
    finally:
        stop.set()
        t.join(2.0)
    doc = json.loads(out.getvalue())
    assert rc == 0
    d = {x["node"]: x for x in doc["drives"]}
    n1, n2, n3, n4 = bus.node_ids
    assert d[n1]["nmt"] == "OPERATIONAL"
    assert [a["state"] for a in d[n1]["axes"]] == ["OPERATION_ENABLED"] * 2
    assert [a["state"] for a in d[n2]["axes"]] == ["SWITCH_ON_DISABLED"] * 2
    assert d[n3]["emcy"] and d[n3]["emcy"][0]["code"] == "0x4310"
    assert d[n4]["nmt"] == "SILENT"
    assert doc["bus"]["sync_frames"] > 5
