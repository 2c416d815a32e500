#!/usr/bin/env python3
"""Fit the polynomial kernels of the control core and measure them in float32.

The core's sin/cos (firmware/core/src/pcw_kin.c, sincos_kernel) and the smooth sign's tanh
(firmware/core/src/pcw_ground.c, tanh_kernel) use minimax polynomials whose coefficients come
from here: a near-minimax fit (Lawson's iteratively reweighted least squares on Chebyshev-spaced
points, float64), rounded to float32, then evaluated exactly as the C code does (numpy float32,
one rounding per operation, no fused multiply-add: C11 mode contracts nothing) against float64
references on millions of points. Prints the coefficients as C hex-float literals and the
measured errors. The C tests (test_kin, test_ground) check the compiled kernels again.

usage: python3 scripts/fit_core_kernels.py [--points N]
"""
import argparse

import numpy as np

F = np.float32
PI_4 = np.pi / 4 * (1 + 1e-5)  # the reduction leaves |r| a few ulp beyond pi/4
TANH_SPLIT = 0.55              # odd polynomial below, exp form above
TANH_ONE = 9.0                 # tanh rounds to 1 in float32 from here on


def lawson(fun, powers, lo, hi, rel=False, n=20000, iters=60):
    """Near-minimax sum c_k x^powers[k] ~ fun(x) on [lo, hi] (absolute or relative error)."""
    x = (lo + hi) / 2 + (hi - lo) / 2 * np.cos(np.linspace(np.pi, 0, n))
    a = np.stack([x ** p for p in powers], 1)
    y = fun(x)
    scale = 1 / np.abs(y) if rel else np.ones_like(y)
    w = np.full(n, 1.0 / n)
    best = None
    for _ in range(iters):
        sw = np.sqrt(w) * scale
        c, *_ = np.linalg.lstsq(a * sw[:, None], y * sw, rcond=None)
        err = (a @ c - y) * scale
        e = np.abs(err).max()
        if best is None or e < best[0]:
            best = (e, c)
        w = w * np.abs(err) + 1e-300
        w /= w.sum()
    return best


def hexf(v):
    """C hex-float literal of a float32 value."""
    m = float.hex(float(F(v)))  # e.g. -0x1.5555400000000p-3
    sign = "-" if m.startswith("-") else ""
    mant, exp = m.lstrip("-").split("p")
    mant = mant.rstrip("0").rstrip(".") if "." in mant else mant
    return f"{sign}{mant}p{exp}f"


def horner(z, coeffs):
    """coeffs[0] + z (coeffs[1] + z (...)) in float32."""
    acc = F(coeffs[-1])
    for c in coeffs[-2::-1]:
        acc = F(c) + z * acc
    return acc


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=4_000_001, help="evaluation points per range")
    n = ap.parse_args().points

    # sin r = r + r^3 (s3 + s5 r^2 + s7 r^4), cos r = 1 - (r^2/2 - r^4 (c4 + c6 r^2 + c8 r^4))
    _, s = lawson(lambda x: np.sin(x) - x, [3, 5, 7], 1e-6, PI_4)
    _, c = lawson(lambda x: np.cos(x) - 1 + x * x / 2, [4, 6, 8], 0.0, PI_4)
    s32, c32 = s.astype(F), c.astype(F)
    r = np.linspace(-PI_4, PI_4, n).astype(F)
    z = r * r
    sin32 = r + r * z * horner(z, s32)
    cos32 = F(1) - (F(0.5) * z - z * z * horner(z, c32))
    rd = r.astype(float)
    print("sincos_kernel: sin", ", ".join(hexf(v) for v in s32), "| cos", ", ".join(hexf(v) for v in c32))
    print(f"  |sin - exact| <= {np.abs(sin32 - np.sin(rd)).max():.2e}, "
          f"|cos - exact| <= {np.abs(cos32 - np.cos(rd)).max():.2e} on |r| <= pi/4")

    # tanh a = a + a^3 P(a^2) below TANH_SPLIT (relative fit of the a^3 part); above,
    # 1 - 2e/(1+e), e = 2^y, y = -2a/ln2 = k + f, 2^f = 1 + f Q(f)
    _, t = lawson(lambda x: np.tanh(x) - x, [3, 5, 7, 9, 11], 1e-3, TANH_SPLIT, rel=True, iters=80)
    _, e = lawson(lambda x: 2 ** x - 1, [1, 2, 3, 4, 5, 6], -0.5, 0.5, iters=80)
    t32, e32 = t.astype(F), e.astype(F)
    neg2_log2e = F(-2 / np.log(2))
    print("tanh_kernel: small", ", ".join(hexf(v) for v in t32), "| 2^f", ", ".join(hexf(v) for v in e32),
          "| -2/ln2", hexf(neg2_log2e))
    a = np.concatenate([np.linspace(0, 10, n), np.linspace(TANH_SPLIT * 0.999, TANH_SPLIT * 1.001, 10001),
                        np.linspace(TANH_ONE * 0.999, TANH_ONE * 1.001, 10001)]).astype(F)
    a2 = a * a
    small = a + a * a2 * horner(a2, t32)
    y = a * neg2_log2e
    shifter = F(1.5 * 2 ** 23)
    kf = (y + shifter) - shifter
    f = y - kf
    p2f = F(1) + f * horner(f, e32)
    ee = (p2f.view(np.int32) + (kf.astype(np.int32) << 23)).view(F)
    large = F(1) - (ee + ee) / (F(1) + ee)
    th32 = np.where(a < F(TANH_SPLIT), small, np.where(a < F(TANH_ONE), large, F(1)))
    exact = np.tanh(a.astype(float))
    err = np.abs(th32.astype(float) - exact)
    ulp = np.spacing(exact.astype(F)).astype(float)
    print(f"  |tanh - exact| <= {err.max():.2e} ({(err / ulp).max():.2f} ulp) on [0, 10]")


if __name__ == "__main__":
    main()
