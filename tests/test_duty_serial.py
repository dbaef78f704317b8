"""``gpsnav run --output duty-serial``: no autopilot, the paper's serial line to the servo
controller. The real CLI in its own process, NMEA in over UDP, its frames out on a
pseudo-terminal — and those bytes driven into the real firmware on the simulated chip."""

from __future__ import annotations

import json
import os
import pty
import signal
import socket
import subprocess
import sys
import time
import tty
from collections.abc import Iterator
from datetime import datetime, timedelta, timezone
from pathlib import Path

import pytest
from gpsd_fake import GPSD, GPSFAKE, NMEA_DIR, Gpsfake
from helpers import free_port, until

from fake_vehicle.mcu import McuUnavailable, SimMcu, build_firmware
from fake_vehicle.nmea_out import rmc_sentence
from gpsnav.config import Config, ConfigError
from gpsnav.link.output import DutySerialOutput, parse_duty_serial
from gpsnav.pwm.frame import TYPE_RELEASE, TYPE_STEER, decode_frames

HOME = (15.5, 32.53)
T0 = datetime(2026, 12, 16, 12, 0, tzinfo=timezone.utc)


@pytest.fixture(scope="module")
def chip_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path] | None:
    try:
        return build_firmware(tmp_path_factory.mktemp("firmware"))
    except McuUnavailable:
        return None  # the serial tests still run; the chip's part is skipped


@pytest.fixture
def serial_pty() -> Iterator[tuple[int, str]]:
    """(master fd, slave path): gpsnav writes to the slave, the test reads the master."""
    master, slave = pty.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    os.set_blocking(master, False)
    yield master, path
    os.close(master)
    os.close(slave)


class Run:
    """``gpsnav run`` in its own process, fed RMC over UDP, its frames read from the pty."""

    def __init__(self, tmp_path: Path, master: int, slave: str, *extra: str) -> None:
        self.master = master
        self.port = free_port()
        mission = tmp_path / "east.csv"
        mission.write_text("lat,lon\n15.5,32.54\n", encoding="utf-8")  # 1.07 km east
        self.json = tmp_path / "run.json"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "gpsnav.cli", "run", "--mission", str(mission),
             "--nmea", f"udpin:127.0.0.1:{self.port}", "--output", f"duty-serial:{slave}",
             "--json", str(self.json), *extra],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.fix_n = 0
        self.frames: list[tuple[float, int, int]] = []  # (wall s, type, value)
        self._buf = b""
        self.raw: list[tuple[float, bytes]] = []

    def send_fix(self, valid: bool = True) -> None:
        utc = T0 + timedelta(seconds=0.2 * self.fix_n)
        self.fix_n += 1
        lat, lon = HOME if valid else (None, None)
        line = rmc_sentence(utc, lat, lon, speed_mps=5.0, course_deg=0.0)
        self.sock.sendto(line.encode("ascii"), ("127.0.0.1", self.port))

    def read(self) -> None:
        try:
            data = os.read(self.master, 4096)
        except (BlockingIOError, OSError):
            return
        now = time.monotonic()
        self.raw.append((now, data))
        self._buf += data
        # keep an incomplete last frame's bytes for the next read
        cut = max(self._buf.rfind(bytes([b])) for b in range(0x80, 0x90))
        if 0 <= cut > len(self._buf) - 3:
            whole, self._buf = self._buf[:cut], self._buf[cut:]
        else:
            whole, self._buf = self._buf, b""
        self.frames.extend((now, t, v) for t, v in decode_frames(whole))

    def feed_until(self, done: object, timeout_s: float, valid: bool, what: str) -> None:
        """Send a fix every 0.2 s (the receiver's rate) and read frames until ``done()``."""
        deadline = time.monotonic() + timeout_s
        next_fix = 0.0
        while not done():  # type: ignore[operator]
            now = time.monotonic()
            if now > deadline or self.proc.poll() is not None:
                err = self.proc.stderr.read() if self.proc.poll() is not None else ""
                raise AssertionError(f"timed out waiting for {what}; frames {self.frames[-5:]}"
                                     f"\n{err}")  # fmt: skip
            if now >= next_fix:
                self.send_fix(valid)
                next_fix = now + 0.2
            self.read()
            time.sleep(0.01)  # polling interval, not synchronisation

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 10
        while self.proc.poll() is None and time.monotonic() < deadline:
            self.read()
            time.sleep(0.01)  # polling interval, not synchronisation
        if self.proc.poll() is None:
            self.proc.kill()
        rc = self.proc.wait()
        for _ in range(3):
            self.read()
        self.sock.close()
        return rc


def count(frames: list[tuple[float, int, int]], kind: int, value: int | None = None) -> int:
    return sum(1 for _, t, v in frames if t == kind and (value is None or v == value))


@pytest.mark.timeout(60)
def test_run_steers_holds_releases_and_releases_at_exit(
    tmp_path: Path, serial_pty: tuple[int, str]
) -> None:
    master, slave = serial_pty
    run = Run(tmp_path, master, slave, "--gps-timeout", "0.6")
    try:
        # heading north with the waypoint due east: full right, the paper's limit 107
        run.feed_until(lambda: count(run.frames, TYPE_STEER, 107) >= 10, 20, True, "steering")
        assert {v for _, t, v in run.frames if t == TYPE_STEER} == {107}
        # the receiver has no fix (void RMC, empty position): after --gps-timeout neutral,
        # after release_after_s (1 s) more the release
        n = len(run.frames)
        run.feed_until(lambda: count(run.frames[n:], TYPE_RELEASE) >= 1, 10, False, "release")
        after = run.frames[n:]
        first_release = next(i for i, (_, t, _v) in enumerate(after) if t == TYPE_RELEASE)
        first_neutral = next(i for i, (_, t, v) in enumerate(after) if (t, v) == (TYPE_STEER, 127))
        holding = after[first_neutral:first_release]
        assert all((t, v) == (TYPE_STEER, 127) for _, t, v in holding), after[:12]
        assert after[first_release][0] - holding[0][0] >= 0.9
        # the fix is back: steering again
        n = len(run.frames)
        run.feed_until(lambda: count(run.frames[n:], TYPE_STEER, 107) >= 3, 10, True, "resume")
        n = len(run.frames)
    finally:
        rc = run.stop()
    assert rc == 0
    # SIGTERM: the release frame, release_repeats (5) times, is the last word
    tail = run.frames[n:]
    assert count(tail, TYPE_RELEASE) == 5 and tail[-1][1] == TYPE_RELEASE, tail[-8:]
    summary = json.loads(run.json.read_text())
    assert summary["output_counts"]["releases"] >= 6
    assert summary["nmea_counts"]["fix"] >= 5, summary["nmea_counts"]

    # the steering frames arrive at least at the refresh rate: the controller's 0.5 s
    # watchdog never fires while gpsnav steers
    steer_times = [s for s, t, v in run.frames if t == TYPE_STEER and v == 107][:10]
    assert max(b - a for a, b in zip(steer_times, steer_times[1:], strict=False)) < 0.5


@pytest.mark.timeout(60)
def test_the_bytes_gpsnav_sends_drive_the_real_firmware(
    tmp_path: Path, serial_pty: tuple[int, str], chip_files: tuple[Path, Path] | None
) -> None:
    if chip_files is None:
        pytest.skip("simulated MCU unavailable (gcc-avr, avr-libc, libsimavr-dev)")
    master, slave = serial_pty
    run = Run(tmp_path, master, slave)
    try:
        run.feed_until(lambda: count(run.frames, TYPE_STEER, 107) >= 10, 20, True, "steering")
    finally:
        rc = run.stop()
    assert rc == 0
    with SimMcu(*chip_files) as chip:
        chip.pilot(1250)  # the pilot's stick, below 1.5 ms: no takeover
        chip.run(0.1)
        last_s = run.raw[0][0]
        for at_s, data in run.raw:  # the bytes as they came, at their wall-clock spacing
            chip.run(min(at_s - last_s, 1.0))
            chip.send(data)
            last_s = at_s
        chip.run(0.05)
        after_release = chip.run(0.3)
    widths = [round(p.width_us) for p in chip.pulses[5:]]
    assert widths.count(1563) >= 10  # byte 107 → 1563 µs at the servo pin
    assert set(widths) <= {1563, 1500, 1250}, set(widths)  # neutral, or the pilot's
    assert all(abs(p.width_us - 1250) <= 2 for p in after_release)  # released: the pilot's


def test_duty_serial_config() -> None:
    assert parse_duty_serial("duty-serial:/dev/ttyUSB0") == ("/dev/ttyUSB0", 57600)
    assert parse_duty_serial("duty-serial:/dev/ttyAMA0,115200") == ("/dev/ttyAMA0", 115200)
    for bad in ("duty-serial:", "duty-serial:/dev/x,fast", "serial:/dev/x"):
        with pytest.raises(ValueError):
            parse_duty_serial(bad)
    with pytest.raises(ConfigError, match="GPS from nmea or gpsd"):
        Config(output="duty-serial:/dev/ttyUSB0")
    with pytest.raises(ConfigError):
        Config(output="pwm:/dev/ttyUSB0", nmea="x")
    assert Config(output="duty-serial:/dev/ttyUSB0", gps="gpsd").external_gps
    with pytest.raises(ConfigError, match="one servo"):
        Config(output="duty-serial:/dev/ttyUSB0", gps="gpsd", throttle_pwm_us=1600)
    with pytest.raises(ConfigError, match="two GPS sources"):
        Config(nmea="/dev/ttyACM0", gps="gpsd")


def test_duty_serial_output_that_cannot_open_says_so(tmp_path: Path) -> None:
    import asyncio

    from gpsnav.link.reconnect import LinkError

    out = DutySerialOutput(f"duty-serial:{tmp_path / 'no-such-port'}")
    with pytest.raises(LinkError, match="servo controller"):
        asyncio.run(out.start())


@pytest.mark.timeout(90)
def test_run_with_gps_from_the_real_gpsd(tmp_path: Path, serial_pty: tuple[int, str]) -> None:
    """``gpsnav run --gps gpsd --output duty-serial``: a parked receiver's log replayed by
    gpsfake into a private gpsd; gpsnav holds neutral (too slow for a course) and releases
    at exit."""
    if GPSFAKE is None or GPSD is None:
        pytest.skip("gpsd / gpsfake not installed (Debian: gpsd gpsd-clients)")
    master, slave = serial_pty
    gpsd = Gpsfake(NMEA_DIR / "sirfstarv-nmea.log", cycle_s=0.02)
    mission = tmp_path / "north.csv"
    mission.write_text("lat,lon\n44.075,-121.3143\n", encoding="utf-8")  # 680 m north
    out = tmp_path / "run.json"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gpsnav.cli", "run", "--mission", str(mission),
         "--gps", f"gpsd:127.0.0.1:{gpsd.port}", "--output", f"duty-serial:{slave}",
         "--json", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    run = Run.__new__(Run)  # only its frame reader
    run.master, run.frames, run._buf, run.raw = master, [], b"", []
    try:
        assert proc.stderr is not None
        while "GPS up: connected to gpsd" not in (line := proc.stderr.readline()):
            assert line, "gpsnav exited before it connected to gpsd"
        gpsd.open_gate()  # gpsnav watches: gpsfake may feed the log now
        deadline = time.monotonic() + 60
        while count(run.frames, TYPE_STEER, 127) < 5:
            assert time.monotonic() < deadline and proc.poll() is None, run.frames[-5:]
            run.read()
            time.sleep(0.01)  # polling interval, not synchronisation
        n = len(run.frames)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0, proc.stderr.read() if proc.stderr else ""
        for _ in range(3):
            run.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        gpsd.stop()
    assert {v for _, t, v in run.frames[:n] if t == TYPE_STEER} == {127}
    assert count(run.frames[n:], TYPE_RELEASE) == 5
    summary = json.loads(out.read_text())
    assert summary["gpsd_counts"]["fix"] >= 1
    assert any("too slow" in e["reason"] for e in summary["events"])


def test_duty_serial_output_survives_the_port_going_away(tmp_path: Path) -> None:
    """The adapter unplugged (the pty's other end closed): the write fails, the output is
    down and counts it, nothing raises; it keeps trying to reopen until closed."""
    import asyncio

    from gpsnav.link.output import RELEASE, Command

    master, slave = pty.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    states: list[tuple[bool, str]] = []

    async def go() -> DutySerialOutput:
        out = DutySerialOutput(
            f"duty-serial:{path}", on_state=lambda up, why: states.append((up, why)),
            reconnect_min_s=0.05, reconnect_max_s=0.1,
        )  # fmt: skip
        await out.start()
        assert out.send(Command(107))
        assert decode_frames(os.read(master, 64)) == [(TYPE_STEER, 107)]
        os.close(master)
        os.close(slave)
        for _ in range(3):  # the first write after the drop fails: then it is down
            out.send(Command(107))
        assert not out.up
        assert not out.send(RELEASE)
        # it tries to reopen, and fails: the pty is gone
        await until(lambda: "cannot open" in out.state_reason, 10.0, "a failed reopen")
        assert not out.up and out.counts["reconnects"] == 0
        out.close()
        return out

    out = asyncio.run(go())
    assert out.counts["frames"] == 1 and out.counts["dropped"] >= 2
    assert [up for up, _ in states][:2] == [True, False]
    assert "closed" in states[-1][1] or not states[-1][0]
