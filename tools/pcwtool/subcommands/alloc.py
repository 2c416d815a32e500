"""pcwtool alloc: evaluate the C control core's torque distribution at one configuration.

Loads build/host/libpcw_core.so through pcwffi.core (the firmware's float32 code, not the numpy
reference) and prints J_I, J_F, the eight joint torques in MATH.md order
[rho_1, phi_1, ..., rho_4, phi_4], and the limit flags for a requested operational wrench.
"""
from __future__ import annotations

import argparse
import json


def floats(n: int, what: str):
    """argparse type: n comma-separated floats."""

    def parse(text: str) -> list[float]:
        try:
            vals = [float(v) for v in text.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what}: not a comma-separated list of numbers: {text!r}") from None
        if len(vals) != n:
            raise argparse.ArgumentTypeError(f"{what}: expected {n} values, got {len(vals)}")
        return vals

    return parse


JOINTS = ["rho1", "phi1", "rho2", "phi2", "rho3", "phi3", "rho4", "phi4"]
FLAG_NAMES = {0x01: "scaled", 0x02: "infeasible", 0x04: "eq28-singular", 0x10: "iteration-cap",
              0x20: "limit-exceeded", 0x40: "warm-start"}


def _matrix(name: str, m, rows: list[str] | None = None) -> list[str]:
    lines = [f"{name} ({len(m)}x{len(m[0])}):"]
    for i, row in enumerate(m):
        label = f"{rows[i]:>5} " if rows else "      "
        lines.append(label + " ".join(f"{v:>10.4f}" for v in row))
    return lines


def _t_lim(args) -> list[float] | None:
    if args.t_lim is None:
        return None
    roll, steer = args.t_lim
    if not (roll > 0 and steer > 0):
        raise SystemExit("pcwtool alloc: --t-lim: both limits must be > 0 N m")
    return [roll, steer] * 4


def _run(args: argparse.Namespace) -> int:
    from pcwffi import core as native

    kin = native.kin(args.phi)
    t_box = _t_lim(args)
    circle = True if args.friction_circle else (False if t_box is not None else None)
    a = native.alloc(args.phi, args.force, args.scheme, limits=args.limits,
                     redistribution=args.redistribution, t_lim=t_box, circle=circle)
    flags = [name for bit, name in FLAG_NAMES.items() if a.flags & bit]
    if t_box is not None:
        t_lim = t_box
        loads = native.wheel_loads(args.phi)
    else:
        loads = native.wheel_loads(args.phi)
        t_lim = native.nonslip_limits(loads)["t_lim"].tolist()
    reasons = a.reasons
    if args.json:
        print(json.dumps({
            "J_I": kin.J_I.tolist(),
            "J_F": kin.J_F.tolist(),
            "gamma": a.gamma.tolist(),
            "limited": a.limited,
            "delivered": a.delivered,
            "achieved": a.achieved.tolist(),
            "flags": flags,
            "status": a.status,
            "scheme": args.scheme,
            "limits": bool(args.limits),
            "T_lim": list(t_lim),
            "redistribution": args.redistribution,
            "limit_reason": reasons,
            "friction_circle": bool(circle) if circle is not None else None,
            "wheel_load": loads.tolist(),
            "iterations": a.passes,
        }))
        return 0
    print(f"phi = {args.phi} rad, F* = {args.force} (N, N, N m), scheme {args.scheme}, "
          f"limits {'on (' + args.redistribution + ')' if args.limits else 'off'}"
          + (f", box {args.t_lim[0]:g} / {args.t_lim[1]:g} N m" if t_box is not None else ""))
    print("\n".join(_matrix("J_I", kin.J_I.tolist(), JOINTS)))
    print("\n".join(_matrix("J_F", kin.J_F.tolist(), ["vx", "vy", "w"])))
    print(f"{'joint':>5} {'gamma N m':>10} {'T_lim':>8}  limited")
    for j in range(8):
        why = f" ({reasons[j]})" if a.limited[j] and reasons[j] != "none" else ""
        print(f"{JOINTS[j]:>5} {a.gamma[j]:>10.4f} {t_lim[j]:>8.3f}  {'yes' + why if a.limited[j] else ''}")
    print(f"achieved J_I^T gamma = [{a.achieved[0]:.3f}, {a.achieved[1]:.3f}, {a.achieved[2]:.4f}], "
          f"delivered {a.delivered:.4f}, flags: {', '.join(flags) if flags else 'none'}")
    if a.status != "PCW_OK":
        print(f"status: {a.status} (Eq. 28's J_F M_a J_I is singular here: no projector, torques zero)")
    return 0


def _pair(text: str) -> tuple[float, float]:
    vals = floats(2, "--t-lim")(text)
    return vals[0], vals[1]


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "alloc", help="torque distribution of the C core at given steering angles and wrench",
        description="Evaluate the firmware control core (build/host/libpcw_core.so, not the numpy "
        "model) at steering angles phi_1..phi_4 (rad) and a requested operational wrench "
        "[Fx, Fy, Mz] in the base frame (N, N, N m): prints J_I, J_F, the eight joint torques in "
        "the order rho_1, phi_1, ..., rho_4, phi_4, and the limit flags. --limits runs the "
        "torque-limit redistribution with T_lim = min(actuator, non-slip) and the default "
        "parameters (per-wheel loads at these steering angles, no acceleration). The default "
        "redistribution is the exact allocation (the closest torques to the scheme's own within the "
        "limits, or the largest deliverable fraction of the wrench in its direction); --t-lim R,S "
        "replaces the limits by exactly that box (friction circle off unless --friction-circle).")
    p.add_argument("--phi", required=True, type=floats(4, "--phi"), metavar="P1,P2,P3,P4",
                   help="steering angles in rad (0 = wheel pointing radially outward); a leading minus is fine: --phi -0.5,0,0,0")
    p.add_argument("--force", required=True, type=floats(3, "--force"), metavar="FX,FY,MZ",
                   help="requested wrench in the base frame: N, N, N m")
    p.add_argument("--scheme", choices=["mtn", "mifdc", "mifdc-eq28"], default="mifdc",
                   help="mtn (minimum torque norm), mifdc (consistent projector), mifdc-eq28 "
                   "(the paper's Eq. 28 as printed); default mifdc")
    p.add_argument("--limits", action="store_true", help="allocate within the torque limits")
    p.add_argument("--redistribution", choices=["exact", "paper"], default="exact",
                   help="with --limits: exact (default; MATH.md §6a) or the paper's heuristic "
                   "(Sec. V-B, no fallback: when it fails its torques may exceed the limits)")
    p.add_argument("--t-lim", type=_pair, metavar="R,S",
                   help="roll and steer limit in N m for every wheel, instead of the parameter "
                   "set's min(actuator, non-slip); the limits are then exactly this box")
    p.add_argument("--friction-circle", action="store_true",
                   help="add each wheel's friction circle mu Q_i (inscribed 24-gon) to the limits")
    p.add_argument("--json", action="store_true",
                   help="one JSON object: J_I, J_F, gamma, limited (8 booleans), delivered, plus "
                   "achieved, flags, status, T_lim, redistribution, limit_reason (8: none, "
                   "actuator, non-slip, friction-circle), friction_circle, wheel_load, iterations")
    p.set_defaults(func=_run)
