"""Driving an ArduPilot-like vehicle: throttle, its channel map, mode and arming, fast clocks.

The service runs in asyncio against the fake vehicle (in a thread) over real UDP on
127.0.0.1; the pure decisions of gpsnav.service.vehicle_setup are tested on their own.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Awaitable, Callable
from dataclasses import replace
from typing import Any

import pytest
from helpers import until

from fake_vehicle.vehicle import FakeVehicle, Snapshot, VehicleConfig
from gpsnav.config import Config, ConfigError
from gpsnav.guidance.geodesy import destination, distance_m
from gpsnav.guidance.mission import Mission, Waypoint
from gpsnav.link.fix import Fix
from gpsnav.link.mavlink import mavlink2
from gpsnav.pwm.servo import ServoChannel
from gpsnav.service.clock import VehicleClock
from gpsnav.service.navigator import Navigator
from gpsnav.service.runner import Service
from gpsnav.service.vehicle_setup import (
    ClockRatio,
    bank_limit,
    choose_outputs,
    gcs_id_warnings,
    mode_number,
    refresh_period_for,
    steer_block,
    switch_refusal,
)
from gpsnav.sim import SimPacing

HOME = (15.5, 32.53)
LOCKSTEP_SPEEDUP = 50.0
ROVER, PLANE = mavlink2.MAV_TYPE_GROUND_ROVER, mavlink2.MAV_TYPE_FIXED_WING
ARDUPILOT = mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
ARMED = mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
PARKED_US = 1500
"""The pilot's throttle at trim: a rover in MANUAL stands still."""
CRUISE_US = 1650
"""The navigator's cruise throttle (≈ 3.9 m/s for the fake rover)."""

Scenario = Callable[[Service, FakeVehicle], Awaitable[None]]


def mission(*legs: tuple[float, float]) -> Mission:
    """Waypoints reached by (bearing_deg, dist_m) legs from HOME, one after the other."""
    points, here = [], HOME
    for bearing, dist in legs:
        here = destination(here[0], here[1], bearing, dist)
        points.append(Waypoint(*here))
    return Mission(tuple(points), home=Waypoint(*HOME))


SHORT = mission((90.0, 120.0), (0.0, 100.0))


def fly(
    scenario: Scenario | None = None,
    *,
    route: Mission = SHORT,
    lockstep: bool = True,
    vehicle: dict[str, Any] | None = None,
    params: dict[str, int] | None = None,
    wall_limit_s: float = 20.0,
    **config: Any,
) -> tuple[dict[str, Any], Service, FakeVehicle]:
    """Run the service against a fake vehicle until the mission ends or ``scenario`` returns.

    ``vehicle``: VehicleConfig changes; ``params``: set on the vehicle before it starts;
    ``config``: Config changes. Returns (summary, service, the stopped vehicle)."""
    cfg = replace(Config(connect="udpin:127.0.0.1:0", heartbeat_timeout_s=5.0), **config)
    pacing = SimPacing(VehicleClock(idle_speedup=LOCKSTEP_SPEEDUP)) if lockstep else None
    service = Service(cfg, route, pacing=pacing, start=route.home)
    made: list[FakeVehicle] = []  # the vehicle, made once the service's port is bound

    async def main() -> dict[str, Any]:
        ready = asyncio.Event()

        async def start_vehicle() -> None:
            assert service.link is not None and service.link.local_address is not None
            vcfg = VehicleConfig(
                outs=(f"udpout:127.0.0.1:{service.link.local_address[1]}",),
                home_lat_deg=HOME[0],
                home_lon_deg=HOME[1],
                lockstep=lockstep,
                speedup=LOCKSTEP_SPEEDUP if lockstep else 10.0,
                seed=3,
            )
            fake = FakeVehicle(replace(vcfg, **(vehicle or {})))
            made.append(fake)
            for name, value in (params or {}).items():
                assert fake.set_param(name, value), name
            fake.start()
            ready.set()

        task = asyncio.ensure_future(service.run(start_vehicle))
        started = asyncio.ensure_future(ready.wait())
        await asyncio.wait({task, started}, return_when=asyncio.FIRST_COMPLETED)
        started.cancel()
        assert made, "the service ended before the vehicle was started"
        watchers = {asyncio.ensure_future(scenario(service, made[0]))} if scenario else set()
        done, _ = await asyncio.wait(
            {task, *watchers}, timeout=wall_limit_s, return_when=asyncio.FIRST_COMPLETED
        )
        for watcher in watchers:
            if watcher not in done:
                watcher.cancel()
        if task not in done:
            service.stop("scenario over" if done else "wall-clock limit")
        summary = await asyncio.wait_for(task, 10.0)  # the service releases on its way out
        for watcher in watchers & done:
            watcher.result()  # a failed check fails the test
        assert done, f"nothing finished within {wall_limit_s} s of wall time"
        return summary

    try:
        summary = asyncio.run(main())
    finally:
        for fake in made:
            fake.stop()
    return summary, service, made[0]


async def moving(fake: FakeVehicle, speed_mps: float = 3.0) -> Snapshot:
    """The vehicle's snapshot once it moves at ``speed_mps`` or more."""
    return await until(
        lambda: (s := fake.snapshot()).state.speed_mps >= speed_mps and s,
        10.0,
        f"the vehicle moving at {speed_mps} m/s",
    )


async def stopped(fake: FakeVehicle) -> Snapshot:
    """The vehicle's snapshot once it has (nearly) stopped."""
    return await until(
        lambda: (s := fake.snapshot()).state.speed_mps < 0.1 and s, 10.0, "the vehicle stopping"
    )


def moved_m(snap: Snapshot) -> float:
    return distance_m(HOME[0], HOME[1], snap.state.lat_deg, snap.state.lon_deg)


# --- throttle --------------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_parked_rover_moves_only_with_the_navigators_throttle() -> None:
    seen: list[Snapshot] = []
    states: list[str] = []

    async def parked(service: Service, fake: FakeVehicle) -> None:
        await until(lambda: fake.snapshot().time_s > 20.0, 10.0, "20 s of vehicle time")
        seen.append(fake.snapshot())
        states.append(service.nav.state)

    pilot = {"pilot_throttle_us": PARKED_US}
    summary, service, _ = fly(parked, vehicle=pilot)
    snap = seen[0]
    assert moved_m(snap) < 1.0 and snap.state.speed_mps < 0.05  # no throttle: it stays put
    assert states == ["holding"]  # no course while standing: rudder neutral
    assert snap.counters["overrides_accepted"] > 50  # it was being steered all the while
    assert summary["reached"] == []

    cruising: list[Snapshot] = []

    async def watch(service: Service, fake: FakeVehicle) -> None:
        cruising.append(await moving(fake))
        await asyncio.Event().wait()  # until the mission ends

    summary, service, fake = fly(watch, vehicle=pilot, throttle_pwm_us=CRUISE_US)
    assert summary["all_reached"], summary["stopped_because"]
    setup = service.setup  # RCMAP_THROTTLE, no --throttle-channel given:
    assert setup is not None and setup.throttle_channel == 3
    assert cruising[0].overrides[3] == (CRUISE_US, 255)
    # at exit both channels were handed back and the parked rover's throttle is the pilot's
    end = fake.snapshot()
    assert end.overrides == {}
    assert end.servo_us[3] == PARKED_US


@pytest.mark.timeout(60)
@pytest.mark.parametrize("failsafe", ["fix-loss", "silence", "switch", "mode", "disarm"])
def test_throttle_is_released_on_each_failsafe(failsafe: str) -> None:
    after: list[Snapshot] = []

    async def scenario(service: Service, fake: FakeVehicle) -> None:
        snap = await moving(fake)
        assert snap.overrides[3][0] == CRUISE_US
        if failsafe == "switch":
            fake.set_switch(1900)
        elif failsafe == "mode":
            fake.set_mode("HOLD")
        elif failsafe == "disarm":
            fake.arm(False)
        else:
            fake.inject_fault(failsafe)
        await until(lambda: 3 not in fake.snapshot().overrides, 10.0, "throttle released")
        want = {"fix-loss": "released", "silence": "link-lost", "switch": "released"}
        await until(
            lambda: service.nav.state == want.get(failsafe, "standby"), 10.0, "the failsafe"
        )
        after.append(await stopped(fake))

    summary, service, fake = fly(
        scenario, route=mission((90.0, 2000.0)),
        vehicle={"pilot_throttle_us": PARKED_US, "lockstep_timeout_s": 0.05},  # no answers now
        throttle_channel=3, throttle_pwm_us=CRUISE_US, switch_channel=7,
    )  # fmt: skip
    assert after[0].overrides == {} or failsafe == "silence"  # silent: steering lapses too
    assert 3 not in after[0].overrides
    assert fake.snapshot().overrides == {}  # and nothing is left overridden after exit
    reasons = " ".join(e["reason"] for e in summary["events"])
    assert {"fix-loss": "fix lost", "silence": "no heartbeat", "switch": "pilot took over",
            "mode": "mode HOLD", "disarm": "disarmed"}[failsafe] in reasons  # fmt: skip


@pytest.mark.timeout(60)
def test_turn_throttle_below_the_cruise_one_in_sharp_turns() -> None:
    cfg = Config(throttle_channel=3, throttle_pwm_us=1650, turn_throttle_pwm_us=1580)
    nav = Navigator(cfg, mission((90.0, 300.0)))
    nav.on_heartbeat(0.0)
    out = nav.on_fix(Fix(HOME[0], HOME[1], 0.0, 5.0, None, True), 0.0)  # target 90° right
    assert out is not None and out.throttle_us == 1580
    out = nav.on_fix(Fix(HOME[0], HOME[1], 80.0, 5.0, None, True), 0.2)  # 10° off: cruise
    assert out is not None and out.throttle_us == 1650
    with pytest.raises(ConfigError, match="needs throttle_pwm_us"):
        Config(turn_throttle_pwm_us=1580)


# --- the channel map -------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_channel_map_and_limits_are_read_from_the_vehicle() -> None:
    params = {"RCMAP_ROLL": 2, "RCMAP_THROTTLE": 5, "RC2_MIN": 1000, "RC2_TRIM": 1520,
              "RC2_MAX": 2000, "RC2_REVERSED": 1}  # fmt: skip
    during: list[Snapshot] = []

    async def watch(service: Service, fake: FakeVehicle) -> None:
        during.append(await moving(fake))
        await asyncio.Event().wait()

    summary, service, fake = fly(
        watch, params=params, vehicle={"pilot_throttle_us": PARKED_US}, throttle_pwm_us=CRUISE_US
    )
    assert summary["all_reached"], summary["stopped_because"]  # reversed RC2 steered right
    c = service.setup
    assert c is not None
    assert (c.channel, c.throttle_channel) == (2, 5)
    assert c.servo == ServoChannel(1000, 1520, 2000, True)
    assert set(during[0].overrides) == {2, 5}
    assert fake.snapshot().overrides == {}


@pytest.mark.timeout(60)
@pytest.mark.parametrize("mode", ["FBWA", "FBWB", "CRUISE", "STABILIZE", None])
def test_a_plane_steers_on_the_roll_stick_where_that_turns_it(mode: str | None) -> None:
    o = choose_outputs(Config(), PLANE, {"RCMAP_ROLL": 1.0, "RCMAP_YAW": 4.0}, mode)
    assert o.channel == 1 and o.plane_stick == "roll" and "RCMAP_ROLL = 1" in o.notes[0]
    assert any("deflection limit on that stick" in n and "1438…1563 µs" in n for n in o.notes)
    assert choose_outputs(Config(channel=4), PLANE, {}, mode).plane_stick is None  # asked for
    armed, manual, fbwa = ARMED, 0, 5
    assert steer_block(PLANE, ARDUPILOT, armed, fbwa, "roll") is None
    why = steer_block(PLANE, ARDUPILOT, armed, manual, "roll")
    assert why is not None and "rudder stick" in why
    assert steer_block(PLANE, ARDUPILOT, armed, manual, None) is None


def test_a_plane_on_the_roll_stick_is_limited_as_a_bank() -> None:
    # ArduPlane banks stick fraction × ROLL_LIMIT_DEG: 30° of SITL's 65° is 127 ± 58 (29.7°),
    # never above the autopilot's own limit; the rudder and the paper's law keep ±20
    assert bank_limit(30.0, 65.0) == (58, pytest.approx(58 / 127 * 65.0))
    assert bank_limit(50.0, 45.0) == (127, pytest.approx(45.0))
    params = {"RCMAP_ROLL": 1.0, "ROLL_LIMIT_DEG": 65.0}
    o = choose_outputs(Config(law="track"), PLANE, params, "FBWB")
    assert o.bank == (58, pytest.approx(29.69, abs=0.01))
    assert any(
        "bank limit 29.7° on the roll stick" in n and "ROLL_LIMIT_DEG 65" in n for n in o.notes
    )
    old = choose_outputs(
        Config(law="track"), PLANE, {"RCMAP_ROLL": 1.0, "LIM_ROLL_CD": 4500.0}, "FBWA"
    )
    assert old.bank is not None and old.bank[0] == 84  # 30 / 45 of 127
    assert choose_outputs(Config(law="track"), PLANE, params, "MANUAL").bank is None  # rudder
    assert choose_outputs(Config(), PLANE, params, "FBWB").bank is None  # the paper's law


def test_plane_gets_the_rudder_channel_from_mav_type() -> None:
    summary, service, _ = fly(route=mission((90.0, 400.0)), vehicle={"profile": "plane"})
    assert summary["all_reached"], summary["stopped_because"]
    s = service.setup
    assert s is not None and s.channel == 4 and s.throttle_channel is None


def test_channel_choice_flags_win_then_params_then_mav_type() -> None:
    o = choose_outputs(Config(), PLANE, {}, "MANUAL")
    assert (o.channel, o.servo, o.throttle_channel) == (4, ServoChannel(), None)
    assert "rudder channel 4" in o.notes[0] and "not read" in o.notes[0]
    assert o.plane_stick == "rudder"
    o = choose_outputs(Config(), ROVER, {"RCMAP_ROLL": 2.0})
    assert o.channel == 2 and "RCMAP_ROLL = 2" in o.notes[0]
    assert any("--throttle-pwm" in n for n in o.notes)  # a rover is told about throttle
    o = choose_outputs(Config(channel=6, servo=ServoChannel(reversed=True)), ROVER,
                       {"RCMAP_ROLL": 2.0, "RC6_MIN": 1000.0})  # fmt: skip
    assert (o.channel, o.servo.reversed) == (6, True)
    o = choose_outputs(Config(throttle_pwm_us=1520), ROVER, {"RCMAP_THROTTLE": 3.0})
    assert o.throttle_channel == 3 and "dead zone" in o.warnings[0]
    with pytest.raises(ConfigError, match="also the steering channel"):
        choose_outputs(Config(throttle_pwm_us=1650), ROVER, {"RCMAP_THROTTLE": 1.0})


def test_gcs_id_under_both_names() -> None:
    assert gcs_id_warnings({"SYSID_MYGCS": 255.0, "MAV_GCS_SYSID": None}, 255) == []
    (w,) = gcs_id_warnings({"SYSID_MYGCS": None, "MAV_GCS_SYSID": 250.0}, 255)
    assert "MAV_GCS_SYSID is 250" in w and "--sysid 250" in w
    (w,) = gcs_id_warnings({}, 255)
    assert "could not read" in w


# --- mode and arming -------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_the_old_default_switch_8_is_refused_on_the_fake_vehicle_as_on_sitl() -> None:
    # the fake vehicle's ch8 is the mode switch at 1800 µs, as SITL's: the mistake
    with pytest.raises(ConfigError, match=r"mode switch \(MODE_CH = 8\)"):
        fly(switch_channel=8)


def test_a_takeover_switch_on_the_mode_channel_is_refused() -> None:
    why = switch_refusal(Config(switch_channel=8), ROVER, {"MODE_CH": 8.0})
    assert why is not None and "mode switch (MODE_CH = 8)" in why
    assert "FLTMODE_CH = 8" in (
        switch_refusal(Config(switch_channel=8), PLANE, {"FLTMODE_CH": 8.0}) or ""
    )
    assert switch_refusal(Config(switch_channel=7), ROVER, {"MODE_CH": 8.0}) is None
    assert switch_refusal(Config(), ROVER, {"MODE_CH": 8.0}) is None  # no switch: nothing to refuse
    assert switch_refusal(Config(switch_channel=8), ROVER, {"MODE_CH": None}) is None  # unread


def test_mode_and_arming_decoded_per_vehicle_type() -> None:
    manual_rover, fbwa = mode_number(ROVER, "manual"), mode_number(PLANE, "FBWA")
    assert steer_block(ROVER, ARDUPILOT, ARMED, manual_rover) is None
    assert "disarmed" in (steer_block(ROVER, ARDUPILOT, 0, manual_rover) or "")
    assert "mode HOLD" in (steer_block(ROVER, ARDUPILOT, ARMED, mode_number(ROVER, "HOLD")) or "")
    assert steer_block(PLANE, ARDUPILOT, ARMED, fbwa) is None
    assert "mode AUTO" in (steer_block(PLANE, ARDUPILOT, ARMED, mode_number(PLANE, "AUTO")) or "")
    generic = mavlink2.MAV_AUTOPILOT_GENERIC
    assert steer_block(ROVER, generic, ARMED, 12345) is None  # other autopilots: arming only
    # (PX4's modes are decoded too: tests/test_px4.py)
    with pytest.raises(ValueError, match="not a mode"):
        mode_number(ROVER, "FBWA")


@pytest.mark.timeout(60)
def test_unarmed_then_hold_vehicle_is_not_steered_until_armed_and_in_manual() -> None:
    def overrides_seen(fake: FakeVehicle) -> int:
        counters = fake.snapshot().counters
        return counters["overrides_accepted"] + counters["overrides_ignored"]

    async def scenario(service: Service, fake: FakeVehicle) -> None:
        await until(lambda: "disarmed" in service.nav.reason, 5.0, "standby: disarmed")
        t0 = fake.snapshot().time_s
        await until(lambda: fake.snapshot().time_s > t0 + 3.0, 10.0, "3 s of vehicle time")
        assert service.nav.state == "standby" and overrides_seen(fake) == 0
        fake.arm(True)
        await until(lambda: "mode HOLD" in service.nav.reason, 5.0, "standby: mode HOLD")
        t1 = fake.snapshot().time_s
        await until(lambda: fake.snapshot().time_s > t1 + 3.0, 10.0, "3 s of vehicle time")
        assert service.nav.state == "standby" and overrides_seen(fake) == 0
        assert moved_m(fake.snapshot()) < 0.5
        fake.set_mode("MANUAL")
        await until(lambda: overrides_seen(fake) > 0, 5.0, "the first override")
        await asyncio.Event().wait()  # now the mission runs to its end

    summary, _, _ = fly(
        scenario, vehicle={"armed": False, "mode": "HOLD", "lockstep_timeout_s": 0.05}
    )
    assert summary["all_reached"], summary["stopped_because"]


@pytest.mark.timeout(60)
def test_mode_and_arm_flags_set_them_at_start() -> None:
    summary, _, fake = fly(vehicle={"armed": False, "mode": "HOLD"}, set_mode="MANUAL", arm=True)
    assert summary["all_reached"], summary["stopped_because"]
    snap = fake.snapshot()
    # MANUAL from the start, to the mission's end; then the end mode (--on-complete auto)
    assert snap.armed and snap.mode == summary["on_complete"]["mode"] == "HOLD"
    assert any(e["to"] == "steering" for e in summary["events"])


# --- a vehicle clock faster than the wall ----------------------------------------------------


def test_clock_ratio_and_the_refresh_it_asks_for() -> None:
    r = ClockRatio()
    reported = [r.observe(10.0 * i * 0.01, i * 0.01) for i in range(100)]  # 10× for 1 s
    assert [x for x in reported if x is not None] == pytest.approx([10.0])
    assert r.observe(0.0, 1.0) is None  # a reboot restarts the window
    assert refresh_period_for(10.0, 1.0) == pytest.approx(0.1)  # real time: as configured
    # 10× fast: ≥ 10 Hz of vehicle time = ≥ 100 Hz wall (with the jitter margin)
    assert 1.0 / (refresh_period_for(10.0, 10.0) * 10.0) >= 10.0


@pytest.mark.timeout(60)
def test_a_vehicle_clock_ten_times_fast_gets_a_refresh_of_10_hz_in_its_own_time() -> None:
    rates: list[float] = []

    async def measure(service: Service, fake: FakeVehicle) -> None:
        ratio = service.clock_ratio
        assert ratio is not None  # the wall clock of gpsnav run
        await until(lambda: service.nav.state == "steering", 10.0, "steering")
        await until(lambda: ratio.ratio is not None, 5.0, "a measured clock ratio")
        a = fake.snapshot()
        await until(lambda: fake.snapshot().time_s > a.time_s + 10.0, 5.0, "10 s vehicle time")
        b = fake.snapshot()
        accepted = b.counters["overrides_accepted"] - a.counters["overrides_accepted"]
        rates.append(accepted / (b.time_s - a.time_s))

    summary, _, fake = fly(measure, route=mission((90.0, 3000.0)), lockstep=False)
    assert summary["vehicle_clock_ratio"] == pytest.approx(10.0, rel=0.25)
    assert rates[0] >= 10.0, f"{rates[0]:.1f} overrides per vehicle second"
    assert math.isfinite(rates[0]) and fake.snapshot().overrides == {}
