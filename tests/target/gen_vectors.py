#!/usr/bin/env python3
"""Golden vectors for the Cortex-M4 target test, from the numpy reference (pcwsim.reference,
float64, written from MATH.md and not from the C code).

Inputs are rounded to float32 first, so the C side sees exactly the values the reference used.
Cases: structured ones (all wheels straight, the robot at rest, zero wrench, quarter turns) and
seeded random ones whose wrenches span the three branches of the torque-limit redistribution
(not binding, regulated in 1..5 passes, infeasible and scaled). A random case is kept only if a
float32 run cannot plausibly take another branch: every limit check at least MARGIN away from
its threshold, N_S N_S^T well conditioned (reference's own diagnostics), and the same branch
under a 1e-4 relative perturbation of the wrench. The header lists how many cases of each
branch it holds; the generator fails if a branch is missing.

usage: gen_vectors.py OUT.h
"""
import sys

import numpy as np

from pcwsim.reference import distribution as dist
from pcwsim.reference import dynamics, ground, kinematics
from pcwsim.reference.params import Params

SEED = 20260213
N_RANDOM = 160
MARGIN = 2e-3   # relative distance of every |G_j| from T_lim_j (float32 error is ~1e-6)
COND_MAX = 1e3  # condition number of N_S N_S^T

# Tolerances, written down once: |c - ref| <= TOL * scale, scale = the largest magnitude of the
# reference quantity in that case (floored). float32 carries ~6e-8 relative; the chains here
# (Jacobians, a 3x3 Cholesky, 13 bodies, an 8x8 projector and up to 5 redistribution passes)
# lose about two decades, so the tolerances sit a decade above what float32 reaches.
TOLS = {
    "KIN": 2e-5,     # J_I, J_F
    "DYN": 1e-4,     # Lambda*, mu* (mu floored at 1e-2 * |Lambda*|)
    "RES": 1e-4,     # F_res (smooth sign, tanh)
    "DIST": 2e-4,    # gamma of MTN and MIFDC with limits, delivered
}


def f32(x):
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def branch(res):
    if res.scaled:
        return "scaled"
    return "regulated" if res.limited else "free"


def robust(p, phi, F, scheme):
    res = dist.distribute(p, phi, F, scheme, limits=True)
    info = res.info
    if info.get("margin", 1.0) < MARGIN or info.get("cond", 1.0) > COND_MAX:
        return None
    for s in (1.0 + 1e-4, 1.0 - 1e-4):
        r2 = dist.distribute(p, phi, F * s, scheme, limits=True)
        if r2.limited != res.limited or r2.scaled != res.scaled or r2.passes != res.passes:
            return None
    return res


def case(p, phi, xdot, F):
    phi, xdot, F = f32(phi), f32(xdot), f32(F)
    res = {}
    for name, scheme in (("mtn", dist.Scheme.MTN), ("mif", dist.Scheme.MIFDC)):
        r = robust(p, phi, F, scheme)
        if r is None:
            return None
        res[name] = r
    lam, mu = dynamics.model(p, phi, xdot)
    return {
        "phi": phi, "xdot": xdot, "f": F,
        "ji": kinematics.J_I(p, phi), "jf": kinematics.J_F(p, phi),
        "lam": lam, "mu": mu, "fres": ground.F_res(p, phi, xdot),
        "res": res,
    }


def c_float(v):
    t = f"{float(np.float32(v)):.9g}"
    if not any(ch in t for ch in ".e"):
        t += ".0"
    return t + "f"


def c_floats(a):
    return "{" + ", ".join(c_float(v) for v in np.ravel(a)) + "}"


def c_mat(a):
    a = np.asarray(a)
    return "{" + ", ".join(c_floats(row) for row in a) + "}"


def main(argv):
    if len(argv) != 2:
        sys.stderr.write(__doc__)
        return 2
    # The parameters as the C core holds them (float32), where the reference offers it.
    p = Params().as_float32() if hasattr(Params, "as_float32") else Params()
    rng = np.random.default_rng(SEED)
    cases = []
    structured = [
        (np.zeros(4), np.zeros(3), np.zeros(3)),
        (np.zeros(4), np.array([0.5, 0.0, 0.0]), np.array([100.0, 0.0, 0.0])),
        (np.full(4, np.pi / 2), np.array([0.0, 0.4, 0.0]), np.array([0.0, 150.0, 5.0])),
        (np.array([0.3, -0.3, 1.2, -2.0]), np.array([0.2, -0.1, 0.8]), np.array([-50.0, 80.0, -10.0])),
    ]
    for phi, xdot, F in structured:
        c = case(p, phi, xdot, F)
        if c is not None:
            cases.append(c)
    tries = 0
    while len(cases) < N_RANDOM and tries < 20 * N_RANDOM:
        tries += 1
        phi = rng.uniform(-np.pi, np.pi, 4)
        xdot = np.array([rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3)])
        scale = rng.choice([60.0, 400.0, 900.0])
        F = np.array([rng.uniform(-1, 1) * scale, rng.uniform(-1, 1) * scale,
                      rng.uniform(-1, 1) * scale / 6.0])
        c = case(p, phi, xdot, F)
        if c is not None:
            cases.append(c)
    counts = {}
    for c in cases:
        for name, r in c["res"].items():
            counts[f"{name}_{branch(r)}"] = counts.get(f"{name}_{branch(r)}", 0) + 1
    for need in ("mtn_free", "mtn_regulated", "mtn_scaled", "mif_free", "mif_regulated",
                 "mif_scaled"):
        if counts.get(need, 0) == 0:
            raise SystemExit(f"gen_vectors: no case of branch {need}; counts {counts}")
    out = ["/* Generated by tests/target/gen_vectors.py from pcwsim.reference (numpy, float64): "
           "do not edit. */",
           "#ifndef TGT_VECTORS_H", "#define TGT_VECTORS_H", "#include <stdint.h>"]
    for k, v in TOLS.items():
        out.append(f"#define TGT_TOL_{k} {v:g}f")
    out.append(f"#define TGT_VEC_COUNT {len(cases)}u")
    out.append("/* branches: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + " */")
    out.append(f"#define TGT_T_LIM {c_floats(p.T_lim)}")
    out += ["typedef struct {",
            "    float phi[4], xdot[3], f[3];",
            "    float ji[8][3], jf[3][8], lam[3][3], mu[3], fres[3];",
            "    float gamma[2][8]; /* [0] MTN, [1] MIFDC, limits on */",
            "    float delivered[2];",
            "    uint8_t limited[2], flags[2];",
            "} tgt_vec_t;",
            "static const tgt_vec_t tgt_vectors[TGT_VEC_COUNT] = {"]
    for c in cases:
        r = [c["res"]["mtn"], c["res"]["mif"]]
        out.append("  {" + ", ".join([
            c_floats(c["phi"]), c_floats(c["xdot"]), c_floats(c["f"]),
            c_mat(c["ji"]), c_mat(c["jf"]), c_mat(c["lam"]), c_floats(c["mu"]),
            c_floats(c["fres"]),
            "{" + c_floats(r[0].gamma) + ", " + c_floats(r[1].gamma) + "}",
            c_floats([r[0].delivered, r[1].delivered]),
            "{" + ", ".join(f"{x.limited}u" for x in r) + "}",
            "{" + ", ".join(f"{x.flags}u" for x in r) + "}",
        ]) + "},")
    out += ["};", "#endif", ""]
    with open(argv[1], "w", encoding="ascii") as f:
        f.write("\n".join(out))
    print(f"gen_vectors: {len(cases)} cases ({tries} random tried), branches {counts}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
