"""Scenarios on the SIL runner: a point-to-point move the way a user runs one, over CAN only.

`run_move(spec)`:
1. boot the firmware (BOOT -> IDLE) against the plant at rest;
2. set the firmware parameters of the spec through the CAN parameter service (HostParamRequest
   SET, answered by CtrlParamResponse; a non-OK result aborts the scenario), then read back every
   parameter the metrics need (GET), so the record holds what the firmware really used;
3. HostCommand ENABLE with the scheme, compensation and torque-limit flags; wait for ENABLED;
4. HostMoveGoal (Duration 0 = the firmware's planner picks the shortest safe duration); once the
   planner has accepted the goal, the spec's `live_params` (the actuator torque limits, which
   the firmware accepts while driving) are SET: the move was planned with the limits in force
   before, and runs under the new ones (how the limit experiments put the limits below what the
   planned move needs); wait until GoalStatus is DONE (or the move fails), then `settle_s` more;
5. HostCommand DISABLE.
The host heartbeat runs all along in sim time. Everything the metrics use comes from the CAN
frames, the plant's ground truth, and the firmware's read-only SIL status (for the reference
trajectory, which is not in the telemetry).
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from .sil import SilRunner

# Firmware parameters read back after set-up (names of the parameter service).
READBACK = ("r", "b", "m_wheel", "m_fork", "m_base", "payload_mass", "g", "mu",
            "tau_roll_max", "tau_steer_max", "reg_fraction", "plan_margin", "slip_threshold")


@dataclasses.dataclass
class MoveSpec:
    """One run: what the user commands and what the world is like."""
    name: str
    scheme: str = "MTN"                  # MTN, MIFDC, MIFDC_EQ28
    compensation: bool = True
    torque_limits: bool = False
    goal: tuple = (2.0, 1.0, 0.0)        # world [X, Y, theta], m, m, rad
    duration: float = 0.0                # 0 = the firmware's planner chooses
    settle_s: float = 1.0                # after GoalStatus DONE
    fw_params: dict = dataclasses.field(default_factory=dict)     # name -> value, via CAN
    live_params: dict = dataclasses.field(default_factory=dict)   # SET once the goal is accepted
    plant_params: dict = dataclasses.field(default_factory=dict)  # PlantParams overrides
    timeout_s: float = 30.0              # sim time for the move before giving up
    drives: str = "native"               # "native" (pcw protocol) or "cia402" (CANopen drives)
    plant_backend: str | None = None     # "c" / "python"; None: pcwsim.sil's default

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["goal"] = list(self.goal)
        return d


@dataclasses.dataclass
class MoveRun:
    spec: MoveSpec
    arrays: dict            # per control cycle: SilRunner channels + fw reference/info
    telemetry: dict
    fw_params: dict         # name -> value read back from the firmware
    t_lim: np.ndarray       # (8,) T_lim per joint, from the read-back parameters
    t_goal: float           # sim time the goal was sent
    t_start: float          # first cycle in MOVING
    t_end: float            # GoalStatus DONE (or the failure)
    move_duration: float    # T the firmware's planner used
    goal_status: str
    final_state: str
    frames: list
    sim_time_s: float
    fault: str = "NONE"     # CtrlStatus.FaultCode at the end (a TRACKING fault aborts a move)
    t_live: float = float("nan")   # sim time the last live parameter took effect
    t_lim_plan: np.ndarray | None = None   # T_lim the move was planned with (before live_params)

    @property
    def ok(self) -> bool:
        return self.goal_status == "DONE"


def torque_limits(fw: dict) -> np.ndarray:
    """T_lim per joint (MATH.md §5): min(actuator limit, mu Q r) roll, min(actuator, mu Q b) steer.

    Q per wheel as pcw_params.h defines it, from the firmware's own read-back parameters.
    """
    q = (fw["m_wheel"] + fw["m_fork"] + fw["m_base"]) * fw["g"] + fw["payload_mass"] * fw["g"] / 4
    roll = min(fw["tau_roll_max"], fw["mu"] * q * fw["r"])
    steer = min(fw["tau_steer_max"], fw["mu"] * q * fw["b"])
    return np.tile([roll, steer], 4).astype(float)


def make_runner(spec: MoveSpec, **kw) -> SilRunner:
    from .plant.params import PlantParams
    kw.setdefault("plant_backend", spec.plant_backend)
    kw.setdefault("drives", spec.drives)
    return SilRunner(PlantParams(**spec.plant_params), **kw)


def drive_summary(r: SilRunner) -> list[dict]:
    """What the firmware knows of each drive: its CiA 402 adapter's view (cia402), or the native
    protocol's DriveStatus."""
    if r.drive_protocol == "cia402":
        return [r.fw.drive_info(i).as_dict() for i in range(4)]
    return [{"protocol": "native"} for _ in range(4)]


def setup(r: SilRunner, fw_params: dict) -> dict:
    """Boot to IDLE, apply fw_params over CAN, return the read-back parameters. With CiA 402
    drives, also wait until the firmware has configured and started all four."""
    r.wait_for(lambda s: s.state() == "IDLE", 1.0, "IDLE after boot")
    if r.drive_protocol == "cia402":
        r.wait_for(lambda s: all(s.fw.drive_info(i).phase == 4 and s.fw.drive_info(i).status == 0
                                 for i in range(4)), 2.0, "four CiA 402 drives started")
    for name, value in fw_params.items():
        res, _ = r.param("SET", r.param_index(name), value)
        if res != "OK":
            raise RuntimeError(f"parameter {name} = {value}: firmware answered {res}")
    out = {}
    for name in sorted(set(READBACK) | set(fw_params)):
        res, value = r.param("GET", r.param_index(name))
        if res != "OK":
            raise RuntimeError(f"GET {name}: firmware answered {res}")
        out[name] = value
    return out


def run_move(spec: MoveSpec, progress: Callable[[int], None] | None = None,
             runner: SilRunner | None = None) -> MoveRun:
    r = runner if runner is not None else make_runner(spec)
    fw = setup(r, spec.fw_params)
    r.command("ENABLE", spec.scheme, spec.compensation, spec.torque_limits)
    r.wait_for(lambda s: s.state() == "ENABLED", 1.0, "ENABLED")
    t_goal = r.t
    r.move_goal(*spec.goal, duration=spec.duration)
    terminal = {"DONE", "REJECTED_UNSAFE", "REJECTED_STATE", "ABORTED"}

    def finished(s: SilRunner) -> bool:
        return s.info.goal_status_name in terminal or s.state() in ("FAULT", "ESTOP")

    t_live = float("nan")
    fw_plan = dict(fw)
    if spec.live_params:
        accepted = {"ACCEPTED", "STRETCHED"}
        r.run(spec.timeout_s, until=lambda s: s.info.goal_status_name in accepted or finished(s),
              progress=progress)
        if r.info.goal_status_name in accepted:
            for name, value in spec.live_params.items():
                res, got = r.param("SET", r.param_index(name), value)
                if res != "OK":
                    raise RuntimeError(f"live parameter {name} = {value}: firmware answered {res}")
                fw[name] = got
            t_live = r.t
    r.run(spec.timeout_s, until=finished, progress=progress)
    t_end = r.t
    goal_status = r.info.goal_status_name
    fault = fault_name(r.info.fault)
    if goal_status == "DONE":
        r.run(spec.settle_s, progress=progress)
    r.command("DISABLE")
    r.run(0.1, progress=progress)
    arrays = r.rec.arrays()
    moving = np.flatnonzero(arrays["fw_state"] == 3)
    t_start = float(arrays["t"][moving[0]] - r.period_s) if moving.size else float("nan")
    return MoveRun(spec=spec, arrays=arrays, telemetry=r.rec.telemetry, fw_params=fw,
                   t_lim=torque_limits(fw), t_goal=t_goal, t_start=t_start, t_end=t_end,
                   move_duration=float(r.info.move_duration), goal_status=goal_status,
                   final_state=str(r.state()), frames=r.rec.frames, sim_time_s=r.t,
                   fault=fault, t_live=t_live, t_lim_plan=torque_limits(fw_plan))


def fault_name(code: int) -> str:
    """The DBC's name of a CtrlStatus.FaultCode value."""
    import pcwproto
    choices = pcwproto.message("CtrlStatus").get_signal_by_name("FaultCode").choices or {}
    return str(choices.get(int(code), code))


def plan_duration(scheme: str, goal=(2.0, 1.0, 0.0), fw_params: dict | None = None,
                  plant_params: dict | None = None,
                  timeout_s: float = 10.0, plant_backend: str | None = None) -> tuple[float, float]:
    """The firmware planner's shortest safe duration for a move from rest at the origin.

    A planning pass in SIL: ENABLE with ``scheme``, HostMoveGoal with Duration = 0, cycle until
    the planner has finished (the move starts, or the goal is rejected), read the duration from
    the firmware, stop. Raises RuntimeError if the planner finds no safe duration.
    """
    r = make_runner(MoveSpec(name="plan", scheme=scheme, plant_params=plant_params or {},
                             plant_backend=plant_backend), keep_frames=False)
    setup(r, fw_params or {})
    r.command("ENABLE", scheme, True, False)
    r.wait_for(lambda s: s.state() == "ENABLED", 1.0, "ENABLED")
    r.move_goal(*goal, duration=0.0)
    r.wait_for(lambda s: s.info.goal_status_name not in ("NONE",) and not s.info.planning
               and s.info.move_duration > 0 or s.info.goal_status_name.startswith("REJECTED"),
               timeout_s, "a planner result")
    if r.info.goal_status_name.startswith("REJECTED"):
        raise RuntimeError(f"the firmware planner rejected the move: {r.info.goal_status_name}")
    return float(r.info.move_duration), r.t


def main(argv=None) -> int:
    import argparse
    import json
    ap = argparse.ArgumentParser(
        prog="python -m pcwsim.scenario",
        description="One point-to-point move in SIL (firmware library + plant), commanded over "
                    "CAN; prints the metrics and can write every frame to a python-can log.")
    ap.add_argument("--scheme", choices=("MTN", "MIFDC", "MIFDC_EQ28"), default="MIFDC")
    ap.add_argument("--no-compensation", action="store_true")
    ap.add_argument("--torque-limits", action="store_true")
    ap.add_argument("--goal", default="2,1,0", help="X,Y,THETA (default: %(default)s)")
    ap.add_argument("--duration", type=float, default=0.0,
                    help="requested duration, 0 = the planner's shortest (default: %(default)s)")
    ap.add_argument("--settle", type=float, default=1.0)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="firmware parameter set over CAN before enabling (repeatable)")
    ap.add_argument("--mu", type=float, help="the plant floor's friction coefficient")
    ap.add_argument("--payload", type=float, help="undeclared payload on the plant [kg]")
    ap.add_argument("--log", help="write all frames to this file (.asc, .blf, .log, .csv)")
    ap.add_argument("--plant", choices=("c", "python"), default=None,
                    help="plant backend: c (fast) or python (the oracle); default: "
                         "$PCW_PLANT_BACKEND or c")
    ap.add_argument("--drives", choices=("native", "cia402"), default="native",
                    help="the drives: pcw's native protocol on the one bus (default) or four "
                         "dual-axis CiA 402 drives on a second bus (python canopen slaves)")
    ap.add_argument("--json", action="store_true",
                    help="print only the JSON object (metrics, final_err_mm, drives), no progress")
    args = ap.parse_args(argv)
    fw = {}
    for item in args.set:
        name, _, value = item.partition("=")
        if not _:
            ap.error(f"--set needs NAME=VALUE, got {item!r}")
        fw[name] = float(value)
    plant = {}
    if args.mu is not None:
        plant["mu"] = args.mu
    if args.payload is not None:
        plant["m_payload"] = args.payload
    spec = MoveSpec(name="run", scheme=args.scheme, compensation=not args.no_compensation,
                    torque_limits=args.torque_limits,
                    goal=tuple(float(v) for v in args.goal.split(",")),
                    duration=args.duration, settle_s=args.settle, fw_params=fw,
                    plant_params=plant, drives=args.drives, plant_backend=args.plant)
    import pcwproto
    from tqdm import tqdm
    with tqdm(total=int((spec.duration or 3.0) / pcwproto.control_period_s()), unit="cyc",
              desc="SIL", disable=True if args.json else None) as bar:  # None: no bar into a pipe
        r = make_runner(spec)
        run = run_move(spec, progress=bar.update, runner=r)
    from .paper import metrics
    out = metrics(run)
    out["final_err_mm"] = 1e3 * out["final_pos_err_m"]   # plant truth against the goal
    out["drive_protocol"] = spec.drives
    out["drives"] = drive_summary(r)
    print(json.dumps(out, indent=2))
    if args.log:
        n = r.rec.write_log(args.log)
        print(f"wrote {n} frames to {args.log}")
    return 0 if run.ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
