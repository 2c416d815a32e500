"""Golden test vectors of the numpy reference as a C header, for the C core's tests.

    python -m pcwsim.reference.vectors OUT.h          (make build/gen/pcw_vectors.h)

Every expected value comes from this float64 reference (MATH.md), never from the C code. The
parameter set is the default one (pcw_params_default()) with every value rounded to float32 as
the C core holds it, except `payload` in the model family, which replaces payload_mass (payload
yaw inertia stays 0).

Header format (C11, data only, include it from one translation unit):

    #define PCW_VEC_FORMAT 2
    #define PCW_VEC_TOL_* ...                 tolerances, see pcwsim/reference/tolerances.py

    typedef struct {                          model family: kinematics, dynamics, resistances
        const char *name;
        float phi[4], twist[3], payload;      inputs (rad, B frame m/s and rad/s, kg)
        float J_I[8][3], J_F[3][8];           expected
        float Lambda[3][3], mu[3], F_res[3];  Lambda*, mu* (body by body), F_res (smooth signs)
        float qa_dot[8], sigma_dot[4];        J_I twist, w - phi_dot_i
    } pcw_vec_model_t;
    static const pcw_vec_model_t pcw_vec_model[PCW_VEC_MODEL_COUNT];

    typedef struct {                          distribution family
        const char *name;
        float phi[4], F[3];                   inputs
        int scheme;                           0 MTN, 1 MIFDC, 2 MIFDC_EQ28 (pcw_dist_scheme_t)
        int limits;                           0/1: allocation within T_lim = min(actuator, Eq. 12)
        int redistribution;                   0 exact (MATH.md §6a, alloc_backoff of the set), 1 paper
        int status;                           expected pcw_status_t (0 OK, 4 PCW_ERR_SINGULAR)
        float gamma[8];                       expected torques (zero when status != 0)
        unsigned limited, flags;              bit masks as pcw_dist_out_t
        int passes;                           paper: redistribution passes (-1: not compared)
        float delivered, achieved[3];
        float tol;                            relative tolerance of gamma/achieved for this vector
    } pcw_vec_dist_t;
    static const pcw_vec_dist_t pcw_vec_dist[PCW_VEC_DIST_COUNT];

Comparison rule (as tests/python/test_core_vs_reference.py): |c - e| <= tol * (max |e| + floor)
over the array, with floor = PCW_VEC_FLOOR_MU for mu and F_res, 1e-3 for rates, 0 otherwise;
limited, flags, passes and status must be equal. The distribution vectors are chosen to hit every
branch (phi = 0, random; exact: joints at a limit with the full wrench, a delivered fraction below
1; paper: regulation in one and in several passes, the heuristic failing; Eq. 28 near-singular
and singular) and to sit clear of every branch boundary, so a correct float32 implementation
cannot take another branch.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import distribution as dist, tolerances as tol
from .dynamics import model
from .ground import F_res
from .kinematics import J_F, J_I, sigma_dot
from .params import Params

FORMAT = 2
P = Params().as_float32()


@dataclass
class ModelVec:
    name: str
    phi: np.ndarray
    twist: np.ndarray
    payload: float


@dataclass
class DistVec:
    name: str
    phi: np.ndarray
    F: np.ndarray
    scheme: dist.Scheme
    limits: bool
    redistribution: int = dist.EXACT


def f32(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float32).astype(float)


def _model_robust(c: ModelVec) -> bool:
    """True when perturbing the inputs by float32 rounding (1e-7 relative) moves mu* and F_res
    by less than a quarter of their tolerance: no rate sits on the steep part of a smooth sign
    by cancellation, so a float32 evaluation stays within the stated tolerance."""
    par = P.with_(payload_mass=c.payload)
    _, mu0 = model(par, c.phi, c.twist)
    f0 = F_res(par, c.phi, c.twist)
    rng = np.random.default_rng(0)
    for _ in range(16):
        phi = c.phi + 1e-7 * rng.uniform(-1, 1, 4) * np.maximum(np.abs(c.phi), 1.0)
        xd = c.twist * (1.0 + 1e-7 * rng.uniform(-1, 1, 3))
        _, mu = model(par, phi, xd)
        f = F_res(par, phi, xd)
        if (np.max(np.abs(mu - mu0)) > 0.25 * tol.TOL_MU * (np.max(np.abs(mu0)) + tol.FLOOR_MU)
                or np.max(np.abs(f - f0)) > 0.25 * tol.TOL_MU * (np.max(np.abs(f0)) + tol.FLOOR_MU)):
            return False
    return True


def model_cases() -> list[ModelVec]:
    rng = np.random.default_rng(20261213)
    cases = [
        ModelVec("phi0_rest", np.zeros(4), np.zeros(3), 0.0),
        ModelVec("phi0_forward", np.zeros(4), np.array([0.5, 0.0, 0.0]), 0.0),
        ModelVec("phi0_spin", np.zeros(4), np.array([0.0, 0.0, 1.0]), 0.0),
        ModelVec("aligned_x_payload200", np.asarray(P.beta), np.array([1.0, 0.0, 0.0]), 200.0),
        ModelVec("slow_smooth_sign", np.array([0.3, -0.7, 1.9, -2.8]), np.array([0.004, -0.003, 0.01]), 0.0),
        ModelVec("creep_twist", np.array([1.0, -2.0, 0.5, 2.5]), np.array([1e-4, 0.0, 0.0]), 0.0),
    ]
    # The named cases are exact by design (phi0_rest, aligned_x_payload200: psi = beta - phi
    # is exactly 0, so the twist rates are exactly 0 in float32 too); random ones are filtered.
    for c in cases:
        c.phi, c.twist, c.payload = f32(c.phi), f32(c.twist), float(np.float32(c.payload))
    k = 0
    while k < 8:
        c = ModelVec(f"random_{k}", f32(rng.uniform(-np.pi, np.pi, 4)),
                     f32(rng.uniform([-1.5, -1.5, -3.0], [1.5, 1.5, 3.0])),
                     float(rng.choice([0.0, 50.0, 120.0])))
        if _model_robust(c):
            cases.append(c)
            k += 1
    return cases


def _clear(par: Params, phi, F, scheme, limits, red=dist.PAPER) -> bool:
    """Inputs whose every branch decision is far from its boundary."""
    if scheme == dist.Scheme.MIFDC_EQ28 and limits and red == dist.PAPER:
        M = dist.eq28_matrix(par, phi)
        ratio = abs(np.linalg.det(M)) / np.prod(np.linalg.norm(M, axis=1))
        if par.eq28_tol / tol.DET_BAND < ratio < par.eq28_tol * tol.DET_BAND:
            return False
        if ratio <= par.eq28_tol:
            return True
    r = dist.distribute(par, phi, F, scheme, limits, redistribution=red)
    if not limits:
        return True
    if red == dist.EXACT:
        # no joint near the at-limit threshold, the deliverable fraction away from 1 and 1 + d
        u = np.abs(r.gamma) / par.T_lim
        if np.any((u > 1 - 1e-3) & (u < 1 - 1e-6)):
            return False
        raw, _ = dist.max_fraction(J_I(par, phi), F, par.T_lim, cap=False)
        return abs(raw - 1.0) > 1e-2 and abs(raw - (1.0 + par.alloc_backoff)) > 1e-2
    i = r.info
    pv = i.get("pivot", np.inf)
    return (i.get("margin", np.inf) > 10 * tol.BRANCH_MARGIN and i.get("cond", 1.0) < 1e3
            and not dist.REDIST_RTOL / tol.PIVOT_BAND < pv < dist.REDIST_RTOL * tol.PIVOT_BAND)


def _kind(r: dist.Result, red=dist.PAPER) -> str:
    if red == dist.EXACT:
        if r.delivered < 1.0:
            return "exact_scaled"
        return "exact_limited" if r.limited else "free"
    if r.failed:
        return "failed"
    if r.limited:
        return "limited_1pass" if r.passes == 1 else "limited_multipass"
    return "free"


def _eq28_ratio(phi) -> float:
    M = dist.eq28_matrix(P, phi)
    return abs(np.linalg.det(M)) / np.prod(np.linalg.norm(M, axis=1))


def _eq28_near_singular(rng) -> tuple[np.ndarray, np.ndarray]:
    """Steering angles where the normalised det of J_F M_a J_I is ~0.3x and ~30x eq28_tol."""
    d0 = np.sign(np.linalg.det(dist.eq28_matrix(P, np.zeros(4))))
    while True:
        phi1 = rng.uniform(-np.pi, np.pi, 4)
        if np.sign(np.linalg.det(dist.eq28_matrix(P, phi1))) != d0:
            break
    lo, hi = 0.0, 1.0
    for _ in range(60):   # bisect to the sign change along s * phi1
        mid = 0.5 * (lo + hi)
        same = np.sign(np.linalg.det(dist.eq28_matrix(P, mid * phi1))) == d0
        lo, hi = (mid, hi) if same else (lo, mid)
    out = []
    for target in (0.3 * P.eq28_tol, 30.0 * P.eq28_tol):
        a, b = 0.0, lo                  # ratio grows away from the root on [0, lo]
        for _ in range(80):
            m = 0.5 * (a + b)
            if _eq28_ratio(f32(m * phi1)) > target:
                a = m
            else:
                b = m
        out.append(f32(a * phi1))
    return out[0], out[1]


def dist_cases() -> list[DistVec]:
    rng = np.random.default_rng(4)
    out: list[DistVec] = []
    for scheme in dist.Scheme:
        base = [("phi0", np.zeros(4), np.array([120.0, -60.0, 10.0]))]
        for k in range(3):
            base.append((f"random_{k}", rng.uniform(-np.pi, np.pi, 4),
                         rng.uniform([-300, -300, -40], [300, 300, 40])))
        for name, phi, F in base:
            phi, F = f32(phi), f32(F)
            if _clear(P, phi, F, scheme, False):
                out.append(DistVec(name, phi, F, scheme, False))
            for red in (dist.EXACT, dist.PAPER):
                if _clear(P, phi, F, scheme, True, red):
                    out.append(DistVec(name, phi, F, scheme, True, red))
        # One clear case of every limited branch of both redistributions, found by search.
        for red, want in ((dist.EXACT, {"exact_limited", "exact_scaled"}),
                          (dist.PAPER, {"limited_1pass", "limited_multipass", "failed"})):
            for _ in range(20000):
                if not want:
                    break
                phi = f32(rng.uniform(-np.pi, np.pi, 4))
                F = f32(rng.uniform([-900, -900, -150], [900, 900, 150]))
                if scheme == dist.Scheme.MIFDC_EQ28 and _eq28_ratio(phi) < P.eq28_tol * tol.DET_BAND:
                    continue
                r = dist.distribute(P, phi, F, scheme, True, redistribution=red)
                k = _kind(r, red)
                if k in want and _clear(P, phi, F, scheme, True, red):
                    want.discard(k)
                    out.append(DistVec(k, phi, F, scheme, False))
                    out.append(DistVec(k, phi, F, scheme, True, red))
            if want:
                raise RuntimeError(f"no clear vector found for {scheme.name}: {sorted(want)}")
    singular, near = _eq28_near_singular(rng)
    F = f32([150.0, 80.0, -12.0])
    for lim in (False, True):
        out.append(DistVec("eq28_singular", singular, F, dist.Scheme.MIFDC_EQ28, lim, dist.PAPER))
        out.append(DistVec("eq28_near_singular", near, F, dist.Scheme.MIFDC_EQ28, lim, dist.PAPER))
    return out


# ---- C emission ---------------------------------------------------------------------------

def _f(x: float) -> str:
    x = float(x)
    if x == 0.0:
        return "0.0f"
    return f"{x:.9g}f" if ("e" in f"{x:.9g}" or "." in f"{x:.9g}") else f"{x:.9g}.0f"


def _arr(a) -> str:
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        return "{" + ", ".join(_f(v) for v in a) + "}"
    return "{" + ", ".join(_arr(row) for row in a) + "}"


def model_expected(c: ModelVec) -> dict:
    par = P.with_(payload_mass=c.payload)     # c.payload is already a float32 value
    L, mu = model(par, c.phi, c.twist)
    JI = J_I(par, c.phi)
    return dict(J_I=JI, J_F=J_F(par, c.phi), Lambda=L, mu=mu, F_res=F_res(par, c.phi, c.twist),
                qa_dot=JI @ c.twist, sigma_dot=sigma_dot(par, c.phi, c.twist))


def dist_expected(c: DistVec) -> dict:
    try:
        r = dist.distribute(P, c.phi, c.F, c.scheme, c.limits, redistribution=c.redistribution)
    except dist.SingularError:
        return dict(name=dist_name(c), status=4, gamma=np.zeros(8), limited=0,
                    flags=dist.FLAG_EQ28_SINGULAR, passes=-1, delivered=0.0, achieved=np.zeros(3),
                    tol=tol.TOL_DIST, kind="eq28_singular")
    exact = c.limits and c.redistribution == dist.EXACT
    if exact:
        t = tol.TOL_EXACT
    else:
        cond = r.info.get("cond", 1.0)
        if c.scheme == dist.Scheme.MIFDC_EQ28 and c.limits:
            # Eq. 28's own conditioning: the float32 inverse loses ~1/ratio of accuracy.
            cond *= max(1.0, 1e-2 / _eq28_ratio(c.phi))
        t = tol.TOL_DIST if not c.limits else max(tol.TOL_DIST, tol.TOL_PER_COND * max(1.0, cond))
    return dict(name=dist_name(c), status=0, gamma=r.gamma, limited=r.limited, flags=r.flags,
                passes=r.passes if c.limits and not exact else -1, delivered=r.delivered,
                achieved=r.achieved, tol=t,
                kind=_kind(r, c.redistribution) if c.limits else "free")


def dist_name(c: DistVec) -> str:
    lim = ("exact" if c.redistribution == dist.EXACT else "paper") if c.limits else "free"
    return f"{c.name}_{c.scheme.name.lower()}_{lim}"


def model_entry(c: ModelVec) -> str:
    e = model_expected(c)
    fields = [f'"{c.name}"', _arr(c.phi), _arr(c.twist), _f(c.payload)]
    fields += [_arr(e[k]) for k in ("J_I", "J_F", "Lambda", "mu", "F_res", "qa_dot", "sigma_dot")]
    return "    {" + ",\n     ".join(fields) + "}"


def dist_entry(c: DistVec) -> str:
    e = dist_expected(c)
    fields = [
        f'"{e["name"]}"', _arr(c.phi), _arr(c.F), str(int(c.scheme)), str(int(c.limits)),
        str(int(c.redistribution)), str(e["status"]), _arr(e["gamma"]), f"0x{e['limited']:02X}u", f"0x{e['flags']:02X}u",
        str(e["passes"]), _f(e["delivered"]), _arr(e["achieved"]), _f(e["tol"]),
    ]
    return "    {" + ",\n     ".join(fields) + "}"


def header(models: list[ModelVec], dists: list[DistVec]) -> str:
    tol_lines = [f"#define PCW_VEC_{name} {_f(getattr(tol, name))}"
                 for name in sorted(vars(tol)) if name.isupper()]
    return "\n".join([
        "/* pcw_vectors.h - golden vectors of the numpy reference (float64, MATH.md).",
        " * Generated by `python -m pcwsim.reference.vectors`; do not edit. Format: see",
        " * host_sim/pcwsim/reference/vectors.py. Parameters: pcw_params_default(), payload_mass",
        " * replaced by `payload` in the model family. */",
        "#ifndef PCW_VECTORS_H",
        "#define PCW_VECTORS_H",
        "",
        f"#define PCW_VEC_FORMAT {FORMAT}",
        "",
        "/* float32 vs float64 tolerances (pcwsim/reference/tolerances.py). */",
        *tol_lines,
        "",
        "typedef struct {",
        "    const char *name;",
        "    float phi[4];",
        "    float twist[3];",
        "    float payload;",
        "    float J_I[8][3];",
        "    float J_F[3][8];",
        "    float Lambda[3][3];",
        "    float mu[3];",
        "    float F_res[3];",
        "    float qa_dot[8];",
        "    float sigma_dot[4];",
        "} pcw_vec_model_t;",
        "",
        "typedef struct {",
        "    const char *name;",
        "    float phi[4];",
        "    float F[3];",
        "    int scheme;",
        "    int limits;",
        "    int redistribution;",
        "    int status;",
        "    float gamma[8];",
        "    unsigned limited;",
        "    unsigned flags;",
        "    int passes;",
        "    float delivered;",
        "    float achieved[3];",
        "    float tol;",
        "} pcw_vec_dist_t;",
        "",
        f"#define PCW_VEC_MODEL_COUNT {len(models)}",
        "static const pcw_vec_model_t pcw_vec_model[PCW_VEC_MODEL_COUNT] = {",
        ",\n".join(model_entry(c) for c in models),
        "};",
        "",
        f"#define PCW_VEC_DIST_COUNT {len(dists)}",
        "static const pcw_vec_dist_t pcw_vec_dist[PCW_VEC_DIST_COUNT] = {",
        ",\n".join(dist_entry(c) for c in dists),
        "};",
        "",
        "#endif /* PCW_VECTORS_H */",
        "",
    ])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m pcwsim.reference.vectors",
        description="Write the numpy reference's golden test vectors (J_I, J_F, Lambda*, mu*, F_res, "
                    "gamma of every scheme with and without limits) and the float32 tolerances "
                    "as a C header for the C core's tests.")
    ap.add_argument("out", type=Path, help="header to write, e.g. build/gen/pcw_vectors.h")
    args = ap.parse_args(argv)
    text = header(model_cases(), dist_cases())
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(args.out.suffix + ".tmp")
    tmp.write_text(text)
    tmp.replace(args.out)
    print(f"{args.out}: {text.count(chr(10))} lines", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
