"""The steering outputs: what each carries for a Command (RC override µs, MANUAL_CONTROL axes)."""

from __future__ import annotations

import pytest

from gpsnav.link.mavlink import MavlinkLink
from gpsnav.link.output import (
    RELEASE,
    Command,
    ManualControlOutput,
    RcOverrideOutput,
    manual_control_axes,
)
from gpsnav.pwm.override import UNCHANGED_US
from gpsnav.pwm.servo import ServoChannel, byte_to_deflection


def override(throttle_channel: int | None = None) -> RcOverrideOutput:
    link = MavlinkLink("udpin:127.0.0.1:0")  # never started: values() needs no socket
    return RcOverrideOutput(link, (1, 1), 1, ServoChannel(), throttle_channel)


def test_override_drives_the_steering_channel_and_leaves_the_others() -> None:
    out = override().values(Command(107))
    assert out[0] == 1563  # full right at the paper's limit on a 1100/1500/1900 channel
    assert all(v == UNCHANGED_US for v in out[1:])


def test_override_throttle_goes_with_steering_and_is_released_with_it() -> None:
    rc = override(throttle_channel=3)
    out = rc.values(Command(147, 1650))
    assert (out[0], out[2]) == (1438, 1650)
    rel = rc.values(RELEASE)
    assert (rel[0], rel[1], rel[2]) == (0, UNCHANGED_US, 0)


def test_override_without_throttle_in_the_command_leaves_it() -> None:
    assert override(throttle_channel=3).values(Command(127))[2] == UNCHANGED_US


@pytest.mark.parametrize(
    ("byte", "deflection"), [(0, 1.0), (107, 20 / 127), (127, 0.0), (147, -20 / 128), (255, -1.0)]
)
def test_byte_deflection_is_the_servo_mapping(byte: int, deflection: float) -> None:
    assert byte_to_deflection(byte) == pytest.approx(deflection)
    assert ServoChannel().byte_to_us(byte) == ServoChannel().deflection_to_us(deflection)


def test_manual_control_axes() -> None:
    assert manual_control_axes(Command(107)) == (157, 500)  # right roll, zero thrust
    assert manual_control_axes(Command(147, 1800)) == (-156, 800)
    assert manual_control_axes(Command(127, 2100)) == (0, 1000)  # clamped
    assert manual_control_axes(Command(0, 1000)) == (1000, 0)


def test_manual_control_release_sends_nothing() -> None:
    link = MavlinkLink("udpin:127.0.0.1:0")
    assert ManualControlOutput(link, 1).send(RELEASE) is False
    assert link.counts["sent"] == 0


def test_manual_control_goes_over_a_real_socket_to_the_target() -> None:
    """A pymavlink receiver on UDP gets MANUAL_CONTROL with the axes and the target system."""
    import asyncio

    from pymavlink import mavutil

    rx = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=7)
    port = rx.port.getsockname()[1]

    async def send() -> None:
        async with MavlinkLink(f"udpout:127.0.0.1:{port}", heartbeat_rate_hz=0) as link:
            assert ManualControlOutput(link, 7).send(Command(107, 1800))

    asyncio.run(send())
    msg = rx.recv_match(type="MANUAL_CONTROL", blocking=True, timeout=5)
    rx.close()
    assert msg is not None
    assert (msg.target, msg.x, msg.y, msg.z, msg.r) == (7, 0, 157, 800, 0)


def test_override_holds_channels_and_releases_them_too() -> None:
    link = MavlinkLink("udpin:127.0.0.1:0")
    rc = RcOverrideOutput(link, (1, 1), 1, ServoChannel(), 3, hold={2: 1500, 4: 1500})
    out = rc.values(Command(127, 1900))
    assert out[:5] == (1500, 1500, 1900, 1500, UNCHANGED_US)
    assert rc.values(RELEASE)[:5] == (0, 0, 0, 0, UNCHANGED_US)
