"""Each fault of the fake vehicle does what it says (config, Python and MAVLink command)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pytest
from helpers import VehicleLink, collect, msg_time_s, recv, recv_until, wait_until
from pymavlink.dialects.v20 import ardupilotmega as mav2

from fake_vehicle.model import GpsConfig
from fake_vehicle.vehicle import FAULT_CODES, FaultSpec, parse_fault
from gpsnav.guidance.geodesy import distance_m

pytestmark = pytest.mark.timeout(30)

Factory = Callable[..., VehicleLink]
EXACT_GPS = GpsConfig(noise_m=0.0, latency_s=0.0, alt_noise_m=0.0)


def gps_times(fixes: list[Any]) -> list[float]:
    return [round(msg_time_s(f), 3) for f in fixes]


def test_fault_syntax() -> None:
    assert parse_fault("gps-dropout@30:5") == FaultSpec("gps-dropout", 30.0, 5.0, 0.0)
    assert parse_fault("glitch@20:3=50") == FaultSpec("glitch", 20.0, 3.0, 50.0)
    assert parse_fault("packet-loss=10") == FaultSpec("packet-loss", 0.0, math.inf, 10.0)
    assert parse_fault("reboot@40") == FaultSpec("reboot", 40.0, 0.0, 0.0)
    for bad in ("warp@1", "glitch@1:2", "packet-loss=150", "silence@-1:2", "fix-loss@x"):
        with pytest.raises(ValueError):
            parse_fault(bad)
    assert FAULT_CODES["gps-dropout"] == 1 and FAULT_CODES["reboot"] == 7


def test_gps_dropout_sends_no_gps_at_all(vehicle_factory: Factory) -> None:
    link = vehicle_factory(faults=(parse_fault("gps-dropout@2:2"),))
    times = gps_times(collect(link.client, "GPS_RAW_INT", until_s=5.0))
    assert 1.8 in times and 4.0 in times
    assert not [t for t in times if 2.0 <= t < 4.0]  # ten fixes missing
    assert len(times) == len(set(times)) == 25 - 10


def test_fix_loss_reports_no_fix(vehicle_factory: Factory) -> None:
    link = vehicle_factory(faults=(parse_fault("fix-loss@2:1"),))
    fixes = collect(link.client, "GPS_RAW_INT", until_s=4.0)
    lost = [f for f in fixes if 2.0 <= msg_time_s(f) < 3.0]
    assert len(lost) == 5
    assert all(f.fix_type == 1 and f.lat == 0 and f.cog == 65535 for f in lost)
    assert all(f.fix_type == 3 for f in fixes if not 2.0 <= msg_time_s(f) < 3.0)


def test_glitch_moves_the_gps_position_north_by_d_m(vehicle_factory: Factory) -> None:
    link = vehicle_factory(gps=EXACT_GPS, faults=(parse_fault("glitch@2:1=50"),))
    truth: dict[float, Any] = {}
    offsets: dict[float, float] = {}

    def pair(m: Any) -> bool:
        t = round(msg_time_s(m), 3)
        if m.get_type() == "GLOBAL_POSITION_INT":
            truth[t] = m
        elif t in truth:
            g = truth[t]
            offsets[t] = distance_m(g.lat / 1e7, g.lon / 1e7, m.lat / 1e7, m.lon / 1e7)
        return t >= 4.0

    recv_until(link.client, ["GLOBAL_POSITION_INT", "GPS_RAW_INT"], pair, 5.0)
    glitched = [d for t, d in offsets.items() if 2.0 <= t < 3.0]
    clean = [d for t, d in offsets.items() if not 2.0 <= t < 3.0]
    assert len(glitched) == 5 and all(abs(d - 50.0) < 0.1 for d in glitched)
    assert clean and max(clean) < 0.05  # GPS = truth when noise and latency are 0


def test_silence_sends_nothing_and_drops_input(vehicle_link: VehicleLink) -> None:
    client, v = vehicle_link.client, vehicle_link.vehicle
    before = msg_time_s(recv(client, "GLOBAL_POSITION_INT"))
    v.inject_fault("silence", duration_s=2.0)
    start = v.snapshot().time_s
    client.mav.param_request_read_send(1, 1, b"SYSID_MYGCS", -1)
    wait_until(lambda: v.snapshot().counters["received_while_silent"] >= 1, 2.0, "dropped input")
    after = recv_until(client, "GLOBAL_POSITION_INT", lambda m: msg_time_s(m) > start, 3.0)
    # nothing was sent with a time inside the silence
    assert msg_time_s(after) >= start + 2.0 - 1e-6 and before <= start
    assert v.snapshot().faults == {}


def test_packet_loss_drops_that_share_of_outgoing_packets(vehicle_factory: Factory) -> None:
    link = vehicle_factory(faults=(parse_fault("packet-loss=30"),), seed=3)
    got = collect(link.client, "GLOBAL_POSITION_INT", until_s=20.0)
    snap = link.vehicle.snapshot()
    share = snap.counters["packets_dropped"] / (
        snap.counters["packets_dropped"] + snap.counters["messages_sent"]
    )
    assert 0.25 < share < 0.35
    assert 0.55 * 200 < len(got) < 0.85 * 200  # 10 Hz for 20 s, 30 % lost
    seqs = [m.get_seq() for m in got]
    assert any((b - a) % 256 > 1 for a, b in zip(seqs, seqs[1:], strict=False))  # gaps seen


def test_corruption_gives_receivers_bad_crcs(vehicle_factory: Factory) -> None:
    link = vehicle_factory(faults=(parse_fault("corrupt=1"),))
    got = collect(link.client, "GLOBAL_POSITION_INT", until_s=10.0)
    snap = link.vehicle.snapshot()
    assert snap.counters["packets_corrupted"] > 20 and len(got) > 30
    assert link.client.mav.total_receive_errors > 0  # CRC failures on the client side


def test_reboot_by_command_restarts_boot_time_keeps_params_clears_overrides(
    vehicle_link: VehicleLink,
) -> None:
    client, v = vehicle_link.client, vehicle_link.vehicle
    assert v.set_param("RC_OVERRIDE_TIME", 30.0)
    vehicle_link.override(1700)
    recv(client, "SERVO_OUTPUT_RAW", servo1_raw=1700)
    wait_until(lambda: v.snapshot().time_s > 3.0, 2.0, "3 s of vehicle time")
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_USER_1, 0, 7, 1.0, 0, 0, 0, 0, 0)
    assert recv(client, "COMMAND_ACK", command=31010).result == mav2.MAV_RESULT_ACCEPTED
    hb_after = recv_until(client, "SYSTEM_TIME", lambda m: m.time_boot_ms < 2000, 3.0)
    assert hb_after.time_boot_ms < 2000
    snap = v.snapshot()
    assert snap.time_s > 4.0 and snap.boot_time_s < snap.time_s - 3.0
    assert snap.overrides == {} and snap.servo_us[1] == 1500
    assert snap.params["RC_OVERRIDE_TIME"] == 30.0 and snap.counters["boots"] == 2
    client.mav.param_request_read_send(1, 1, b"RC_OVERRIDE_TIME", -1)
    assert recv(client, "PARAM_VALUE", param_id="RC_OVERRIDE_TIME").param_value == 30.0


def test_fault_command_codes_and_clearing(vehicle_link: VehicleLink) -> None:
    client, v = vehicle_link.client, vehicle_link.vehicle
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_USER_1, 0, 1, -1, 0, 0, 0, 0, 0)
    assert recv(client, "COMMAND_ACK", command=31010).result == mav2.MAV_RESULT_ACCEPTED
    assert v.snapshot().faults["gps-dropout"][0] == math.inf
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_USER_1, 0, 1, 0, 0, 0, 0, 0, 0)  # clear
    recv(client, "COMMAND_ACK", command=31010)
    assert "gps-dropout" not in v.snapshot().faults
    recv(client, "GPS_RAW_INT")
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_USER_1, 0, 99, 1, 0, 0, 0, 0, 0)
    assert recv(client, "COMMAND_ACK", command=31010).result == mav2.MAV_RESULT_DENIED
    client.mav.command_long_send(1, 1, mav2.MAV_CMD_USER_1, 0, 5, 1, 0, 0, 0, 0, 0)  # no %
    assert recv(client, "COMMAND_ACK", command=31010).result == mav2.MAV_RESULT_DENIED
