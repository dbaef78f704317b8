"""The servo controller firmware's timing, measured on the simulated chip (simavr), in
simulated time (the same on every machine): pulse width per duty byte, frame period, the
pilot's override latency, and flash / RAM size. ``python -m benchmarks.mcu_timing`` prints
one JSON object (the README's "Without an autopilot" numbers come from it).

Override latency: from the end of the pilot's first pulse above 1.5 ms (the controller can
know its width only then) to the start of the first servo pulse of that width, over 200
phases of the pilot's frame against the servo's, both edges measured at the pins.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks._stats import emit
from fake_vehicle.mcu import McuUnavailable, SimMcu, build_firmware
from gpsnav.pwm.frame import steer_frame
from gpsnav.pwm.servo import ServoChannel

PHASES = 200
"""Pilot phases sampled for the latency: 0.1 ms apart over one 20 ms frame."""


def size_bytes(elf: Path) -> dict[str, int]:
    """Flash (.text + .data) and RAM (.data + .bss) of the ELF, from avr-size's columns."""
    out = subprocess.run(["avr-size", str(elf)], capture_output=True, text=True, check=True)
    text, data, bss = (int(x) for x in out.stdout.splitlines()[1].split()[:3])
    return {"flash_bytes": text + data, "ram_bytes": data + bss}


def widths_us(chip: SimMcu) -> dict[str, float]:
    out: dict[str, float] = {}
    chip.pilot(0)
    chip.run(1.2)  # the watchdog's release, so no earlier state lingers
    for duty in (107, 127, 147, 0, 255):
        chip.send(steer_frame(duty))
        out[str(duty)] = round(chip.run(0.1)[-1].width_us, 3)
    worst = 0.0
    channel = ServoChannel()
    for duty in range(256):
        chip.send(steer_frame(duty))
        worst = max(worst, abs(chip.run(0.06)[-1].width_us - channel.byte_to_us(duty)))
    out["worst_error_all_bytes_us"] = round(worst, 3)
    return out


def period_us(chip: SimMcu) -> dict[str, float]:
    chip.take_pulses()
    for k in range(100):
        chip.send(steer_frame(107 + k % 41))
        chip.run(0.1)
    starts = [p.start_s for p in chip.take_pulses()]
    periods = [(b - a) * 1e6 for a, b in zip(starts, starts[1:], strict=False)]
    return {"min": min(periods), "max": max(periods), "mean": statistics.fmean(periods),
            "n": len(periods)}  # fmt: skip


def latency_ms(chip: SimMcu) -> dict[str, float]:
    samples = []
    for i in range(PHASES):
        chip.send(steer_frame(107))
        chip.pilot(0)
        chip.run(0.03 + i * 1e-4)
        chip.pilot(1200)
        chip.run(0.1)
        chip.take_pulses()
        chip.pilot_pulses.clear()
        chip.pilot(1900)
        pulses = chip.run(0.1)
        pilot = next(p for p in chip.pilot_pulses if p.width_us > 1500)
        servo = next(p for p in pulses if abs(p.width_us - 1900) <= 2)
        samples.append((servo.start_s - pilot.start_s - pilot.width_us * 1e-6) * 1e3)
    return {"min": round(min(samples), 3), "max": round(max(samples), 3),
            "mean": round(statistics.fmean(samples), 3), "n": len(samples)}  # fmt: skip


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        try:
            elf, harness = build_firmware(Path(tmp))
        except McuUnavailable as e:
            print(f"mcu_timing: {e}", file=sys.stderr)
            return 1
        with SimMcu(elf, harness) as chip:
            chip.run(0.1)
            p = period_us(chip)
            emit({
                "benchmark": "mcu_timing",
                "what": "servo controller firmware on simavr's ATmega328P at 16 MHz",
                "size": size_bytes(elf),
                "pulse_width_us": widths_us(chip),
                "frame_period_us": {k: round(v, 4) for k, v in p.items()},
                "override_latency_ms": latency_ms(chip),
            })  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
