"""The fake vehicle's ``--servo-mcu``: its steering servo is the servo controller firmware on a
simulated chip. Frames written to its pty move the servo (SERVO_OUTPUT_RAW reports the pulse
measured at the chip's pin); the pilot's steering stick above 1.5 ms takes it over in the
chip; a release or silence gives the pilot's pulse."""

from __future__ import annotations

import os
import tty
from collections.abc import Callable

import pytest
from helpers import VehicleLink, wait_until

from fake_vehicle.mcu import missing_tools
from gpsnav.pwm.frame import release_frame, steer_frame

why = missing_tools()
pytestmark = pytest.mark.skipif(why is not None, reason=f"simulated MCU unavailable: {why}")


def servo_us(link: VehicleLink) -> int:
    return link.vehicle.snapshot().servo_us[1]


@pytest.mark.timeout(60)
def test_servo_mcu_follows_frames_the_pilot_and_its_watchdog(
    vehicle_factory: Callable[..., VehicleLink],
) -> None:
    link = vehicle_factory(servo_mcu=True)
    mcu = link.vehicle.mcu
    assert mcu is not None
    fd = os.open(mcu.path, os.O_RDWR | os.O_NOCTTY)
    tty.setraw(fd)
    try:

        def steer(duty: int, want_us: int, what: str) -> None:
            # frames at the navigator's 10 Hz (of wall time: the vehicle runs 20× faster,
            # so a frame is 2 s of its time apart — more than the 0.5 s watchdog: write
            # until the servo shows it)
            def shown() -> bool:
                os.write(fd, steer_frame(duty))
                return servo_us(link) == want_us

            wait_until(shown, 10, what)

        steer(107, 1563, "the navigator's full right")
        link.vehicle.set_rc(1, 1800)  # the pilot's stick right of centre: takeover
        steer(107, 1800, "the pilot's pulse")
        link.vehicle.set_rc(1, 1450)  # back left of centre: the navigator again
        steer(147, 1438, "the navigator's full left")
        os.write(fd, release_frame())  # released: the pilot's pulse, whatever it is
        wait_until(lambda: servo_us(link) == 1450, 10, "the pilot's pulse after a release")
        steer(120, 1522, "steering again after the release")
        # silence: the pilot's pulse after 1 s of vehicle time (the 0.5 s of neutral before
        # it is 25 ms of wall time here: tests/test_firmware.py measures it)
        wait_until(lambda: servo_us(link) == 1450, 10, "the pilot's pulse on silence")
        assert link.vehicle.counters["fixes_answered"] == 0  # not lock-step: nothing owed
    finally:
        os.close(fd)
