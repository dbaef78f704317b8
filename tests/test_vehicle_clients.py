"""Independent clients of the fake vehicle: MAVSDK, a pyserial NMEA reader, the CLI, lock-step."""

from __future__ import annotations

import asyncio
import os
import selectors
import signal
import subprocess
import sys
import time
from datetime import datetime, timezone
from typing import Any

import pynmea2
import pytest
import serial
from helpers import recv, recv_until, udp_client, wait_until
from pymavlink import mavutil

from fake_vehicle.links import Pty
from fake_vehicle.nmea_out import gga_sentence, nmea_checksum, rmc_sentence
from fake_vehicle.vehicle import FakeVehicle, VehicleConfig, parse_fault

pytestmark = pytest.mark.timeout(30)

UTC0 = datetime(2015, 6, 13, 22, 5, 16, tzinfo=timezone.utc)


# -- NMEA sentences (pure) --------------------------------------------------------------------


def test_sentences_parse_with_checksums_and_round_trip_the_position() -> None:
    rmc = rmc_sentence(UTC0, -33.8688, 151.2093, speed_mps=8.0, course_deg=231.8)
    gga = gga_sentence(UTC0, -33.8688, 151.2093, alt_m=58.0, satellites=12, hdop=0.8)
    for text in (rmc, gga):
        assert text.endswith("\r\n") and len(text) <= 82
    r = pynmea2.parse(rmc.strip(), check=True)
    assert r.status == "A" and r.mode_indicator == "A"
    assert abs(r.latitude + 33.8688) < 1e-6 and abs(r.longitude - 151.2093) < 1e-6
    assert abs(r.spd_over_grnd - 8.0 / 0.514444) < 0.06 and r.true_course == 231.8
    assert r.datestamp.isoformat() == "2015-06-13" and r.timestamp.hour == 22
    g = pynmea2.parse(gga.strip(), check=True)
    assert g.gps_qual == 1 and g.num_sats == "12" and g.altitude == 58.0
    assert nmea_checksum("GPRMC,220516,A,5133.82,N,00042.24,W,173.8,231.8,130694,004.2,W") == "70"


def test_void_rmc_has_empty_fields_and_minutes_carry() -> None:
    void = pynmea2.parse(rmc_sentence(UTC0, None, None).strip(), check=True)
    assert void.status == "V" and void.lat == "" and void.lon == "" and void.mode_indicator == "N"
    assert pynmea2.parse(gga_sentence(UTC0, None, None).strip(), check=True).gps_qual == 0
    # 59.9999999' rounds to the next degree, never to "60.00000"
    r = pynmea2.parse(rmc_sentence(UTC0, 10.99999999, -0.5).strip(), check=True)
    assert r.lat == "1100.00000" and r.lon_dir == "W" and r.true_course is None


# -- NMEA from a pseudo-terminal with pyserial ------------------------------------------------


def test_nmea_on_a_pty_read_with_pyserial() -> None:
    cfg = VehicleConfig(
        outs=("udpin:127.0.0.1:0",),
        nmea_outs=("pty",),
        speedup=20.0,
        utc_start=UTC0,
        faults=(parse_fault("fix-loss@3:1"),),
    )
    with FakeVehicle(cfg) as v:
        path = v.nmea_addresses[0].removeprefix("pty:")
        assert os.path.exists(path)
        with serial.Serial(path, 9600, timeout=0.5) as port:
            port.reset_input_buffer()
            seen: dict[str, list[Any]] = {"A": [], "V": []}
            deadline = time.monotonic() + 5.0
            while not (seen["A"] and seen["V"]) and time.monotonic() < deadline:
                line = port.readline().decode("ascii", errors="replace").strip()
                if line.startswith("$GPRMC"):
                    rmc = pynmea2.parse(line, check=True)
                    seen[rmc.status].append(rmc)
        good = seen["A"][0]
        assert abs(good.latitude - 15.5530) < 0.01 and abs(good.longitude - 32.5330) < 1e-3
        assert good.datestamp.isoformat() == "2015-06-13"
        assert seen["V"], "fix loss gives a void RMC"


# -- MAVSDK --------------------------------------------------------------------------------


@pytest.mark.timeout(40)
def test_mavsdk_discovers_the_vehicle_and_reads_position_and_raw_gps() -> None:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    async def first(gen: Any, timeout_s: float) -> Any:
        return await asyncio.wait_for(gen.__anext__(), timeout_s)

    async def fly() -> tuple[Any, Any, bool]:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        config.system_id = 255
        # the vehicle binds port 0; MAVSDK sends to it (its heartbeat makes it a peer)
        cfg = VehicleConfig(outs=("udpin:127.0.0.1:0",), speedup=5.0)
        with FakeVehicle(cfg) as vehicle:
            port = vehicle.mavlink_addresses[0].rsplit(":", 1)[1]
            async with Mavsdk(config) as mavsdk:
                await mavsdk.add_any_connection(f"udpout://127.0.0.1:{port}")
                system = await mavsdk.first_autopilot(timeout_s=10.0)
                assert system is not None
                telemetry = TelemetryAsync(system)
                position = await first(telemetry.subscribe_position(), 10.0)
                raw = await first(telemetry.subscribe_raw_gps(), 10.0)
                armed = await first(telemetry.subscribe_armed(), 10.0)
                return position, raw, armed

    position, raw, armed = asyncio.run(fly())
    assert abs(position.latitude_deg - 15.5530) < 0.01
    assert abs(position.longitude_deg - 32.5330) < 1e-3
    assert abs(raw.latitude_deg - 15.5530) < 0.01 and raw.hdop == pytest.approx(0.8)
    assert armed is True


# -- the command line --------------------------------------------------------------------------


def _read_lines_until(proc: subprocess.Popen[bytes], marker: str, timeout_s: float) -> list[str]:
    """Lines of the child's stdout up to the one containing marker (raw reads, no buffering)."""
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    sel = selectors.DefaultSelector()
    sel.register(fd, selectors.EVENT_READ)
    data = b""
    deadline = time.monotonic() + timeout_s
    while marker.encode() not in data:
        left = deadline - time.monotonic()
        assert left > 0 and proc.poll() is None, f"no {marker!r} in {data!r}"
        if sel.select(left):
            data += os.read(fd, 4096)
    return data.decode().splitlines()


def test_cli_prints_ready_lines_serves_and_exits_0_on_sigterm() -> None:
    client, port = udp_client()
    args = [sys.executable, "-m", "fake_vehicle", "--out", f"udpout:127.0.0.1:{port}",
            "--out", "tcpin:127.0.0.1:0", "--nmea-out", "pty", "--speedup", "10",
            "--home", "51.5,-0.7,50,90", "--pilot-throttle", "1500",
            "--fault", "glitch@100:1=5"]  # fmt: skip
    with subprocess.Popen(args, stdout=subprocess.PIPE) as proc:
        try:
            lines = _read_lines_until(proc, "fake-vehicle: running", 10.0)
            assert lines[0] == f"fake-vehicle: mavlink udpout:127.0.0.1:{port} ready"
            assert lines[1].startswith("fake-vehicle: mavlink tcpin:127.0.0.1:")
            assert lines[2].startswith("fake-vehicle: nmea pty:/dev/")
            fix = recv(client, "GPS_RAW_INT", timeout_s=5.0)
            assert abs(fix.lat / 1e7 - 51.5) < 1e-3 and fix.cog == 65535  # parked
            assert recv(client, "GLOBAL_POSITION_INT").hdg == 9000
            proc.send_signal(signal.SIGTERM)
            assert proc.wait(5.0) == 0
        finally:
            proc.kill()
            client.close()


def test_cli_refuses_bad_input_with_status_2() -> None:
    from fake_vehicle.__main__ import main

    assert main(["--out", "carrier-pigeon:1", "--duration", "0"]) == 2
    with pytest.raises(SystemExit):
        main(["--fault", "glitch@1:2"])  # a glitch needs =METRES


def test_cli_duration_runs_and_exits_0() -> None:
    from fake_vehicle.__main__ import main

    assert main(["--out", "udpin:127.0.0.1:0", "--speedup", "100", "--duration", "0.5"]) == 0


# -- lock-step -------------------------------------------------------------------------------


def fly_lockstep(seed: int, sim_s: float) -> list[tuple[int, int, int, int]]:
    """A client that answers each fix with a steering command computed from it: the track."""
    client, port = udp_client()
    cfg = VehicleConfig(outs=(f"udpout:127.0.0.1:{port}",), lockstep=True, seed=seed)
    track: list[tuple[int, int, int, int]] = []
    with FakeVehicle(cfg) as v:
        while True:
            fix = recv(client, "GPS_RAW_INT", timeout_s=5.0)
            track.append((fix.time_usec, fix.lat, fix.lon, fix.cog))
            if fix.time_usec >= sim_s * 1e6:
                break
            # weave: steer toward a course that depends on the noisy fix itself
            steer = 1500 + (300 if (fix.lat // 10) % 2 else -300)
            client.mav.rc_channels_override_send(1, 1, steer, *[65535] * 7)
        snap = v.snapshot()
    client.close()
    assert snap.counters["lockstep_timeouts"] == 0
    assert snap.counters["fixes_answered"] == len(track) - 1
    return track


def test_lockstep_same_seed_same_track_fix_by_fix() -> None:
    # (how fast lock-step runs is measured in benchmarks/, not asserted here)
    a = fly_lockstep(seed=7, sim_s=30.0)
    b = fly_lockstep(seed=7, sim_s=30.0)
    c = fly_lockstep(seed=8, sim_s=30.0)
    assert len(a) == 150 and [t for t, *_ in a] == [200_000 * (i + 1) for i in range(150)]
    assert a == b
    assert a != c


def test_lockstep_without_answers_waits_the_timeout_then_goes_on() -> None:
    cfg = VehicleConfig(outs=("udpin:127.0.0.1:0",), lockstep=True, lockstep_timeout_s=0.05)
    with FakeVehicle(cfg) as v:  # udpin and nobody there: each fix waits out the timeout
        wait_until(lambda: v.snapshot().counters["lockstep_timeouts"] >= 4, 3.0, "timeouts")
        snap = v.snapshot()
    n = snap.counters["lockstep_timeouts"]
    assert n * 0.2 - 1e-9 <= snap.time_s <= (n + 1) * 0.2 + 1e-9  # one fix per timeout


def test_lockstep_dropout_runs_paced() -> None:
    client, port = udp_client()
    cfg = VehicleConfig(
        outs=(f"udpout:127.0.0.1:{port}",),
        lockstep=True,
        speedup=100.0,
        lockstep_timeout_s=5.0,
        faults=(parse_fault("gps-dropout@0:3"),),
    )
    with FakeVehicle(cfg) as v:
        t0 = time.monotonic()
        fix = recv(client, "GPS_RAW_INT", timeout_s=5.0)  # first fix after the dropout
        wall_s = time.monotonic() - t0
        assert fix.time_usec == 3_000_000 and wall_s > 0.02  # paced: 3 s at 100× ≈ 0.03 s
        client.mav.rc_channels_override_send(1, 1, *[65535] * 8)  # answer: "unchanged" counts
        assert recv(client, "GPS_RAW_INT", timeout_s=2.0).time_usec == 3_200_000
        assert v.snapshot().counters["fixes_answered"] == 1
    client.close()


def test_a_vehicle_behind_its_pace_still_reads_its_input() -> None:
    # at 10^6 x no step is ever on time: it read input only while ahead of its pace, so a
    # loaded machine (the 50x of lock-step's paced stretches) applied overrides late
    client, port = udp_client()
    cfg = VehicleConfig(outs=(f"udpout:127.0.0.1:{port}",), speedup=1e6)
    with FakeVehicle(cfg) as v:
        recv(client, "HEARTBEAT")
        client.mav.rc_channels_override_send(1, 1, 1700, *[65535] * 7)
        # the count, not the live override: at 10^6 x its RC_OVERRIDE_TIME (3 s of vehicle
        # time) lapses within a few ms of wall time, before a snapshot may look
        wait_until(
            lambda: v.snapshot().counters["overrides_accepted"] >= 1, 5.0, "the override read"
        )
    client.close()


def test_lockstep_an_override_to_all_components_answers_no_fix() -> None:
    # A client's timer decided a neutral hold on a message sent just before the first fix
    # after a dropout; it arrives after that fix. Addressed to all components (0), it is
    # applied, but the fix waits for the answer to its own component.
    client, port = udp_client()
    cfg = VehicleConfig(
        outs=(f"udpout:127.0.0.1:{port}",), lockstep=True, speedup=100.0,
        lockstep_timeout_s=30.0, faults=(parse_fault("gps-dropout@0:1"),),
    )  # fmt: skip
    with FakeVehicle(cfg) as v:
        fix = recv(client, "GPS_RAW_INT", timeout_s=5.0)  # the first fix after the dropout
        assert fix.time_usec == 1_000_000
        client.mav.rc_channels_override_send(1, 0, 1500, *[65535] * 7)  # the stale hold
        client.mav.rc_channels_override_send(1, 1, 1700, *[65535] * 7)  # the fix's answer
        servo = recv_until(client, "SERVO_OUTPUT_RAW", lambda m: m.time_usec >= 1_050_000, 5.0)
        snap = v.snapshot()
    client.close()
    assert servo.servo1_raw == 1700  # the answer steered from the fix on, not the stale hold
    assert snap.counters["fixes_answered"] >= 1 and snap.counters["lockstep_timeouts"] == 0


def test_nmea_over_udp_one_rmc_and_gga_per_fix() -> None:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(2.0)
        port = sock.getsockname()[1]
        cfg = VehicleConfig(
            outs=("udpin:127.0.0.1:0",), nmea_outs=(f"udpout:127.0.0.1:{port}",), speedup=20.0
        )
        with FakeVehicle(cfg) as v:
            lines = sock.recv(2048).decode("ascii").splitlines()
            assert v.nmea_addresses == [f"udpout:127.0.0.1:{port}"]
        kinds = [pynmea2.parse(line, check=True).sentence_type for line in lines]
        assert kinds == ["RMC", "GGA"]


@pytest.mark.timeout(30)
def test_lockstep_start_wait_holds_time_until_the_client_speaks() -> None:
    # gpsnav sim opens its NMEA input only once it has heard the vehicle: time must wait
    client, port = udp_client()
    cfg = VehicleConfig(
        outs=(f"udpout:127.0.0.1:{port}",), lockstep=True, lockstep_start_wait_s=20.0
    )
    with FakeVehicle(cfg) as v:
        for _ in range(2):  # heartbeats a wall second apart, and no time passes meanwhile
            recv(client, "HEARTBEAT", timeout_s=3.0)
        assert v.snapshot().time_s == 0.0
        client.mav.heartbeat_send(6, 8, 0, 0, 0)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID
        fix = recv(client, "GPS_RAW_INT", timeout_s=5.0)
        assert fix.time_usec == 200_000  # the first fix, at 0.2 s: none was sent unheard
    client.close()


@pytest.mark.timeout(30)
def test_lockstep_start_wait_holds_time_until_the_nmea_pty_has_a_reader() -> None:
    # gpsnav sim speaks (heartbeat, mission upload) before it opens the vehicle's NMEA pty,
    # and opening flushes what was queued: a fix written before would be lost, unanswered
    client, port = udp_client()
    cfg = VehicleConfig(
        outs=(f"udpout:127.0.0.1:{port}",), nmea_outs=("pty",), lockstep=True,
        lockstep_start_wait_s=20.0, utc_start=UTC0,
    )  # fmt: skip
    with FakeVehicle(cfg) as v:
        pty = v.nmea_eps[0]
        assert isinstance(pty, Pty) and not pty.has_reader()
        recv(client, "HEARTBEAT", timeout_s=3.0)
        client.mav.heartbeat_send(6, 8, 0, 0, 0)  # the client speaks; nobody reads the pty
        recv(client, "HEARTBEAT", timeout_s=3.0)  # the next wall-second heartbeat: still 0
        assert v.snapshot().time_s == 0.0 and v.snapshot().counters["fixes_sent"] == 0
        with serial.Serial(pty.slave_path, 9600, timeout=3.0) as port_:
            assert pty.has_reader()
            fix = recv(client, "GPS_RAW_INT", timeout_s=5.0)
            assert fix.time_usec == 200_000  # the first fix, at 0.2 s
            rmc = pynmea2.parse(port_.readline().decode("ascii").strip(), check=True)
            assert rmc.sentence_type == "RMC" and rmc.status == "A"  # the same fix, read
            assert rmc.timestamp.second == UTC0.second  # position time 0.1 s (GPS lag)
        wait_until(lambda: not pty.has_reader(), 3.0, "the reader gone")
    client.close()


# -- routing between clients, as ArduPilot's ----------------------------------------------------


def test_a_clients_broadcasts_are_routed_to_the_others_not_its_overrides() -> None:
    """A companion's heartbeat and STATUSTEXT reach a ground station on another output (as
    ArduPilot routes SERIAL0 to SERIAL1); an override for the vehicle stays with it."""
    cfg = VehicleConfig(outs=("udpin:127.0.0.1:0", "udpin:127.0.0.1:0"))
    with FakeVehicle(cfg) as v:
        ports = [int(a.rsplit(":", 1)[1]) for a in v.mavlink_addresses]
        companion = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{ports[0]}", source_system=255, source_component=191
        )
        gcs = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{ports[1]}", source_system=250, source_component=190
        )
        gcs.mav.heartbeat_send(6, 8, 0, 0, 0)  # the GCS speaks first: a peer of output 2
        recv(gcs, "HEARTBEAT", timeout_s=3.0, type=v.profile.mav_type)
        companion.mav.heartbeat_send(18, 8, 0, 0, 4)  # ONBOARD_CONTROLLER, AUTOPILOT_INVALID
        companion.mav.rc_channels_override_send(1, 1, *([1600] + [0] * 17))
        companion.mav.statustext_send(6, b"gpsnav: hello", 0, 0)
        seen = recv(gcs, "STATUSTEXT", timeout_s=3.0)
        assert (seen.get_srcSystem(), seen.get_srcComponent(), seen.text) == (
            255,
            191,
            "gpsnav: hello",
        )
        wait_until(lambda: v.counters["messages_forwarded"] >= 3, 3.0, "forwarded")
        # the two heartbeats and the text; not the override
        assert v.counters["messages_forwarded"] == 3
        assert v.counters["overrides_accepted"] == 1
    companion.close()
    gcs.close()
