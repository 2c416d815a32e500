"""pcwtool model: evaluate the C control core's dynamic model at one state.

Loads build/host/libpcw_core.so through pcwffi.core and prints Lambda* (3x3, body by body),
mu* (3), F_res (3, with the controller's smooth signs), the joint rates qa_dot = J_I xdot and the
twist rates sigma_dot at steering angles phi and a base-frame twist.
"""
from __future__ import annotations

import argparse
import json

from pcwtool.subcommands.alloc import JOINTS, floats


def _run(args: argparse.Namespace) -> int:
    from pcwffi import core as native

    if args.payload is not None:
        from pcwtool.errors import UsageError

        d = next(d for d in native.param_descriptors() if d.name == "payload_mass")
        if not d.min <= args.payload <= d.max:  # the core's own range (pcw_params.h)
            raise UsageError(f"--payload {args.payload:g} kg is outside {d.min:g}..{d.max:g} {d.unit}")
    m = native.model_full(args.phi, args.twist, payload=args.payload)
    if args.json:
        print(json.dumps({
            "Lambda": m.Lambda.tolist(),
            "mu": m.mu.tolist(),
            "F_res": m.F_res.tolist(),
            "qa_dot": m.qa_dot.tolist(),
            "sigma_dot": m.sigma_dot.tolist(),
            "payload": 0.0 if args.payload is None else args.payload,
        }))
        return 0
    payload = 0.0 if args.payload is None else args.payload
    print(f"phi = {args.phi} rad, twist = {args.twist} (m/s, m/s, rad/s), payload {payload:g} kg")
    print("Lambda* (kg, kg m, kg m^2):")
    for row in m.Lambda:
        print("  " + " ".join(f"{v:>11.4f}" for v in row))
    print("mu*   (N, N, N m): " + " ".join(f"{v:>10.4f}" for v in m.mu))
    print("F_res (N, N, N m): " + " ".join(f"{v:>10.4f}" for v in m.F_res))
    print("qa_dot (rad/s):    " + " ".join(f"{n}={v:.4f}" for n, v in zip(JOINTS, m.qa_dot)))
    print("sigma_dot (rad/s): " + " ".join(f"{v:.4f}" for v in m.sigma_dot))
    return 0


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "model", help="dynamic model of the C core (Lambda*, mu*, F_res) at one state",
        description="Evaluate the firmware control core's dynamic model (build/host/libpcw_core.so, "
        "not the numpy model) at steering angles phi_1..phi_4 (rad) and a base-frame twist "
        "[vx, vy, w] (m/s, m/s, rad/s): Lambda* (3x3), mu* (3) and F_res (3, with the same smooth "
        "signs the controller uses), plus the joint rates qa_dot and the twist rates sigma_dot.")
    p.add_argument("--phi", required=True, type=floats(4, "--phi"), metavar="P1,P2,P3,P4",
                   help="steering angles in rad (a leading minus is fine: --phi -0.5,0,0,0)")
    p.add_argument("--twist", required=True, type=floats(3, "--twist"), metavar="VX,VY,W",
                   help="base-frame twist: m/s, m/s, rad/s")
    p.add_argument("--payload", type=float, default=None, metavar="KG",
                   help="payload mass at the robot centre, kg, within the core's payload_mass range "
                   "(0..200 kg; default 0)")
    p.add_argument("--json", action="store_true",
                   help="one JSON object: Lambda, mu, F_res, qa_dot, sigma_dot (and payload)")
    p.set_defaults(func=_run)
