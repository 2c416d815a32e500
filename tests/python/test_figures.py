"""The figures people show (issue 14 §3), checked where a machine can check them
(pcwplot.check_figure): every axes with data has both axes labelled with a unit, no legend covers
a data point, and an aborted run's curve ends where it aborted (no drop to 0). The demo's figures
are built from real SIL runs (short moves); the sweep's and `pcwtool plot`'s from their inputs.
Looking at the PNGs stays a person's job (GUIDE.md); this keeps what was fixed fixed.
"""
from __future__ import annotations

import copy

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import pcwplot  # noqa: E402
from pcwsim import paper, slip  # noqa: E402
from pcwsim.scenario import MoveSpec, run_move  # noqa: E402

GOAL = (0.4, 0.2, 0.0)


def _spec(name: str, scheme: str, **kw) -> MoveSpec:
    return MoveSpec(name=name, scheme=scheme, goal=GOAL, duration=1.2, settle_s=0.3, **kw)


@pytest.fixture(scope="module")
def runs():
    """Real SIL runs under the demo's names: MTN / MIFDC, compensation on and off, and a limit
    run; MIF28-lim is MIF-lim aborted half way, as the recorder records an abort (from the
    aborting cycle on: FAULT, zero torques, the reference reset to the pose)."""
    out = {"MTN-1": run_move(_spec("MTN-1", "MTN")),
           "MIF-1": run_move(_spec("MIF-1", "MIFDC")),
           "MIF-2": run_move(_spec("MIF-2", "MIFDC", compensation=False)),
           "MIF-lim": run_move(_spec("MIF-lim", "MIFDC", torque_limits=True))}
    out["MTN-2"] = copy.deepcopy(out["MIF-2"])
    for name in ("MTN-lim", "MTN-limC", paper.MODEL_ERROR_RUN):
        out[name] = copy.deepcopy(out["MIF-lim"])
    out["MIF28-lim"] = aborted(out["MIF-lim"], at=0.5)
    for base in ("MTN-lim", "MIF-lim", "MTN-limC", "MIF28-lim"):
        out[base + "-paper"] = copy.deepcopy(out[base])
    return out


def aborted(run, at: float):
    r = copy.deepcopy(run)
    r.spec.name = "MIF28-lim"
    a = r.arrays
    k = int(np.searchsorted(a["t"], r.t_start + at))
    r.t_end = float(a["t"][k])
    r.goal_status, r.fault, r.final_state = "ABORTED", "TRACKING", "FAULT"
    a["fw_state"][k:] = 5
    a["gamma"][k:] = 0.0
    a["ref"][k:] = a["pose"][k:]
    return r


def assert_clean(fig):
    problems = pcwplot.check_figure(fig)
    plt.close(fig)
    assert not problems, "\n".join(problems)


# ---- the checker itself: it does find what it is for ------------------------------------------

def test_check_finds_a_legend_over_data_and_a_missing_unit():
    fig, ax = plt.subplots()
    t = np.linspace(0, 1, 200)
    ax.plot(t, np.ones_like(t), label="flat at the top")
    ax.set_ylim(0, 1.05)
    ax.legend(loc="upper center")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("error")
    problems = pcwplot.check_figure(fig)
    assert any("covers" in p for p in problems), problems
    assert any("no unit" in p for p in problems), problems
    ax.set_ylabel("error [mm]")
    pcwplot.legend_outside(ax)
    assert pcwplot.check_figure(fig) == []
    plt.close(fig)


def test_check_sees_a_limit_line_under_a_legend():
    # an axhline has two points, at the axes' edges: the check samples along the segment
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 0.2], label="data")
    ax.axhline(0.95, color="r", label="limit")
    ax.set_ylim(0, 1)
    ax.set(xlabel="t [s]", ylabel="torque [N m]")
    ax.legend(loc="upper right")
    assert any("covers" in p for p in pcwplot.check_figure(fig))
    plt.close(fig)


def test_shared_x_label_on_the_bottom_row_is_enough():
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True)
    a1.plot([0, 1], [0, 1])
    a2.plot([0, 1], [1, 0])
    a1.set_ylabel("x [m]")
    a2.set_ylabel("y [m]")
    assert pcwplot.unlabelled_axes(fig), "no x label anywhere: reported"
    a2.set_xlabel("t [s]")
    assert pcwplot.unlabelled_axes(fig) == []
    plt.close(fig)


# ---- the demo's figures --------------------------------------------------------------------

def test_trajectory(runs):
    assert_clean(paper.fig_trajectory(runs))


def test_tracking_errors(runs):
    fig = paper.fig_tracking(runs)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log", "position errors span decades: log axis"
    assert_clean(fig)


def test_torques(runs):
    assert_clean(paper.fig_torques(runs, ("MTN-1", "MIF-1"), "unlimited"))
    assert_clean(paper.fig_torques(runs, ("MTN-lim", "MIF-lim", "MIF28-lim"), "limited"))


def test_limit_runs_side_by_side(runs):
    assert_clean(paper.fig_limits_side_by_side(runs))


def test_delivered_and_errors_of_the_limit_runs(runs):
    fig = paper.fig_delivered(runs)
    assert all(ax.get_yscale() == "log" for ax in fig.axes if "error" in ax.get_ylabel())
    assert_clean(fig)


def test_fast_run_against_the_septic_plan(runs):
    """fast.png: the reference and the plant of each run both visible, units, legends outside.
    (A short limit run stands in for MIF-fast: the figure's rules do not depend on the plan.)"""
    fig = paper.fig_fast({"MIF-1": runs["MIF-1"], "MIF-fast": runs["MIF-lim"]})
    speed = fig.axes[0]
    styles = {(ln.get_color(), str(ln.get_linestyle())) for ln in speed.lines}
    assert len(styles) == 4, "reference and plant of both runs drawn apart"
    assert_clean(fig)
    assert paper.fig_fast({"MIF-1": runs["MIF-1"]}) is None


@pytest.mark.parametrize("build", [
    lambda runs: paper.fig_torques(runs, ("MIF-lim", "MIF28-lim"), "limited"),
    lambda runs: paper.fig_tracking(runs, ("MIF-lim", "MIF28-lim")),
    lambda runs: paper.fig_limits_side_by_side(runs),
    lambda runs: paper.fig_delivered(runs),
], ids=["torques", "tracking", "side-by-side", "delivered"])
def test_an_aborted_run_ends_at_its_abort(runs, build):
    r = runs["MIF28-lim"]
    t_abort = r.t_end - r.t_start
    fig = build(runs)
    ends = [(np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float))
            for ax in fig.axes for ln in ax.lines if ln.get_gid() == "MIF28-lim"]
    plt.close(fig)
    assert ends, "no curve of the aborted run"
    for x, y in ends:
        assert x[-1] < t_abort, f"curve runs to {x[-1]:.3f} s, the run aborted at {t_abort:.3f} s"
        assert x[-1] > t_abort - 0.01, "curve stops early"
        assert abs(y[-1]) > 0 or np.all(y == 0), "the curve drops to 0 at the abort"


def test_slip_figure_keeps_the_residual_visible():
    run = run_move(slip.slip_spec(slip.SLIP_MU, (1.0, 0.5, 0.0), settle_s=0.3))
    fig = slip.fig_slip(run)
    for ax in fig.axes:
        res = [ln for ln in ax.lines if "residual" in ln.get_label()]
        assert res and res[0].get_zorder() > max(c.get_zorder() for c in ax.collections), \
            "the residual is drawn under the band"
    assert_clean(fig)


# ---- the sweep's figure and pcwtool plot ---------------------------------------------------

def _sample(i, mu, payload, outcome="DONE", scheme="MTN", ice=0.0):
    return {"index": i, "outcome": outcome,
            "inputs": {"mu": mu, "payload_kg": payload, "ice_width": ice, "scheme": scheme},
            "metrics": {"final_pos_err_m": 1e-3 * (1 + i), "slip_time_s": 0.01 * i,
                        "max_torque_ratio": 0.5 + 0.01 * i}}


def test_sweep_figure():
    from pcwsim import sweep
    rng = np.random.default_rng(1)
    samples = [_sample(i, float(rng.uniform(0.15, 0.8)), float(rng.uniform(0, 60)),
                       outcome="DONE" if i % 7 else "ABORTED:DRIVE_FAULT",
                       scheme=("MTN", "MIFDC")[i % 2], ice=0.3 * (i % 3 == 0)) for i in range(60)]
    assert_clean(sweep.fig_sweep(samples, "test sweep"))


def test_pcwtool_plot_figure(tmp_path):
    import can

    import pcwproto
    from pcwtool.subcommands import plot

    log = tmp_path / "run.asc"
    with can.Logger(str(log)) as writer:
        for k in range(200):
            t = 0.02 * k
            for name, sig in (
                    ("CtrlPose", {"X": 0.002 * k, "Y": 0.001 * k, "Theta": 0.0}),
                    ("CtrlTorque12", {"TorqueRoll1": np.sin(t), "TorqueSteer1": 0.5 * np.cos(t),
                                      "TorqueRoll2": 9.5, "TorqueSteer2": -3.5}),
                    ("CtrlTorque34", {"TorqueRoll3": -1.0, "TorqueSteer3": 0.2,
                                      "TorqueRoll4": 2.0, "TorqueSteer4": 3.6}),
                    ("CtrlSlip", {"Slip1": 0.001 * k, "Slip2": 0.0, "Slip3": 0.05, "Slip4": 0.0,
                                  "Delivered": 1.0, "Scaled": 0})):
                msg = pcwproto.encode(name, sig, counter=k % 16)
                msg.timestamp = t
                writer.on_message_received(msg)
            if k % 3 == 0:
                msg = pcwproto.encode("CtrlStatus", {
                    "State": 3 if 20 < k < 150 else 1, "Scheme": 1, "Compensation": 1,
                    "TorqueLimits": 1, "FaultCode": 0, "LimitedJoints": 0b100 if k > 100 else 0,
                    "SlipWheels": 1 if 50 < k < 80 else 0, "GoalStatus": 2,
                    "MoveProgress": k / 2, "RxRejects": 0, "GoalCounter": 1}, counter=k % 16)
                msg.timestamp = t
                writer.on_message_received(msg)
    series, _ = plot.read_log(str(log))
    assert_clean(plot.build_figure(series, str(log), plot.ROLL_LIMIT_NM, plot.STEER_LIMIT_NM))
