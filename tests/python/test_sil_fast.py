"""MIF-fast on the SIL firmware (issue 12): the time-optimal plan, run against the plant with
load transfer. The demo's figures (README) within a little of what make demo reports: a plan
from the time-optimal planner, shorter than 1.9 s, no slip, friction use below 0.9, final error
below 2 mm (the targets are 1.8 s and 0.85: not met, README says by how much)."""
from pcwsim import paper
from pcwsim.scenario import run_move


def test_mif_fast_runs_without_slip():
    spec = paper.fast_specs()[0]
    run = run_move(spec)
    m = paper.fast_metrics(run)
    assert run.goal_status == "DONE"
    # the firmware flew the time-optimal plan (the core's planner gives the same duration)
    from pcwffi import core as native
    from pcwsim.reference.params import Params
    topp = native.topp_plan((0, 0, 0), spec.goal, (0, 0, 0, 0), params=Params(**paper.FAST_FW).as_float32())
    assert abs(run.move_duration - topp.duration) < 1e-4, (run.move_duration, topp.duration)
    assert 1.6 < m["duration_s"] < 1.9, m
    assert m["slip_time_s"] == 0.0, m
    assert m["friction_use_max"] < 0.9, m
    assert m["final_pos_mm"] < 2.0, m
    # the septic plan of the same parameters is much longer
    sept = native.traj_plan((0, 0, 0), spec.goal, (0, 0, 0, 0), scheme="mifdc",
                            params=Params(**{**paper.FAST_FW, "plan_mode": 0.0}).as_float32())
    assert sept.duration > m["duration_s"] + 0.5
