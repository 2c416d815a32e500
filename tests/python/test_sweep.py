"""pcwsim.sweep: the CLI on a Dask LocalCluster, reproducible samples, the same result on either
engine, spec checks. Short runs (0.15 m in 0.5 s, the default Monte-Carlo) on the C plant."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from pcwsim import sweep


SHORT = ("--goal", "0.15,0.05,0", "--duration", "0.5", "--settle", "0.1")


def _cli(*args, timeout=300):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run([sys.executable, "-m", "pcwsim.sweep", *args], capture_output=True,
                          text=True, timeout=timeout, env=env)


@pytest.fixture(scope="module")
def dask_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "f.json"
    res = _cli("--samples", "8", "--dask", "local", "--jobs", "2", *SHORT, "--out", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    return out, json.loads(out.read_text()), res


def test_dask_local_writes_eight_samples_a_summary_and_a_figure(dask_run):
    out, doc, res = dask_run
    assert doc["engine"]["kind"] == "dask" and doc["engine"]["workers"] == 2
    samples = doc["samples"]
    assert [s["index"] for s in samples] == list(range(8))
    for s in samples:
        assert set(sweep.PARAMS) <= set(s["inputs"])
        assert s["outcome"] == "DONE" or s["outcome"].split(":")[0] in (
            "ABORTED", "REJECTED_UNSAFE", "REJECTED_STATE", "FAULT", "TIMEOUT"), s["outcome"]
        if s["metrics"]:
            assert s["metrics"]["final_pos_err_m"] >= 0.0
    summ = doc["summary"]
    assert summ["n"] == 8 and summ["done"] + sum(summ["failures"].values()) == 8
    ran = sum(1 for s in samples if s["metrics"])
    assert summ["final_pos_err_m"]["n"] == ran >= 4
    fe = summ["final_pos_err_m"]
    assert fe["p5"] <= fe["p50"] <= fe["p95"] <= fe["max"]
    for key in ("slip_time_s", "max_torque_ratio"):
        assert set(summ[key]) >= {"p5", "p50", "p95", "max"}
    # the inputs really vary
    assert len({s["inputs"]["mu"] for s in samples}) == 8
    png = out.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "8 runs in" in res.stdout


def test_the_same_samples_on_the_process_pool_give_the_same_results(dask_run, tmp_path):
    _, doc, _ = dask_run
    out = tmp_path / "again.json"
    res = _cli("--samples", "8", "--only", "2,5", "--jobs", "1", *SHORT, "--out", str(out))
    assert res.returncode == 0, res.stdout + res.stderr
    again = {s["index"]: s for s in json.loads(out.read_text())["samples"]}
    assert sorted(again) == [2, 5]
    for i in (2, 5):
        first = doc["samples"][i]
        assert again[i]["inputs"] == first["inputs"]
        assert again[i]["noise_seed"] == first["noise_seed"]
        assert again[i]["outcome"] == first["outcome"]
        assert again[i]["metrics"] == first["metrics"]      # deterministic, bit for bit


def test_samples_depend_only_on_spec_seed_and_index():
    spec = sweep.load_spec(None, None)
    a = sweep.make_samples(spec, 20, seed=3)
    b = sweep.make_samples(spec, 20, seed=3)
    c = sweep.make_samples(spec, 20, seed=4)
    assert a == b and a != c
    assert sweep.make_samples(spec, 5, seed=3) == a[:5]
    mus = np.array([s["inputs"]["mu"] for s in a])
    assert mus.min() >= 0.15 and mus.max() <= 0.8
    assert all(len(s["inputs"]["bias_angle"]) == 4 for s in a)


def test_grid_is_the_product_of_the_values_axes():
    spec = sweep.load_spec(None, "short", bare=True)
    sweep.apply_flags(spec, ["scheme=MTN,MIFDC", "mu=0.2,0.4,0.6", "payload_kg=0:40"],
                      ["noise_vel=0.01"])
    s = sweep.make_samples(spec, 1, seed=1, grid=True, repeat=2)
    assert len(s) == 12
    assert {(x["inputs"]["scheme"], x["inputs"]["mu"]) for x in s} == {
        (a, b) for a in ("MTN", "MIFDC") for b in (0.2, 0.4, 0.6)}
    assert all(0.0 <= x["inputs"]["payload_kg"] <= 40.0 for x in s)
    assert all(x["inputs"]["noise_vel"] == 0.01 for x in s)


def test_bad_specs_are_refused_with_a_reason(tmp_path):
    spec = sweep.load_spec(None, None)
    spec["vary"]["friction"] = 0.3
    with pytest.raises(sweep.SpecError, match="unknown input 'friction'"):
        sweep.make_samples(spec, 1, 1)
    spec = sweep.load_spec(None, None, bare=True)
    spec["vary"]["mu"] = {"uniform": [0.1]}
    with pytest.raises(sweep.SpecError, match="uniform needs"):
        sweep.make_samples(spec, 1, 1)
    bad = tmp_path / "bad.json"
    bad.write_text('{"vary": {"mu": {"choice": [0.1, 0.2], "p": [0.5]}}}')
    res = _cli("--spec", str(bad), "--samples", "1", "--out", str(tmp_path / "x.json"))
    assert res.returncode == 2 and "p must have one probability per value" in res.stderr
