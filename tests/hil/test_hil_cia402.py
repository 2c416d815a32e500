"""Issue 15 over vcan: pcw-fw with CiA 402 drives on a second interface (vcan1), the plant's drives
as python-canopen slaves there (pcwsim.cia402), the host on vcan0; the controller configures the
drives over SDO, starts them and moves to the goal.

Checked: the move is DONE without a fault and the plant's true final position is within 2 mm of
the goal (the issue's bar). The same move in SIL: `python -m pcwsim.scenario --drives cia402`.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from conftest import CHANNELS, SLOWDOWN

from fwharness import FW_PATH, require_fw

# Shorter than test_hil_move's 0.2 m: a CiA 402 tick moves about twice the frames through the TCG
# guest (RPDO + SYNC down, two TPDOs up per drive), so the same move would take twice as long.
GOAL = (0.1, 0.05, 0.0)
GOAL_TOLERANCE_M = 0.002


def test_hil_cia402_move_reaches_goal(channel, tmp_path, measure):
    require_fw()
    if len(CHANNELS) < 2:
        pytest.skip("needs a second vcan channel for the drive bus (PCW_CAN_CHANNELS)")
    from pcwsim import hil

    out = Path(os.environ.get("PCW_VM_OUT", str(tmp_path))) / "hil-cia402-move.json"
    rec = hil.run_hil(channel, GOAL, fw=FW_PATH, record=out, slowdown=SLOWDOWN,
                      drive_channel=CHANNELS[1])
    print(f"HIL CiA 402 move {GOAL}: {rec.get('ticks')} ticks, plant process {rec.get('wall_s')} s, "
          f"whole run {rec['total_wall_s']} s wall; final truth error {rec.get('final_truth_err_m')} m")
    measure("hil_cia402_move_wall_s", rec["total_wall_s"])
    measure("hil_cia402_final_truth_err_m", rec.get("final_truth_err_m"))
    detail = "\n".join((rec.get("host_out", ""), rec.get("fw_log", ""), rec.get("plant_log", "")))
    assert rec.get("host_rc") == 0, detail
    assert rec.get("reached_done"), detail
    assert not rec.get("faults"), detail
    assert rec["final_truth_err_m"] < GOAL_TOLERANCE_M, detail
    assert rec.get("motion_onset_tick") is not None  # it really moved
