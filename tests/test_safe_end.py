"""The end of a run, pure: which mode for which vehicle (--on-complete), what the operator's
GCS failsafe does for which parameters (--on-gcs-loss), and the watch of its heartbeat."""

from __future__ import annotations

import dataclasses

import pytest

from gpsnav.config import Config
from gpsnav.link.mavlink import mavlink2 as mav
from gpsnav.service import px4
from gpsnav.service.ending import (
    ON_COMPLETE_CHOICES,
    Outcome,
    end_plan,
    outcome_text,
    px4_end_warning,
)
from gpsnav.service.gcs_failsafe import (
    DEFAULT_TIMEOUT_S,
    ON_GCS_LOSS_CHOICES,
    GcsFailsafe,
    GcsWatch,
    gcs_failsafe,
    params_for,
    vehicle_failsafe,
)

AP, PX4 = mav.MAV_AUTOPILOT_ARDUPILOTMEGA, mav.MAV_AUTOPILOT_PX4
ROVER, BOAT, PLANE = mav.MAV_TYPE_GROUND_ROVER, mav.MAV_TYPE_SURFACE_BOAT, mav.MAV_TYPE_FIXED_WING
ROVER_FS = {"FS_GCS_ENABLE": 1.0, "FS_GCS_TIMEOUT": 3.0, "FS_ACTION": 2.0}
"""Issue 20's measurement: Rover with its GCS failsafe on, 3 s, Hold."""


# --- --on-complete ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("choice", "mav_type", "autopilot", "params", "mode", "number"),
    [
        ("auto", ROVER, AP, {}, "HOLD", 4),
        ("auto", ROVER, AP, {"MIS_DONE_BEHAVE": 1.0}, "LOITER", 5),
        ("auto", ROVER, AP, {"MIS_DONE_BEHAVE": 2.0}, "HOLD", 4),  # Acro: no pilot, Hold
        ("auto", BOAT, AP, {"MIS_DONE_BEHAVE": 0.0}, "LOITER", 5),  # a boat in HOLD drifts
        ("auto", PLANE, AP, {}, "LOITER", 12),
        ("hold", PLANE, AP, {}, "LOITER", 12),  # a plane has no HOLD
        ("hold", ROVER, AP, {}, "HOLD", 4),
        ("loiter", ROVER, AP, {}, "LOITER", 5),
        ("rtl", ROVER, AP, {}, "RTL", 11),
        ("rtl", PLANE, AP, {}, "RTL", 11),
        ("auto", ROVER, PX4, {}, "AUTO.LOITER", px4.custom_mode(4, 3)),
        ("hold", PLANE, PX4, {}, "AUTO.LOITER", px4.custom_mode(4, 3)),
        ("rtl", ROVER, PX4, {}, "AUTO.RTL", px4.custom_mode(4, 5)),
    ],
)
def test_the_end_mode_of_each_vehicle(
    choice: str,
    mav_type: int,
    autopilot: int,
    params: dict[str, float | None],
    mode: str,
    number: int,
) -> None:
    plan = end_plan(choice, mav_type, autopilot, params)
    assert (plan.name, plan.custom_mode) == (mode, number), plan
    if autopilot == PX4:
        assert plan.mode_params == (4.0, float((number >> 24) & 0xFF))  # main, sub
    else:
        assert plan.mode_params == (float(number),)


@pytest.mark.parametrize(
    ("choice", "mav_type", "autopilot", "params", "why"),
    [
        ("release", ROVER, AP, {}, "--on-complete release"),
        ("auto", ROVER, AP, {"MIS_DONE_BEHAVE": 3.0}, "Manual, released only"),
        ("auto", mav.MAV_TYPE_QUADROTOR, AP, {}, "no rover, boat or plane"),
        ("auto", ROVER, mav.MAV_AUTOPILOT_GENERIC, {}, "ArduPilot and PX4 modes only"),
    ],
)
def test_release_only_where_no_mode_fits(
    choice: str, mav_type: int, autopilot: int, params: dict[str, float | None], why: str
) -> None:
    plan = end_plan(choice, mav_type, autopilot, params)
    assert plan.name is None and plan.custom_mode is None
    assert why in plan.why


# --- the operator's GCS failsafe --------------------------------------------------------------


def test_the_parameters_read_for_each_vehicle() -> None:
    assert params_for(AP, ROVER) == ("FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_ACTION")
    assert params_for(AP, BOAT) == params_for(AP, ROVER)
    assert params_for(AP, PLANE) == ("FS_GCS_ENABL", "FS_LONG_TIMEOUT", "FS_LONG_ACTN")
    assert params_for(PX4, ROVER) == ("NAV_DLL_ACT", "COM_DL_LOSS_T")
    assert params_for(AP, mav.MAV_TYPE_QUADROTOR) == ()


@pytest.mark.parametrize(
    ("action", "expected"),
    [(1, "rtl"), (2, "hold"), (3, "rtl"), (4, "hold"), (5, "hold"), (6, "loiter")],
)
def test_rover_fs_action_gives_the_mode(action: int, expected: str) -> None:
    fs = vehicle_failsafe(AP, ROVER, {**ROVER_FS, "FS_ACTION": float(action)})
    assert fs is not None and fs.action == expected and fs.timeout_s == 3.0


@pytest.mark.parametrize(
    "params",
    [
        {},  # not read
        {**ROVER_FS, "FS_GCS_ENABLE": 0.0},  # off
        {**ROVER_FS, "FS_ACTION": 0.0},  # Nothing: ArduPilot only says so
    ],
)
def test_rover_failsafe_off_or_nothing_is_not_watched(params: dict[str, float | None]) -> None:
    assert vehicle_failsafe(AP, ROVER, params) is None
    assert gcs_failsafe("auto", None, AP, ROVER, params) is None


def test_plane_and_px4_failsafes() -> None:
    plane = vehicle_failsafe(
        AP, PLANE, {"FS_GCS_ENABL": 1.0, "FS_LONG_TIMEOUT": 20.0, "FS_LONG_ACTN": 0.0}
    )
    assert plane == GcsFailsafe(20.0, "rtl", plane.why if plane else "")
    assert vehicle_failsafe(PX4, ROVER, {"NAV_DLL_ACT": 0.0, "COM_DL_LOSS_T": 10.0}) is None
    hold = vehicle_failsafe(PX4, ROVER, {"NAV_DLL_ACT": 1.0, "COM_DL_LOSS_T": 10.0})
    assert hold is not None and (hold.action, hold.timeout_s) == ("hold", 10.0)
    # PX4's own failsafe is not hidden by gpsnav (no GCS heartbeat): auto leaves it to PX4
    assert gcs_failsafe("auto", None, PX4, ROVER, {"NAV_DLL_ACT": 1.0}) is None
    asked = gcs_failsafe("hold", None, PX4, ROVER, {"NAV_DLL_ACT": 1.0, "COM_DL_LOSS_T": 10.0})
    assert asked is not None and (asked.action, asked.timeout_s) == ("hold", 10.0)
    rtl = vehicle_failsafe(PX4, PLANE, {"NAV_DLL_ACT": 2.0, "COM_DL_LOSS_T": None})
    assert rtl is not None and (rtl.action, rtl.timeout_s) == ("rtl", DEFAULT_TIMEOUT_S)


def test_the_flags_override_the_vehicle() -> None:
    assert gcs_failsafe("ignore", 2.0, AP, ROVER, ROVER_FS) is None
    timed = gcs_failsafe("auto", 1.5, AP, ROVER, ROVER_FS)
    assert timed is not None and (timed.timeout_s, timed.action) == (1.5, "hold")
    # an explicit action watches even with the vehicle's failsafe off, on its timeout
    off = {**ROVER_FS, "FS_GCS_ENABLE": 0.0}
    rtl = gcs_failsafe("rtl", None, AP, ROVER, off)
    assert rtl is not None and (rtl.timeout_s, rtl.action) == (DEFAULT_TIMEOUT_S, "rtl")
    on = gcs_failsafe("release", None, AP, ROVER, ROVER_FS)
    assert on is not None and (on.timeout_s, on.action) == (3.0, "release")


def test_the_watch_needs_a_gcs_heard_and_says_once_per_silence() -> None:
    w = GcsWatch((255, 191), GcsFailsafe(3.0, "hold", "test"))
    assert w.lost(100.0) is None  # no GCS ever heard: nothing changes
    assert not w.heartbeat((255, 191), mav.MAV_TYPE_GCS, 0.0)  # our own
    assert not w.heartbeat((1, 1), mav.MAV_TYPE_GROUND_ROVER, 0.0)  # the vehicle
    assert w.heartbeat((255, 190), mav.MAV_TYPE_GCS, 10.0)  # the operator's
    assert w.lost(12.9) is None
    why = w.lost(13.0)
    assert why is not None and "255/190" in why and "3.0 s" in why
    assert w.lost(20.0) is None  # said once
    w.heartbeat((255, 190), mav.MAV_TYPE_GCS, 30.0)  # back: a new silence is told again
    assert w.lost(33.5) is not None


def test_the_choices_are_the_config_flags_choices() -> None:
    choices = {f.name: f.metadata["tunable"].choices for f in dataclasses.fields(Config)}
    assert choices["on_complete"] == ON_COMPLETE_CHOICES
    assert choices["on_gcs_loss"] == ON_GCS_LOSS_CHOICES


def test_what_the_ground_station_is_told() -> None:
    ok = Outcome("mission complete", "HOLD", accepted=True, confirmed=True)
    assert outcome_text("on_complete", ok) == (mav.MAV_SEVERITY_NOTICE, "HOLD set, servo released")
    no = Outcome("mission complete", "RTL", accepted=False, note="refused: MAV_RESULT 4")
    assert outcome_text("on_complete", no) == (
        mav.MAV_SEVERITY_WARNING,
        "RTL NOT set (refused: MAV_RESULT 4), servo released",
    )
    lost = Outcome("operator's GCS lost: …", "HOLD", accepted=True, confirmed=True)
    assert outcome_text("on_gcs_loss", lost) == (
        mav.MAV_SEVERITY_WARNING,
        "operator's GCS lost: HOLD set",
    )


@pytest.mark.parametrize(
    ("params", "warns"),
    [
        ({"COM_RCL_EXCEPT": 0.0, "NAV_RCL_ACT": 2.0}, True),  # PX4's defaults: Return
        ({"COM_RCL_EXCEPT": 2.0, "NAV_RCL_ACT": 2.0}, False),  # Hold exempt
        ({"COM_RCL_EXCEPT": 7.0, "NAV_RCL_ACT": 2.0}, False),
        ({"COM_RCL_EXCEPT": 0.0, "NAV_RCL_ACT": 0.0}, False),  # no action on the loss
        ({}, True),  # not read: say so
    ],
)
def test_px4_leaves_hold_when_the_stick_stops_unless_exempt(
    params: dict[str, float | None], warns: bool
) -> None:
    warning = px4_end_warning("AUTO.LOITER", params)
    assert (warning is not None) == warns, warning
    assert px4_end_warning("AUTO.RTL", params) is None
