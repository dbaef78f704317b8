"""Real ArduPilot SITL for the tests: start one, watch it, be its pilot, run gpsnav against it.

    from sitl import Sitl, needs_sitl

    @needs_sitl("ardurover")
    def test_x(tmp_path):
        with Sitl("ardurover", "rover", tmp_path) as sitl:    # -I N chosen free, locked
            gpsnav = sitl.gpsnav("--mission", M, "--mode", "MANUAL", "--arm")  # on SERIAL0
            obs = sitl.observer()                              # pymavlink on SERIAL1
            obs.wait("HEARTBEAT", lambda m: m.base_mode & 128, 30)
            sitl.pilot(8, 1000)                                # the pilot's RC input (UDP)
            summary = gpsnav.wait(120)                         # its --json summary

The binaries are found in ``$GPSNAV_SITL_DIR``, else ``$GPSNAV_SHARED/sitl`` or
``<repo>/../shared/sitl``; without them ``needs_sitl`` skips with a one-line reason. Every
instance runs in its own scratch directory with its own instance number N (TCP 5760+10N …
5763+10N, UDP RC input 5501+10N), taken under a lock file in the system temp dir so parallel
runs never collide. Every wait has a timeout and waits for a message or an output line, never
for time; everything started is killed at exit.
"""

from __future__ import annotations

import abc
import contextlib
import fcntl
import json
import math
import os
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from itertools import pairwise
from pathlib import Path
from types import TracebackType
from typing import IO, Any, TypeVar

os.environ["MAVLINK20"] = "1"

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SITL_DIR_ENV = "GPSNAV_SITL_DIR"
SPEEDUP_ENV = "GPSNAV_SITL_SPEEDUP"
DEFAULT_SPEEDUP = 20.0
"""Simulated seconds per wall second. Measured on the shared 2-core machine (load 6): at 10
 the vehicle clock held 9.9–10.0× wall, at 20 it wandered 15–23× with the same tracks and
misses (SITL keeps its own time exact; only the wall duration stretches), so 20."""
HOME = "15.5,32.53,381,0"
"""The bundled Khartoum mission's home: LAT,LON,ALT_M,HEADING_DEG."""
START_TIMEOUT_S = 30.0
"""Wall seconds for SITL to open a port or print a line it always prints."""
INSTANCES = range(1, 100)
"""Instance numbers tried (0 is left to people running SITL by hand)."""
OBSERVER_SYSID = 250
"""The observer's system id: not the GCS id 255, so ArduPilot never takes its overrides."""
PILOT_START_US = (1500, 1500, 1500, 1500, 1800, 1000, 1000, 1800)
"""SITL's RC input before any datagram (measured): ch5 1800, ch6/7 1000, ch8 1800 (MODE6)."""
MODELS_DEFAULTS = {
    "rover": ("rover.parm",),
    "motorboat": ("rover.parm", "motorboat.parm"),
    "plane": ("plane.parm",),
}
"""The default parameter files ArduPilot's sim_vehicle.py loads for each model."""


def sitl_dir() -> Path:
    """Where the SITL binaries are: $GPSNAV_SITL_DIR, else $GPSNAV_SHARED/sitl, else
    ../shared/sitl beside the repo."""
    shared = Path(os.environ.get("GPSNAV_SHARED") or REPO / ".." / "shared")
    return Path(os.environ.get(SITL_DIR_ENV) or shared / "sitl").resolve()


def skip_reason(binary: str) -> str | None:
    """Why SITL ``binary`` cannot run here (one line), or None when it can."""
    path = sitl_dir() / binary
    if not os.access(path, os.X_OK):
        return f"no ArduPilot SITL {binary} in {sitl_dir()} (set {SITL_DIR_ENV})"
    return None


def needs_sitl(binary: str = "ardurover") -> pytest.MarkDecorator:
    """Marker for a SITL test: ``sitl``, and skipped with a reason when ``binary`` is absent."""
    reason = skip_reason(binary)

    def mark(fn: Any) -> Any:
        fn = pytest.mark.sitl(fn)
        return pytest.mark.skipif(reason is not None, reason=reason or "")(fn)

    return mark  # type: ignore[return-value]


def speedup() -> float:
    """The SITL speedup of this run ($GPSNAV_SITL_SPEEDUP, default DEFAULT_SPEEDUP)."""
    return float(os.environ.get(SPEEDUP_ENV) or DEFAULT_SPEEDUP)


def ports(instance: int) -> dict[str, int]:
    """SITL's ports for instance N: every port moves up by 10·N."""
    n = 10 * instance
    return {
        "serial0": 5760 + n,
        "serial1": 5762 + n,
        "serial2": 5763 + n,
        "rc_in": 5501 + n,
    }


def _free(port: int, kind: int) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        if kind == socket.SOCK_STREAM:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # TIME_WAIT is no owner
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
    return True


def _instance_ports_free(instance: int) -> bool:
    p = ports(instance)
    tcp = range(p["serial0"], p["serial2"] + 1)
    udp = (p["rc_in"], p["rc_in"] + 1, p["rc_in"] + 2)  # RC in, and the sim's own sockets
    return all(_free(x, socket.SOCK_STREAM) for x in tcp) and all(
        _free(x, socket.SOCK_DGRAM) for x in udp
    )


@contextlib.contextmanager
def instance_lock() -> Iterator[int]:
    """A SITL instance number whose ports are free, held under a lock file until exit."""
    lock_dir = Path(tempfile.gettempdir())
    for n in INSTANCES:
        f = (lock_dir / f"gpsnav-sitl-I{n}.lock").open("w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        if not _instance_ports_free(n):
            f.close()
            continue
        try:
            yield n
        finally:
            f.close()  # closing releases the lock
        return
    raise RuntimeError(f"no free SITL instance in {INSTANCES}")


class LineLog:
    """A child's output, copied to a file and kept in memory so a test can wait for a line."""

    def __init__(self, stream: IO[bytes], path: Path) -> None:
        self.lines: list[str] = []
        self.path = path
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._pump, args=(stream,), daemon=True)
        self._thread.start()

    def _pump(self, stream: IO[bytes]) -> None:
        with self.path.open("w", encoding="utf-8") as out:
            for raw in stream:
                line = raw.decode("utf-8", "replace").rstrip("\n")
                out.write(line + "\n")
                out.flush()
                with self._cond:
                    self.lines.append(line)
                    self._cond.notify_all()
        with self._cond:
            self.lines.append("")  # end of stream marker for waiters
            self._cond.notify_all()

    def wait_for(self, text: str, timeout_s: float, start: int = 0) -> int:
        """Index of the first line from ``start`` on containing ``text``; AssertionError."""
        deadline = time.monotonic() + timeout_s
        i = start
        with self._cond:
            while True:
                while i < len(self.lines):
                    if text in self.lines[i]:
                        return i
                    i += 1
                left = deadline - time.monotonic()
                if left <= 0:
                    tail = "\n".join(self.lines[-15:])
                    raise AssertionError(f"no line with {text!r} in {timeout_s} s:\n{tail}")
                self._cond.wait(left)

    def text(self) -> str:
        """Everything so far, one string."""
        with self._cond:
            return "\n".join(self.lines)

    def join(self, timeout_s: float) -> None:
        """Wait (at most ``timeout_s``) until the child's output has ended and every line of
        it is here: after the child exits its last lines may still be in the pipe."""
        self._thread.join(timeout_s)


class Observer:
    """An independent pymavlink ground station on one of SITL's MAVLink ports.

    A thread reads everything; ``wait`` returns the next (or a recent) message of a type
    passing a predicate. It never sends RC overrides (its system id is not the GCS id)."""

    KEEP = 20000
    """Messages of each type kept for ``history``."""

    def __init__(self, port: int, sysid: int = OBSERVER_SYSID, signing_key: bytes | None = None):
        conn = _connect_tcp(port, sysid)
        if signing_key is not None:
            conn.setup_signing(signing_key, sign_outgoing=True)
        self._start(conn, (1, 1))

    def _start(self, conn: Any, target: tuple[int, int]) -> None:
        """Read ``conn`` in a thread from now on; commands go to ``target`` (system, comp)."""
        self.conn = conn
        self.target = target
        self._cond = threading.Condition()
        self._seq = 0
        self._history: dict[str, deque[tuple[int, float, Any]]] = {}
        self._closed = False
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _tick(self) -> None:
        """Called before each read (nothing here; PX4's observer sends its heartbeat)."""

    def _wanted(self, msg: Any) -> bool:
        """Whether to keep ``msg`` (all here; PX4's observer keeps only its vehicle's)."""
        return True

    def _read(self) -> None:
        while not self._closed:
            self._tick()
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, ValueError):
                if self._closed:
                    return
                continue
            if msg is None or msg.get_type() == "BAD_DATA" or not self._wanted(msg):
                continue
            now = time.monotonic()
            with self._cond:
                self._seq += 1
                kept = self._history.setdefault(msg.get_type(), deque(maxlen=self.KEEP))
                kept.append((self._seq, now, msg))
                self._cond.notify_all()

    def close(self) -> None:
        """Stop reading and close the connection."""
        self._closed = True
        self._thread.join(2)
        with contextlib.suppress(Exception):
            self.conn.close()

    def mark(self) -> int:
        """A point in the message stream: ``wait(..., since=mark)`` only sees later ones."""
        with self._cond:
            return self._seq

    def history(self, msg_type: str, since: int = 0) -> list[tuple[float, Any]]:
        """(arrival wall s, message) of every kept ``msg_type`` after ``since``."""
        with self._cond:
            return [(t, m) for s, t, m in self._history.get(msg_type, ()) if s > since]

    def wait(
        self,
        msg_type: str | tuple[str, ...],
        predicate: Callable[[Any], Any] | None = None,
        timeout_s: float = 10.0,
        since: int | None = None,
        what: str = "",
    ) -> Any:
        """First ``msg_type`` (or any of several) after ``since`` (default: from now on)
        passing ``predicate``."""
        types = (msg_type,) if isinstance(msg_type, str) else msg_type
        start = self.mark() if since is None else since
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                found = [
                    (s, m)
                    for t in types
                    for s, _, m in self._history.get(t, ())
                    if s > start and (predicate is None or predicate(m))
                ]
                if found:
                    return min(found, key=lambda sm: sm[0])[1]
                left = deadline - time.monotonic()
                if left <= 0:
                    last = self._history.get(types[0])
                    raise AssertionError(
                        f"no {msg_type} {what} within {timeout_s} s"
                        f" (last: {last[-1][2] if last else None})"
                    )
                self._cond.wait(min(left, 0.5))

    def last(self, msg_type: str) -> Any:
        """The latest ``msg_type`` received, or None."""
        with self._cond:
            kept = self._history.get(msg_type)
            return kept[-1][2] if kept else None

    def statustext(self) -> list[str]:
        """Every STATUSTEXT seen, in order."""
        return [m.text for _, m in self.history("STATUSTEXT")]

    # --- asking the vehicle --------------------------------------------------------------

    def command(self, cmd: int, *params: float, timeout_s: float = 5.0) -> int | None:
        """COMMAND_LONG ``cmd``; its MAV_RESULT, or None when no COMMAND_ACK came."""
        p = (list(params) + [0.0] * 7)[:7]
        since = self.mark()
        self.conn.mav.command_long_send(*self.target, cmd, 0, *p)
        try:
            ack = self.wait("COMMAND_ACK", lambda m: m.command == cmd, timeout_s, since)
        except AssertionError:
            return None
        return int(ack.result)

    def streams(self, rates_hz: dict[str, float]) -> None:
        """Ask for each message at its rate (SET_MESSAGE_INTERVAL) on the observer's link."""
        for name, hz in rates_hz.items():
            msg_id = getattr(mav2, f"MAVLINK_MSG_ID_{name}")
            result = self.command(mav2.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)
            assert result == mav2.MAV_RESULT_ACCEPTED, f"{name} interval refused: {result}"

    def param(self, name: str, timeout_s: float = 5.0) -> float:
        """Read parameter ``name``."""
        since = self.mark()
        self.conn.mav.param_request_read_send(*self.target, name.encode(), -1)
        return float(
            self.wait("PARAM_VALUE", lambda m: m.param_id == name, timeout_s, since).param_value
        )

    def set_param(self, name: str, value: float, timeout_s: float = 5.0) -> None:
        """Set parameter ``name`` and wait for the vehicle's PARAM_VALUE saying so."""
        since = self.mark()
        self.conn.mav.param_set_send(*self.target, name.encode(), value, mav2.MAV_PARAM_TYPE_REAL32)
        self.wait(
            "PARAM_VALUE",
            lambda m: m.param_id == name and abs(m.param_value - value) < 1e-3,
            timeout_s,
            since,
            what=f"{name} = {value}",
        )

    def heartbeat(self, predicate: Callable[[Any], Any], timeout_s: float, what: str) -> Any:
        """The vehicle's next HEARTBEAT passing ``predicate``."""
        return self.wait(
            "HEARTBEAT", lambda m: is_autopilot(m) and predicate(m), timeout_s, what=what
        )

    def mode(self) -> str:
        """The vehicle's current mode name (from its latest heartbeat)."""
        hb = self.last_vehicle_heartbeat() or self.heartbeat(lambda m: True, 10, "any")
        return str(mavutil.mode_mapping_bynumber(hb.type).get(hb.custom_mode))

    def last_vehicle_heartbeat(self) -> Any:
        """The vehicle's latest HEARTBEAT (not a GCS's or a companion's, gpsnav's)."""
        for _, m in reversed(self.history("HEARTBEAT")):
            if is_autopilot(m):
                return m
        return None

    def set_mode(self, name: str, timeout_s: float = 10.0, attempts: int = 3) -> None:
        """Switch to mode ``name`` and wait for a heartbeat showing it. Asked again when a
        heartbeat still shows another mode: at boot the pilot's mode switch (its first RC
        frame) may override the command."""
        hb = self.heartbeat(lambda m: True, 10, "any")
        number = {v: k for k, v in mavutil.mode_mapping_bynumber(hb.type).items()}[name]
        for attempt in range(attempts):
            result = self.command(
                mav2.MAV_CMD_DO_SET_MODE, mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number
            )
            assert result == mav2.MAV_RESULT_ACCEPTED, (
                f"mode {name} refused: {result}: {self.statustext()[-4:]}"
            )
            try:
                self.heartbeat(lambda m: m.custom_mode == number, timeout_s, f"in mode {name}")
                return
            except AssertionError:
                if attempt == attempts - 1:
                    raise

    def arm(self, timeout_s: float = 60.0) -> None:
        """Arm as soon as the pre-arm checks pass (asked again each refusal); wait until armed."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            since = self.mark()
            result = self.command(mav2.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            if result == mav2.MAV_RESULT_ACCEPTED:
                self.heartbeat(lambda m: m.base_mode & 128, 10, "armed")
                return
            # refused: the next try after the vehicle's next STATUSTEXT or heartbeat
            with contextlib.suppress(AssertionError):
                self.wait("HEARTBEAT", None, 2, since)
        raise AssertionError(f"not armed in {timeout_s} s: {self.statustext()[-5:]}")


def is_autopilot(hb: Any) -> bool:
    """A HEARTBEAT from an autopilot: not a ground station's nor a companion's (gpsnav says
    MAV_TYPE_ONBOARD_CONTROLLER, and ArduPilot forwards it to the other ports)."""
    return bool(hb.autopilot != mav2.MAV_AUTOPILOT_INVALID)


def _connect_tcp(port: int, sysid: int) -> Any:
    """pymavlink tcp: client of 127.0.0.1:port (SITL must already be listening)."""
    conn = mavutil.mavlink_connection(
        f"tcp:127.0.0.1:{port}", source_system=sysid, source_component=191, retries=0
    )
    conn.mav.robust_parsing = True
    return conn


class GpsnavRun:
    """``gpsnav run`` as its own process; its log and ``--json`` summary in the scratch dir."""

    def __init__(self, args: Sequence[str], workdir: Path, name: str = "gpsnav") -> None:
        self.json_path = workdir / f"{name}.json"
        exe = Path(sys.executable).with_name("gpsnav")
        cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "gpsnav.cli"]
        self.argv = [*cmd, "run", *args, "--json", str(self.json_path)]
        self.proc = subprocess.Popen(
            self.argv,
            cwd=workdir,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        assert self.proc.stdout is not None
        self.log = LineLog(self.proc.stdout, workdir / f"{name}.log")

    def wait(self, timeout_s: float) -> dict[str, Any]:
        """Wait for it to exit by itself; returns the summary (AssertionError on failure)."""
        try:
            rc = self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.stop()
            raise AssertionError(
                f"gpsnav still running after {timeout_s} s:\n{self.log.text()[-3000:]}"
            ) from None
        return self._summary(rc)

    def stop(self, timeout_s: float = 10.0) -> dict[str, Any] | None:
        """SIGTERM (it releases and writes its summary), then wait; SIGKILL if it hangs."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.json_path.exists():
            return dict(json.loads(self.json_path.read_text()))
        return None

    def _summary(self, rc: int) -> dict[str, Any]:
        self.log.join(5.0)
        assert rc == 0, f"gpsnav exited {rc}:\n{self.log.text()[-3000:]}"
        return dict(json.loads(self.json_path.read_text()))


_Sim = TypeVar("_Sim", bound="SimProcess")
_Obs = TypeVar("_Obs", bound="Observer")


class SimProcess(abc.ABC):
    """A simulator process with its own instance number (``instance_lock``), its ports and
    the gpsnav runs and observers started against it, all stopped at close(). Subclasses
    give ``start()`` and ``_release()`` (what else they hold); a simulator with other
    ports (PX4's UDP) gives its own ``lock_instance`` and ``ports_of``."""

    lock_instance = staticmethod(instance_lock)
    ports_of = staticmethod(ports)

    def __init__(self, workdir: Path) -> None:
        self.workdir = Path(workdir)
        self.instance = -1
        self.ports: dict[str, int] = {}
        self.proc: subprocess.Popen[bytes] | None = None
        self.log: LineLog | None = None
        self._stack = contextlib.ExitStack()
        self._runs: list[GpsnavRun] = []
        self._observers: list[Observer] = []

    def __enter__(self: _Sim) -> _Sim:
        self.instance = self._stack.enter_context(self.lock_instance())
        self.ports = self.ports_of(self.instance)
        try:
            self.start()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @abc.abstractmethod
    def start(self) -> None:
        """Start the process and wait until it is ready."""

    def stop(self) -> None:
        """SIGTERM the process and wait for it (SIGKILL if it hangs); its ports close."""
        proc = self.proc
        if proc is not None and proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()

    def close(self) -> None:
        """Stop every gpsnav run and observer started here, then the process; release the
        instance."""
        for run in self._runs:
            run.stop()
        for obs in self._observers:
            obs.close()
        self.stop()
        self._release()
        self._stack.close()

    @abc.abstractmethod
    def _release(self) -> None:
        """What else the subclass holds (sockets, files), closed after the process stops."""

    def _track(self, run: GpsnavRun) -> GpsnavRun:
        self._runs.append(run)
        return run

    def _watch(self, obs: _Obs) -> _Obs:
        self._observers.append(obs)
        obs.heartbeat(lambda m: True, START_TIMEOUT_S, "from the vehicle")
        return obs


class Sitl(SimProcess):
    """One ArduPilot SITL process with its own instance number and scratch directory."""

    def __init__(
        self,
        binary: str,
        model: str,
        workdir: Path,
        *,
        home: str = HOME,
        defaults: Sequence[str] | None = None,
        speed: float | None = None,
        extra_args: Sequence[str] = (),
    ) -> None:
        super().__init__(workdir)
        self.binary = sitl_dir() / binary
        self.model = model
        self.home = home
        names = defaults if defaults is not None else MODELS_DEFAULTS[model]
        self.defaults = [str(sitl_dir() / n) for n in names]
        self.speedup = speed if speed is not None else speedup()
        self.extra_args = list(extra_args)
        self._rc = list(PILOT_START_US)
        self._rc_sock: socket.socket | None = None
        self._starts = 0

    # --- life cycle ----------------------------------------------------------------------

    def argv(self, wipe: bool = True) -> list[str]:
        """The SITL command line (as docs/ardupilot.md shows it)."""
        return [
            str(self.binary),
            "--model",
            self.model,
            "--home",
            self.home,
            "--defaults",
            ",".join(self.defaults),
            f"-I{self.instance}",
            *(["-w"] if wipe else []),
            "--speedup",
            f"{self.speedup:g}",
            *self.extra_args,
        ]

    def start(self, wipe: bool = True) -> None:
        """Start SITL and wait until SERIAL0 listens (SITL waits there for its first client)."""
        self._starts += 1
        self.proc = subprocess.Popen(
            self.argv(wipe),
            cwd=self.workdir,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        assert self.proc.stdout is not None
        self.log = LineLog(self.proc.stdout, self.workdir / f"sitl{self._starts}.log")
        self.log.wait_for("Waiting for connection", START_TIMEOUT_S)

    def restart(self) -> None:
        """Stop SITL and start it again on the same ports, parameters kept (no -w)."""
        self.stop()
        self.start(wipe=False)

    def _release(self) -> None:
        if self._rc_sock is not None:
            self._rc_sock.close()

    # --- what runs against it ------------------------------------------------------------

    def url(self, serial: int = 0) -> str:
        """pymavlink connection string of SERIALn (0, 1 or 2)."""
        return f"tcp:127.0.0.1:{self.ports[f'serial{serial}']}"

    def wait_serials(self) -> None:
        """Until SERIAL1 and SERIAL2 listen (SITL opens them once SERIAL0 has a client)."""
        assert self.log is not None
        self.log.wait_for(f"SERIAL2 on TCP port {self.ports['serial2']}", START_TIMEOUT_S)

    def observer(self, serial: int = 1, signing_key: bytes | None = None) -> Observer:
        """A pymavlink observer on SERIALn, with the streams a test watches asked for."""
        if serial:
            self.wait_serials()
        return self._watch(Observer(self.ports[f"serial{serial}"], signing_key=signing_key))

    def gpsnav(self, *args: str, serial: int = 0, name: str = "gpsnav") -> GpsnavRun:
        """Start ``gpsnav run --connect tcp:…SERIALn`` with ``args``; stopped at close()."""
        if serial:
            self.wait_serials()
        return self._track(GpsnavRun(["--connect", self.url(serial), *args], self.workdir, name))

    def pilot(self, channel: int | None = None, us: int | None = None, **more: int) -> None:
        """Set the pilot's RC input: ``pilot(8, 1000)`` or ``pilot(ch8=1000, ch3=1500)``.

        Sent to SITL's RC input socket (UDP 5501+10N) as 8 or 16 little-endian uint16 µs;
        SITL holds it until the next datagram."""
        if channel is not None and us is not None:
            more[f"ch{channel}"] = us
        for key, value in more.items():
            n = int(key.removeprefix("ch"))
            while len(self._rc) < n:
                self._rc.append(1500)
            self._rc[n - 1] = value
        values = self._rc + [1500] * ((8 if len(self._rc) <= 8 else 16) - len(self._rc))
        if self._rc_sock is None:
            self._rc_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        data = struct.pack(f"<{len(values)}H", *values)
        self._rc_sock.sendto(data, ("127.0.0.1", self.ports["rc_in"]))


# --- what the observer saw, in numbers --------------------------------------------------------


def driven_window(obs: Observer, pilot_us: dict[int, int]) -> tuple[float, float]:
    """Vehicle seconds of the first and the last RC_CHANNELS in which any of the channels
    ``pilot_us`` (channel → the pilot's µs) differs from the pilot: when gpsnav drove."""
    times = [
        m.time_boot_ms * 1e-3
        for _, m in obs.history("RC_CHANNELS")
        if any(getattr(m, f"chan{c}_raw") != us for c, us in pilot_us.items())
    ]
    assert times, "the observer never saw an override"
    return times[0], times[-1]


def last_position_s(obs: Observer, before_wall_s: float) -> float:
    """Vehicle seconds of the last GLOBAL_POSITION_INT that arrived before ``before_wall_s``
    (time.monotonic()): the end of a run, even when its last commands were the pilot's µs
    (a neutral roll stick is 1500 µs, so ``driven_window`` can end early)."""
    kept = [m for t, m in obs.history("GLOBAL_POSITION_INT") if t <= before_wall_s]
    assert kept, "the observer saw no position"
    return float(kept[-1].time_boot_ms) * 1e-3


def track(
    obs: Observer, window: tuple[float, float] = (0.0, float("inf"))
) -> list[tuple[float, float, float]]:
    """(vehicle s, lat deg, lon deg) of each GLOBAL_POSITION_INT kept within ``window`` (s)."""
    return [
        (m.time_boot_ms * 1e-3, m.lat * 1e-7, m.lon * 1e-7)
        for _, m in obs.history("GLOBAL_POSITION_INT")
        if window[0] <= m.time_boot_ms * 1e-3 <= window[1]
    ]


def closest_approach_m(
    points: Sequence[tuple[float, float, float]], lat: float, lon: float
) -> float:
    """Nearest the track came to (lat, lon), m: the distance to its nearest segment."""
    return min(_segment_dist_m(points, lat, lon), default=float("inf"))


def _segment_dist_m(
    points: Sequence[tuple[float, float, float]], lat: float, lon: float
) -> list[float]:
    """Distance (m) from (lat, lon) to each segment of the track."""
    from gpsnav.guidance.geodesy import enu_offset_m

    xy = [enu_offset_m(lat, lon, p[1], p[2]) for p in points]
    out = []
    for (ax, ay), (bx, by) in pairwise(xy):
        t = _closest_fraction((ax, ay), (bx, by))
        out.append(((ax + t * (bx - ax)) ** 2 + (ay + t * (by - ay)) ** 2) ** 0.5)
    return out


def _closest_fraction(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Where (0 at a … 1 at b) the segment from a to b (m, from a point) comes nearest it."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    seg2 = dx * dx + dy * dy
    return 0.0 if seg2 == 0 else max(0.0, min(1.0, -(a[0] * dx + a[1] * dy) / seg2))


def ordered_passes(
    points: Sequence[tuple[float, float, float]], waypoints: Sequence[tuple[float, float]]
) -> list[tuple[int, float]]:
    """Each waypoint's pass (track segment index, closest approach m), the visits in mission
    order: the segments j1 ≤ j2 ≤ … with the least sum of distances (a square's first corner
    flown again at the end is scored twice, each pass on its own)."""
    dists = [_segment_dist_m(points, lat, lon) for lat, lon in waypoints]
    best = dists[0]  # least sum of the visits so far, the last one on segment j
    back: list[list[int]] = []  # the previous visit's segment of each best
    for d in dists[1:]:
        cost, arg = [], []
        run_j = 0
        for j, dj in enumerate(d):
            if best[j] < best[run_j]:
                run_j = j
            cost.append(best[run_j] + dj)
            arg.append(run_j)
        best = cost
        back.append(arg)
    j = min(range(len(best)), key=best.__getitem__)
    chosen = [j]
    for arg in reversed(back):
        j = arg[j]
        chosen.append(j)
    chosen.reverse()
    return [(j, d[j]) for d, j in zip(dists, chosen, strict=True)]


def ordered_misses_m(
    points: Sequence[tuple[float, float, float]], waypoints: Sequence[tuple[float, float]]
) -> list[float]:
    """Each waypoint's closest approach (m), the visits in mission order (``ordered_passes``)."""
    return [m for _, m in ordered_passes(points, waypoints)]


def path_length_m(points: Sequence[tuple[float, float, float]]) -> float:
    """Length of the track (m), great-circle between successive points."""
    from gpsnav.guidance.geodesy import distance_m

    return sum(distance_m(a[1], a[2], b[1], b[2]) for a, b in pairwise(points))


def mission_numbers(
    points: Sequence[tuple[float, float, float]],
    waypoints: Sequence[tuple[float, float]],
    home: tuple[float, float],
    ordered: bool = False,
) -> dict[str, Any]:
    """The track against the mission: each waypoint's closest approach (m) and the worst,
    path length ÷ the legs from home through every waypoint, and the track's vehicle time (s).
    ``ordered``: each approach on the track after the one before (``ordered_misses_m``)."""
    from gpsnav.guidance.geodesy import distance_m

    route = [home, *waypoints]
    legs_m = sum(distance_m(*a, *b) for a, b in pairwise(route))
    if ordered:
        misses = ordered_misses_m(points, waypoints)
    else:
        misses = [closest_approach_m(points, *wp) for wp in waypoints]
    return {
        "misses_m": [round(m, 2) for m in misses],
        "worst_miss_m": round(max(misses), 2),
        "path_over_legs": round(path_length_m(points) / legs_m, 4),
        "time_s": round(points[-1][0] - points[0][0], 1),
    }


# --- the README's Rover example and what the observer checks --------------------------------

MISSION = REPO / "gpsnav" / "data" / "khartoum.waypoints"
README_ROVER = (
    "--mission", str(MISSION), "--mode", "MANUAL", "--arm",
    "--throttle-pwm", "1650", "--turn-throttle-pwm", "1600",
)  # fmt: skip
"""The Rover SITL example's flags after --connect (docs/ardupilot.md; telemetry and JSON aside)."""
REACH_RADIUS_M = 3.0
"""gpsnav's default reach radius."""
RC_OVERRIDE_TIME_MS = 3000
"""ArduPilot's RC_OVERRIDE_TIME default, in the vehicle's milliseconds."""
PILOT_US = {1: 1500, 3: 1500}
"""The pilot's steering and throttle in SITL (sticks centred): what a release returns to."""
WATCH = {"RC_CHANNELS": 10.0, "GLOBAL_POSITION_INT": 10.0}
"""What the observer watches (Hz of vehicle time)."""


CRUISE_US = (1600, 1650)
"""The throttle gpsnav sends in the README example (turn, cruise): the override is on."""


def driving(m: Any) -> bool:
    """RC_CHANNELS shows gpsnav's throttle override."""
    return m.chan3_raw in CRUISE_US


def released(m: Any) -> bool:
    """RC_CHANNELS shows the pilot's own steering and throttle (centred)."""
    return m.chan1_raw == 1500 and m.chan3_raw == 1500


def assert_released_at_once(obs: Observer, pilot_us: dict[int, int]) -> None:
    """Once gpsnav has gone, RC_CHANNELS is back to the pilot's values, and it went back well
    before the override would have lapsed by itself (RC_OVERRIDE_TIME of vehicle time)."""
    obs.wait("RC_CHANNELS", None, 10)  # one more, sent after gpsnav exited
    rows = [m for _, m in obs.history("RC_CHANNELS")]

    def pilots(m: Any) -> bool:
        return all(getattr(m, f"chan{c}_raw") == us for c, us in pilot_us.items())

    driven = [i for i, m in enumerate(rows) if not pilots(m)]
    assert driven, "the observer never saw the override"
    assert pilots(rows[-1]), rows[-1]
    last, back = rows[driven[-1]], rows[driven[-1] + 1]
    assert back.time_boot_ms - last.time_boot_ms < RC_OVERRIDE_TIME_MS / 3, (back, last)


# --- the plane: take-off, then a stabilised mode at cruise ------------------------------------

PLANE_CRUISE_THROTTLE_US = 1600
"""The pilot's throttle stick (µs) at ArduPlane's cruise in FBWB and CRUISE: there the stick
sets the airspeed demand, AIRSPEED_MIN + stick · (AIRSPEED_MAX − AIRSPEED_MIN) with the stick
0…1 over RC3 1000…2000; plane.parm's 10 + 0.6 · 20 = 22 m/s is its AIRSPEED_CRUISE, at which
AUTO flies."""
PLANE_CLIMB_M = 40.0
"""Height above home (m) that counts as taken off (TKOFF_ALT is 50 m)."""


def take_off_plane(
    obs: Observer, sitl: Sitl, mode: str, throttle_us: int = PLANE_CRUISE_THROTTLE_US
) -> None:
    """FBWA, arm, TAKEOFF until PLANE_CLIMB_M above home, the pilot's throttle stick to
    ``throttle_us``, then ``mode`` (FBWB, CRUISE, or FBWA before AUTO)."""
    home_alt_m = float(sitl.home.split(",")[2])
    obs.set_mode("FBWA")
    obs.arm()
    obs.set_mode("TAKEOFF")
    obs.wait("VFR_HUD", lambda m: m.alt >= home_alt_m + PLANE_CLIMB_M, 60, what="climbed out")
    sitl.pilot(3, throttle_us)
    obs.set_mode(mode)


PLANE_SQUARE_SPEEDUP = 5.0
"""SITL speedup of the plane square runs (tests/test_sitl_plane_track.py, benchmarks.sitl_auto
--plane-square). gpsnav's wall-clock latency is multiplied by the speedup in the plane's
time, and at 20× on a loaded machine (p99 5.5 ms, max 29 ms of wall: 0.1–0.6 s of flight)
the track law missed corners it flies through at 5× (loop-backs at 20×: 3, 1, 2, 3, 2 in
five runs; at 5× with the corner goal as reach radius: 0 in 8), where AUTO runs inside
the SITL process."""
PLANE_SQUARE_THROTTLE_US = 1620
"""The pilot's throttle stick (µs) for the plane square in FBWB: the airspeed AUTO flies at
AIRSPEED_CRUISE 22 m/s (measured level: FBWB 21.98 m/s at 1620 µs, 21.57 at 1600; AUTO
21.99). ArduPlane reads the stick past RC3_DZ (30 µs above RC3_TRIM 1000), so 1600 µs asks
for 21.75, not 22."""
PLANE_CRUISE_SETTLED_MPS = 0.5
"""A plane has settled at cruise when its airspeed spread and climb rate (m/s) over
PLANE_CRUISE_SETTLED_N VFR_HUD (2 Hz: 3 s) stay below this (TAKEOFF climbs at full
throttle, 26–28 m/s of ground speed; FBWB then slows to the stick's airspeed): a track law
that starts in that change fits a "wind" to it."""
PLANE_CRUISE_SETTLED_N = 6


def settle_cruise(obs: Observer, timeout_s: float = 120.0) -> None:
    """Wait until the plane flies steady at cruise (PLANE_CRUISE_SETTLED_MPS): the state
    both gpsnav and AUTO start the square from."""
    recent: deque[Any] = deque(maxlen=PLANE_CRUISE_SETTLED_N)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        recent.append(obs.wait("VFR_HUD", None, 10))
        speeds = [m.airspeed for m in recent]
        steady = max(speeds) - min(speeds) < PLANE_CRUISE_SETTLED_MPS
        level = all(abs(m.climb) < PLANE_CRUISE_SETTLED_MPS for m in recent)
        if len(recent) == recent.maxlen and steady and level:
            return
    raise AssertionError(f"the plane did not settle at cruise in {timeout_s} s")


def path_over_optimum(
    points: Sequence[tuple[float, float, float]],
    waypoints: Sequence[tuple[float, float]],
    radius_m: float,
) -> float:
    """The track's length ÷ the shortest path through every waypoint at ``radius_m`` from
    where and on which course the track begins (gpsnav.guidance.dubins, the whole mission's
    optimum as docs/quality.md compares with): 1.0 is the best any law can do at that radius."""
    from gpsnav.guidance.dubins import dubins_mission_optimum_m
    from gpsnav.guidance.geodesy import bearing_deg, distance_m

    _, lat0, lon0 = points[0]
    ahead = next((p for p in points if distance_m(lat0, lon0, p[1], p[2]) > 10.0), points[-1])
    course_deg = bearing_deg(lat0, lon0, ahead[1], ahead[2])
    optimum_m = dubins_mission_optimum_m((lat0, lon0, course_deg), waypoints, radius_m)
    return path_length_m(points) / optimum_m


SQUARE_END_M = 60.0
"""The square's end for every flight alike (``square_span``): its first position within this
(m) of the last waypoint. ArduPlane's AUTO counts its last waypoint reached within WP_RADIUS
(50 m; its mission, and its observed track, end 47–52 m from it) and gpsnav within its reach
radius (10 m), so each flight's own end is a different place; both are scored to the same
circle, passed by both before either ends (the rest of gpsnav's flight to the point is its
end miss)."""


def square_span(
    points: Sequence[tuple[float, float, float]],
    waypoints: Sequence[tuple[float, float]],
    end_m: float = SQUARE_END_M,
) -> tuple[float, float]:
    """(vehicle s, path m) of a flight over a mission from its pass of the first waypoint to
    its first position within ``end_m`` of the last one after the pass before it: the
    closest point of the first pass (``ordered_passes``) and the crossing of that circle,
    each interpolated on its track segment (at 10 Hz a plane flies 2.3 m between positions).
    The same span for any driver: like-for-like times whatever each counts as reached."""
    from gpsnav.guidance.geodesy import enu_offset_m

    passes = ordered_passes(points, waypoints)
    j0 = passes[0][0]
    lat0, lon0 = waypoints[0]
    a, b = (enu_offset_m(lat0, lon0, p[1], p[2]) for p in points[j0 : j0 + 2])
    f0 = _closest_fraction(a, b)
    lat_n, lon_n = waypoints[-1]
    for j in range(passes[-2][0], len(points) - 1):
        a, b = (enu_offset_m(lat_n, lon_n, p[1], p[2]) for p in points[j : j + 2])
        if math.hypot(*b) > end_m:
            continue
        if math.hypot(*a) <= end_m:  # (already inside at the pass before: from here)
            f1 = 0.0
        else:  # |a + f (b − a)| = end_m, the root in [0, 1]
            d = (b[0] - a[0], b[1] - a[1])
            qa, qb = d[0] ** 2 + d[1] ** 2, 2.0 * (a[0] * d[0] + a[1] * d[1])
            qc = a[0] ** 2 + a[1] ** 2 - end_m**2
            f1 = (-qb - math.sqrt(max(0.0, qb * qb - 4.0 * qa * qc))) / (2.0 * qa)
        break
    else:
        raise AssertionError(f"the track never came within {end_m} m of the last waypoint")

    def at(i: int, f: float) -> tuple[float, float, float]:
        p, q = points[i], points[i + 1]
        return (p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1]), p[2] + f * (q[2] - p[2]))

    start, end = at(j0, f0), at(j, f1)
    inner = [start, *points[j0 + 1 : j + 1], end] if j > j0 else [start, end]
    return end[0] - start[0], path_length_m(inner)
