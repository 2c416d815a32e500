"""SIL on the C plant against the SIL on the Python plant: the same move, the same result.

The firmware reacts to the plant through quantised encoder frames, so a difference between the
plants of rounding size could flip one encoder LSB and from there the runs would differ by the
firmware's response to one LSB. The bound (1e-6 m, 1e-6 rad on the true pose) leaves room for
that and still catches any modelling difference (a 0.1 % change of the friction law moves the
pose by far more; test_plant_c.py). Measured on x86-64/gcc/glibc: every frame is identical.
"""
import numpy as np
import pytest

from pcwsim.sil import SilRunner


def _move(backend):
    r = SilRunner(plant_backend=backend, keep_frames=True)
    r.wait_for(lambda s: s.state() == "IDLE", 1.0, "IDLE")
    r.command("ENABLE", "MIFDC", True, False)
    r.wait_for(lambda s: s.state() == "ENABLED", 1.0, "ENABLED")
    r.move_goal(0.3, 0.1, 0.05, duration=1.0)
    r.run(1.2)
    return r


def test_sil_on_the_c_plant_gives_the_python_plant_result():
    py, c = _move("python"), _move("c")
    assert type(c.plant).__name__ == "CPlant" and type(py.plant).__name__ == "Plant"
    a, b = py.rec.arrays(), c.rec.arrays()
    np.testing.assert_allclose(b["pose"], a["pose"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(b["twist_world"], a["twist_world"], rtol=0, atol=1e-5)
    np.testing.assert_allclose(b["gamma"], a["gamma"], rtol=0, atol=0.011)   # 2 LSB of DriveCmd
    assert np.array_equal(a["fw_state"], b["fw_state"])
    assert len(py.rec.frames) == len(c.rec.frames) > 1000
    same = sum(fa.key() == fb.key() for fa, fb in zip(py.rec.frames, c.rec.frames))
    assert same >= 0.99 * len(py.rec.frames)
    assert np.hypot(*a["pose"][-1, :2]) > 0.2            # it moved


def test_unknown_plant_backend_is_refused():
    with pytest.raises(ValueError, match="backend"):
        SilRunner(plant_backend="numba")
