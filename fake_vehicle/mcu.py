"""The servo controller's real firmware (``firmware/``) on a simulated ATmega328P (simavr).

``build_firmware`` runs ``make -C firmware`` (avr-gcc) and builds the C harness against
libsimavr; ``SimMcu`` drives that harness over a pipe in simulated time: bytes onto the
chip's UART, the pilot's receiver pulse onto its input-capture pin, and the servo pin's
level changes back, timed in simulated CPU cycles. What the servo gets is measured at the
pin, never read from the firmware's variables.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from gpsnav.pwm.frame import decode_frames

F_CPU_HZ = 16_000_000
"""The simulated chip's clock (Hz): an Arduino Uno or Nano."""

FIRMWARE_DIR = Path(__file__).resolve().parents[1] / "firmware"
"""The firmware's sources in this checkout."""

REQUIRED_TOOLS = ("make", "avr-gcc", "cc")


class McuUnavailable(RuntimeError):
    """The firmware or the simulator cannot be built here (tools or libsimavr missing)."""


def missing_tools() -> str | None:
    """Why the simulated MCU cannot be built here, in one line; None when it can."""
    for tool in REQUIRED_TOOLS:
        if shutil.which(tool) is None:
            return f"{tool} not installed (Debian: gcc-avr avr-libc libsimavr-dev)"
    if not Path("/usr/include/simavr/sim_avr.h").exists():
        return "libsimavr headers not installed (Debian: libsimavr-dev)"
    if not (FIRMWARE_DIR / "Makefile").exists():
        return f"no firmware sources at {FIRMWARE_DIR}"
    return None


def build_firmware(build_dir: Path) -> tuple[Path, Path]:
    """Build the firmware ELF and the simavr harness into ``build_dir``: (elf, harness).

    McuUnavailable (with make's output) when the tools are missing or the build fails.
    """
    why = missing_tools()
    if why:
        raise McuUnavailable(why)
    build_dir.mkdir(parents=True, exist_ok=True)
    cmd = ["make", "-s", "-C", str(FIRMWARE_DIR), f"BUILD={build_dir.resolve()}", "all", "harness"]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise McuUnavailable(f"{' '.join(cmd)} failed:\n{done.stdout}{done.stderr}")
    return build_dir / "gpsnav-servo.elf", build_dir / "simharness"


@dataclass(frozen=True, slots=True)
class Pulse:
    """One servo pulse as measured at the pin: rising edge (s of simulated time) and width."""

    start_s: float
    width_us: float


def _edge(rise_cycle: int | None, fields: list[str], pulses: list[Pulse]) -> int | None:
    """One edge ``CYCLE LEVEL`` of a pin: a fall after a rise appends the pulse to
    ``pulses``; the rise cycle still open afterwards (None when there is none)."""
    cycle, level = int(fields[0]), int(fields[1])
    if level:
        return cycle
    if rise_cycle is not None:
        pulses.append(Pulse(rise_cycle / F_CPU_HZ, (cycle - rise_cycle) * 1e6 / F_CPU_HZ))
    return None


class SimMcu:
    """One simulated chip running ``elf``, driven through the harness program (a pipe)."""

    def __init__(self, elf: Path, harness: Path) -> None:
        env = dict(os.environ, SIMHARNESS_LOG="0")
        self._proc = subprocess.Popen(
            [str(harness), str(elf)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            bufsize=1,
            env=env,
        )
        assert self._proc.stdin is not None and self._proc.stdout is not None
        self._in = self._proc.stdin
        self._out = self._proc.stdout
        while True:  # simavr prints what it loaded before the harness is ready
            line = self._out.readline()
            if not line:
                raise McuUnavailable(f"{harness} exited before it was ready")
            if line.startswith("READY"):
                break
        self.cycle = 0
        """Simulated CPU cycles since reset."""
        self._rise_cycle: int | None = None
        self._pilot_rise_cycle: int | None = None
        self.pulses: list[Pulse] = []
        """Every complete servo pulse measured so far (``take_pulses`` empties it)."""
        self.pilot_pulses: list[Pulse] = []
        """Every pulse the harness put on the pilot's input (for latencies)."""

    @property
    def time_s(self) -> float:
        """Simulated time since reset (s)."""
        return self.cycle / F_CPU_HZ

    def send(self, data: bytes) -> None:
        """Put bytes on the chip's UART RX now (they arrive at the baud rate)."""
        if data:
            self._in.write("tx " + " ".join(f"{b:02x}" for b in data) + "\n")

    def pilot(self, width_us: int, period_us: int = 20_000) -> None:
        """The pilot's receiver pulse on ICP1 from its next frame on (0: no pulse)."""
        self._in.write(f"pilot {int(width_us)} {int(period_us)}\n")

    def run(self, duration_s: float) -> list[Pulse]:
        """Advance simulated time; the pulses completed meanwhile (also kept in ``pulses``)."""
        self._in.write(f"run {round(duration_s * 1e6)}\n")
        self._in.flush()
        done: list[Pulse] = []
        while True:
            line = self._out.readline()
            if not line:
                raise RuntimeError("the simulated MCU exited")
            kind, *fields = line.split()
            if kind == "E":
                self._rise_cycle = _edge(self._rise_cycle, fields, done)
            elif kind == "I":
                self._pilot_rise_cycle = _edge(self._pilot_rise_cycle, fields, self.pilot_pulses)
            elif kind == "T":
                self.cycle = int(fields[0])
                break
            elif kind == "X":
                raise RuntimeError(f"the simulated MCU crashed at cycle {fields[0]}")
        self.pulses.extend(done)
        return done

    def take_pulses(self) -> list[Pulse]:
        """The pulses measured since the last call."""
        out, self.pulses = self.pulses, []
        return out

    def close(self) -> None:
        """Stop the simulator."""
        if self._proc.poll() is None:
            try:
                self._in.write("quit\n")
                self._in.flush()
                self._in.close()
            except (BrokenPipeError, OSError):
                pass
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        self._out.close()

    def __enter__(self) -> SimMcu:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


FRAME_S = 0.02
"""The controller's servo frame (s): 50 Hz."""


class PtyServoController:
    """The vehicle's steering servo driven by the servo controller firmware: its UART on a
    pseudo-terminal (the navigator writes its duty frames there), its servo pulse measured
    at the pin, one 20 ms frame at a time, in the vehicle's simulation time."""

    def __init__(self, pilot_us: int) -> None:
        import pty
        import tempfile
        import tty

        self._build = tempfile.TemporaryDirectory(prefix="gpsnav-mcu-")
        elf, harness = build_firmware(Path(self._build.name))
        self.chip = SimMcu(elf, harness)
        self.master, self._slave = pty.openpty()
        tty.setraw(self._slave)
        tty.setraw(self.master)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self._slave)
        """The pty the navigator opens (``gpsnav run --output duty-serial:PATH``)."""
        self._pilot_us = -1
        self.pilot(pilot_us)
        self.pulse_us = 1500
        """The last complete servo pulse (µs) measured at the pin."""
        self._frame_buf = b""
        self.frames = 0
        """Valid frames (steer or release) received so far."""

    def pilot(self, width_us: int) -> None:
        """The pilot's receiver pulse on the controller's input (µs)."""
        if width_us != self._pilot_us:
            self._pilot_us = width_us
            self.chip.pilot(width_us)

    def read(self) -> int:
        """Take what the navigator wrote onto the chip's UART; the valid frames it completed."""
        try:
            data = os.read(self.master, 4096)
        except (BlockingIOError, InterruptedError):
            return 0
        except OSError:  # the navigator closed its end
            return 0
        self.chip.send(data)
        buf = self._frame_buf + data
        start = max((i for i, b in enumerate(buf) if b & 0x80), default=-1)
        if start >= 0 and len(buf) - start < 3:
            buf, self._frame_buf = buf[:start], buf[start:]
        else:
            self._frame_buf = b""
        n = len(decode_frames(buf))
        self.frames += n
        return n

    def advance(self, dt_s: float) -> int:
        """Run the chip ``dt_s`` (one frame or less); the servo pulse (µs) now."""
        pulses = self.chip.run(dt_s)
        self.chip.pulses.clear()
        if pulses:
            self.pulse_us = round(pulses[-1].width_us)
        return self.pulse_us

    def close(self) -> None:
        """Stop the chip, close the pty, remove the build."""
        self.chip.close()
        for fd in (self.master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._build.cleanup()
