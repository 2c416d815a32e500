"""The golden-vector header (pcwsim.reference.vectors): branch coverage, that it compiles under
the project's strict flags, and that the C core reproduces every vector within the vector's own
tolerance on the host (so the QEMU Cortex-M4 run can hold the core to the same numbers)."""
import shutil
import subprocess

import numpy as np
import pytest

from pcwffi import core as native
from pcwsim.reference import distribution as dist, vectors
from pcwsim.reference.tolerances import FLOOR_MU, TOL_DYN, TOL_KIN, TOL_MU

MODELS = vectors.model_cases()
DISTS = vectors.dist_cases()
CWARN = ["-std=c11", "-Wall", "-Wextra", "-Wconversion", "-Wdouble-promotion", "-Wshadow", "-Werror"]


def close(c, r, tol, floor=0.0, what=""):
    c, r = np.asarray(c, dtype=float), np.asarray(r, dtype=float)
    scale = float(np.max(np.abs(r))) + floor
    err = float(np.max(np.abs(c - r)))
    assert err <= tol * max(scale, 1e-30), f"{what}: {err:.3e} > {tol:g} * {scale:.3e}"


def test_every_branch_is_covered():
    kinds = {(c.scheme, c.limits, vectors.dist_expected(c)["kind"]) for c in DISTS}
    for s in dist.Scheme:
        assert (s, False, "free") in kinds
        for k in ("exact_limited", "exact_scaled", "limited_1pass", "limited_multipass", "failed"):
            assert (s, True, k) in kinds, (s.name, k)
    assert (dist.Scheme.MIFDC_EQ28, True, "eq28_singular") in kinds
    names = {c.name for c in MODELS}
    assert {"phi0_rest", "phi0_forward", "slow_smooth_sign"} <= names


def test_header_compiles_strict(tmp_path):
    h = tmp_path / "pcw_vectors.h"
    assert vectors.main([str(h)]) == 0
    src = tmp_path / "t.c"
    src.write_text('#include "pcw_vectors.h"\n'
                   "int main(void) { return (PCW_VEC_MODEL_COUNT > 0 && PCW_VEC_DIST_COUNT > 0 &&\n"
                   "    pcw_vec_model[0].Lambda[0][0] > 0.0f && pcw_vec_dist[0].tol > 0.0f) ? 0 : 1; }\n")
    for cc, extra in (("gcc", []), ("arm-none-eabi-gcc", ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard",
                                                         "-mfpu=fpv4-sp-d16", "-c"])):
        if shutil.which(cc) is None:
            assert cc != "gcc", "gcc is required"
            continue
        out = tmp_path / f"t-{cc}"
        subprocess.run([cc, *CWARN, *extra, f"-I{tmp_path}", str(src), "-o", str(out)], check=True)
        if cc == "gcc":
            subprocess.run([str(out)], check=True)


@pytest.mark.parametrize("c", MODELS, ids=lambda c: c.name)
def test_core_meets_model_vectors(c):
    e = vectors.model_expected(c)
    m = native.model_full(c.phi, c.twist, payload=c.payload)
    k = native.kin(c.phi)
    close(k.J_I, e["J_I"], TOL_KIN, what="J_I")
    close(k.J_F, e["J_F"], TOL_KIN, what="J_F")
    close(m.Lambda, e["Lambda"], TOL_DYN, what="Lambda*")
    close(m.mu, e["mu"], TOL_MU, FLOOR_MU, what="mu*")
    close(m.F_res, e["F_res"], TOL_MU, FLOOR_MU, what="F_res")
    close(m.qa_dot, e["qa_dot"], TOL_KIN, 1e-3, what="qa_dot")
    close(m.sigma_dot, e["sigma_dot"], TOL_KIN, 1e-3, what="sigma_dot")


@pytest.mark.parametrize("c", DISTS, ids=vectors.dist_name)
def test_core_meets_dist_vectors(c):
    e = vectors.dist_expected(c)
    P = vectors.P
    a = native.alloc(c.phi, c.F, int(c.scheme), c.limits, redistribution=int(c.redistribution),
                     t_lim=P.T_lim, backoff=P.alloc_backoff)
    assert a.status == ("PCW_OK" if e["status"] == 0 else "PCW_ERR_SINGULAR")
    assert (a.limited_mask, a.flags) == (e["limited"], e["flags"])
    close(a.gamma, e["gamma"], e["tol"], 1e-6, what="gamma")
    close(a.achieved, e["achieved"], e["tol"], 1e-3, what="achieved")
    assert a.delivered == pytest.approx(e["delivered"], abs=10 * e["tol"])
