"""Geodesy against the paper's numbers and closed forms (SPEC §1.2–1.6)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpsnav.guidance.geodesy import (
    EARTH_RADIUS_M,
    bearing_deg,
    ddmm_to_degrees,
    destination,
    distance_m,
    enu_offset_m,
    heading_error_deg,
    reach_box_deg,
    wrap180,
    wrap360,
)

DET = settings(derandomize=True, max_examples=300, deadline=None)
angles = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


# --- eq. 2: NMEA DDMM.MMMM → degrees -----------------------------------------------------


def test_paper_example_1537_3637() -> None:
    # the paper: 1537.3637 means 15 degrees and 37.3637 minutes
    assert ddmm_to_degrees("1537.3637", "N") == pytest.approx(15.0 + 37.3637 / 60.0, abs=1e-12)
    assert ddmm_to_degrees("1537.3637", "N") == pytest.approx(15.622728333, abs=1e-9)


def test_paper_rmc_coordinates() -> None:
    # $GPRMC,220516,A,5133.82,N,00042.24,W,... → 51.563667, −0.704000 (SPEC §1.1)
    assert ddmm_to_degrees("5133.82", "N") == pytest.approx(51.563667, abs=1e-6)
    assert ddmm_to_degrees("00042.24", "W") == pytest.approx(-0.704000, abs=1e-6)


@pytest.mark.parametrize(
    ("value", "hemi", "expected"),
    [
        ("3351.5000", "S", -(33 + 51.5 / 60)),  # Sydney
        ("15112.3000", "E", 151 + 12.3 / 60),
        ("07400.6000", "W", -(74 + 0.6 / 60)),
        (4807.038, "N", 48 + 7.038 / 60),  # a float works too
        ("0000.0000", "S", 0.0),
        ("18000.0000", "E", 180.0),
        ("9000.0000", "S", -90.0),
    ],
)
def test_ddmm_hemispheres(value: str | float, hemi: str, expected: float) -> None:
    assert ddmm_to_degrees(value, hemi) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("value", "hemi"),
    [
        ("1560.0000", "N"),  # minutes >= 60
        ("1599.9", "N"),
        ("abc", "N"),
        ("", "N"),
        ("1537.3637", "X"),
        ("1537.3637", ""),
        ("-1537.3637", "N"),
        ("nan", "N"),
        ("9100.0000", "N"),  # beyond 90°
        ("18100.0000", "E"),
    ],
)
def test_ddmm_refuses(value: str, hemi: str) -> None:
    with pytest.raises(ValueError):
        ddmm_to_degrees(value, hemi)


# --- wrap180 and the shortest turn ------------------------------------------------------


@DET
@given(angles)
def test_wrap180_range_and_idempotence(deg: float) -> None:
    w = wrap180(deg)
    assert -180.0 < w <= 180.0
    assert wrap180(w) == w
    # same direction: differs from the input by a whole number of turns
    turns = (deg - w) / 360.0
    assert abs(turns - round(turns)) < 1e-6


def test_wrap180_edges() -> None:
    assert wrap180(180.0) == 180.0
    assert wrap180(-180.0) == 180.0
    assert wrap180(540.0) == 180.0
    assert wrap180(-190.0) == 170.0
    assert wrap180(360.0) == 0.0
    assert wrap360(-10.0) == 350.0
    assert wrap360(360.0) == 0.0


@DET
@given(st.floats(-720, 720), st.floats(-720, 720))
def test_heading_error_symmetry(target: float, course: float) -> None:
    e = heading_error_deg(target, course)
    back = heading_error_deg(course, target)
    assert -180.0 < e <= 180.0
    if abs(e) < 180.0 - 1e-9:
        assert back == pytest.approx(-e, abs=1e-9)


def test_shortest_turn_examples() -> None:
    # the paper's scenario 2: waypoint just left of north, plane a little right of north
    assert heading_error_deg(-10.0, 10.0) == pytest.approx(-20.0)  # turn left 20°, not right 340°
    assert heading_error_deg(300.0, 0.0) == pytest.approx(-60.0)  # 60° left, not 300° right
    assert heading_error_deg(90.0, 0.0) == pytest.approx(90.0)  # right
    assert heading_error_deg(170.0, -170.0) == pytest.approx(-20.0)


# --- distance and bearings --------------------------------------------------------------


def test_distance_closed_forms() -> None:
    one_deg = EARTH_RADIUS_M * math.pi / 180.0
    assert distance_m(0, 0, 1, 0) == pytest.approx(one_deg, rel=1e-12)
    assert distance_m(0, 0, 0, 1) == pytest.approx(one_deg, rel=1e-12)
    assert distance_m(0, 179.5, 0, -179.5) == pytest.approx(one_deg, rel=1e-9)  # antimeridian
    assert distance_m(90, 0, -90, 0) == pytest.approx(EARTH_RADIUS_M * math.pi, rel=1e-12)
    assert distance_m(15.5, 32.5, 15.5, 32.5) == 0.0


@pytest.mark.parametrize(
    ("lat", "paper_minus_true"),
    [(0.0, 0.0), (15.5, 1.06), (51.5, 13.1), (70.0, 26.1)],
)
def test_bearing_methods_differ_by_latitude(lat: float, paper_minus_true: float) -> None:
    # a short north-east leg (equal dLat and dLon): SPEC §1.5's 0°, 1°, 13° and 26°
    d = 0.001
    gc = bearing_deg(lat, 10.0, lat + d, 10.0 + d, "great-circle")
    eq = bearing_deg(lat, 10.0, lat + d, 10.0 + d, "equirect")
    paper = bearing_deg(lat, 10.0, lat + d, 10.0 + d, "paper")
    assert paper == pytest.approx(45.0, abs=1e-9)
    assert gc == pytest.approx(eq, abs=0.01)
    assert paper - gc == pytest.approx(paper_minus_true, abs=0.1)


@pytest.mark.parametrize("method", ["great-circle", "equirect", "paper"])
def test_cardinal_bearings(method: str) -> None:
    assert bearing_deg(10, 10, 10.01, 10, method) == pytest.approx(0.0, abs=1e-9)  # type: ignore[arg-type]
    assert bearing_deg(10, 10, 10, 10.01, method) == pytest.approx(90.0, abs=0.01)  # type: ignore[arg-type]
    assert bearing_deg(10, 10, 9.99, 10, method) == pytest.approx(180.0, abs=1e-9)  # type: ignore[arg-type]
    assert bearing_deg(10, 10, 10, 9.99, method) == pytest.approx(-90.0, abs=0.01)  # type: ignore[arg-type]


def test_bearing_southern_hemisphere() -> None:
    # Sydney harbour, due east and south-west legs
    assert bearing_deg(-33.86, 151.2, -33.86, 151.21) == pytest.approx(90.0, abs=0.01)
    # equal dLat = dLon = −0.001°: south-west, flattened by cos(33.86°) → −140.3°
    expected = -180.0 + math.degrees(math.atan(math.cos(math.radians(33.8605))))
    assert bearing_deg(-33.86, 151.2, -33.861, 151.199) == pytest.approx(expected, abs=0.05)
    assert bearing_deg(-33.86, 151.2, -33.861, 151.199, "equirect") == pytest.approx(
        expected, abs=0.01
    )
    assert bearing_deg(-33.86, 151.2, -33.861, 151.199, "paper") == pytest.approx(-135.0)


def test_antimeridian_short_way() -> None:
    # from just west of 180° to just east of it: the short way is east (90°)
    for method in ("great-circle", "equirect"):
        assert bearing_deg(0.0, 179.999, 0.0, -179.999, method) == pytest.approx(90.0, abs=1e-6)  # type: ignore[arg-type]
        assert bearing_deg(0.0, -179.999, 0.0, 179.999, method) == pytest.approx(-90.0, abs=1e-6)  # type: ignore[arg-type]
    # the paper's formula does not wrap dLon: it turns the long way round, as its MCU would
    assert bearing_deg(0.0, 179.999, 0.0, -179.999, "paper") == pytest.approx(-90.0)


def test_bearing_range_and_unknown_method() -> None:
    assert bearing_deg(0, 0, -1, 0) == 180.0  # (−180, 180]: due south is +180, never −180
    with pytest.raises(ValueError):
        bearing_deg(0, 0, 1, 1, "flat")  # type: ignore[arg-type]


@DET
@given(
    st.floats(-80, 80),
    st.floats(-180, 180),
    st.floats(-180, 180),
    st.floats(1.0, 50_000.0),
)
def test_destination_inverts_bearing_and_distance(
    lat: float, lon: float, brg: float, dist: float
) -> None:
    lat2, lon2 = destination(lat, lon, brg, dist)
    assert distance_m(lat, lon, lat2, lon2) == pytest.approx(dist, rel=1e-6, abs=1e-6)
    assert heading_error_deg(bearing_deg(lat, lon, lat2, lon2), brg) == pytest.approx(0, abs=1e-4)


def test_enu_offset_and_reach_box() -> None:
    east, north = enu_offset_m(15.5, 32.5, 15.5, 32.5 + reach_box_deg(3.0))
    assert north == 0.0
    assert east == pytest.approx(3.0 * math.cos(math.radians(15.5)), rel=1e-9)
    assert reach_box_deg(3.0) == pytest.approx(2.698e-5, rel=1e-3)
    e2, _ = enu_offset_m(0.0, 179.9999, 0.0, -179.9999)
    assert e2 == pytest.approx(2 * EARTH_RADIUS_M * math.radians(0.0001), rel=1e-6)
