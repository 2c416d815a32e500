"""pcwsim serve: one simulated robot for many processes, behind the socketcand protocol.

    pcwsim serve                              # 127.0.0.1:29536, channel pcw0, real time
    pcwtool status -i socketcand              # every pcwtool call joins the same robot
    pcwtool param set app_stop_settle 300 -i socketcand; pcwtool param get app_stop_settle -i socketcand
    cantools monitor protocol/pcw.dbc -i socketcand -c pcw0 --bus-kwargs host=127.0.0.1 port=29536
    python -m can.viewer -i socketcand -c pcw0 --bus-kwargs host=127.0.0.1 port=29536
    python -m can.logger -i socketcand -c pcw0 --bus-kwargs host=127.0.0.1 port=29536 -f run.blf
    can.Bus(interface="socketcand", host="127.0.0.1", port=29536, channel="pcw0")   # any script

`pcwtool -i pcwsim` boots a robot inside each command; this server keeps one robot (the SIL
firmware and the plant, paced in real time) for as long as it runs, so a parameter set by one
process is read by the next and a move's end pose is where the next command starts.

The wire protocol is socketcand's (linux-can/socketcand, doc/protocol.md), as python-can's
`socketcand` interface speaks it:
- the server greets with `< hi >`; `< open pcw0 >` is answered `< ok >` (another bus name:
  `< error could not open bus >` and the connection is closed); the session is then in BCM mode,
  where `< rawmode >` (answered `< ok >`) switches to raw mode, the mode python-can uses;
- in raw mode every frame on the bus comes as `< frame ID SECONDS.MICROS DATA >`: ID three
  upper-case hex digits (eight for an extended ID), DATA upper-case hex without spaces;
- `< send ID DLC B0 B1 ... >` (hex bytes with spaces; an eight-digit ID is extended) puts a
  frame on the bus: the robot receives it and so does every other raw-mode client, but not the
  sender itself, as a SocketCAN raw socket without CAN_RAW_RECV_OWN_MSGS; a malformed send is
  ignored (counted), as socketcand does; `< echo >` is echoed; another command is answered
  `< error unknown command >`. The BCM mode's cyclic jobs and subscriptions (add, update,
  delete, subscribe, filter) are not offered: use raw mode.
- python-can reads `< ok >` of rawmode with one recv() and compares it whole, so frames start
  `rawmode_holdoff_s` after that answer (a frame in the same TCP segment would break its
  handshake); from then on each element is right-aligned in a 64-byte slot (leading spaces,
  which every socketcand parser skips), written in pieces of at most 1024 bytes, so that
  python-can's 1024-byte reads end on element boundaries (it logs a warning for every frame cut
  in two, into cantools monitor's screen too).
Timestamps are the robot's clock (`bus_time()` of the engine: the simulated instant on the
wall-clock scale), for the robot's frames and the clients' alike, so a log keeps one time base.

The engine behind the server is any python-can bus (`BusABC`): by default `pcwsim`'s, the SIL
firmware and the plant (in C by default, `-E plant_backend=python` for the oracle) in a paced
thread; a compiled lockstep loop can replace it as another python-can interface (`--engine`). Optional attributes it may offer, used for reports:
`bus_time()`, `sim_time`, `lag_s`, `behind_s`, `lag_resets`, `realtime_factor`.

Loopback only by default: the simulated robot accepts commands from whoever connects.
"""
from __future__ import annotations

import collections
import socket
import sys
import threading
import time
from typing import Any, Callable

import can

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 29536        # socketcand's default port
DEFAULT_CHANNEL = "pcw0"
RAWMODE_HOLDOFF_S = 0.25
MAX_QUEUED_FRAMES = 50_000  # per client (a few minutes of the robot's telemetry): then dropped
MAX_COMMAND_CHARS = 200     # a command longer than this without '>' is garbage
# python-can's client reads 1024 bytes at a time and logs a warning whenever a read ends inside
# an element (a frame cut in two, which it then handles). In raw mode every element is therefore
# right-aligned in a 64-byte slot (leading spaces: every socketcand parser skips to '<') and
# written in pieces of at most 1024 bytes, so each read ends on an element's '>'.
SLOT_BYTES = 64
CHUNK_BYTES = 1024


def frame_text(msg: can.Message) -> str | None:
    """A bus frame in socketcand's raw-mode syntax, or None for what socketcand does not send
    (remote frames, CAN FD)."""
    stamp = f"{float(msg.timestamp or 0.0):.6f}"
    if msg.is_error_frame:
        return f"< error {msg.arbitration_id & 0x1FFFFFFF:03X} {stamp} >"
    if msg.is_remote_frame or msg.is_fd or len(msg.data) > 8:
        return None
    ident = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
    return f"< frame {ident} {stamp} {bytes(msg.data).hex().upper()} >"


def parse_send(command: str) -> can.Message | None:
    """`< send ID DLC B0 .. >` as a Message (timestamp 0), or None if malformed."""
    parts = command[1:-1].split()
    if len(parts) < 3 or parts[0] != "send":
        return None
    try:
        ident = int(parts[1], 16)
        dlc = int(parts[2], 16)
        data = bytes(int(b, 16) for b in parts[3:])
    except ValueError:
        return None
    extended = len(parts[1]) == 8
    if dlc > 8 or len(data) != dlc or ident > (0x1FFFFFFF if extended else 0x7FF):
        return None
    return can.Message(arbitration_id=ident, is_extended_id=extended, data=data, dlc=dlc)


def slotted(text: str) -> str:
    """``text`` right-aligned in a whole number of SLOT_BYTES slots."""
    return " " * (-len(text) % SLOT_BYTES) + text


def _chunks(texts: list[str], size: int = CHUNK_BYTES):
    """Whole elements joined into pieces of at most ``size`` bytes (one element may exceed it)."""
    piece: list[str] = []
    n = 0
    for t in texts:
        if piece and n + len(t) > size:
            yield "".join(piece).encode("ascii")
            piece, n = [], 0
        piece.append(t)
        n += len(t)
    if piece:
        yield "".join(piece).encode("ascii")


class _Client:
    """One TCP connection: a reader thread (commands) and a writer thread (a bounded queue)."""

    def __init__(self, server: SocketcandServer, sock: socket.socket, peer: Any, number: int):
        self.server, self.sock, self.peer, self.number = server, sock, peer, number
        self.mode = "nobus"
        self.raw_from = float("inf")  # monotonic time from which frames are forwarded
        self.out: collections.deque[str] = collections.deque()
        self.cv = threading.Condition()
        self.closed = False
        self.dropped = False
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.reader = threading.Thread(target=self._read, name=f"socketcand-rx-{number}", daemon=True)
        self.writer = threading.Thread(target=self._write, name=f"socketcand-tx-{number}", daemon=True)

    def start(self) -> None:
        self.put("< hi >")
        self.writer.start()
        self.reader.start()

    # -- out --
    def put(self, text: str) -> None:
        with self.cv:
            if self.closed:
                return
            if len(self.out) >= MAX_QUEUED_FRAMES:
                self.dropped = True
                self.closed = True
            else:
                self.out.append(text)
            self.cv.notify()
        if self.dropped:
            self.server.log(f"client {self.number} ({self.peer}) does not read its frames: "
                            "disconnected")
            self._shutdown_socket()

    def frame(self, text: str) -> None:
        """A bus frame, already slotted: sent in raw mode after the hold-off."""
        if self.mode == "raw" and time.monotonic() >= self.raw_from:
            self.put(text)

    def reply(self, text: str) -> None:
        """An answer to a command: slotted in raw mode (the switch to raw mode is answered
        before it, as python-can expects: a bare '< ok >')."""
        self.put(slotted(text) if self.mode == "raw" else text)

    def _write(self) -> None:
        try:
            while True:
                with self.cv:
                    while not self.out and not self.closed:
                        self.cv.wait()
                    if self.closed and not self.out:
                        return
                    batch = list(self.out)
                    self.out.clear()
                for chunk in _chunks(batch):
                    self.sock.sendall(chunk)
        except OSError:
            pass
        finally:
            self.close()

    # -- in --
    def _read(self) -> None:
        buf = ""
        try:
            while not self.closed:
                data = self.sock.recv(4096)
                if not data:
                    break
                buf += data.decode("ascii", errors="replace")
                while True:
                    start = buf.find("<")
                    if start < 0:
                        buf = ""
                        break
                    end = buf.find(">", start)
                    if end < 0:
                        buf = buf[start:] if len(buf) - start <= MAX_COMMAND_CHARS else ""
                        break
                    command, buf = buf[start:end + 1], buf[end + 1:]
                    if not self._command(" ".join(command.split())):
                        return
        except OSError:
            pass
        finally:
            self.close()

    def _command(self, command: str) -> bool:
        """Act on one `< ... >` element; False ends the session."""
        srv = self.server
        if self.mode == "nobus":
            words = command[1:-1].split()
            if len(words) == 2 and words[0] == "open":
                if words[1] != srv.channel:
                    self.put("< error could not open bus >")
                    self.close(flush=True)
                    return False
                self.mode = "bcm"
                self.put("< ok >")
            elif len(words) >= 2 and words[1] in ("B", "C"):  # bit timing, control mode
                if words[0] != srv.channel:
                    self.put("< error could not open bus >")
                    self.close(flush=True)
                    return False
                self.put("< ok >")  # nothing to configure on a simulated bus
            else:
                self.put("< error unknown command >")
            return True
        if command == "< echo >":
            self.reply(command)
        elif command == "< rawmode >":
            self.reply("< ok >")
            if self.mode != "raw":
                self.raw_from = time.monotonic() + srv.rawmode_holdoff_s
            self.mode = "raw"
        elif command == "< bcmmode >":
            self.reply("< ok >")
            self.mode = "bcm"
            self.raw_from = float("inf")
        elif command.startswith("< send "):
            msg = parse_send(command)
            if msg is None:
                srv.count("bad_commands")
                srv.log(f"client {self.number}: malformed {command!r} ignored", verbose=True)
            else:
                srv.from_client(self, msg)
        elif self.mode == "bcm" and command[1:-1].split()[:1] in (
                ["add"], ["update"], ["delete"], ["subscribe"], ["unsubscribe"], ["filter"],
                ["muxfilter"], ["controlmode"], ["isotpmode"]):
            self.reply("< error not offered by pcwsim serve, use rawmode >")
        else:
            srv.count("bad_commands")
            self.reply("< error unknown command >")
        return True

    def _shutdown_socket(self) -> None:
        try:
            self.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass

    def close(self, flush: bool = False) -> None:
        """Close; with flush, what is queued is sent first (the error before a disconnect)."""
        with self.cv:
            self.closed = True
            self.cv.notify_all()
        if flush and threading.current_thread() is not self.writer:
            self.writer.join(timeout=2.0)  # it sends what is queued, then returns
        self._shutdown_socket()
        try:
            self.sock.close()
        except OSError:
            pass
        self.server.forget(self)


class SocketcandServer:
    """socketcand's protocol in front of one python-can bus, the engine (see the module doc)."""

    def __init__(self, engine: can.BusABC, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 channel: str = DEFAULT_CHANNEL, *, rawmode_holdoff_s: float = RAWMODE_HOLDOFF_S,
                 log: Callable[..., None] | None = None, verbose: bool = False) -> None:
        self.engine = engine
        self.channel = channel
        self.rawmode_holdoff_s = float(rawmode_holdoff_s)
        self.verbose = verbose
        self._log = log if log is not None else self._stderr
        self._listener = socket.create_server((host, port), reuse_port=False)
        self._listener.settimeout(0.2)
        self.address = self._listener.getsockname()[:2]
        self._clients: dict[int, _Client] = {}
        self._lock = threading.Lock()
        self._engine_lock = threading.Lock()
        self._stop = threading.Event()
        self._stats = collections.Counter()
        self.error: BaseException | None = None
        self._threads = [threading.Thread(target=self._accept, name="socketcand-accept", daemon=True),
                         threading.Thread(target=self._pump, name="socketcand-engine", daemon=True)]

    @staticmethod
    def _stderr(text: str, verbose: bool = False) -> None:
        print(f"pcwsim serve: {text}", file=sys.stderr, flush=True)

    def log(self, text: str, verbose: bool = False) -> None:
        if verbose and not self.verbose:
            return
        self._log(text)

    @property
    def port(self) -> int:
        return int(self.address[1])

    def count(self, key: str, n: int = 1) -> None:
        with self._lock:
            self._stats[key] += n

    def stats(self) -> dict:
        with self._lock:
            out = dict(self._stats)
            out["clients_now"] = len(self._clients)
        out.setdefault("bad_commands", 0)
        return out

    def start(self) -> SocketcandServer:
        for t in self._threads:
            t.start()
        return self

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the server stops (shutdown, or the engine failed); True if it stopped."""
        return self._stop.wait(timeout)

    def shutdown(self) -> None:
        self._stop.set()
        for t in self._threads:
            if t.is_alive() and t is not threading.current_thread():
                t.join(timeout=2.0)
        try:
            self._listener.close()
        except OSError:
            pass
        with self._lock:
            clients = list(self._clients.values())
        for c in clients:
            c.close()

    # -- threads --
    def _accept(self) -> None:
        number = 0
        while not self._stop.is_set():
            try:
                sock, peer = self._listener.accept()
            except socket.timeout:
                continue
            except OSError:
                if not self._stop.is_set():
                    self._stop.set()
                return
            number += 1
            client = _Client(self, sock, f"{peer[0]}:{peer[1]}", number)
            with self._lock:
                self._clients[number] = client
                self._stats["clients"] += 1
            self.log(f"client {number} connected from {client.peer}", verbose=True)
            client.start()

    def _pump(self) -> None:
        """The engine's frames to every raw-mode client."""
        try:
            while not self._stop.is_set():
                msg = self.engine.recv(0.1)
                if msg is None:
                    continue
                self.count("from_engine")
                self._broadcast(msg, None)
        except Exception as exc:  # noqa: BLE001 - the simulation died: report, stop serving
            self.error = exc
            self._stop.set()

    def _broadcast(self, msg: can.Message, origin: _Client | None) -> None:
        text = frame_text(msg)
        if text is None:
            return
        text = slotted(text)
        with self._lock:
            clients = [c for c in self._clients.values() if c is not origin]
        for c in clients:
            c.frame(text)

    def from_client(self, client: _Client, msg: can.Message) -> None:
        """A client's frame: to the robot and to the other clients, stamped on the bus clock."""
        bus_time = getattr(self.engine, "bus_time", None)
        msg.timestamp = bus_time() if callable(bus_time) else time.time()
        try:
            with self._engine_lock:
                self.engine.send(msg)
        except can.CanError as exc:  # a dead simulation also ends the engine thread's recv
            self.log(f"client {client.number}: the engine refused a frame: {exc}")
            return
        self.count("from_clients")
        self._broadcast(msg, client)

    def forget(self, client: _Client) -> None:
        with self._lock:
            gone = self._clients.pop(client.number, None)
        if gone is not None:
            self.log(f"client {client.number} disconnected", verbose=True)


# -- the command line ---------------------------------------------------------------------------

class LagReport:
    """Says when the simulation falls behind real time, and when it keeps up again."""

    WINDOW_S = 2.0
    EVERY_S = 5.0

    def __init__(self, engine, log: Callable[[str], None]) -> None:
        self.engine, self.log = engine, log
        self.t0 = time.monotonic()
        self.sim0 = self._sim()
        self.last = (self.t0, self.sim0)
        self.behind = False
        self.reported = 0.0
        self.max_behind = 0.0

    def _sim(self) -> float:
        return float(getattr(self.engine, "sim_time", 0.0) or 0.0)

    def poll(self) -> None:
        now, sim = time.monotonic(), self._sim()
        factor = float(getattr(self.engine, "realtime_factor", 0.0) or 0.0)
        behind = float(getattr(self.engine, "behind_s", 0.0) or 0.0)
        self.max_behind = max(self.max_behind, behind)
        resets = int(getattr(self.engine, "lag_resets", 0) or 0)
        if now - self.last[0] < self.WINDOW_S:
            return
        achieved = (sim - self.last[1]) / (now - self.last[0])
        self.last = (now, sim)
        if not (factor > 0.0 and factor != float("inf")):
            return
        slow = achieved < 0.95 * factor
        if slow and (not self.behind or now - self.reported >= self.EVERY_S):
            extra = (f"; {resets} time(s) it gave a lag up rather than race to catch it up"
                     if resets else "")
            self.log(f"behind real time: {behind:.2f} s in all, the last {self.WINDOW_S:g} s "
                     f"ran at {achieved:.2f}x ({factor:g}x asked): the machine is too slow or "
                     f"too loaded{extra}")
            self.behind, self.reported = True, now
        elif not slow and self.behind:
            self.log(f"keeping up with real time again ({behind:.2f} s behind in all)")
            self.behind = False

    def summary(self) -> str:
        wall = time.monotonic() - self.t0
        sim = self._sim() - self.sim0
        return (f"simulated {sim:.1f} s in {wall:.1f} s of wall-clock time ({sim / max(wall, 1e-9):.2f}x), "
                f"at most {self.max_behind:.2f} s behind real time")


def _option(text: str) -> tuple[str, Any]:
    """KEY=VALUE, the value converted as python-can converts its own --bus-kwargs."""
    import argparse

    from can.util import cast_from_string

    key, sep, raw = text.partition("=")
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return key, cast_from_string(raw)


def add_subparser(subparsers) -> None:
    import argparse

    p = subparsers.add_parser(
        "serve", help="one simulated robot for many processes, behind the socketcand protocol",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run one simulated robot (the SIL firmware and the plant, paced in real time) "
        "behind the socketcand protocol, until Ctrl-C. Every python-can program joins the same "
        "robot with can.Bus(interface=\"socketcand\", host=HOST, port=PORT, channel=\"pcw0\"):\n\n"
        "  pcwtool status -i socketcand            (-O port=PORT when not 29536)\n"
        "  cantools monitor protocol/pcw.dbc -i socketcand -c pcw0 --bus-kwargs host=127.0.0.1 "
        "port=29536\n"
        "  python -m can.viewer -i socketcand -c pcw0 --bus-kwargs host=127.0.0.1 port=29536\n"
        "  python -m can.logger -i socketcand -c pcw0 --bus-kwargs host=127.0.0.1 port=29536 "
        "-f run.blf\n\n"
        "The robot keeps its state between commands (parameters, pose, faults). When the "
        "machine cannot keep the pace, the lag is reported here. Loopback only unless --host "
        "says otherwise.")
    p.add_argument("--host", default=DEFAULT_HOST,
                   help=f"address to listen on (default: {DEFAULT_HOST}, this machine only; "
                   "0.0.0.0 lets anyone who can reach it command the robot)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT,
                   help=f"TCP port (default: {DEFAULT_PORT}, socketcand's; 0 = any free port, "
                   "printed at start)")
    p.add_argument("--channel", default=DEFAULT_CHANNEL,
                   help=f"the bus name clients open (default: {DEFAULT_CHANNEL})")
    p.add_argument("--realtime-factor", type=float, default=1.0,
                   help="simulated seconds per wall-clock second (default: 1; above about 4 a "
                   "client's 50 ms heartbeat no longer meets the firmware's 250 ms host timeout)")
    p.add_argument("--max-lag", type=float, default=1.0, metavar="S",
                   help="when the simulation falls this far behind its pace, give the lag up "
                   "instead of running fast to catch it up (default: 1 s)")
    p.add_argument("--engine", default="pcwsim", metavar="INTERFACE",
                   help="the python-can interface that simulates the robot (default: pcwsim)")
    p.add_argument("-E", "--engine-option", action="append", default=[], type=_option,
                   metavar="KEY=VALUE",
                   help="keyword for the engine's can.Bus, repeatable: e.g. mu=0.2, payload_kg=60, "
                   "drive_traffic=true (also serve DriveCmd/DriveState/SimTick), sil_lib=PATH")
    p.add_argument("-v", "--verbose", action="store_true", help="log connections and bad commands")
    p.set_defaults(func=run)


def _open_engine(args) -> can.BusABC:
    import inspect

    options = dict(args.engine_option)
    if args.engine == "pcwsim":
        from .interface import PcwSimBus

        known = set(inspect.signature(PcwSimBus.__init__).parameters) - {"self", "kwargs", "channel"}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ValueError(f"-E {unknown[0]}: the pcwsim engine takes no option "
                             f"{unknown[0]!r} (it takes: {', '.join(sorted(known))})")
        options.setdefault("realtime_factor", args.realtime_factor)
        options.setdefault("max_lag_s", args.max_lag)
    return can.Bus(interface=args.engine, **options)


def run(args) -> int:
    import signal

    def stop(signum, frame):
        raise KeyboardInterrupt

    try:
        engine = _open_engine(args)
    except (can.CanError, OSError, ValueError) as exc:
        print(f"pcwsim serve: cannot start the {args.engine} engine: {exc}", file=sys.stderr)
        return 1
    try:
        server = SocketcandServer(engine, args.host, args.port, args.channel, verbose=args.verbose)
    except OSError as exc:
        engine.shutdown()
        print(f"pcwsim serve: cannot listen on {args.host}:{args.port}: {exc}", file=sys.stderr)
        if args.port:
            print("pcwsim serve: hint: is another server running? --port 0 picks a free port",
                  file=sys.stderr)
        return 1
    host, port = server.address
    info = getattr(engine, "channel_info", args.engine)
    server.log(f"one simulated robot ({info}) on socketcand {host}:{port}, channel "
               f"{args.channel}; Ctrl-C stops it")
    extra = "" if port == DEFAULT_PORT else f" -O port={port}"
    extra += "" if host == DEFAULT_HOST else f" -O host={host}"
    server.log(f"connect: pcwtool status -i socketcand{extra}   |   can.Bus(interface=\"socketcand\", "
               f"host=\"{host}\", port={port}, channel=\"{args.channel}\")")
    if host not in ("127.0.0.1", "::1", "localhost"):
        server.log(f"warning: listening on {host}: anyone who can reach this machine can command "
                   "the simulated robot")
    old = signal.signal(signal.SIGTERM, stop)
    lag = LagReport(engine, server.log)
    server.start()
    code = 0
    try:
        while not server.wait(0.5):
            lag.poll()
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, old)
        server.shutdown()
        stats = server.stats()
        if server.error is not None:
            print(f"pcwsim serve: the simulation stopped: {server.error}", file=sys.stderr)
            code = 1
        engine.shutdown()
        server.log(f"{lag.summary()}; {stats.get('clients', 0)} client(s), "
                   f"{stats.get('from_clients', 0)} frames from clients, "
                   f"{stats.get('from_engine', 0)} from the robot")
    return code
