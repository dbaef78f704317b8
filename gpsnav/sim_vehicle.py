"""The fake vehicle's process for ``gpsnav sim``: started ahead, told its command line later.

``spawn()`` starts ``python -m fake_vehicle --args-from-stdin`` before gpsnav imports its
own service, so the vehicle's interpreter and imports (a quarter to a third of a second)
run beside gpsnav's on another core instead of after them; ``start()`` gives it its
command line once the service's port is bound, and waits for it to say it is ready. Light
on purpose: asyncio and the standard library only, so it can run before the rest is imported.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import os
import re
import sys
import time
from typing import Any

log = logging.getLogger("gpsnav.sim")

VEHICLE_READY_TIMEOUT_S = 20.0
"""How long to wait for the vehicle process to say it is ready (wall s)."""
STOP_TIMEOUT_S = 5.0
"""How long the vehicle has to exit after SIGTERM before it is killed (wall s)."""


class VehicleError(RuntimeError):
    """The fake vehicle did not start: it exited (its own message is on stderr) or never
    said it was ready."""


class SimVehicle:
    """The fake vehicle's process, and (duty-serial) the navigator's output to the servo
    controller on the vehicle's pty."""

    def __init__(self, proc: asyncio.subprocess.Process) -> None:
        self._proc = proc
        self._outputs: list[Any] = []  # DutySerialOutput (imported with the service)
        self._drain: asyncio.Task[None] | None = None
        self._own_cpus: set[int] | None = None  # this process's CPUs before share_core

    @classmethod
    async def spawn(cls) -> SimVehicle:
        """Start the vehicle's interpreter now; it waits for its command line on stdin."""
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "fake_vehicle", "--args-from-stdin",
            stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE,
        )  # fmt: skip
        return cls(proc)

    async def start(
        self, argv: list[str], want_nmea: bool, want_mcu: bool
    ) -> tuple[str | None, str | None]:
        """Run the vehicle with ``argv`` (its options, without ``python -m fake_vehicle``);
        the NMEA pty's path and the servo controller's pty path, once it says it is ready."""
        proc = self._proc
        assert proc.stdin is not None
        log.info("starting the fake vehicle: %s", " ".join(argv))
        proc.stdin.write((json.dumps(argv) + "\n").encode())
        await proc.stdin.drain()
        proc.stdin.close()
        nmea_path, mcu_path = await self._wait_ready(want_nmea, want_mcu)
        self._drain = asyncio.get_running_loop().create_task(self._keep_reading())
        return nmea_path, mcu_path

    def share_core(self) -> bool:
        """Lock-step: this process and the vehicle's on the one CPU this process runs on,
        until ``terminate``; False where that cannot be done (not Linux, one CPU, refused).

        The two take turns (a fix, then its answer), so one CPU is all they can use, and a
        datagram that wakes a process on the same CPU takes a third of the time of one that
        must wake another CPU (here 25 against 90 µs a round trip, a fifth of a fix's wall
        time). Done once the vehicle is ready, so both start-ups still run side by side.
        """
        try:
            own = os.sched_getaffinity(0)
            with open("/proc/self/stat", encoding="ascii") as f:
                cpu = int(f.read().rsplit(")", 1)[1].split()[36])  # field 39: the CPU last run on
            if len(own) < 2 or cpu not in own:
                return False
            os.sched_setaffinity(self.pid, {cpu})
            os.sched_setaffinity(0, {cpu})
        except (AttributeError, OSError, ValueError, IndexError):  # not Linux, or not allowed
            return False
        self._own_cpus = own
        return True

    @property
    def pid(self) -> int:
        """The vehicle's process id."""
        return self._proc.pid

    @property
    def returncode(self) -> int | None:
        """The vehicle's exit status once it has exited (None while it runs)."""
        return self._proc.returncode

    def add_output(self, output: Any) -> None:
        """An output on the vehicle's pty, closed before the vehicle stops."""
        self._outputs.append(output)

    def terminate(self) -> None:
        """Ask the vehicle to exit (SIGTERM) without waiting (``stop`` waits); this process
        back on the CPUs ``share_core`` found it on."""
        if self._own_cpus is not None:
            with contextlib.suppress(OSError):
                os.sched_setaffinity(0, self._own_cpus)
            self._own_cpus = None
        for out in self._outputs:
            out.close()
        self._outputs.clear()
        if self._proc.returncode is None:
            with contextlib.suppress(ProcessLookupError):
                self._proc.terminate()

    async def stop(self) -> None:
        """Close the servo controller's output, stop the vehicle and wait until it has."""
        self.terminate()
        try:
            await asyncio.wait_for(self._proc.wait(), STOP_TIMEOUT_S)
        except asyncio.TimeoutError:
            self._proc.kill()
            await self._proc.wait()
        if self._drain is not None:
            self._drain.cancel()

    async def _wait_ready(self, want_nmea: bool, want_mcu: bool) -> tuple[str | None, str | None]:
        """Read the vehicle's stdout until it says its outputs are ready."""
        stdout = self._proc.stdout
        assert stdout is not None
        nmea_path: str | None = None
        mcu_path: str | None = None
        mavlink_ready = False
        deadline = time.monotonic() + VEHICLE_READY_TIMEOUT_S
        while not (mavlink_ready and (nmea_path or not want_nmea) and (mcu_path or not want_mcu)):
            remaining = deadline - time.monotonic()
            try:
                line = await asyncio.wait_for(stdout.readline(), max(0.01, remaining))
            except asyncio.TimeoutError:
                raise VehicleError("the fake vehicle did not become ready in time") from None
            if not line:
                status = await self._proc.wait()
                raise VehicleError(f"the fake vehicle exited at start (status {status})")
            text = line.decode(errors="replace").strip()
            log.debug("vehicle: %s", text)
            if "nmea" in text or "servo-mcu" in text:
                m = re.search(r"(/dev/\S+)", text)
                if m and "servo-mcu" in text:
                    mcu_path = m.group(1)
                elif m:
                    nmea_path = m.group(1)
            elif "ready" in text:
                mavlink_ready = True
        return nmea_path, mcu_path

    async def _keep_reading(self) -> None:
        """Keep reading the vehicle's stdout so it never blocks on a full pipe."""
        stdout = self._proc.stdout
        assert stdout is not None
        while await stdout.readline():
            pass
