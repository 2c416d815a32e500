"""The firmware's gain check (pcw_app_sm.c loop_stable: Jury's conditions in closed form) against
numpy's eigenvalues of the sampled loop it models.

The model (firmware/app/README.md, "Parameter service"): per axis, e'' = u held over each control
period dt on a double integrator (zero-order hold), u = -(kp e + kv e' + ki I) with the integral
updated before use, I <- I + e dt, as pcw_ctrl.c does. State (I, e, e'); the SET is accepted iff
the spectral radius is below 1. Every SET goes through the same service path as a CAN request
(pcw_app_param_set); a refused SET leaves the set unchanged, so each attempt is one sample.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pcwproto
from pcwproto import control_period_s

sil = pytest.importorskip("pcwsim.sil")

DT = control_period_s()
REFUSALS = {str(v): k for k, v in pcwproto.message("CtrlDiag").get_signal_by_name(
    "ParamRefusal").choices.items()}
REFUSE_GAINS_UNSTABLE = REFUSALS["GAINS_UNSTABLE"]
MARGIN = 1e-3               # spectral radii this close to 1 are the float's call, not judged


def spectral_radius(kp: float, kv: float, ki: float, dt: float = DT) -> float:
    h2 = 0.5 * dt * dt
    # u = -(ki (I + dt e) + kp e + kv v)
    u = np.array([-ki, -(kp + ki * dt), -kv])
    a = np.array([[1.0, dt, 0.0],
                  [0.0, 1.0, dt],
                  [0.0, 0.0, 1.0]]) + np.outer([0.0, h2, dt], u)
    return float(max(abs(np.linalg.eigvals(a))))


def _firmware():
    try:
        f = sil.Firmware()
    except sil.SilLibraryError as exc:
        pytest.fail(f"{exc} (make build/host/libpcw_sil.so)")
    for _ in range(3):
        f.step()
    names = f.param_names()
    return f, {n: names.index(n) for n in ("kp_x", "kv_x", "ki_x")}


@pytest.fixture(scope="module")
def fw():
    return _firmware()


log_gain = lambda lo, hi: st.floats(np.log10(lo), np.log10(hi)).map(lambda x: float(10.0 ** x))


@settings(max_examples=400, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(["kp_x", "kv_x", "ki_x"]), kp=log_gain(1.0, 1e4),
       kv=log_gain(1.0, 1e3), ki=st.one_of(st.just(0.0), log_gain(1.0, 1e5)))
def test_gain_sets_accepted_iff_the_sampled_loop_is_stable(fw, name, kp, kv, ki):
    f, idx = fw
    cur = {n: f.param_get(i) for n, i in idx.items()}
    cand = dict(cur)
    cand[name] = {"kp_x": kp, "kv_x": kv, "ki_x": ki}[name]
    cand = {n: float(np.float32(v)) for n, v in cand.items()}
    rho = spectral_radius(cand["kp_x"], cand["kv_x"], cand["ki_x"])
    res = f.param_set(idx[name], cand[name])
    if abs(rho - 1.0) < MARGIN:
        return
    if rho < 1.0:
        assert res == 0, (cand, rho, f.status().refusal)
    else:
        assert res != 0, (cand, rho)
        # the core's own rule (continuous Routh-Hurwitz, ki < kp kv) may see it first
        assert f.status().refusal in (REFUSE_GAINS_UNSTABLE, REFUSALS["CORE_RULE"]), (cand, rho)


def test_the_findings_gains_and_the_defaults():
    f, idx = _firmware()
    assert spectral_radius(100.0, 20.0, 200.0) < 1.0          # Table I defaults: stable
    assert spectral_radius(100.0, 1000.0, 200.0) >= 1.0       # issue 9: kv dt = 2
    assert [f.param_get(idx[n]) for n in ("kp_x", "kv_x", "ki_x")] == [100.0, 20.0, 200.0]
    assert f.param_set(idx["kv_x"], 1000.0) != 0
    assert f.status().refusal == REFUSE_GAINS_UNSTABLE
