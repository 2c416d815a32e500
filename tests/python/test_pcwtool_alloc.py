"""pcwtool alloc / model: the C core's distribution and model through the CLI (issue 2's
"Diagnostics command"). One subprocess run checks the installed entry point; the rest call
pcwtool's main() in-process (same code path, without the interpreter start-up)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pcwtool.cli import main

REPO = Path(__file__).resolve().parents[2]
rng = np.random.default_rng(7)


def run_json(capsys, *argv: str) -> dict:
    assert main(list(argv) + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)


def csv(v) -> str:
    return ",".join(f"{x:.6g}" for x in v)


def test_entry_point_prints_documented_json_keys():
    exe = Path(sys.executable).parent / "pcwtool"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "pcwtool"]
    out = subprocess.run(cmd + ["alloc", "--phi", "0.1,0.2,0.3,0.4", "--force", "100,50,5", "--scheme", "mtn",
                                "--json"], check=True, capture_output=True, text=True, cwd=REPO, timeout=60)
    d = json.loads(out.stdout)
    assert {"J_I", "J_F", "gamma", "limited", "delivered"} <= set(d)
    assert np.asarray(d["J_I"]).shape == (8, 3) and np.asarray(d["J_F"]).shape == (3, 8)
    assert len(d["gamma"]) == 8 and all(isinstance(b, bool) for b in d["limited"])


@pytest.mark.parametrize("scheme", ["mtn", "mifdc", "mifdc-eq28"])
def test_alloc_without_limits_delivers_the_wrench(capsys, scheme):
    for _ in range(10):
        phi = rng.uniform(-np.pi, np.pi, 4)
        f = rng.uniform(-300, 300, 3) * [1, 1, 0.1]
        d = run_json(capsys, "alloc", "--phi=" + csv(phi), "--force=" + csv(f), "--scheme", scheme)
        ji, jf, g = np.asarray(d["J_I"]), np.asarray(d["J_F"]), np.asarray(d["gamma"])
        f_in = np.array([float(x) for x in csv(f).split(",")])
        np.testing.assert_allclose(ji.T @ g, f_in, atol=2e-4 * np.abs(f_in).max())
        np.testing.assert_allclose(jf @ ji, np.eye(3), atol=1e-4)
        assert d["delivered"] == 1.0 and not any(d["limited"])


def test_alloc_with_limits_scales_and_flags_an_infeasible_wrench(capsys):
    d = run_json(capsys, "alloc", "--phi", "0.2,1.0,-2.0,0.5", "--force=5000,-3000,400", "--scheme", "mifdc",
                 "--limits")
    g, t_lim, ji = np.asarray(d["gamma"]), np.asarray(d["T_lim"]), np.asarray(d["J_I"])
    assert np.all(np.abs(g) <= t_lim)
    assert d["delivered"] < 0.5 and any(d["limited"]) and d["redistribution"] == "exact"
    assert "scaled" in d["flags"] and "infeasible" in d["flags"]
    # the exact allocation keeps the wrench's direction: J_I^T gamma = delivered F*
    np.testing.assert_allclose(ji.T @ g, d["delivered"] * np.array([5000, -3000, 400]), atol=0.05)
    assert all(r in ("non-slip", "none") for r in d["limit_reason"])
    assert any(r == "non-slip" for r, lim in zip(d["limit_reason"], d["limited"]) if lim)
    # a moderate wrench is delivered exactly, possibly with some joints at a limit
    d = run_json(capsys, "alloc", "--phi", "0,0,0,0", "--force", "150,80,4", "--scheme", "mtn", "--limits")
    ji, g = np.asarray(d["J_I"]), np.asarray(d["gamma"])
    assert d["delivered"] == 1.0
    np.testing.assert_allclose(ji.T @ g, [150, 80, 4], atol=0.05)


def test_alloc_t_lim_box_and_redistribution_options(capsys):
    phi, f = "0.3,-0.2,0.5,0.1", "900,300,20"
    d = run_json(capsys, "alloc", "--phi", phi, "--force", f, "--limits", "--t-lim=3,1")
    assert d["T_lim"] == [3.0, 1.0] * 4 and d["friction_circle"] is False
    g, ji = np.asarray(d["gamma"]), np.asarray(d["J_I"])
    assert np.all(np.abs(g) <= [3.0, 1.0] * 4) and 0 < d["delivered"] < 1
    assert all(r in ("actuator", "none") for r in d["limit_reason"])
    np.testing.assert_allclose(ji.T @ g, d["delivered"] * np.array([900, 300, 20]), atol=0.05)
    # the same box with the paper's heuristic: no scaling; when it fails, it says so
    p = run_json(capsys, "alloc", "--phi", phi, "--force", f, "--limits", "--t-lim=3,1",
                 "--redistribution", "paper")
    assert p["redistribution"] == "paper" and p["delivered"] == 1.0
    if "limit-exceeded" not in p["flags"]:
        assert np.all(np.abs(np.asarray(p["gamma"])) <= [3.0, 1.0] * 4)
    # the friction circle on top of a box that does not bind: every wheel inside mu Q_i
    c = run_json(capsys, "alloc", "--phi", phi, "--force", "700,300,20", "--limits", "--t-lim=20,10",
                 "--friction-circle")
    g = np.asarray(c["gamma"])
    use = np.hypot(g[0::2] / 0.055, g[1::2] / 0.020) / (0.6 * np.asarray(c["wheel_load"]))
    assert c["friction_circle"] is True and np.all(use <= 1.0 + 1e-5)
    assert "friction-circle" in c["limit_reason"]
    with pytest.raises(SystemExit):
        main(["alloc", "--phi", phi, "--force", f, "--limits", "--t-lim=3"])
    with pytest.raises(SystemExit):
        main(["alloc", "--phi", phi, "--force", f, "--limits", "--redistribution", "scale"])


def test_model_check_values_and_consistency(capsys):
    d = run_json(capsys, "model", "--phi", "0,0,0,0", "--twist", "0,0,0")
    np.testing.assert_allclose(np.diag(d["Lambda"]), [125.74, 125.74, 2.218], atol=0.01)
    assert np.allclose(d["mu"], 0) and np.allclose(d["F_res"], 0)
    phi, tw = [0.3, -1.0, 2.0, 0.7], [0.4, -0.2, 0.6]
    d = run_json(capsys, "model", "--phi=" + csv(phi), "--twist=" + csv(tw))
    a = run_json(capsys, "alloc", "--phi=" + csv(phi), "--force", "0,0,0")
    lam = np.asarray(d["Lambda"])
    np.testing.assert_allclose(lam, lam.T, atol=1e-4)
    np.testing.assert_allclose(d["qa_dot"], np.asarray(a["J_I"]) @ tw, atol=1e-4)
    np.testing.assert_allclose(d["sigma_dot"], tw[2] - np.asarray(d["qa_dot"])[1::2], atol=1e-5)
    assert np.dot(d["F_res"], tw) < 0  # resistances dissipate
    heavy = run_json(capsys, "model", "--phi=" + csv(phi), "--twist=" + csv(tw), "--payload", "50")
    np.testing.assert_allclose(np.asarray(heavy["Lambda"]) - lam, np.diag([50, 50, 0]), atol=1e-3)
    # the payload's centripetal term: m [-w vy, w vx, 0]
    np.testing.assert_allclose(np.asarray(heavy["mu"]) - d["mu"], 50 * np.array([-tw[2] * tw[1], tw[2] * tw[0], 0]),
                               atol=1e-3)


def test_bad_arguments_are_rejected(capsys):
    with pytest.raises(SystemExit) as e:
        main(["alloc", "--phi", "0,0,0", "--force", "1,2,3"])
    assert e.value.code == 2
    assert "expected 4 values" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["alloc", "--phi", "0,0,0,0", "--force", "1,2,3", "--scheme", "nope"])
    assert main(["model", "--phi", "0,0,0,0", "--twist", "0,0,0", "--payload", "500"]) == 2  # usage
    assert "outside 0..200" in capsys.readouterr().err
    assert main(["alloc", "--phi", "nan,0,0,0", "--force", "1,2,3"]) == 1
    assert "PCW_ERR_NONFINITE" in capsys.readouterr().err


def test_human_readable_output(capsys):
    assert main(["alloc", "--phi", "0,0,0,0", "--force", "100,0,0", "--scheme", "mifdc-eq28", "--limits"]) == 0
    out = capsys.readouterr().out
    assert "J_I (8x3)" in out and "J_F (3x8)" in out and "delivered" in out
    assert main(["model", "--phi", "0,0,0,0", "--twist", "0.5,0,0"]) == 0
    assert "Lambda*" in capsys.readouterr().out


# ---- the binding under the CLI (pcwffi.core) ---------------------------------------------


def test_binding_reports_a_missing_library_clearly(tmp_path):
    code = ("import pcwffi.core as n\n"
            "try:\n    n.kin([0, 0, 0, 0])\nexcept FileNotFoundError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         env={"PCW_CORE_LIB": str(tmp_path / "nope.so"), "PATH": "/usr/bin:/bin"}, cwd=REPO)
    assert "run `make build/host/libpcw_core.so`" in out.stdout


def test_binding_params_errors_and_controller():
    from pcwffi import core as native

    names = [d.name for d in native.param_descriptors()]
    assert names[:3] == ["r", "b", "h"] and "payload_mass" in names and len(set(names)) == len(names)
    ok, why = native.params_validate({"ki_x": 5000.0})
    assert not ok and "ki" in why
    with pytest.raises(KeyError):
        native.params_array({"no_such": 1.0})
    with pytest.raises(native.CoreError) as e:
        native.kin([0, 0, float("inf"), 0])
    assert e.value.name == "PCW_ERR_NONFINITE"
    # the reference model's parameter object maps onto the core's table
    from pcwsim.reference.params import Params
    np.testing.assert_allclose(native.params_array(Params(payload_mass=30.0)),
                               native.params_array({"payload_mass": 30.0}))
    c = native.Controller()
    out = c.step(np.zeros(8), np.zeros(8), [0.01, 0, 0], [0, 0, 0], [0, 0, 0])
    assert out.f_star[0] > 0 and np.allclose(out.achieved, out.f_star, atol=1e-3)
    with pytest.raises(native.CoreError):
        c.step(np.zeros(8), np.zeros(8), [0, 0, 0], [0, 0, 0], [0, 0, 0], dt=0.0)
    plan = native.traj_plan((0, 0, 0), (2, 1, 0), scheme="mifdc")
    assert plan.outcome == "shortest" and 1.5 < plan.duration < 3.0
    assert native.traj_check((0, 0, 0), (2, 1, 0), (0, 0, 0, 0), plan.duration)[0]
    assert native.traj_plan((0, 0, 0), (2, 1, 0), request="reject", t_request=0.5).outcome == "rejected"
