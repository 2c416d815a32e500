"""Issue 4's HIL: pcw-fw, the plant (as the four drives) and pcwtool as three processes on
vcan, in lockstep; a short move reaches its goal and matches the same move in SIL.

The SIL reference is computed natively before the VM boots (`make test-hil` writes it and passes
its path in PCW_HIL_SIL_REF); run by hand without it, the test computes it here (slow in the VM).
Tolerances: pcwsim.hil.TOLERANCES and GOAL_TOLERANCE_M, with the reasons given there.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from conftest import SLOWDOWN

from fwharness import FW_PATH, require_fw

GOAL = (0.2, 0.1, 0.0)


def test_hil_move_reaches_goal_and_matches_sil(channel, tmp_path, measure):
    require_fw()
    from pcwsim import hil

    ref = os.environ.get("PCW_HIL_SIL_REF")
    if ref and Path(ref).is_file():
        sil = json.loads(Path(ref).read_text())
        assert sil["goal"] == list(GOAL) and sil["substeps"] == hil.SUBSTEPS, \
            f"{ref} is a different move: rebuild it (make test-hil does)"
    else:
        sil = hil.run_sil(GOAL)
    out = Path(os.environ.get("PCW_VM_OUT", str(tmp_path))) / "hil-move.json"
    rec = hil.run_hil(channel, GOAL, fw=FW_PATH, record=out, slowdown=SLOWDOWN)
    diff = hil.compare(rec, sil) if rec.get("truth") else {}
    print(f"HIL move {GOAL}: {rec.get('ticks')} ticks, plant process {rec.get('wall_s')} s, "
          f"whole run {rec['total_wall_s']} s wall; final truth error "
          f"{rec.get('final_truth_err_m')} m; vs SIL {diff}")
    measure("hil_move_wall_s", rec["total_wall_s"])
    measure("hil_move_plant_ticks", rec.get("ticks"))
    measure("hil_move_final_truth_err_m", rec.get("final_truth_err_m"))
    if diff:
        measure("hil_vs_sil_max_truth_pos_diff_m", diff["max_truth_pos_diff_m"])
        measure("hil_vs_sil_max_odom_pos_diff_m", diff["max_odom_pos_diff_m"])
    bad = hil.check(rec, sil)
    assert not bad, "\n".join(bad) + "\n" + rec.get("fw_log", "") + "\n" + rec.get("plant_log", "")
    # The comparison is not vacuous: the robot really moved the whole way in both runs.
    assert diff["aligned_samples"] > 100
    assert rec["final_truth_err_m"] < 0.01 and sil["final_truth_err_m"] < 0.01
