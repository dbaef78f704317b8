"""A bare fake autopilot on plain pymavlink, and the bare echo reference, for the link benchmarks.

``FakeAutopilot`` owns one UDP socket on 127.0.0.1; the client (``gpsnav run --connect
udpout:127.0.0.1:PORT``, or the echo) sends to it first, and it answers to that address.
It is system 1 / component 1, a rover in MANUAL, and answers what gpsnav asks at connect:
COMMAND_ACK (accepted) for SET_MESSAGE_INTERVAL and PARAM_VALUE 255 for SYSID_MYGCS and
MAV_GCS_SYSID, so gpsnav waits for no timeout. GPS_RAW_INT is sent when the benchmark says.

``python -m benchmarks._autopilot echo PORT`` is the reference: a bare pymavlink process that
decodes each GPS_RAW_INT it receives, encodes an RC_CHANNELS_OVERRIDE and sends it back.
``python -m benchmarks._autopilot asyncio-echo PORT`` does the same work on an asyncio event
loop (a reader callback on the non-blocking socket, a 10 Hz timer and a 1 Hz heartbeat, as a
service is built): the floor of any asyncio navigator, between the echo and gpsnav.
"""

from __future__ import annotations

import asyncio
import math
import select
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from benchmarks._stats import env, gpsnav_cmd, python

HOME = (15.5, 32.53)
"""Where the fake vehicle drives (deg): the bundled mission's home, Khartoum."""
FAR_NORTH_DEG = 0.4
"""The benchmark mission's only waypoint is this far north (deg, ~44 km): never reached in
the memory benchmark's simulated hour at SPEED_MPS (29 km), and inside gpsnav's far-start
guard (50 km), which refuses a mission whose first waypoint is farther."""
SPEED_MPS = 8.0
"""Ground speed (m/s) the fake vehicle reports, due north (course 0)."""
PARAM_ANSWERS = {"SYSID_MYGCS": 255.0, "MAV_GCS_SYSID": 255.0}
HEARTBEAT_PERIOD_S = 1.0
CONNECT_TIMEOUT_S = 30.0


class _Out:
    """The file pymavlink's MAVLink object writes to: nothing, the caller sends the bytes."""

    def write(self, data: bytes) -> None:
        return None


class FakeAutopilot:
    """The autopilot side of one UDP link: handshake answers, heartbeats, GPS on demand."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port: int = self.sock.getsockname()[1]
        self.mav = mavlink2.MAVLink(_Out(), srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.peer: tuple[str, int] | None = None
        self.fixes_sent = 0
        self.overrides = 0
        self.last_override: Any = None
        self._next_heartbeat_s = 0.0

    def close(self) -> None:
        self.sock.close()

    def send(self, msg: Any) -> None:
        """Pack and send one message to the client (once it has been heard from)."""
        if self.peer is not None:
            self.sock.sendto(msg.pack(self.mav), self.peer)

    def heartbeat_if_due(self, now_s: float) -> None:
        """A rover heartbeat (ArduPilot, MANUAL, armed) once a second, once the client spoke."""
        if self.peer is not None and now_s >= self._next_heartbeat_s:
            self._next_heartbeat_s = now_s + HEARTBEAT_PERIOD_S
            self.send(
                mavlink2.MAVLink_heartbeat_message(
                    mavlink2.MAV_TYPE_GROUND_ROVER,
                    mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA,
                    mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
                    | mavlink2.MAV_MODE_FLAG_SAFETY_ARMED,
                    0,
                    mavlink2.MAV_STATE_ACTIVE,
                    3,
                )
            )

    def send_gps(self, boot_s: float) -> None:
        """One GPS_RAW_INT: 3D fix, driving north at SPEED_MPS from HOME, ``boot_s`` in."""
        north_deg = math.degrees(SPEED_MPS * boot_s / 6_371_008.8)
        self.send(
            mavlink2.MAVLink_gps_raw_int_message(
                int(boot_s * 1e6),
                3,
                round((HOME[0] + north_deg) * 1e7),
                round(HOME[1] * 1e7),
                381_000,
                80,
                120,
                round(SPEED_MPS * 100),
                0,
                12,
            )
        )
        self.fixes_sent += 1

    def wait_override(self, deadline_s: float) -> float | None:
        """Handle input until an RC_CHANNELS_OVERRIDE arrives; its arrival (perf_counter s).

        None when ``deadline_s`` (perf_counter) passes first. Handshake requests met on the
        way are answered.
        """
        while True:
            timeout = deadline_s - time.perf_counter()
            if timeout <= 0.0:
                return None
            ready, _, _ = select.select([self.sock], [], [], timeout)
            if not ready:
                return None
            data, addr = self.sock.recvfrom(65536)
            arrival_s = time.perf_counter()
            self.peer = addr
            got = False
            for msg in self.mav.parse_buffer(data) or ():
                got = self._handle(msg) or got
            if got:
                return arrival_s

    def _handle(self, msg: Any) -> bool:
        """Answer one client message; True for an RC_CHANNELS_OVERRIDE."""
        kind = msg.get_type()
        if kind == "RC_CHANNELS_OVERRIDE":
            self.overrides += 1
            self.last_override = msg
            return True
        if kind == "COMMAND_LONG":
            self.send(mavlink2.MAVLink_command_ack_message(msg.command, 0))
        elif kind == "PARAM_REQUEST_READ" and msg.param_id in PARAM_ANSWERS:
            self.send(
                mavlink2.MAVLink_param_value_message(
                    msg.param_id.encode("ascii"),
                    PARAM_ANSWERS[msg.param_id],
                    mavlink2.MAV_PARAM_TYPE_INT16,
                    1,
                    0,
                )
            )
        return False

    def connect(self, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
        """Heartbeat and a 10 Hz GPS until the client answers a fix with an override."""
        t0 = time.perf_counter()
        boot_s = 0.0
        while time.perf_counter() - t0 < timeout_s:
            now = time.perf_counter()
            self.heartbeat_if_due(now)
            boot_s += 0.1
            self.send_gps(boot_s)
            if self.peer is None:  # not heard from yet: wait for the client's first packet
                self.wait_override(now + 0.1)
                continue
            if self.wait_override(now + 0.1) is not None:
                return
        raise TimeoutError(f"no RC_CHANNELS_OVERRIDE within {timeout_s:g} s")


def far_mission(directory: Path) -> Path:
    """A QGC WPL mission: home at HOME, one waypoint FAR_NORTH_DEG north (never reached)."""
    lat, lon = HOME
    rows = ["QGC WPL 110"]
    for i, (la, lo) in enumerate(((lat, lon), (lat + FAR_NORTH_DEG, lon))):
        rows.append(f"{i}\t{int(i == 0)}\t0\t16\t0\t0\t0\t0\t{la:.8f}\t{lo:.8f}\t0\t1")
    path = directory / "far.waypoints"
    path.write_text("\n".join(rows) + "\n", encoding="ascii")
    return path


def start_gpsnav(port: int, mission: Path, *extra: str) -> subprocess.Popen[bytes]:
    """``gpsnav run`` sending to our UDP port, quiet, in its own process."""
    argv = [*gpsnav_cmd(), "run", "--connect", f"udpout:127.0.0.1:{port}"]
    argv += ["--mission", str(mission), "-q", *extra]
    return subprocess.Popen(argv, env=env(), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)


def start_echo(port: int, kind: str = "echo") -> subprocess.Popen[bytes]:
    """An echo reference process (``kind`` echo or asyncio-echo), sending to our UDP port."""
    argv = [python(), "-m", "benchmarks._autopilot", kind, str(port)]
    return subprocess.Popen(argv, env=env(), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)


def stop(proc: subprocess.Popen[bytes], timeout_s: float = 10.0) -> int:
    """Ask a child to stop (SIGTERM: gpsnav releases the servo), kill it if it will not."""
    if proc.poll() is None:
        proc.terminate()
        try:
            return proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
    return proc.wait()


class _Echo:
    """The echo's work on one UDP socket: say hello, answer each GPS_RAW_INT in ``data``."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.peer = ("127.0.0.1", port)
        self.mav = mavlink2.MAVLink(_Out(), srcSystem=255, srcComponent=190)
        self.heartbeat = mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)  # a GCS
        self.channels = [0] * 18
        self.beat()

    def beat(self) -> None:
        self.sock.sendto(self.heartbeat.pack(self.mav), self.peer)

    def answer(self, data: bytes) -> None:
        for msg in self.mav.parse_buffer(data) or ():
            if msg.get_type() == "GPS_RAW_INT":
                self.channels[0] = 1500 + msg.cog // 100  # the decoded fix, as a navigator's
                out = mavlink2.MAVLink_rc_channels_override_message(1, 1, *self.channels)
                self.sock.sendto(out.pack(self.mav), self.peer)


def echo(port: int) -> None:
    """The bare echo: GPS_RAW_INT in → decode → RC_CHANNELS_OVERRIDE out, until killed."""
    e = _Echo(port)
    while True:
        e.answer(e.sock.recv(65536))


async def asyncio_echo(port: int) -> None:
    """The echo on an asyncio loop, with a service's two timers (10 Hz, 1 Hz), until killed."""
    e = _Echo(port)
    e.sock.setblocking(False)
    loop = asyncio.get_running_loop()

    def readable() -> None:
        while True:
            try:
                data = e.sock.recv(65536)
            except BlockingIOError:
                return
            e.answer(data)

    def every(period_s: float, work: Callable[[], None]) -> None:
        work()
        loop.call_later(period_s, every, period_s, work)

    loop.add_reader(e.sock.fileno(), readable)
    every(0.1, lambda: None)  # the override refresh's timer: a loop turn, nothing sent
    every(HEARTBEAT_PERIOD_S, e.beat)
    await asyncio.Event().wait()


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "echo":
        echo(int(sys.argv[2]))
    elif len(sys.argv) == 3 and sys.argv[1] == "asyncio-echo":
        asyncio.run(asyncio_echo(int(sys.argv[2])))
    else:
        sys.exit("usage: python -m benchmarks._autopilot echo|asyncio-echo PORT")
