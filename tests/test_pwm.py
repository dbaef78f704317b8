"""The controlling MCU's arithmetic against the paper's numbers (eq. 5, 6, timer, limits)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpsnav.pwm.duty import DEFAULT_GAIN, NEUTRAL_BYTE, duty_byte
from gpsnav.pwm.pic import pic_timer_reload, pulse_width_counts
from gpsnav.pwm.servo import ServoChannel
from gpsnav.pwm.takeover import pilot_has_taken_over

DET = settings(derandomize=True, max_examples=300, deadline=None)
errors = st.floats(min_value=-360.0, max_value=360.0, allow_nan=False)


def test_duty_byte_paper_limits() -> None:
    assert duty_byte(0.0) == 127  # neutral
    assert duty_byte(180.0) == 107  # full right at the limit (the paper's 107)
    assert duty_byte(-180.0) == 147  # full left (147)
    assert duty_byte(10.0) == 127 - round(DEFAULT_GAIN * 10.0)  # proportional, right below 127
    assert duty_byte(-10.0) == 127 + round(DEFAULT_GAIN * 10.0)
    assert duty_byte(30.0, gain=1.0, limit=127) == 97
    assert duty_byte(1000.0, gain=1.0, limit=127) == 0
    assert duty_byte(-1000.0, gain=1.0, limit=127) == 254  # 127 + 127: the left side clamps too


def test_duty_byte_refuses_bad_limits() -> None:
    with pytest.raises(ValueError):
        duty_byte(1.0, limit=128)
    with pytest.raises(ValueError):
        duty_byte(float("nan"))


@DET
@given(errors, st.floats(0.01, 5.0), st.integers(0, 127))
def test_duty_byte_bounds_and_symmetry(error: float, gain: float, limit: int) -> None:
    b = duty_byte(error, gain, limit)
    assert 127 - limit <= b <= 127 + limit
    assert duty_byte(-error, gain, limit) - 127 == -(b - 127)
    if error > 0:
        assert b <= 127  # a right turn never moves the byte above neutral


@DET
@given(errors, errors, st.floats(0.01, 5.0))
def test_duty_byte_monotonic(e1: float, e2: float, gain: float) -> None:
    lo, hi = sorted((e1, e2))
    assert duty_byte(lo, gain) >= duty_byte(hi, gain)  # more right error → lower byte


def test_pic_timer_paper_numbers() -> None:
    # T = 256 − 20 ms / (4 · 256 / 10 MHz) = 60.69 → 61 (the paper prints prescaler 8)
    assert pic_timer_reload(20e-3, 256, 10e6) == 61
    with pytest.raises(ValueError, match="8-bit"):
        pic_timer_reload(20e-3, 8, 10e6)  # 6250 counts: the paper's misprint, refused
    with pytest.raises(ValueError):
        pic_timer_reload(0.0, 256, 10e6)


def test_pulse_width_counts_paper_number() -> None:
    assert pulse_width_counts(1.5e-3, 10e6) == 3750  # eq. 6
    assert pulse_width_counts(1.0e-3, 10e6) == 2500
    assert pulse_width_counts(2.0e-3, 20e6) == 10000


def test_pilot_takeover_switch() -> None:
    assert pilot_has_taken_over(1501)
    assert pilot_has_taken_over(2000)
    assert not pilot_has_taken_over(1500)  # "longer than 1.5 ms"
    assert not pilot_has_taken_over(1000)
    assert not pilot_has_taken_over(0)  # no receiver
    assert not pilot_has_taken_over(65535)  # channel unused
    assert pilot_has_taken_over(1700, threshold_us=1600)


def test_byte_to_us_default_channel() -> None:
    ch = ServoChannel()
    assert ch.byte_to_us(NEUTRAL_BYTE) == 1500  # 127 ↔ trim exactly
    assert ch.byte_to_us(0) == 1900  # full right → above trim (autopilot sense)
    assert ch.byte_to_us(255) == 1100
    assert ch.byte_to_us(107) == round(1500 + 20 / 127 * 400)  # the paper's full right: 1563
    assert ch.byte_to_us(147) == round(1500 - 20 / 128 * 400)  # full left: 1438
    rev = ServoChannel(reversed=True)
    assert rev.byte_to_us(107) == 2 * 1500 - ch.byte_to_us(107)
    assert rev.byte_to_us(NEUTRAL_BYTE) == 1500
    assert ch.us_to_byte(1500) == 127
    assert ch.us_to_byte(3000) == 0  # clamped
    assert ch.us_to_byte(500) == 255


def test_asymmetric_trim() -> None:
    ch = ServoChannel(min_us=1000, trim_us=1400, max_us=2000)
    assert ch.byte_to_us(127) == 1400
    assert ch.byte_to_us(0) == 2000
    assert ch.byte_to_us(255) == 1000


def test_servo_channel_validation() -> None:
    with pytest.raises(ValueError):
        ServoChannel(min_us=1500, trim_us=1500, max_us=1900)
    with pytest.raises(ValueError):
        ServoChannel().byte_to_us(256)


@st.composite
def channels(draw: st.DrawFn) -> ServoChannel:
    trim = draw(st.integers(1200, 1800))
    lo = trim - draw(st.integers(128, 600))  # each side ≥ 128 µs: one byte step ≥ 1 µs
    hi = trim + draw(st.integers(128, 600))
    return ServoChannel(min_us=lo, trim_us=trim, max_us=hi, reversed=draw(st.booleans()))


@DET
@given(channels(), st.integers(0, 255))
def test_byte_us_round_trip(ch: ServoChannel, b: int) -> None:
    us = ch.byte_to_us(b)
    assert ch.min_us <= us <= ch.max_us
    assert ch.us_to_byte(us) == b


@DET
@given(channels(), st.integers(0, 254))
def test_byte_to_us_monotonic(ch: ServoChannel, b: int) -> None:
    # lower byte = more right = higher µs (lower when reversed)
    if ch.reversed:
        assert ch.byte_to_us(b) <= ch.byte_to_us(b + 1)
    else:
        assert ch.byte_to_us(b) >= ch.byte_to_us(b + 1)


def test_override_values_follow_spec_section_3() -> None:
    from gpsnav.pwm.override import UNCHANGED_US, override_values, release_value

    v = override_values({1: 1563})
    assert len(v) == 18
    assert v[0] == 1563
    assert all(x == UNCHANGED_US for x in v[1:])  # never 0 for a channel we do not drive
    r = override_values(release=(1, 3, 12))
    assert r[0] == 0 and r[2] == 0  # channels 1–8 release with 0
    assert r[11] == 65534  # channels 9–18 release with 65534
    assert r[1] == UNCHANGED_US
    both = override_values({3: 1650}, release=(1,))
    assert (both[0], both[2]) == (0, 1650)
    assert release_value(8) == 0 and release_value(9) == 65534
    with pytest.raises(ValueError):
        override_values({19: 1500})
    with pytest.raises(ValueError):
        override_values({1: 0})  # 0 would be a release, not a pulse
