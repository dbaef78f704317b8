"""The fake vehicle's MAVLink endpoint over real UDP/TCP sockets with a pymavlink client."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import pytest
from helpers import VehicleLink, collect, msg_time_s, recv, recv_until, wait_until
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav2

from fake_vehicle.model import PROFILES, GpsConfig
from fake_vehicle.status import ardupilot_modes
from fake_vehicle.vehicle import FakeVehicle, VehicleConfig

pytestmark = pytest.mark.timeout(30)

Factory = Callable[..., VehicleLink]


def drive(link: VehicleLink, channels: tuple[int, ...], msg_type: str,
          predicate: Callable[[Any], bool], timeout_s: float = 5.0) -> Any:  # fmt: skip
    """Keep refreshing an override (every 20 ms wall) until a message satisfies predicate."""
    deadline = time.monotonic() + timeout_s
    last_sent = 0.0
    while (now := time.monotonic()) < deadline:
        if now - last_sent > 0.02:
            link.override(*channels)
            last_sent = now
        msg = link.client.recv_match(type=msg_type, blocking=True, timeout=0.02)
        if msg is not None and predicate(msg):
            return msg
    raise AssertionError(f"no {msg_type} satisfying the condition within {timeout_s} s")


def test_heartbeat_says_ardupilot_rover_armed_in_manual(vehicle_link: VehicleLink) -> None:
    hb = recv(vehicle_link.client, "HEARTBEAT")
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.type == mav2.MAV_TYPE_GROUND_ROVER
    assert hb.autopilot == mav2.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.base_mode & mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.base_mode & mav2.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == 0  # Rover MANUAL
    assert hb.get_msgbuf()[0] == 0xFD  # a MAVLink 2 frame


def test_plane_and_boat_types_and_a_disarmed_heartbeat(vehicle_factory: Factory) -> None:
    plane = vehicle_factory(profile="plane", armed=False)
    hb = recv(plane.client, "HEARTBEAT")
    assert hb.type == mav2.MAV_TYPE_FIXED_WING and hb.custom_mode == 0
    assert not hb.base_mode & mav2.MAV_MODE_FLAG_SAFETY_ARMED
    boat = vehicle_factory(profile="boat")
    assert recv(boat.client, "HEARTBEAT").type == mav2.MAV_TYPE_SURFACE_BOAT


@pytest.mark.parametrize("rate_hz", [5.0, 10.0])
def test_gps_raw_int_at_the_gps_rate_with_honest_units(
    vehicle_factory: Factory, rate_hz: float
) -> None:
    link = vehicle_factory(gps=GpsConfig(rate_hz=rate_hz))
    fixes = collect(link.client, "GPS_RAW_INT", until_s=7.0)
    in_window = [f for f in fixes if 2.0 <= msg_time_s(f) < 7.0]
    assert len(in_window) == round(5 * rate_hz)  # fixes per 5 s of simulation
    fix = fixes[-1]
    snap = link.vehicle.snapshot()
    assert fix.fix_type == 3 and fix.satellites_visible == 12
    assert fix.eph == 80  # HDOP 0.8 × 100
    assert fix.h_acc == round(math.sqrt(2) * 1.5 * 1000)  # mm
    assert abs(fix.lat / 1e7 - 15.5530) < 0.01 and abs(fix.lon / 1e7 - 32.5330) < 1e-3
    assert abs(fix.alt / 1000 - 380.0) < 15.0  # mm
    assert abs(fix.vel / 100 - snap.state.ground_speed_mps) < 1.0  # cm/s
    assert fix.cog < 200 or fix.cog > 35800  # heading north, cdeg


def test_global_position_int_is_the_true_position(vehicle_link: VehicleLink) -> None:
    gpi = recv(vehicle_link.client, "GLOBAL_POSITION_INT")
    state = vehicle_link.vehicle.snapshot().state
    # 10 Hz of a ≤ 8 m/s rover: the snapshot is at most a few steps later
    assert abs(gpi.lat / 1e7 - state.lat_deg) < 3e-5 and gpi.relative_alt == 0


def test_unknown_course_is_65535_when_parked(vehicle_factory: Factory) -> None:
    link = vehicle_factory(pilot_throttle_us=1500)
    fix = recv(link.client, "GPS_RAW_INT")
    assert fix.cog == 65535 and fix.vel < 50
    assert link.vehicle.snapshot().state.speed_mps == 0.0


@pytest.mark.parametrize(("steer_us", "right"), [(1650, True), (1350, False)])
def test_steering_override_turns_the_right_way(
    vehicle_link: VehicleLink, steer_us: int, right: bool
) -> None:
    recv_until(vehicle_link.client, "GLOBAL_POSITION_INT", lambda m: m.vx > 500, 5.0)  # moving
    servo = drive(vehicle_link, (steer_us,), "SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == steer_us)
    assert servo.servo3_raw == vehicle_link.vehicle.snapshot().rc_in_us[3]  # throttle: pilot's
    gpi = drive(vehicle_link, (steer_us,), "GLOBAL_POSITION_INT",
                lambda m: 3000 < m.hdg < 33000)  # fmt: skip
    assert (gpi.hdg < 18000) == right  # above trim = course increases (right turn)
    snap = vehicle_link.vehicle.snapshot()
    assert snap.overrides[1] == (steer_us, 255)
    assert snap.counters["overrides_accepted"] > 0 and snap.counters["overrides_ignored"] == 0


def test_release_gives_the_servo_back(vehicle_link: VehicleLink) -> None:
    drive(vehicle_link, (1700,), "SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == 1700)
    vehicle_link.override(0)
    recv_until(vehicle_link.client, "SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == 1500, 2.0)
    assert 1 not in vehicle_link.vehicle.snapshot().overrides


def test_override_lapses_after_rc_override_time_of_vehicle_time(vehicle_link: VehicleLink) -> None:
    vehicle_link.override(1700)
    first = recv_until(vehicle_link.client, "SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == 1700, 2)
    back = recv_until(vehicle_link.client, "SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == 1500, 3)
    # set at most one 10 Hz message before `first`; lapses RC_OVERRIDE_TIME = 3 s after it was set
    assert 2.9 <= msg_time_s(back) - msg_time_s(first) <= 3.11


def test_override_time_zero_disables_and_negative_never_lapses(vehicle_link: VehicleLink) -> None:
    v = vehicle_link.vehicle
    assert v.set_param("RC_OVERRIDE_TIME", 0.0)
    vehicle_link.override(1700)
    wait_until(lambda: v.snapshot().counters["overrides_ignored"] == 1, 2.0, "ignored override")
    assert v.set_param("RC_OVERRIDE_TIME", -1.0)
    vehicle_link.override(1700)
    start = wait_until(lambda: v.snapshot().overrides and v.snapshot().time_s, 2.0, "override")
    wait_until(lambda: v.snapshot().time_s > start + 5.0, 3.0, "5 s of vehicle time")
    assert v.snapshot().servo_us[1] == 1700


def test_override_from_another_system_or_for_another_target_is_ignored(
    vehicle_link: VehicleLink,
) -> None:
    client = vehicle_link.client
    client.mav.srcSystem = 200
    vehicle_link.override(1700)
    client.mav.srcSystem = 255
    vehicle_link.override(1700, target_system=2)
    v = vehicle_link.vehicle
    wait_until(lambda: v.snapshot().counters["overrides_ignored"] == 2, 2.0, "two ignored")
    recv(client, "SERVO_OUTPUT_RAW", servo1_raw=1500)
    assert v.snapshot().overrides == {} and v.snapshot().counters["overrides_accepted"] == 0


def test_65535_leaves_unchanged_and_65534_releases_channels_9_to_18(
    vehicle_link: VehicleLink,
) -> None:
    v = vehicle_link.vehicle
    vehicle_link.override(1700, 65535, 1600, 65535, 65535, 65535, 65535, 65535, 1800)
    wait_until(lambda: set(v.snapshot().overrides) == {1, 3, 9}, 2.0, "ch 1, 3, 9 overridden")
    # ch1 unchanged (65535), ch3 released (0), ch9 unchanged (0 on channels 9-18)
    vehicle_link.override(65535, 65535, 0, 65535, 65535, 65535, 65535, 65535, 0)
    wait_until(lambda: set(v.snapshot().overrides) == {1, 9}, 2.0, "ch 3 released")
    assert v.snapshot().overrides[1][0] == 1700 and v.snapshot().servo_us[9] == 1800
    vehicle_link.override(65535, 65535, 65535, 65535, 65535, 65535, 65535, 65535, 65534)
    wait_until(lambda: set(v.snapshot().overrides) == {1}, 2.0, "ch 9 released by 65534")
    assert v.snapshot().servo_us[9] == 1500


def test_params_list_read_and_set(vehicle_link: VehicleLink) -> None:
    client = vehicle_link.client
    client.mav.param_request_list_send(1, 1)
    first = recv(client, "PARAM_VALUE")
    values = {first.param_index: first}
    while len(values) < first.param_count:
        msg = recv(client, "PARAM_VALUE", timeout_s=2.0)
        values[msg.param_index] = msg
    by_name = {m.param_id: m for m in values.values()}
    assert sorted(values) == list(range(first.param_count))
    assert by_name["SYSID_MYGCS"].param_value == 255 == by_name["MAV_GCS_SYSID"].param_value
    assert by_name["SYSID_THISMAV"].param_value == 1
    assert by_name["RC_OVERRIDE_TIME"].param_value == 3.0
    assert by_name["RC_OVERRIDE_TIME"].param_type == mav2.MAV_PARAM_TYPE_REAL32
    assert [by_name[f"RCMAP_{a}"].param_value for a in ("ROLL", "PITCH", "THROTTLE", "YAW")] == [
        1, 2, 3, 4
    ]  # fmt: skip
    for n in range(1, 9):
        for kind in ("RC", "SERVO"):
            fields = ("MIN", "TRIM", "MAX", "REVERSED")
            got = [by_name[f"{kind}{n}_{f}"].param_value for f in fields]
            assert got == [1100, 1500, 1900, 0]
    assert by_name["RCMAP_ROLL"].param_type == mav2.MAV_PARAM_TYPE_INT8
    assert by_name["FAKE_CRUISE_SPD"].param_value == 8.0

    client.mav.param_request_read_send(1, 1, b"RC_OVERRIDE_TIME", -1)
    assert recv(client, "PARAM_VALUE", param_id="RC_OVERRIDE_TIME").param_value == 3.0
    client.mav.param_request_read_send(1, 1, b"", by_name["RCMAP_YAW"].param_index)
    assert recv(client, "PARAM_VALUE", param_id="RCMAP_YAW").param_value == 4

    client.param_set_send("RC_OVERRIDE_TIME", 1.5, mav2.MAV_PARAM_TYPE_REAL32)
    assert recv(client, "PARAM_VALUE", param_id="RC_OVERRIDE_TIME").param_value == 1.5
    # the two names of the GCS id move together, and overrides then come from that id
    client.param_set_send("MAV_GCS_SYSID", 200, mav2.MAV_PARAM_TYPE_INT16)
    assert recv(client, "PARAM_VALUE", param_id="SYSID_MYGCS").param_value == 200
    client.mav.srcSystem = 200
    drive(vehicle_link, (1700,), "SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == 1700)
    # refused (min above trim): the unchanged value comes back
    client.param_set_send("SERVO1_MIN", 1600, mav2.MAV_PARAM_TYPE_INT16)
    assert recv(client, "PARAM_VALUE", param_id="SERVO1_MIN").param_value == 1100
    # read-only profile numbers
    client.param_set_send("FAKE_CRUISE_SPD", 3.0, mav2.MAV_PARAM_TYPE_REAL32)
    assert recv(client, "PARAM_VALUE", param_id="FAKE_CRUISE_SPD").param_value == 8.0


def test_servo_params_shape_the_output(vehicle_link: VehicleLink) -> None:
    v = vehicle_link.vehicle
    assert v.set_param("SERVO1_REVERSED", 1) and v.set_param("SERVO1_MAX", 2000)
    vehicle_link.override(1300)  # half left on RC1 → reversed → half of 1500..2000 up
    wait_until(lambda: v.snapshot().servo_us[1] == 1750, 2.0, "reversed servo output")


def test_commands_are_acknowledged(vehicle_link: VehicleLink) -> None:
    client = vehicle_link.client
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
    ack = recv(client, "COMMAND_ACK", command=mav2.MAV_CMD_REQUEST_MESSAGE)
    assert ack.result == mav2.MAV_RESULT_ACCEPTED and ack.target_system == 255
    version = recv(client, "AUTOPILOT_VERSION")
    assert version.capabilities & mav2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_REQUEST_MESSAGE, 0, 242, 0, 0, 0, 0, 0, 0)
    assert abs(recv(client, "HOME_POSITION").latitude / 1e7 - 15.5530) < 1e-7
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 0)
    ack = recv(client, "COMMAND_ACK", command=mav2.MAV_CMD_NAV_TAKEOFF)
    assert ack.result == mav2.MAV_RESULT_UNSUPPORTED


def test_set_message_interval_and_request_data_stream_change_rates(
    vehicle_link: VehicleLink,
) -> None:
    client = vehicle_link.client
    gpi_id = mav2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    client.mav.command_long_send(1, 1, 511, 0, gpi_id, 500_000, 0, 0, 0, 0, 0)
    ack = recv(client, "COMMAND_ACK", command=mav2.MAV_CMD_SET_MESSAGE_INTERVAL)
    assert ack.result == mav2.MAV_RESULT_ACCEPTED
    client.mav.request_data_stream_send(1, 1, mav2.MAV_DATA_STREAM_RC_CHANNELS, 1, 1)
    start = msg_time_s(recv(client, "GLOBAL_POSITION_INT")) + 1.0
    counts: dict[str, int] = {}

    def count(m: Any) -> bool:
        if msg_time_s(m) >= start:
            counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
        return msg_time_s(m) >= start + 4.0

    recv_until(client, ["GLOBAL_POSITION_INT", "RC_CHANNELS", "SERVO_OUTPUT_RAW"], count, 5.0)
    assert counts["GLOBAL_POSITION_INT"] in (8, 9)  # 2 Hz over 4 s
    assert counts["RC_CHANNELS"] in (4, 5) and counts["SERVO_OUTPUT_RAW"] in (4, 5)  # 1 Hz


def test_rc_channels_report_the_pilot_and_the_switch(vehicle_link: VehicleLink) -> None:
    rc = recv(vehicle_link.client, "RC_CHANNELS")
    cruise = vehicle_link.vehicle.snapshot().rc_in_us[3]
    assert (rc.chan1_raw, rc.chan3_raw, rc.chan7_raw) == (1500, cruise, 1000) and cruise > 1530
    assert (rc.chan5_raw, rc.chan6_raw, rc.chan8_raw) == (1800, 1000, 1800)  # as SITL starts
    vehicle_link.vehicle.set_switch(1900)
    recv(vehicle_link.client, "RC_CHANNELS", chan7_raw=1900)


def test_arming_and_modes(vehicle_factory: Factory) -> None:
    link = vehicle_factory(armed=False)
    client, v = link.client, link.vehicle
    start = v.snapshot()
    wait_until(lambda: v.snapshot().time_s > 2.0, 2.0, "2 s of vehicle time")
    snap = v.snapshot()
    assert snap.state.lat_deg == start.state.lat_deg and snap.servo_us[1] == 1500
    assert snap.servo_us[3] == 1500  # disarmed: throttle at trim
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert recv(client, "COMMAND_ACK", command=400).result == mav2.MAV_RESULT_ACCEPTED
    recv_until(client, "HEARTBEAT", lambda m: m.base_mode & mav2.MAV_MODE_FLAG_SAFETY_ARMED, 2)
    wait_until(lambda: v.snapshot().state.speed_mps > 1.0, 3.0, "the armed rover moves")
    # HOLD: RC no longer steers, the override is held at neutral
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_DO_SET_MODE, 0, 1, 4, 0, 0, 0, 0, 0)
    assert recv(client, "COMMAND_ACK", command=176).result == mav2.MAV_RESULT_ACCEPTED
    recv(client, "HEARTBEAT", custom_mode=4)
    link.override(1700)
    wait_until(lambda: v.snapshot().overrides, 2.0, "override accepted")
    assert v.snapshot().servo_us[1] == 1500 and v.snapshot().mode == "HOLD"
    client.mav.set_mode_send(1, mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0)
    assert recv(client, "COMMAND_ACK", command=11).result == mav2.MAV_RESULT_ACCEPTED
    drive(link, (1700,), "SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == 1700)
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_DO_SET_MODE, 0, 1, 99, 0, 0, 0, 0, 0)
    assert recv(client, "COMMAND_ACK", command=176).result == mav2.MAV_RESULT_DENIED


def test_parked_rover_moves_only_on_throttle_override(vehicle_factory: Factory) -> None:
    link = vehicle_factory(pilot_throttle_us=1500)
    v = link.vehicle
    wait_until(lambda: v.snapshot().time_s > 2.0, 2.0, "2 s of vehicle time")
    assert v.snapshot().state.speed_mps == 0.0
    link.override(65535, 65535, 1520)  # inside the ±30 µs dead zone: still parked
    wait_until(lambda: v.snapshot().time_s > 4.0, 2.0, "4 s of vehicle time")
    assert v.snapshot().state.speed_mps == 0.0
    drive(link, (65535, 65535, 1700), "VFR_HUD", lambda m: m.groundspeed > 3.0)


def test_plane_steers_with_the_rudder_channel(vehicle_factory: Factory) -> None:
    link = vehicle_factory(profile="plane")
    drive(link, (1700,), "SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == 1700)
    assert link.vehicle.snapshot().state.yaw_rate_dps == 0.0  # roll channel: not the rudder
    gpi = drive(link, (65535, 65535, 65535, 1600), "GLOBAL_POSITION_INT",
                lambda m: 3000 < m.hdg < 33000)  # fmt: skip
    assert gpi.hdg < 18000  # rudder right → course increases
    att = recv(link.client, "ATTITUDE")
    assert att.roll > 0.05 and att.yawspeed > 0.0  # banked into the coordinated turn


def test_mission_protocol_answers(vehicle_link: VehicleLink) -> None:
    client = vehicle_link.client
    client.mav.mission_request_list_send(1, 1)
    assert recv(client, "MISSION_COUNT").count == 0
    client.mav.mission_count_send(1, 1, 3)  # an upload: the first item is asked for (ArduPilot)
    assert recv(client, "MISSION_REQUEST").seq == 0
    client.mav.mission_count_send(1, 1, 0)  # an empty one clears it
    assert recv(client, "MISSION_ACK").type == mav2.MAV_MISSION_ACCEPTED


def test_tcp_server_output_with_a_tcp_client() -> None:
    cfg = VehicleConfig(outs=("tcpin:127.0.0.1:0",), speedup=20.0)  # the OS picks the port
    with FakeVehicle(cfg) as v:
        (address,) = v.mavlink_addresses
        port = int(address.rsplit(":", 1)[1])
        assert address == f"tcpin:127.0.0.1:{port}" and port > 0
        client = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255)
        try:
            assert recv(client, "HEARTBEAT").autopilot == mav2.MAV_AUTOPILOT_ARDUPILOTMEGA
            client.mav.param_request_read_send(1, 1, b"SYSID_MYGCS", -1)
            assert recv(client, "PARAM_VALUE", param_id="SYSID_MYGCS").param_value == 255
            client.mav.rc_channels_override_send(1, 1, 1650, *[65535] * 7)
            recv(client, "SERVO_OUTPUT_RAW", servo1_raw=1650)
        finally:
            client.close()


def test_signing_signs_everything_and_accepts_only_signed_commands(
    vehicle_factory: Factory,
) -> None:
    key = bytes(range(32))
    link = vehicle_factory(signing_key=key)
    client, v = link.client, link.vehicle
    hb = recv(client, "HEARTBEAT")
    assert hb.get_header().incompat_flags & mav2.MAVLINK_IFLAG_SIGNED
    link.override(1700)  # unsigned: ignored
    wait_until(lambda: v.snapshot().counters["overrides_ignored"] == 1, 2.0, "unsigned ignored")
    client.setup_signing(key, sign_outgoing=True)
    recv(client, "HEARTBEAT")  # the client now checks the vehicle's signatures too
    drive(link, (1700,), "SERVO_OUTPUT_RAW", lambda m: m.servo1_raw == 1700)
    assert v.snapshot().counters["overrides_accepted"] >= 1
    client.setup_signing(bytes(32), sign_outgoing=True)  # the wrong key: ignored again
    ignored = v.snapshot().counters["overrides_ignored"]
    link.override(1600)
    wait_until(lambda: v.snapshot().counters["overrides_ignored"] > ignored, 2.0, "bad key")


def test_the_mode_switch_is_channel_8_as_on_sitl() -> None:
    """MODE_CH 8 with SITL's slots: ch8 at 1800 µs is slot 6, MANUAL; moving it changes mode."""
    from fake_vehicle.vehicle import FakeVehicle, VehicleConfig

    v = FakeVehicle(VehicleConfig(outs=("udpout:127.0.0.1:9",)))
    assert v.params["MODE_CH"] == 8 and v.params["MODE6"] == 0 and v.mode_name == "MANUAL"
    v.set_rc(8, 1425)  # slot 3: RTL
    assert v.mode_name == "RTL"
    v.set_rc(8, 1815)  # back to slot 6
    assert v.mode_name == "MANUAL"
    plane = FakeVehicle(VehicleConfig(outs=("udpout:127.0.0.1:9",), profile="plane"))
    assert plane.params["FLTMODE_CH"] == 8 and plane.params["FLTMODE4"] == 5


def test_the_pilots_rc_input_comes_through_a_udp_socket_as_on_sitl() -> None:
    """8 little-endian uint16 µs to the RC input port set the sticks, ch8 the mode."""
    import socket
    import struct

    from helpers import wait_until

    from fake_vehicle.vehicle import FakeVehicle, VehicleConfig

    with FakeVehicle(VehicleConfig(outs=("udpout:127.0.0.1:9",), rc_in_port=0)) as v:
        assert v.rc_in_port
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as pilot:
            values = (1500, 1500, 1500, 1500, 1800, 1000, 1900, 1425)
            pilot.sendto(struct.pack("<8H", *values), ("127.0.0.1", v.rc_in_port))
            wait_until(lambda: v.mode_name == "RTL", 5.0, "ch8 in slot 3 (RTL)")
            assert v.rc.pilot_us[6] == 1900  # the takeover switch, ch7


def test_plane_in_fbwa_steers_with_the_roll_stick_as_arduplane(vehicle_factory: Factory) -> None:
    """In FBWA (FBWB, CRUISE …) ArduPlane turns on the roll stick (a bank demand) and its
    rudder stick does not steer: the fake plane too; MANUAL stays the rudder plane."""
    link = vehicle_factory(profile="plane")
    link.vehicle.set_mode("FBWA")
    drive(link, (65535, 65535, 65535, 1700), "SERVO_OUTPUT_RAW", lambda m: m.servo4_raw == 1700)
    assert link.vehicle.snapshot().state.yaw_rate_dps == 0.0  # the rudder: not in FBWA
    gpi = drive(link, (1600,), "GLOBAL_POSITION_INT", lambda m: 3000 < m.hdg < 33000)
    assert gpi.hdg < 18000  # roll stick right → course increases
    rate = link.vehicle.snapshot().state.yaw_rate_dps
    assert rate == pytest.approx(
        math.degrees(0.72 * 9.80665 * math.tan(math.radians(0.25 * 65)) / 15.0), rel=0.05
    )


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_the_modes_are_named_as_mavutil_names_them(profile: str) -> None:
    """The vehicle reads its mode numbers from the dialect's enum, without mavutil; the names
    are mavutil's (and so MAVProxy's and gpsnav's), but for Rover's LEARNING, gone from
    ArduPilot and from the enum."""
    mav_type = PROFILES[profile].mav_type
    expected = dict(mavutil.mode_mapping_bynumber(mav_type) or {})
    if expected.get(2) == "LEARNING":
        del expected[2]
    assert ardupilot_modes(mav_type) == expected
