"""HIL over SocketCAN: pcw-fw, the plant and the host as three processes on one (v)can bus.

    pcw-fw --can vcan0 --lockstep       the firmware, its own process (firmware/ports/linux)
    python -m pcwsim.hil plant          the plant as the four drives and the lockstep master
    ScenarioHost / pcwtool move         the host (heartbeat, ENABLE, HostMoveGoal, DISABLE)

The plant process owns time: each control cycle it sends the drive states owed for the last
DriveCmd pair, then a SimTick, waits for the firmware's DriveCmd12/34, hands them to the drives
and integrates one control period (the order of pcwsim.sil.SilRunner, so a HIL run and a SIL
run of the same move can be compared). It never runs faster than real time (`--rt-factor`), so a
real-time host such as pcwtool sees a robot that behaves like the real one; on a slow machine
(the TCG VM of scripts/vm) simulated time simply runs slower and the result is the same.

    python -m pcwsim.hil run  --channel vcan0 --goal 0.2 0.1 0 --out build/hil/hil.json
    python -m pcwsim.hil sil  --goal 0.2 0.1 0 --out build/hil/sil.json    (the same move in SIL)
    python -m pcwsim.hil compare build/hil/hil.json build/hil/sil.json

`make hil` runs `run` (inside the VM where the kernel has no CAN) and compares it with SIL.
Every encode/decode goes through pcwproto (cantools); the bus is python-can socketcan.
"""

from __future__ import annotations

import argparse
import bisect
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pcwproto

REPO = Path(__file__).resolve().parents[2]
DEFAULT_FW = REPO / "build" / "host" / "pcw-fw"
PERIOD_S = pcwproto.control_period_s()  # the DBC's control cycle, the firmware's default period
SUBSTEPS = 2          # plant steps per control period: 1 kHz keeps the VM run short; the SIL
                      # reference of a comparison uses the same value
RECORDED = ("CtrlStatus", "CtrlPose")
DONE_STATES = ("DONE", "REJECTED_UNSAFE", "REJECTED_STATE", "ABORTED")


# ----- the plant process --------------------------------------------------------------------

class PlantNode:
    """The plant and its four drives on a python-can bus, master of lockstep time."""

    def __init__(self, bus, *, substeps: int = SUBSTEPS, mu: float = 0.6,
                 rt_factor: float = 1.0, tick_timeout_s: float = 5.0, drive_bus=None) -> None:
        import pcwproto
        from pcwsim.plant import Plant, PlantParams
        from pcwsim.plant.drives_can import DrivesCan

        self.pcwproto = pcwproto
        self.bus = bus
        self.plant = Plant(PlantParams(mu=mu), dt=PERIOD_S / substeps)
        # With a drive bus the drives are CiA 402 slaves there (pcwsim.cia402); the cycle ends
        # with the controller's SYNC on it instead of DriveCmd34 on the protocol bus.
        self.drive_bus = drive_bus
        if drive_bus is not None:
            from pcwsim.cia402 import Cia402Drives
            self.drives = Cia402Drives(self.plant)
        else:
            self.drives = DrivesCan(self.plant)
        self.rt_factor = rt_factor
        self.tick_timeout_s = tick_timeout_s
        self.tick = 0
        self._owed: list[tuple[int, bytes]] = []
        self._tick_counter = pcwproto.CounterSender()
        self._tick_id = pcwproto.message("SimTick").frame_id
        self._cmd_ids = {pcwproto.message(n).frame_id for n in ("DriveCmd12", "DriveCmd34")}
        self._last_cmd = pcwproto.message("DriveCmd34").frame_id
        self._rec_ids = {pcwproto.message(n).frame_id: n for n in RECORDED}
        self._goal_id = pcwproto.message("HostMoveGoal").frame_id
        self.goal_ticks: list[int] = []
        self.telemetry: dict[str, list] = {n: [] for n in RECORDED}
        self.truth: list[list[float]] = []   # per tick: t, X, Y, theta (after the period)
        self.decode_errors = 0

    def _send(self, can_id: int, data: bytes, bus=None) -> None:
        import can

        (bus or self.bus).send(can.Message(arbitration_id=can_id, data=data, dlc=len(data),
                                           is_extended_id=False), timeout=1.0)

    def _on_frame(self, msg) -> bool:
        """Route one received frame; True for the cycle's last drive command."""
        cid = msg.arbitration_id
        if cid in self._cmd_ids:
            self.drives.rx(cid, bytes(msg.data))
            return cid == self._last_cmd
        if cid == self._goal_id:
            self.goal_ticks.append(self.tick)
        name = self._rec_ids.get(cid)
        if name is not None:
            try:
                fr = self.pcwproto.decode(msg)
            except self.pcwproto.ProtocolError:
                self.decode_errors += 1
                return False
            sig = {k: (str(v) if hasattr(v, "name") else float(v)) for k, v in fr.signals.items()}
            self.telemetry[name].append([self.tick, sig])
        return False

    def cycle(self) -> None:
        """One control cycle: the drives' frames owed, SimTick, the controller's frames up to the
        end of its cycle (DriveCmd34 on the protocol bus; with CiA 402 drives its SYNC on the drive
        bus, the telemetry drained after), then the plant integrates the period."""
        from pcwproto import drivebus

        bus = self.drive_bus if self.drive_bus is not None else self.bus
        for can_id, data in self._owed:
            self._send(can_id, data, bus)
        sim_us = (self.tick * int(round(PERIOD_S * 1e6))) & 0xFFFFFFFF
        self._send(self._tick_id, self.pcwproto.encode_data(
            "SimTick", {"SimTime": sim_us}, self._tick_counter.next()))
        deadline = time.monotonic() + self.tick_timeout_s
        while True:
            msg = bus.recv(timeout=max(deadline - time.monotonic(), 0.0))
            if msg is None:
                what = "SYNC on the drive bus (pcw-fw --drive-can?)" if self.drive_bus else \
                    "DriveCmd34 (is pcw-fw --lockstep running?)"
                raise TimeoutError(f"no {what} from pcw-fw for SimTick {self.tick} within "
                                   f"{self.tick_timeout_s:g} s")
            if self.drive_bus is None:
                if self._on_frame(msg):
                    break
                continue
            self.drives.rx(msg.arbitration_id, bytes(msg.data))
            if msg.arbitration_id == drivebus.COB_SYNC:
                break
        if self.drive_bus is not None:
            while (msg := self.bus.recv(timeout=0.0)) is not None:
                self._on_frame(msg)
        self.drives.advance(PERIOD_S)
        self._owed = list(self.drives.tx())
        self.tick += 1
        x, y, th = (float(v) for v in self.plant.pose)
        self.truth.append([round(self.tick * PERIOD_S, 6), x, y, th])

    def run(self, stop: threading.Event, max_ticks: int | None = None) -> None:
        t0 = time.monotonic()
        while not stop.is_set() and (max_ticks is None or self.tick < max_ticks):
            self.cycle()
            if self.rt_factor > 0:
                ahead = t0 + self.tick * PERIOD_S / self.rt_factor - time.monotonic()
                if ahead > 0:
                    stop.wait(ahead)
        self.wall_s = time.monotonic() - t0

    def record(self) -> dict[str, Any]:
        return {"period_s": PERIOD_S, "ticks": self.tick, "goal_ticks": self.goal_ticks,
                "telemetry": self.telemetry, "truth": self.truth,
                "decode_errors": self.decode_errors, "drive_rejects": dict(self.drives.rejects),
                "wall_s": round(getattr(self, "wall_s", 0.0), 3)}


def plant_main(args: argparse.Namespace) -> int:
    import can

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    drive_bus = (can.Bus(interface="socketcan", channel=args.drive_channel)
                 if args.drive_channel else None)
    with can.Bus(interface="socketcan", channel=args.channel) as bus:
        node = PlantNode(bus, substeps=args.substeps, mu=args.mu, rt_factor=args.rt_factor,
                         tick_timeout_s=args.tick_timeout, drive_bus=drive_bus)
        print("pcwsim.hil plant: ticking", file=sys.stderr, flush=True)
        rc = 0
        try:
            node.run(stop, args.max_ticks)
        except TimeoutError as exc:
            print(f"pcwsim.hil plant: {exc}", file=sys.stderr, flush=True)
            rc = 1
    if drive_bus is not None:
        drive_bus.shutdown()
    Path(args.record).parent.mkdir(parents=True, exist_ok=True)
    Path(args.record).write_text(json.dumps(node.record()))
    print(f"pcwsim.hil plant: {node.tick} ticks in {node.record()['wall_s']} s, "
          f"record {args.record}", file=sys.stderr, flush=True)
    return rc


# ----- the host: a scenario runner (or pcwtool) -------------------------------------------

class HostError(RuntimeError):
    pass


class ScenarioHost:
    """The host side of a move, as `pcwtool move` does it, with timeouts that scale.

    A real-time host: HostHeartbeat every 50 ms of wall time from a thread, then NOP, ENABLE,
    HostMoveGoal (its counter continued from CtrlStatus.GoalCounter), follow CtrlStatus until
    GoalStatus DONE for this goal, DISABLE. Unlike pcwtool (which expects a CtrlStatus within
    1 s, right for a robot), every wait is `slowdown` times longer, so it also works against a
    lockstep simulation running far below real time in the TCG VM.
    """

    def __init__(self, bus, slowdown: float = 1.0, enable_tries: int = 1) -> None:
        import pcwproto

        self.pcwproto = pcwproto
        self.bus = bus
        self.slowdown = slowdown
        self.enable_tries = enable_tries
        self.counters: dict[str, Any] = {}
        self.latest: dict[str, Any] = {}
        self._new = threading.Condition()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self.log: list[str] = []

    def _send(self, name: str, signals: dict | None = None, counter: int | None = None) -> int:
        with self._lock:
            sender = self.counters.setdefault(name, self.pcwproto.CounterSender())
            if counter is not None:
                sender = self.counters[name] = self.pcwproto.CounterSender(counter)
            c = sender.next()
            self.bus.send(self.pcwproto.encode(name, signals or {}, c), timeout=1.0)
        return c

    def _heartbeat(self) -> None:
        while not self._stop.wait(0.05):
            self._send("HostHeartbeat")

    def _listen(self) -> None:
        status_id = self.pcwproto.message("CtrlStatus").frame_id
        pose_id = self.pcwproto.message("CtrlPose").frame_id
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.1)
            if msg is None or msg.arbitration_id not in (status_id, pose_id):
                continue
            fr = self.pcwproto.decode(msg)
            with self._new:
                self.latest[fr.name] = (self.latest.get(fr.name, (0, None))[0] + 1, fr)
                self._new.notify_all()

    def wait(self, pred, seconds: float, what: str):
        """Wait for a CtrlStatus newer than now that satisfies `pred`; HostError naming `what`."""
        deadline = time.monotonic() + seconds * self.slowdown
        with self._new:
            seen = self.latest.get("CtrlStatus", (0, None))[0]
            while True:
                n, st = self.latest.get("CtrlStatus", (0, None))
                if n > seen:
                    seen = n
                    if pred(st):
                        return st
                left = deadline - time.monotonic()
                if left <= 0:
                    last = "none" if st is None else (f"State {st['State']} GoalStatus "
                                                     f"{st['GoalStatus']} FaultCode {st['FaultCode']}")
                    raise HostError(f"{what}: not within {seconds * self.slowdown:g} s (last "
                                    f"CtrlStatus: {last})")
                self._new.wait(min(left, 0.2))

    def move(self, goal: tuple[float, float, float], scheme: str = "MIFDC",
             move_timeout_s: float = 30.0) -> str:
        threads = [threading.Thread(target=f, daemon=True) for f in (self._heartbeat, self._listen)]
        for t in threads:
            t.start()
        try:
            self.wait(lambda st: st["State"] == "IDLE", 2.0, "controller IDLE")
            time.sleep(0.15)  # three heartbeats out before commanding (pcwproto README)
            flags = {"Scheme": scheme, "Compensation": 1, "TorqueLimits": 1}
            self._send("HostCommand", {"Command": "NOP", **flags})
            # CiA 402 drives are configured by the controller after its boot: ENABLE is refused
            # (NOT_ALLOWED) until they report ready, so it is repeated a few times.
            for attempt in range(self.enable_tries):
                self._send("HostCommand", {"Command": "ENABLE", **flags})
                try:
                    st = self.wait(lambda st: st["State"] in ("ENABLED", "FAULT", "ESTOP"),
                                   2.0 if self.enable_tries == 1 else 0.3, "ENABLED")
                    break
                except HostError:
                    if attempt + 1 == self.enable_tries:
                        raise
            if st["State"] != "ENABLED":
                raise HostError(f"ENABLE failed: {st['State']} {st['FaultCode']}")
            counter = self._send("HostMoveGoal", {"X": goal[0], "Y": goal[1], "Theta": goal[2],
                                                  "Duration": 0.0},
                                 counter=(int(st["GoalCounter"]) + 1) % 16)
            st = self.wait(lambda st: (int(st["GoalCounter"]) == counter
                                       and st["GoalStatus"] in DONE_STATES)
                           or st["State"] in ("FAULT", "ESTOP"), move_timeout_s, "move DONE")
            self.log.append(f"goal {goal}: {st['GoalStatus']}, state {st['State']}")
            if st["GoalStatus"] != "DONE":
                raise HostError(f"move failed: GoalStatus {st['GoalStatus']}, State {st['State']}, "
                                f"FaultCode {st['FaultCode']}")
            self._send("HostCommand", {"Command": "DISABLE", **flags})
            self.wait(lambda st: st["State"] == "IDLE", 2.0, "IDLE after DISABLE")
            return "DONE"
        finally:
            self._stop.set()
            for t in threads:
                t.join(timeout=2.0)


# ----- the orchestrated run -----------------------------------------------------------------

class ChildProcess:
    """A child process whose stderr lines are collected (`lines`); `wait_line` waits for one.
    Also the HIL tests' handle on pcw-fw (tests/hil/fwharness.py)."""

    def __init__(self, cmd: list[str], name: str) -> None:
        self.name = name
        self.lines: list[str] = []
        self._cv = threading.Condition()
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True, bufsize=1)
        threading.Thread(target=self._read, name=f"{name} stderr", daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            with self._cv:
                self.lines.append(line.rstrip("\n"))
                self._cv.notify_all()

    def wait_line(self, text: str, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        with self._cv:
            while not any(text in ln for ln in self.lines):
                left = deadline - time.monotonic()
                if left <= 0 or self.proc.poll() is not None:
                    return any(text in ln for ln in self.lines)
                self._cv.wait(min(left, 0.1))
        return True

    def stop(self, timeout: float, sig: int = signal.SIGTERM) -> int:
        """Signal the process (SIGKILL after `timeout` s) and wait; returns its exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def log(self, prefix: bool = True) -> str:
        with self._cv:
            return "\n".join(f"{self.name}: {ln}" if prefix else ln for ln in self.lines)


def run_hil(channel: str, goal: tuple[float, float, float], *, scheme: str = "MIFDC",
            fw: Path = DEFAULT_FW, record: Path, slowdown: float = 1.0,
            substeps: int = SUBSTEPS, mu: float = 0.6, host: str = "scenario",
            drive_channel: str | None = None) -> dict[str, Any]:
    """pcw-fw + plant process + the host; returns the plant's record plus the outcome.

    `host`: "scenario" (ScenarioHost in this process) or "pcwtool" (`pcwtool move` as a process;
    it expects a CtrlStatus within 1 s of wall time, so it needs the simulation to run at 1/20 of
    real time or faster: fine natively, not in the loaded TCG VM). `slowdown` stretches every
    wall-clock timeout (20 in the VM). `drive_channel`: CiA 402 drives on this second bus
    (pcw-fw --drive-can, the plant's drives as canopen slaves there).
    """
    t0 = time.monotonic()
    drive_args = ["--drive-can", drive_channel] if drive_channel else []
    fw_proc = ChildProcess([str(fw), "--can", channel, *drive_args, "--lockstep"], "pcw-fw")
    plant = None
    try:
        if not fw_proc.wait_line("pcw-fw: ready", 2.0 * slowdown):
            raise RuntimeError("pcw-fw did not start:\n" + fw_proc.log())
        plant = ChildProcess([sys.executable, "-m", "pcwsim.hil", "plant", "--channel", channel,
                       "--record", str(record), "--substeps", str(substeps), "--mu", str(mu),
                       "--tick-timeout", f"{0.5 * slowdown:g}",
                       *(["--drive-channel", drive_channel] if drive_channel else [])], "plant")
        # Python start-up of the plant (numpy, cantools) is the slow part in the VM.
        if not plant.wait_line("ticking", 10.0 * slowdown):
            raise RuntimeError("the plant process did not start:\n" + plant.log())
        if host == "pcwtool":
            tool = [str(Path(sys.executable).parent / "pcwtool"), "move", *(f"{v:g}" for v in goal),
                    "--scheme", scheme, "--quiet", "--interface", "socketcan", "--channel", channel,
                    "--timeout", f"{2.0 * slowdown:g}", "--info-timeout", f"{2.5 * slowdown:g}",
                    "--move-timeout", f"{30.0 * slowdown:g}"]
            done = subprocess.run(tool, capture_output=True, text=True, timeout=120.0 * slowdown)
            host_rc, host_out = done.returncode, done.stdout + done.stderr
        else:
            import can

            with can.Bus(interface="socketcan", channel=channel) as bus:
                runner = ScenarioHost(bus, slowdown, enable_tries=10 if drive_channel else 1)
                try:
                    runner.move(goal, scheme)
                    host_rc, host_out = 0, "\n".join(runner.log)
                except HostError as exc:
                    host_rc, host_out = 2, "\n".join([*runner.log, str(exc)])
    finally:
        plant_rc = plant.stop(5.0 * slowdown) if plant is not None else None
        fw_rc = fw_proc.stop(2.0 * slowdown)
    rec = json.loads(Path(record).read_text()) if Path(record).is_file() else {}
    rec.update({
        "mode": "hil", "goal": list(goal), "scheme": scheme, "substeps": substeps, "mu": mu,
        "host": host, "host_rc": host_rc, "drives": "cia402" if drive_channel else "native", "host_out": host_out[-2000:],
        "plant_rc": plant_rc, "fw_rc": fw_rc, "fw_log": fw_proc.log()[-2000:],
        "plant_log": plant.log()[-2000:] if plant is not None else "",
        "total_wall_s": round(time.monotonic() - t0, 2),
    })
    rec.update(summarise(rec))
    Path(record).write_text(json.dumps(rec))
    return rec


def run_sil(goal: tuple[float, float, float], *, scheme: str = "MIFDC",
            substeps: int = SUBSTEPS, mu: float = 0.6, timeout_s: float = 30.0) -> dict[str, Any]:
    """The same move in SIL (pcwsim.sil), in the order pcwtool move uses: ENABLE, wait ENABLED,
    HostMoveGoal, wait DONE, DISABLE; recorded like the HIL plant process records."""
    from pcwsim.plant import PlantParams
    from pcwsim.sil import SilRunner

    t0 = time.monotonic()
    r = SilRunner(PlantParams(mu=mu), substeps=substeps)
    telemetry: dict[str, list] = {n: [] for n in RECORDED}
    truth: list[list[float]] = []
    goal_ticks: list[int] = []

    def cycle() -> None:
        before = {n: len(r.rec.telemetry.get(n, [])) for n in RECORDED}
        tick = r.tick
        r.cycle()
        for n in RECORDED:
            for _, sig in r.rec.telemetry.get(n, [])[before[n]:]:
                telemetry[n].append([tick, {k: (str(v) if hasattr(v, "name") else float(v))
                                            for k, v in sig.items()}])
        x, y, th = (float(v) for v in r.plant.pose)
        truth.append([round(r.tick * PERIOD_S, 6), x, y, th])

    def status(name: str) -> str | None:
        st = telemetry["CtrlStatus"]
        return st[-1][1][name] if st else None

    def until(pred, seconds: float) -> None:
        for _ in range(int(seconds / PERIOD_S)):
            if pred():
                return
            cycle()
        raise TimeoutError("SIL run did not reach its state")

    until(lambda: status("State") == "IDLE", 1.0)
    r.command("ENABLE", scheme, True, True)
    until(lambda: status("State") == "ENABLED", 1.0)
    goal_ticks.append(r.tick)
    r.move_goal(*goal)
    cycle()
    until(lambda: status("GoalStatus") in DONE_STATES, timeout_s)
    r.command("DISABLE", scheme, True, True)
    until(lambda: status("State") == "IDLE", 1.0)
    rec = {"mode": "sil", "period_s": PERIOD_S, "ticks": r.tick, "goal_ticks": goal_ticks,
           "telemetry": telemetry, "truth": truth, "goal": list(goal), "scheme": scheme,
           "substeps": substeps, "mu": mu, "total_wall_s": round(time.monotonic() - t0, 2)}
    rec.update(summarise(rec))
    return rec


# ----- results ------------------------------------------------------------------------------

def motion_onset(truth: list[list[float]], eps: float = 1e-4) -> int | None:
    """Index of the first truth sample more than `eps` m from the start pose."""
    if not truth:
        return None
    x0, y0 = truth[0][1], truth[0][2]
    for i, (_, x, y, _) in enumerate(truth):
        if (x - x0) ** 2 + (y - y0) ** 2 > eps * eps:
            return i
    return None


def summarise(rec: dict[str, Any]) -> dict[str, Any]:
    """Outcome of one run: goal status, final poses (firmware odometry and plant truth)."""
    statuses = [s for _, s in rec.get("telemetry", {}).get("CtrlStatus", [])]
    poses = rec.get("telemetry", {}).get("CtrlPose", [])
    truth = rec.get("truth", [])
    goal = rec.get("goal", [0.0, 0.0, 0.0])
    goal_status = [s["GoalStatus"] for s in statuses]
    out: dict[str, Any] = {
        "reached_done": "DONE" in goal_status,
        "goal_status_last": goal_status[-1] if goal_status else None,
        "faults": sorted({s["FaultCode"] for s in statuses} - {"NONE"}),
        "moving_status_count": sum(1 for s in statuses if s["State"] == "MOVING"),
    }
    if poses:
        p = poses[-1][1]
        out["final_odom"] = [p["X"], p["Y"], p["Theta"]]
        out["final_odom_err_m"] = ((p["X"] - goal[0]) ** 2 + (p["Y"] - goal[1]) ** 2) ** 0.5
    if truth:
        x, y, th = truth[-1][1:]
        out["final_truth"] = [x, y, th]
        out["final_truth_err_m"] = ((x - goal[0]) ** 2 + (y - goal[1]) ** 2) ** 0.5
        out["motion_onset_tick"] = motion_onset(truth)
    return out


def _transitions(rec: dict[str, Any]) -> list[tuple[str, str]]:
    """The sequence of distinct (State, GoalStatus) pairs in the CtrlStatus stream."""
    out: list[tuple[str, str]] = []
    for _, st in rec["telemetry"]["CtrlStatus"]:
        pair = (st["State"], st["GoalStatus"])
        if not out or out[-1] != pair:
            out.append(pair)
    return out


def compare(hil: dict[str, Any], sil: dict[str, Any]) -> dict[str, Any]:
    """HIL against SIL, aligned on the plant's motion onset (the host's commands land on
    different ticks in the two runs):
    - the plant's pose over the move (ground truth, every tick);
    - the firmware's CtrlPose telemetry, sample by sample where both runs sent one at the same
      aligned tick (+-1: frames are attributed to the tick they arrive in);
    - the final poses, and the CtrlStatus (State, GoalStatus) sequence from ENABLED on."""
    hi, si = motion_onset(hil["truth"]), motion_onset(sil["truth"])
    if hi is None or si is None:
        raise ValueError("one of the runs never moved")
    n = min(len(hil["truth"]) - hi, len(sil["truth"]) - si)
    dpos = dth = 0.0
    for k in range(n):
        _, xh, yh, th_h = hil["truth"][hi + k]
        _, xs, ys, th_s = sil["truth"][si + k]
        dpos = max(dpos, ((xh - xs) ** 2 + (yh - ys) ** 2) ** 0.5)
        dth = max(dth, abs(th_h - th_s))
    offset = hi - si
    # CtrlPose goes out every 10th tick at a phase fixed at boot, so the two runs' samples need
    # not fall on the same aligned tick: compare each HIL sample with the SIL series interpolated
    # at that tick (on this smooth move the interpolation error is below 0.1 mm). A frame is
    # attributed to the tick it arrives in, which in the VM lags by up to two ticks: the best of
    # lags -2..+2 is taken per sample (a tick at the move's 0.3 m/s is 0.6 mm).
    sil_series = sorted(sil["telemetry"]["CtrlPose"], key=lambda tp: tp[0])
    st = [t for t, _ in sil_series]

    def sil_odom_at(s_t: float) -> tuple[float, float] | None:
        j = bisect.bisect_left(st, s_t)
        if j == 0 or j >= len(st):
            return None  # outside the SIL record
        (ta, qa), (tb, qb) = sil_series[j - 1], sil_series[j]
        w = 1.0 if tb == ta else (s_t - ta) / (tb - ta)
        return qa["X"] + w * (qb["X"] - qa["X"]), qa["Y"] + w * (qb["Y"] - qa["Y"])

    matched, dodom = 0, 0.0
    for t, p in hil["telemetry"]["CtrlPose"]:
        if t < hi - 50:
            continue  # at rest before the move: nothing to compare
        errs = [((p["X"] - q[0]) ** 2 + (p["Y"] - q[1]) ** 2) ** 0.5
                for q in (sil_odom_at(t - offset + d) for d in (-2, -1, 0, 1, 2)) if q is not None]
        if not errs:
            continue
        matched += 1
        dodom = max(dodom, min(errs))

    def from_enabled(seq):
        """From ENABLED to the first DONE: the host's DISABLE after it is not part of the move
        (and the HIL record may stop before its status arrives)."""
        seq = seq[next((i for i, (s, _) in enumerate(seq) if s == "ENABLED"), 0):]
        end = next((i for i, (_, g) in enumerate(seq) if g == "DONE"), len(seq) - 1)
        return seq[:end + 1]

    seq_h, seq_s = from_enabled(_transitions(hil)), from_enabled(_transitions(sil))
    fo_h, fo_s = hil.get("final_odom"), sil.get("final_odom")
    return {
        "aligned_samples": n,
        "max_truth_pos_diff_m": dpos,
        "max_truth_theta_diff_rad": dth,
        "odom_samples_matched": matched,
        "max_odom_pos_diff_m": dodom if matched else float("inf"),
        "final_truth_diff_m": float(sum((a - b) ** 2 for a, b in
                                        zip(hil["final_truth"][:2], sil["final_truth"][:2])) ** 0.5),
        "final_odom_diff_m": float(sum((a - b) ** 2 for a, b in zip(fo_h[:2], fo_s[:2])) ** 0.5)
        if fo_h and fo_s else float("inf"),
        "moving_status_count_diff": abs(hil["moving_status_count"] - sil["moving_status_count"]),
        "status_sequence_equal": seq_h == seq_s,
        "status_sequence_hil": [f"{a}/{b}" for a, b in seq_h],
    }


# Tolerances of a HIL-vs-SIL comparison. The two runs are the same firmware sources and flags
# (pcw-fw and libpcw_sil.so), the same plant and the same order of frames in a cycle; what differs
# is the tick on which the real-time host's frames land, which the alignment on motion onset
# removes while the robot is at rest. So the runs should agree to rounding; 1 mm / 1 mrad (five
# CtrlPose LSBs) leaves room for a reordering of float operations between the two builds and
# still catches a lost or late frame (a tick late at the move's 0.3 m/s is 0.6 mm per tick, and it
# accumulates). Measured in the VM: 2.2e-6 m.
TOLERANCES = {"max_truth_pos_diff_m": 0.001, "max_truth_theta_diff_rad": 0.001,
              "max_odom_pos_diff_m": 0.001, "final_truth_diff_m": 0.001,
              "final_odom_diff_m": 0.001, "moving_status_count_diff": 1}
GOAL_TOLERANCE_M = 0.01


def check(hil: dict[str, Any], sil: dict[str, Any] | None) -> list[str]:
    """Failures of a HIL run (and of its comparison with SIL), as messages; [] = passed."""
    bad = []
    if hil.get("host_rc") != 0:
        bad.append(f"the host ({hil.get('host')}) failed ({hil.get('host_rc')}): "
                   f"{hil.get('host_out', '')}")
    if not hil.get("reached_done"):
        bad.append(f"GoalStatus DONE never seen (last {hil.get('goal_status_last')})")
    if hil.get("faults"):
        bad.append(f"faults during the run: {hil['faults']}")
    for key in ("final_truth_err_m", "final_odom_err_m"):
        if not hil.get(key, 1e9) <= GOAL_TOLERANCE_M:
            bad.append(f"{key} = {hil.get(key)} > {GOAL_TOLERANCE_M} m")
    if hil.get("decode_errors"):
        bad.append(f"{hil['decode_errors']} telemetry frames failed to decode")
    if sil is not None:
        diff = compare(hil, sil)
        for key, tol in TOLERANCES.items():
            if not diff[key] <= tol:
                bad.append(f"HIL vs SIL: {key} = {diff[key]:.4g} > {tol}")
        if diff["odom_samples_matched"] < 10:
            bad.append(f"HIL vs SIL: only {diff['odom_samples_matched']} CtrlPose samples matched")
        if not diff["status_sequence_equal"]:
            bad.append(f"HIL vs SIL: CtrlStatus sequences differ: HIL {diff['status_sequence_hil']}")
    return bad


def _print_summary(rec: dict[str, Any]) -> None:
    keys = ("mode", "goal", "reached_done", "goal_status_last", "faults", "final_truth",
            "final_truth_err_m", "final_odom", "final_odom_err_m", "ticks", "wall_s",
            "total_wall_s")
    for k in keys:
        if k in rec:
            print(f"  {k:18s} {rec[k]}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m pcwsim.hil",
        description="HIL over SocketCAN: pcw-fw, the plant (as the four drives) and the host "
                    "(pcwtool) as separate processes on one bus, in lockstep.")
    sub = ap.add_subparsers(dest="cmd", required=True)

    p = sub.add_parser("plant", help="the plant as the four drives and the lockstep master")
    p.add_argument("--channel", default="vcan0", help="SocketCAN interface (default vcan0)")
    p.add_argument("--record", required=True, help="JSON record written at exit")
    p.add_argument("--substeps", type=int, default=SUBSTEPS, help="plant steps per 2 ms cycle")
    p.add_argument("--mu", type=float, default=0.6, help="friction coefficient")
    p.add_argument("--rt-factor", type=float, default=1.0,
                   help="never faster than this times real time (0: as fast as possible)")
    p.add_argument("--tick-timeout", type=float, default=5.0,
                   help="seconds to wait for the firmware's DriveCmd34 after a SimTick")
    p.add_argument("--max-ticks", type=int, default=None, help="stop after this many cycles")
    p.add_argument("--drive-channel", default=None,
                   help="CiA 402 drives (canopen slaves) on this second interface, e.g. vcan1")

    def add_move(q: argparse.ArgumentParser) -> None:
        q.add_argument("--goal", type=float, nargs=3, default=(0.2, 0.1, 0.0),
                       metavar=("X", "Y", "THETA"), help="goal in the odometry frame (m, m, rad)")
        q.add_argument("--scheme", default="MIFDC", choices=("MTN", "MIFDC", "MIFDC_EQ28"))
        q.add_argument("--substeps", type=int, default=SUBSTEPS, help="plant steps per 2 ms cycle")
        q.add_argument("--mu", type=float, default=0.6, help="friction coefficient")
        q.add_argument("--out", required=True, help="JSON record of the run")

    r = sub.add_parser("run", help="pcw-fw + plant process + the host (scenario runner or pcwtool move); checks the goal")
    add_move(r)
    r.add_argument("--channel", default="vcan0", help="SocketCAN interface (default vcan0)")
    r.add_argument("--fw", default=str(DEFAULT_FW), help="the pcw-fw binary")
    r.add_argument("--drive-channel", default=None,
                   help="CiA 402 drives on this second interface (pcw-fw --drive-can), e.g. vcan1")
    r.add_argument("--host", choices=("scenario", "pcwtool"), default="scenario",
                   help="who commands the move: the scenario runner here (default; its timeouts "
                        "scale with --slowdown) or `pcwtool move` (needs the simulation at 1/20 "
                        "of real time or faster)")
    r.add_argument("--sil", help="a SIL record (python -m pcwsim.hil sil) to compare with")
    r.add_argument("--slowdown", type=float,
                   default=float(os.environ.get("PCW_HIL_SLOWDOWN",
                                                "20" if os.environ.get("PCW_HIL_MODE") == "vm" else "2")),
                   help="stretch wall-clock timeouts (default 20 in the VM, 2 otherwise)")

    s = sub.add_parser("sil", help="the same move in SIL, recorded the same way")
    add_move(s)

    c = sub.add_parser("compare", help="check a HIL record against a SIL record")
    c.add_argument("hil")
    c.add_argument("sil")

    args = ap.parse_args(argv)
    if args.cmd == "plant":
        return plant_main(args)
    if args.cmd == "sil":
        rec = run_sil(tuple(args.goal), scheme=args.scheme, substeps=args.substeps, mu=args.mu)
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(rec))
        print(f"SIL move written to {args.out}")
        _print_summary(rec)
        return 0
    if args.cmd == "run":
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        rec = run_hil(args.channel, tuple(args.goal), scheme=args.scheme, fw=Path(args.fw),
                      record=Path(args.out), slowdown=args.slowdown, substeps=args.substeps,
                      mu=args.mu, host=args.host, drive_channel=args.drive_channel)
        sil = json.loads(Path(args.sil).read_text()) if args.sil else None
        print(f"HIL move written to {args.out}")
        _print_summary(rec)
        if sil is not None:
            for k, v in compare(rec, sil).items():
                print(f"  vs SIL {k:26s} {v:.4g}" if isinstance(v, float) else f"  vs SIL {k:26s} {v}")
            print(f"  tolerances {TOLERANCES}")
        bad = check(rec, sil)
        for msg in bad:
            print(f"FAILED: {msg}", file=sys.stderr)
        if bad:
            print(rec.get("fw_log", ""), rec.get("plant_log", ""), sep="\n", file=sys.stderr)
        return 1 if bad else 0
    hil = json.loads(Path(args.hil).read_text())
    sil = json.loads(Path(args.sil).read_text())
    for k, v in compare(hil, sil).items():
        print(f"{k:28s} {v}")
    bad = check(hil, sil)
    for msg in bad:
        print(f"FAILED: {msg}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
