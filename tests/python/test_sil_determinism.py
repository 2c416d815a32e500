"""SIL: the same inputs give the same frames, bit for bit, and the same plant truth."""
import numpy as np

from pcwsim.sil import SilRunner


def _session():
    r = SilRunner()
    r.wait_for(lambda s: s.state() == "IDLE", 1.0, "IDLE")
    r.command("ENABLE", "MIFDC", True, False)
    r.wait_for(lambda s: s.state() == "ENABLED", 1.0, "ENABLED")
    # 0.7 s: with load transfer the planner's shortest safe duration of this move is 0.63 s
    r.move_goal(0.1, 0.05, 0.02, duration=0.7)
    r.run(0.9)
    return r


def test_two_runs_give_identical_frames_and_truth():
    a, b = _session(), _session()
    assert len(a.rec.frames) > 1000
    assert [f.key() for f in a.rec.frames] == [f.key() for f in b.rec.frames]
    ta, tb = a.rec.arrays(), b.rec.arrays()
    for k in ("pose", "gamma", "ref"):
        assert np.array_equal(ta[k], tb[k]), k
    # and it did something: the robot moved and the firmware commanded torque
    assert np.abs(ta["gamma"]).max() > 0.1
    assert np.hypot(*ta["pose"][-1, :2]) > 0.05


def test_every_firmware_frame_is_valid_protocol():
    r = _session()
    assert "UNDECODABLE" not in r.rec.telemetry
    assert not r.rec.rx_status          # every frame we pushed was queued
    for name in ("CtrlStatus", "CtrlPose", "CtrlTwist", "CtrlTorque12", "CtrlTorque34",
                 "CtrlSlip"):
        assert r.rec.telemetry.get(name), name
