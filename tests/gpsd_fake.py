"""A real gpsd for the tests: gpsfake replays a receiver log from tests/data/nmea into a
private gpsd on a free port, gated until the test's client watches (``Gpsfake``)."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest
from helpers import free_port, until

from gpsnav.link.gpsd import GpsdSource

NMEA_DIR = Path(__file__).parent / "data" / "nmea"
SBIN_PATH = os.pathsep.join(
    [os.environ.get("PATH", ""), "/usr/sbin", "/usr/local/sbin"]
)  # gpsfake starts gpsd, which Debian installs in sbin
GPSFAKE = shutil.which("gpsfake")
GPSD = shutil.which("gpsd", path=SBIN_PATH)
needs_gpsd = pytest.mark.skipif(
    GPSFAKE is None or GPSD is None,
    reason="gpsd / gpsfake not installed (Debian: gpsd gpsd-clients)",
)


class Gpsfake:
    """gpsfake feeding ``log`` (once, one sentence every ``cycle_s``) to a gpsd on ``port``.

    gpsfake writes the log as soon as gpsd is up, watched or not, and gpsd throws away what
    comes before a client watches (a loaded machine lost the whole log that way). So the
    feed is gated: gpsfake runs single-stepped (``-i``, one stdin line per sentence) and
    ``feed()`` opens the gate once the test's client is watching."""

    def __init__(self, log: Path, cycle_s: float = 0.01) -> None:
        self.port = free_port(socket.SOCK_STREAM)
        self.sentences = len(log.read_bytes().splitlines())  # an upper bound
        assert GPSFAKE is not None
        self.proc = subprocess.Popen(
            [GPSFAKE, "-1", "-q", "-i", "-c", str(cycle_s), "-P", str(self.port), str(log)],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            env=dict(os.environ, PATH=SBIN_PATH),
            start_new_session=True,
        )
        deadline = time.monotonic() + 20.0
        while True:  # gpsd is up when its port accepts
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=0.5).close()
                break
            except OSError:
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    err = self.proc.stderr.read().decode() if self.proc.stderr else ""
                    self.stop()
                    pytest.fail(f"gpsfake did not start a gpsd on {self.port}: {err}")
                time.sleep(0.05)  # polling interval, not synchronisation

    async def feed(self, source: GpsdSource, reports_before: int = 0) -> None:
        """Once ``source`` is watching (this gpsd answered it with VERSION, DEVICES and WATCH
        reports, after ``reports_before`` from an earlier gpsd: the device is open), let
        gpsfake write the whole log."""
        await until(
            lambda: source.counts["reports"] >= reports_before + 3, 20.0, "gpsd's WATCH answer"
        )
        self.open_gate()

    def open_gate(self) -> None:
        """Let gpsfake write the whole log (a client must be watching by now)."""
        assert self.proc.stdin is not None
        self.proc.stdin.write(b"\n" * self.sentences)
        self.proc.stdin.flush()

    def stop(self) -> None:
        """SIGTERM, then SIGKILL to its whole session (gpsfake and the gpsd it started)."""
        if self.proc.stdin:
            with contextlib.suppress(BrokenPipeError):
                self.proc.stdin.close()  # a gpsfake waiting at its prompt exits
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)  # its own session (start_new_session)
                self.proc.wait()
        if self.proc.stderr:
            self.proc.stderr.close()
