"""SIL: on a floor more slippery than the firmware was told, wheels slip and the firmware says so."""
import pytest

from pcwsim import slip
from pcwsim.scenario import run_move

GOAL = (0.4, 0.2, 0.0)


@pytest.fixture(scope="module")
def runs():
    return {"slippery": run_move(slip.slip_spec(slip.SLIP_MU, GOAL, settle_s=0.3)),
            "nominal": run_move(slip.slip_spec(slip.NOMINAL_MU, GOAL, settle_s=0.3))}


def test_wheels_really_slip_and_are_flagged(runs):
    res = slip.analyse(runs["slippery"])
    assert sum(res["truth_slip_time_s"]) > 0.1          # the scenario does what it says
    for src in ("SlipWheels", "CtrlSlip"):
        s = res["sources"][src]
        assert s["episodes"] > 0
        assert s["detected"] >= 1
        # a flag that comes, comes within a few telemetry periods of the slip's onset
        assert s["delay_median_s"] < 4 * s["period_s"]


def test_no_flags_where_nothing_slips(runs):
    res = slip.analyse(runs["nominal"])
    assert sum(res["truth_slip_time_s"]) == 0.0
    for s in res["sources"].values():
        assert s["flagged_samples"] == 0
