"""The servo controller firmware: its mapping and framing against gpsnav.pwm, and its real
machine code on a simulated ATmega328P (simavr) measured at the servo pin."""

from __future__ import annotations

import random
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from fake_vehicle.mcu import FIRMWARE_DIR, McuUnavailable, Pulse, SimMcu, build_firmware
from gpsnav.pwm.frame import crc7, decode_frames, release_frame, steer_frame
from gpsnav.pwm.servo import ServoChannel

FRAME_S = 0.020
TOLERANCE_US = 2.0
HOST_CC = shutil.which("cc")


@pytest.fixture(scope="module")
def firmware(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    try:
        return build_firmware(tmp_path_factory.mktemp("firmware"))
    except McuUnavailable as e:
        pytest.skip(f"simulated MCU unavailable: {str(e).splitlines()[0]}")


@pytest.fixture
def mcu(firmware: tuple[Path, Path]) -> Iterator[SimMcu]:
    with SimMcu(*firmware) as chip:
        chip.run(0.1)  # past reset and the first frames
        chip.take_pulses()
        yield chip


def host_program(tmp_path: Path, body: str) -> list[str]:
    """Compile ``body`` (C, with the firmware's pure headers) for this host and run it."""
    if HOST_CC is None:
        pytest.skip("no host C compiler (cc)")
    src = tmp_path / "prog.c"
    src.write_text('#include <stdio.h>\n#include "servo_map.h"\n#include "frame.h"\n' + body)
    exe = tmp_path / "prog"
    subprocess.run([HOST_CC, "-I", str(FIRMWARE_DIR), "-o", str(exe), str(src)], check=True)
    return subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()


# --- the firmware's pure code, compiled for the host ----------------------------------------


def test_firmware_byte_to_us_is_gpsnav_mapping_for_every_byte(tmp_path: Path) -> None:
    out = host_program(
        tmp_path, 'int main(void){for(int d=0;d<256;d++)printf("%u\\n",byte_to_us(d));}'
    )
    channel = ServoChannel()
    assert [int(us) for us in out] == [channel.byte_to_us(d) for d in range(256)]


def test_firmware_crc7_is_gpsnav_crc7(tmp_path: Path) -> None:
    out = host_program(
        tmp_path,
        'int main(void){for(int a=128;a<256;a++)for(int b=0;b<128;b++)printf("%u\\n",crc7(a,b));}',
    )
    assert [int(c) for c in out] == [crc7(a, b) for a in range(128, 256) for b in range(128)]


def test_frame_detects_every_single_bit_flip() -> None:
    for duty in range(256):
        frame = steer_frame(duty)
        assert decode_frames(frame) == [(0, duty)]
        for bit in range(24):
            bad = bytearray(frame)
            bad[bit // 8] ^= 1 << (bit % 8)
            assert decode_frames(bytes(bad)) == []


# --- the real firmware on the simulated chip --------------------------------------------------


def steady_width(pulses: list[Pulse]) -> float:
    """The width all of the last pulses share (asserts they agree)."""
    widths = {round(p.width_us, 3) for p in pulses[-2:]}
    assert len(widths) == 1, pulses[-4:]
    return widths.pop()


def test_pulse_width_per_byte_within_2us_of_the_mapping(mcu: SimMcu) -> None:
    channel = ServoChannel()
    worst = 0.0
    for duty in range(256):
        mcu.send(steer_frame(duty))
        pulses = mcu.run(3 * FRAME_S)
        error = abs(steady_width(pulses) - channel.byte_to_us(duty))
        worst = max(worst, error)
        assert error <= TOLERANCE_US, (duty, pulses)
    assert worst <= TOLERANCE_US


@pytest.mark.parametrize(("duty", "us"), [(107, 1563), (127, 1500), (147, 1438)])
def test_the_papers_limits_and_trim(mcu: SimMcu, duty: int, us: int) -> None:
    mcu.send(steer_frame(duty))
    assert steady_width(mcu.run(3 * FRAME_S)) == pytest.approx(us, abs=TOLERANCE_US)


def test_frame_period_is_20ms_within_0_1_percent(mcu: SimMcu) -> None:
    for i in range(60):  # the navigator's frames at 10 Hz between pulses
        mcu.send(steer_frame(107 + i % 41))
        mcu.run(0.1)
    starts = [p.start_s for p in mcu.take_pulses()]
    periods = [b - a for a, b in zip(starts, starts[1:], strict=False)]
    assert len(periods) > 250
    assert all(abs(p - FRAME_S) <= FRAME_S * 1e-3 for p in periods), (min(periods), max(periods))


def override_latency_s(mcu: SimMcu, phase_s: float) -> float:
    """From the end of the pilot's first pulse above 1.5 ms (when the MCU can know its
    width) to the start of the first servo pulse of that width, both measured at the pins."""
    mcu.send(steer_frame(107))
    mcu.pilot(0)  # restart the pilot's frames at another phase against the servo's
    mcu.run(0.03 + phase_s)
    mcu.pilot(1200)
    assert steady_width(mcu.run(0.1)) == pytest.approx(1563, abs=TOLERANCE_US)
    mcu.take_pulses()
    mcu.pilot_pulses.clear()
    mcu.pilot(1900)
    pulses = mcu.run(0.1)
    pilot = next(p for p in mcu.pilot_pulses if p.width_us > 1500)
    servo = next(p for p in pulses if abs(p.width_us - 1900) <= TOLERANCE_US)
    assert all(abs(p.width_us - 1900) <= TOLERANCE_US for p in pulses if p.start_s > servo.start_s)
    return servo.start_s - (pilot.start_s + pilot.width_us * 1e-6)


def test_pilot_above_1500us_takes_the_servo_within_one_frame(mcu: SimMcu) -> None:
    latencies = [override_latency_s(mcu, phase_ms * 1e-3) for phase_ms in range(0, 20, 1)]
    # a pulse that ends in the last 100 µs of a frame waits for the next one
    assert all(0 < s <= FRAME_S + 1e-4 for s in latencies), latencies
    assert max(latencies) - min(latencies) > 0.015  # the phases were really different


def test_pilot_below_1500us_leaves_the_navigator_steering(mcu: SimMcu) -> None:
    mcu.send(steer_frame(147))
    mcu.pilot(1800)
    assert steady_width(mcu.run(0.1)) == pytest.approx(1800, abs=TOLERANCE_US)
    for width_us in (1500, 1450, 1000):  # 1.5 ms exactly is not "above"
        mcu.pilot(width_us)
        mcu.send(steer_frame(147))
        assert steady_width(mcu.run(0.1)) == pytest.approx(1438, abs=TOLERANCE_US)


def test_watchdog_neutral_after_half_a_second_then_the_pilot(mcu: SimMcu) -> None:
    mcu.pilot(1300)
    last_frame_s = mcu.time_s + 0.0006  # three bytes at 57600 baud
    mcu.send(steer_frame(147))
    pulses = mcu.run(1.6)
    for p in pulses:
        since_s = p.start_s - last_frame_s
        if FRAME_S < since_s < 0.5 - FRAME_S:
            assert p.width_us == pytest.approx(1438, abs=TOLERANCE_US)
        elif 0.5 + FRAME_S < since_s < 1.0 - FRAME_S:
            assert p.width_us == pytest.approx(1500, abs=TOLERANCE_US)  # neutral
        elif since_s > 1.0 + FRAME_S:
            assert p.width_us == pytest.approx(1300, abs=TOLERANCE_US)  # the pilot's
    assert not any(
        abs(p.width_us - 1438) <= TOLERANCE_US for p in pulses if p.start_s > last_frame_s + 0.52
    ), "a frozen deflection"


def test_watchdog_without_a_pilot_stays_neutral(mcu: SimMcu) -> None:
    mcu.send(steer_frame(107))
    mcu.run(0.1)
    pulses = mcu.run(2.0)
    assert all(p.width_us == pytest.approx(1500, abs=TOLERANCE_US) for p in pulses[-70:])


def test_release_hands_the_servo_to_the_pilot_at_once(mcu: SimMcu) -> None:
    mcu.pilot(1250)
    mcu.send(steer_frame(107))
    assert steady_width(mcu.run(0.1)) == pytest.approx(1563, abs=TOLERANCE_US)
    mcu.send(release_frame())
    pulses = mcu.run(0.1)
    assert all(p.width_us == pytest.approx(1250, abs=TOLERANCE_US) for p in pulses[2:])
    mcu.send(steer_frame(110))  # and a steer frame takes it back
    assert steady_width(mcu.run(0.1)) == pytest.approx(ServoChannel().byte_to_us(110), abs=2)


def test_corrupted_frames_are_ignored(mcu: SimMcu) -> None:
    mcu.send(steer_frame(120))
    assert steady_width(mcu.run(0.1)) == pytest.approx(ServoChannel().byte_to_us(120), abs=2)
    for duty, bit in ((107, 0), (147, 9), (20, 17), (230, 6)):
        bad = bytearray(steer_frame(duty))
        bad[bit // 8] ^= 1 << (bit % 8)
        mcu.send(bytes(bad))
        pulses = mcu.run(0.1)
        assert steady_width(pulses) == pytest.approx(ServoChannel().byte_to_us(120), abs=2)


def test_a_lost_byte_costs_one_frame_only(mcu: SimMcu) -> None:
    channel = ServoChannel()
    mcu.send(steer_frame(107)[:2])  # the check byte lost, the next frame right behind
    mcu.send(steer_frame(140))
    assert steady_width(mcu.run(0.1)) == pytest.approx(channel.byte_to_us(140), abs=2)
    mcu.send(steer_frame(107)[1:])  # the start byte lost
    mcu.send(steer_frame(115))
    assert steady_width(mcu.run(0.1)) == pytest.approx(channel.byte_to_us(115), abs=2)


def test_a_noisy_line_never_moves_the_servo_to_a_value_not_sent(mcu: SimMcu) -> None:
    """Seeded: 300 frames at 10 Hz, a quarter of them with a byte lost, flipped or added;
    every pulse is neutral or the width of a frame that was sent."""
    rng = random.Random(13)
    channel = ServoChannel()
    sent = {1500}
    for _ in range(300):
        duty = rng.randrange(256)
        frame = bytearray(steer_frame(duty))
        fault = rng.random()
        if fault < 0.08:
            del frame[rng.randrange(3)]
        elif fault < 0.16:
            frame[rng.randrange(3)] ^= 1 << rng.randrange(8)
        elif fault < 0.25:
            frame.insert(rng.randrange(4), rng.randrange(256))
        else:
            sent.add(channel.byte_to_us(duty))
        # a flipped or added byte can still form a frame from the previous one's tail
        # only if its CRC-7 matches: then it is a frame that was sent
        sent.update(channel.byte_to_us(v) for t, v in decode_frames(bytes(frame)) if t == 0)
        mcu.send(bytes(frame))
        mcu.run(0.1)
    pulses = mcu.take_pulses()
    assert len(pulses) >= 1490
    assert all(any(abs(p.width_us - us) <= TOLERANCE_US for us in sent) for p in pulses)


def test_a_pilot_pulse_in_step_with_the_servo_never_stalls_the_controller(mcu: SimMcu) -> None:
    """The pilot's pulse ending just before the servo's (same period, 1.5 ms): its capture
    interrupt must never swallow the frame's compare interrupt (found in simavr: a TIFR1
    write there cleared a pending compare B, and the output froze after ~2 s)."""
    channel = ServoChannel()
    mcu.pilot(1500)
    for k in range(150):
        duty = 107 + (k * 7) % 41
        mcu.send(steer_frame(duty))
        width_us = mcu.run(0.2)[-1].width_us
        assert width_us == pytest.approx(channel.byte_to_us(duty), abs=TOLERANCE_US), k
