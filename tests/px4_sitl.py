"""Real PX4 SITL (SIH, its built-in physics) for the tests: start one, watch it, run gpsnav.

    from px4_sitl import Px4, needs_px4

    @needs_px4
    def test_x(tmp_path):
        with Px4(ROVER, tmp_path, home=(15.5, 32.53)) as px4:   # instance N chosen free, locked
            obs = px4.observer()                  # pymavlink on PX4's ground-station link
            run = px4.gpsnav("--mission", M, "--mode", "MANUAL", "--arm")  # offboard link
            summary = run.wait(120)

The build is found in ``$GPSNAV_PX4_DIR``, else ``$GPSNAV_SHARED/px4``, else
``<repo>/../shared/px4``; without it ``needs_px4`` skips with a one-line reason. Instance N
(0..9) has PX4's ground-station link on UDP 18570+N and its offboard link on 14580+N,
sending to 14540+N (above 9 every instance sends to 14549, so only 0..9 are used). N is taken
under a lock file in the system temp dir with its ports checked free, so parallel runs never
collide. gpsnav listens on 14540+N (udpin); the observer speaks first to 18570+N (udpout), so
PX4 answers it there rather than on the shared 14550. Every wait has a timeout and waits for
a message or a line, never for time; everything started is killed at exit.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

os.environ["MAVLINK20"] = "1"

import pytest  # noqa: E402
import sitl  # noqa: E402  (the ArduPilot harness: the common parts)
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402
from sitl import GpsnavRun, LineLog  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PX4_DIR_ENV = "GPSNAV_PX4_DIR"
ROVER = 10045
"""SIH airframe: Ackermann rover."""
AIRPLANE = 10041
"""SIH airframe: fixed-wing airplane."""
INSTANCES = range(0, 10)
START_TIMEOUT_S = 30.0
"""Wall seconds for PX4 to boot and send its first heartbeat (about 2 s unloaded)."""
OBSERVER_SYSID = 250
OBSERVER_COMPID = 191


def px4_dir() -> Path:
    """Where the PX4 build is: $GPSNAV_PX4_DIR, $GPSNAV_SHARED/px4, or ../shared/px4."""
    explicit = os.environ.get(PX4_DIR_ENV)
    if explicit:
        return Path(explicit).resolve()
    shared = os.environ.get("GPSNAV_SHARED") or REPO.parent / "shared"
    return (Path(shared) / "px4").resolve()


def skip_reason() -> str | None:
    """Why PX4 SIH cannot run here (one line), or None when it can."""
    if not os.access(px4_dir() / "run-sih", os.X_OK) or not (px4_dir() / "px4").exists():
        return f"no PX4 SITL build in {px4_dir()} (set {PX4_DIR_ENV} or GPSNAV_SHARED)"
    return None


needs_px4 = pytest.mark.skipif(skip_reason() is not None, reason=skip_reason() or "")
"""Skip a test (with the reason) when the PX4 build is absent."""


def ports(instance: int) -> dict[str, int]:
    """PX4's UDP ports for instance N (etc/init.d-posix/px4-rc.mavlink)."""
    return {"gcs": 18570 + instance, "offboard": 14580 + instance, "companion": 14540 + instance}


def _udp_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
    return True


@contextlib.contextmanager
def instance_lock() -> Iterator[int]:
    """A PX4 instance number whose ports are free, held under a lock file until exit."""
    for n in INSTANCES:
        f = (Path(tempfile.gettempdir()) / f"gpsnav-px4-{n}.lock").open("w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        if not all(_udp_free(p) for p in ports(n).values()):
            f.close()
            continue
        try:
            yield n
        finally:
            f.close()
        return
    raise RuntimeError(f"no free PX4 instance in {INSTANCES}")


def px4_mode(custom_mode: int) -> tuple[int, int]:
    """(main, sub) of a PX4 custom_mode."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


MANUAL, ALTCTL, AUTO = 1, 2, 4
AUTO_TAKEOFF, AUTO_LOITER, AUTO_RTL = 2, 3, 5


class Observer(sitl.Observer):
    """An independent ground station on PX4's GCS link (sitl.Observer on UDP): it sends
    heartbeats, since PX4 answers a link only once it has heard it, but never a stick or an
    override, and keeps only its vehicle's messages."""

    def __init__(self, port: int, target_system: int) -> None:
        conn = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{port}",
            source_system=OBSERVER_SYSID,
            source_component=OBSERVER_COMPID,
        )
        conn.mav.robust_parsing = True
        self._last_hb_s = 0.0
        self._start(conn, (target_system, 1))

    def _tick(self) -> None:
        now = time.monotonic()
        if now - self._last_hb_s >= 0.5:
            self.conn.mav.heartbeat_send(mav2.MAV_TYPE_GCS, mav2.MAV_AUTOPILOT_INVALID, 0, 0, 4)
            self._last_hb_s = now

    def _wanted(self, msg: Any) -> bool:
        return bool(msg.get_srcSystem() == self.target[0])

    def ready(self, timeout_s: float = 60.0) -> None:
        """Until PX4's pre-arm checks pass (SYS_STATUS). PX4 takes a mode and an arming a few
        seconds earlier, but an airplane's takeoff latched then veers off the runway."""
        prearm = mav2.MAV_SYS_STATUS_PREARM_CHECK
        self.wait("SYS_STATUS", lambda m: m.onboard_control_sensors_health & prearm,
                  timeout_s, since=0, what="with the pre-arm checks passed")  # fmt: skip

    def set_mode(self, main: int, sub: int = 0, timeout_s: float = 10.0) -> None:
        """MAV_CMD_DO_SET_MODE to PX4 (main, sub); waits for a heartbeat in it."""
        result = self.command(mav2.MAV_CMD_DO_SET_MODE, 1, main, sub)
        assert result == mav2.MAV_RESULT_ACCEPTED, f"mode {main}.{sub} refused: {result}"
        self.heartbeat(lambda m: px4_mode(m.custom_mode) == (main, sub), timeout_s, "in mode")

    def positions(self, since: int = 0) -> list[tuple[float, float, float]]:
        """(lat, lon, relative altitude m) of every GLOBAL_POSITION_INT after ``since``."""
        return [
            (m.lat * 1e-7, m.lon * 1e-7, m.relative_alt * 1e-3)
            for _, m in self.history("GLOBAL_POSITION_INT", since)
        ]


class Px4(sitl.SimProcess):
    """One PX4 SIH process with its own instance number and scratch directory."""

    lock_instance = staticmethod(instance_lock)
    ports_of = staticmethod(ports)

    def __init__(
        self,
        airframe: int,
        workdir: Path,
        home: tuple[float, float],
        params: dict[str, float] | None = None,
    ) -> None:
        super().__init__(workdir)
        self.airframe = airframe
        self.home = home
        self.params = {"SIH_LOC_LAT0": home[0], "SIH_LOC_LON0": home[1], **(params or {})}

    @property
    def sysid(self) -> int:
        """PX4 SITL's MAV_SYS_ID: instance + 1."""
        return self.instance + 1

    def argv(self) -> list[str]:
        """The command line, as docs/px4.md shows it."""
        px4_params = [f"PX4_PARAM_{k}={v}" for k, v in self.params.items()]
        return [str(px4_dir() / "run-sih"), str(self.airframe), str(self.workdir), *px4_params]

    def start(self) -> None:
        """Start PX4 and wait until its start-up script has finished."""
        env = {**os.environ, "PX4_INSTANCE": str(self.instance)}
        self.proc = subprocess.Popen(
            self.argv(),
            cwd=self.workdir,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        assert self.proc.stdout is not None
        self.log = LineLog(self.proc.stdout, self.workdir / "px4.log")
        self.log.wait_for("Startup script returned", START_TIMEOUT_S)

    def _release(self) -> None:
        with contextlib.suppress(OSError):
            Path(tempfile.gettempdir(), f"px4-sock-{self.instance}").unlink()

    def url(self) -> str:
        """gpsnav's connection string: listen where PX4's offboard link sends."""
        return f"udpin:127.0.0.1:{self.ports['companion']}"

    def observer(self) -> Observer:
        """An observer on the GCS link, once the vehicle's heartbeat arrives there."""
        return self._watch(Observer(self.ports["gcs"], self.sysid))

    def gpsnav(self, *args: str, name: str = "gpsnav") -> GpsnavRun:
        """Start ``gpsnav run --connect udpin:…`` with ``args``; stopped at close()."""
        return self._track(GpsnavRun(["--connect", self.url(), *args], self.workdir, name))
