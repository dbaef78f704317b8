"""parse_rmc on the paper's sentence and on real receiver lines (tests/data/nmea/README.md)."""

from __future__ import annotations

import contextlib
import math
from datetime import datetime, timezone
from functools import reduce

import pynmea2
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpsnav.link.fix import KNOT_MPS, Fix
from gpsnav.link.nmea import (
    MAX_SPEED_MPS,
    ChecksumError,
    EmptyPositionError,
    ImpossibleCoordinateError,
    ImpossibleSpeedError,
    MalformedFieldError,
    MalformedSentenceError,
    MissingChecksumError,
    NmeaError,
    NotRmcError,
    NotTextError,
    parse_rmc,
)

FUZZ = settings(derandomize=True, max_examples=200, deadline=None, database=None)

PAPER = "$GPRMC,220516,A,5133.82,N,00042.24,W,173.8,231.8,130694,004.2,W*70"
F9P = "$GNRMC,003956.00,A,4552.65403,S,17030.00668,E,0.025,,120419,,,A,V*07"  # ublox-zed-f9p
LEA4S = "$GPRMC,175504.00,A,3825.60966,N,02708.53787,E,0.142,113.02,111206,,,A*6F"  # lea-4s


def utc(
    year: int, month: int, day: int, hour: int, minute: int, second: int, micro: int = 0
) -> datetime:
    return datetime(year, month, day, hour, minute, second, micro, timezone.utc)


def with_checksum(body: str) -> str:
    """``$body*HH`` with the XOR checksum computed here, independently of pynmea2."""
    return f"${body}*{reduce(lambda a, c: a ^ ord(c), body, 0):02X}"


def derive(line: str, field: int, value: str) -> str:
    """A real line with one comma-separated field replaced (0 = address), checksum redone."""
    fields = line[1 : line.index("*")].split(",")
    fields[field] = value
    return with_checksum(",".join(fields))


def test_checksum_helper_agrees_with_real_lines() -> None:
    assert with_checksum(PAPER[1:-3]) == PAPER
    assert with_checksum(F9P[1:-3]) == F9P


def test_paper_example() -> None:
    fix = parse_rmc(PAPER)
    assert fix.lat_deg == pytest.approx(51.563667, abs=5e-7)
    assert fix.lon_deg == pytest.approx(-0.704000, abs=5e-7)
    assert fix.course_deg == 231.8  # degrees already: eq. 2 is not applied to the course
    assert fix.speed_mps == pytest.approx(173.8 * 1852 / 3600, rel=1e-12)
    assert fix.time == utc(1994, 6, 13, 22, 5, 16)
    assert fix.valid


def test_paper_minutes_example_1537_3637() -> None:
    # The paper's eq. 2 example, 1537.3637 = 15° 37.3637', in a sentence built around it.
    fix = parse_rmc(with_checksum("GPRMC,101500,A,1537.3637,N,03232.5000,E,10.0,90.0,010315,,,A"))
    assert fix.lat_deg == pytest.approx(15.622728333, abs=1e-9)
    assert fix.lon_deg == pytest.approx(32.541666667, abs=1e-9)


def test_knot_is_exact() -> None:
    assert KNOT_MPS == 1852 / 3600
    assert parse_rmc(derive(LEA4S, 7, "1")).speed_mps == pytest.approx(0.5144444444444, rel=1e-12)


REAL = [
    # (origin, line, lat_deg, lon_deg, course_deg, speed_kn, time, valid)
    ("ublox-zed-f9p-nmea: mode A, nav status V", F9P,
     -(45 + 52.65403 / 60), 170 + 30.00668 / 60, None, 0.025,
     utc(2019, 4, 12, 0, 39, 56), True),
    ("ublox-lea-4s: NMEA 2.3 mode, no nav status", LEA4S,
     38 + 25.60966 / 60, 27 + 8.53787 / 60, 113.02, 0.142, utc(2006, 12, 11, 17, 55, 4), True),
    ("sirfstarv-nmea: GN, west",
     "$GNRMC,020935.000,A,4404.1351,N,12118.8556,W,0.04,359.11,050219,,,A*6C",
     44 + 4.1351 / 60, -(121 + 18.8556 / 60), 359.11, 0.04, utc(2019, 2, 5, 2, 9, 35), True),
    ("mtk-3329", "$GPRMC,102127.000,A,5129.0623,N,00632.2911,E,0.33,30.68,210211,,,A*51",
     51 + 29.0623 / 60, 6 + 32.2911 / 60, 30.68, 0.33, utc(2011, 2, 21, 10, 21, 27), True),
    ("telit-pls83-w: Galileo talker GA",
     "$GARMC,043539.00,A,4333.190206,N,00127.618380,E,0.0,,040925,1.7,W,A,V*6D",
     43 + 33.190206 / 60, 1 + 27.618380 / 60, None, 0.0, utc(2025, 9, 4, 4, 35, 39), True),
    ("humminbird-M37: talker IN, NMEA 2.0 (no mode)",
     "$INRMC,194101,A,4426.1130,N,07140.5596,W,5.2,77.3,160906,15.8,W*60",
     44 + 26.1130 / 60, -(71 + 40.5596 / 60), 77.3, 5.2, utc(2006, 9, 16, 19, 41, 1), True),
    ("meinberg-gps164: 2 decimals of minutes",
     "$GPRMC,220952.00,A,4742.21,N,01200.75,E,0.0,0.0,181223,0.0,E*5A",
     47 + 42.21 / 60, 12 + 0.75 / 60, 0.0, 0.0, utc(2023, 12, 18, 22, 9, 52), True),
    ("magellan-ec10: lower-case checksum",
     "$GPRMC,205210.00,A,4405.556,N,12118.398,W,000.0,000.0,090605,0.0,E*4e",
     44 + 5.556 / 60, -(121 + 18.398 / 60), 0.0, 0.0, utc(2005, 6, 9, 20, 52, 10), True),
    ("st-teseo-liv4f: nav status C (after its doubled $)",
     "$GNRMC,135806.000,A,4723.00484,N,00045.88150,E,0.5,120.9,210325,,,A,C*11",
     47 + 23.00484 / 60, 45.88150 / 60, 120.9, 0.5, utc(2025, 3, 21, 13, 58, 6), True),
    ("nmea-fuzzy-cases: Trimble RTK, mode D, 8 decimals",
     "$GPRMC,132820.60,A,4134.49821229,N,09345.03351845,W,3.252,92.308,180320,11.5985,E,D*1A",
     41 + 34.49821229 / 60, -(93 + 45.03351845 / 60), 92.308, 3.252,
     utc(2020, 3, 18, 13, 28, 20, 600000), True),
    ("GPSmap-76S: simulator mode S, status V",
     "$GPRMC,125106,V,3854.5087,N,07726.4523,W,0.0,0.0,241011,10.5,W,S*28",
     38 + 54.5087 / 60, -(77 + 26.4523 / 60), 0.0, 0.0, utc(2011, 10, 24, 12, 51, 6), False),
    ("blumax-gps009: void fix with a position, empty speed and course",
     "$GPRMC,142818.899,V,5201.0687,N,00832.0645,E,,,180708,,,N*7F",
     52 + 1.0687 / 60, 8 + 32.0645 / 60, None, 0.0, utc(2008, 7, 18, 14, 28, 18, 899000), False),
    ("rgm3800: zeroed no-fix, GPS epoch date",
     "$GPRMC,235951.952,V,0000.0000,N,00000.0000,E,,0.00,050180,,,N*63",
     0.0, 0.0, 0.0, 0.0, utc(1980, 1, 5, 23, 59, 51, 952000), False),
]  # fmt: skip


@pytest.mark.parametrize(
    ("line", "lat", "lon", "course", "speed_kn", "time", "valid"),
    [r[1:] for r in REAL],
    ids=[r[0] for r in REAL],
)
def test_real_receiver_lines(
    line: str,
    lat: float,
    lon: float,
    course: float | None,
    speed_kn: float,
    time: datetime,
    valid: bool,
) -> None:
    fix = parse_rmc(line)
    assert fix.lat_deg == pytest.approx(lat, abs=1e-12)
    assert fix.lon_deg == pytest.approx(lon, abs=1e-12)
    assert fix.course_deg == course
    assert fix.speed_mps == pytest.approx(speed_kn * KNOT_MPS, rel=1e-12)
    assert fix.time == time and fix.time.tzinfo is timezone.utc
    assert fix.valid is valid
    assert parse_rmc(line + "\r\n") == fix  # the line as a serial port delivers it


def test_nav_status_v_does_not_void_a_good_fix_unlike_pynmea2_is_valid() -> None:
    assert pynmea2.parse(F9P).is_valid is False  # the pitfall of SPEC §4 ...
    assert parse_rmc(F9P).valid  # ... not repeated here


@pytest.mark.parametrize("talker", ["GP", "GN", "GL", "GA", "BD", "GB", "GQ", "GI"])
def test_any_talker(talker: str) -> None:
    # ublox-zed-f9p line with its talker changed
    assert parse_rmc(derive(F9P, 0, f"{talker}RMC")) == parse_rmc(F9P)


@pytest.mark.parametrize(("mode", "valid"), [(m, m in "ADFPR") for m in "ADFPREMNS"])
def test_mode_indicator(mode: str, valid: bool) -> None:
    # lea-4s line (status A) with its NMEA 2.3 mode changed
    assert parse_rmc(derive(LEA4S, 12, mode)).valid is valid


def test_empty_mode_leaves_status_to_decide() -> None:
    assert parse_rmc(derive(LEA4S, 12, "")).valid
    assert not parse_rmc(derive(derive(LEA4S, 12, ""), 2, "V")).valid


def test_zeros_with_status_a_are_not_a_fix() -> None:
    zeros = derive(derive(LEA4S, 3, "0000.0000"), 5, "00000.0000")  # lea-4s, zeroed position
    fix = parse_rmc(zeros)
    assert (fix.lat_deg, fix.lon_deg, fix.valid) == (0.0, 0.0, False)


def test_south_and_west() -> None:
    fix = parse_rmc(derive(derive(LEA4S, 4, "S"), 6, "W"))  # lea-4s with hemispheres flipped
    assert fix.lat_deg == pytest.approx(-(38 + 25.60966 / 60), abs=1e-12)
    assert fix.lon_deg == pytest.approx(-(27 + 8.53787 / 60), abs=1e-12)


def test_course_360_is_north() -> None:
    assert parse_rmc(derive(LEA4S, 8, "360.0")).course_deg == 0.0


def error_cases() -> list[tuple[str, str, type[NmeaError]]]:
    cut = LEA4S[: LEA4S.index(",E,") + 3]
    return [
        ("one digit changed", LEA4S.replace("3825.60966", "3825.60967"), ChecksumError),
        ("checksum removed", LEA4S[:-3], MissingChecksumError),
        ("meinberg-gps164 comment '$GPRMC.'", "$GPRMC.", MissingChecksumError),
        ("truncated before the checksum", cut, MissingChecksumError),
        ("truncated inside the checksum", LEA4S[:-1], MalformedSentenceError),
        ("no $", LEA4S[1:], MalformedSentenceError),
        ("too few fields", with_checksum("GPRMC,175504.00,A,3825.60966,N"), MalformedSentenceError),
        ("GGA", "$GPGGA,175504.00,3825.60966,N,02708.53787,E,1,07,1.24,58.1,M,37.7,M,,*61",
         NotRmcError),
        ("Garmin proprietary PGRMC", with_checksum("PGRMC,A,218.8,100,,,,,,,,,,,"), NotRmcError),
        ("blumax-gps009: empty position", "$GPRMC,142816.359,V,,,,,,,180708,,,N*4C",
         EmptyPositionError),
        ("quectel-eg25-g: all empty", "$GPRMC,,V,,,,,,,,,,N*53", EmptyPositionError),
        ("empty hemisphere (pynmea2 says 0.0)", derive(LEA4S, 4, ""), EmptyPositionError),
        ("tn200: 360 degrees of latitude",
         "$GPRMC,000416.984,V,36000.0000,N,72000.0000,E,0.000000,,260120,,*3B",
         ImpossibleCoordinateError),
        ("60 minutes", derive(LEA4S, 3, "3860.00000"), ImpossibleCoordinateError),
        ("longitude 181", derive(LEA4S, 5, "18100.0000"), ImpossibleCoordinateError),
        ("latitude hemisphere E", derive(LEA4S, 4, "E"), MalformedFieldError),
        ("status X", derive(LEA4S, 2, "X"), MalformedFieldError),
        ("latitude with a sign", derive(LEA4S, 3, "-3825.60966"), MalformedFieldError),
        ("latitude nan", derive(LEA4S, 3, "nan"), MalformedFieldError),
        ("speed letters", derive(LEA4S, 7, "fast"), MalformedFieldError),
        ("speed exponent", derive(LEA4S, 7, "1e3"), MalformedFieldError),
        ("course 400", derive(LEA4S, 8, "400"), MalformedFieldError),
        ("course negative", derive(LEA4S, 8, "-1.0"), MalformedFieldError),
        ("mode X", derive(LEA4S, 12, "X"), MalformedFieldError),
        ("time 25 h", derive(LEA4S, 1, "255504.00"), MalformedFieldError),
        ("time letters", derive(LEA4S, 1, "17a504"), MalformedFieldError),
        ("date 31 Feb", derive(LEA4S, 9, "310206"), MalformedFieldError),
        ("date short", derive(LEA4S, 9, "11126"), MalformedFieldError),
        # issue 10: what the stream reader refused and parse_rmc took
        ("a line feed inside", derive(LEA4S, 10, "\n"), NotTextError),
        ("a NUL inside", derive(LEA4S, 10, "\x00"), NotTextError),
        ("non-ASCII inside", derive(LEA4S, 10, "é"), NotTextError),
        ("a '$' inside", derive(LEA4S, 10, "$"), MalformedSentenceError),
        ("lower-case talker", derive(LEA4S, 0, "gpRMC"), MalformedSentenceError),
        ("speed 10^35 knots", derive(LEA4S, 7, "1" + "0" * 35), ImpossibleSpeedError),
        ("speed 1001 knots", derive(LEA4S, 7, "1001"), ImpossibleSpeedError),
        ("speed of 309 digits (inf)", derive(LEA4S, 7, "1" + "0" * 309), MalformedFieldError),
        ("course of 309 digits (inf)", derive(LEA4S, 8, "9" * 309), MalformedFieldError),
        ("minutes 99.99… rounding to 4900", derive(LEA4S, 3, "4899.9999999999999"),
         ImpossibleCoordinateError),
        ("time 24:00:00", derive(LEA4S, 1, "240000"), MalformedFieldError),
        ("time 24:00:00 without a date", derive(derive(LEA4S, 9, ""), 1, "240000"),
         MalformedFieldError),
        ("second 60 not at 23:59", derive(LEA4S, 1, "175560"), MalformedFieldError),
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("line", "error"), [c[1:] for c in error_cases()], ids=[c[0] for c in error_cases()]
)
def test_rejects(line: str, error: type[NmeaError]) -> None:
    with pytest.raises(error) as info:
        parse_rmc(line)
    assert type(info.value) is error
    assert isinstance(info.value, ValueError)
    assert info.value.reason == error.reason


def test_reasons_are_distinct_and_fields_are_named() -> None:
    classes: list[type[NmeaError]] = [
        MalformedSentenceError, ChecksumError, MissingChecksumError, NotRmcError,
        MalformedFieldError, ImpossibleCoordinateError, EmptyPositionError,
        ImpossibleSpeedError, NotTextError,
    ]  # fmt: skip
    assert len({c.reason for c in classes}) == len(classes)
    assert issubclass(MissingChecksumError, ChecksumError)
    with pytest.raises(MalformedFieldError) as info:
        parse_rmc(derive(LEA4S, 8, "400"))
    assert info.value.field == "course" and info.value.value == "400"
    with pytest.raises(ImpossibleCoordinateError) as impossible:
        parse_rmc(derive(LEA4S, 5, "18100.0000"))
    assert impossible.value.field == "longitude"


@FUZZ
@given(st.text(max_size=100))
def test_any_text_gives_a_fix_or_an_nmea_error(text: str) -> None:
    for candidate in (text, "$GPRMC," + text, with_checksum("GNRMC," + text)):
        with contextlib.suppress(NmeaError):
            parse_rmc(candidate)


FIELD = st.one_of(
    st.sampled_from(["", "A", "V", "N", "S", "E", "W", "0", "0000.0000", "360", "nan", "-1"]),
    st.from_regex(r"\A[0-9]{4,6}(\.[0-9]{0,5})?\Z"),
    st.text(alphabet="0123456789.,-+eE ANSVW", max_size=10),
)


@FUZZ
@given(st.lists(FIELD, min_size=0, max_size=15), st.sampled_from(["GP", "GN", "BD", "GA"]))
def test_checksummed_field_soup_gives_a_sane_fix_or_an_nmea_error(
    fields: list[str], talker: str
) -> None:
    try:
        fix = parse_rmc(with_checksum(",".join([f"{talker}RMC", *fields])))
    except NmeaError:
        return
    assert isinstance(fix, Fix)
    assert -90.0 <= fix.lat_deg <= 90.0 and -180.0 <= fix.lon_deg <= 180.0
    assert fix.course_deg is None or 0.0 <= fix.course_deg < 360.0
    assert fix.speed_mps >= 0.0 and math.isfinite(fix.speed_mps)
    assert fix.time is None or fix.time.tzinfo is timezone.utc


def test_a_leap_second_is_a_good_fix_at_the_last_microsecond_of_the_minute() -> None:
    leap = derive(LEA4S, 1, "235960.00")  # lea-4s line at a leap second (23:59:60 UTC)
    fix = parse_rmc(leap)
    assert fix.valid and fix.time == utc(2006, 12, 11, 23, 59, 59, 999_999)
    assert parse_rmc(derive(derive(LEA4S, 9, ""), 1, "235960")).time is None  # no date


def test_minutes_are_read_from_the_digits_not_after_float_rounding() -> None:
    # 59.99999999999999 minutes: float("4759.99999999999999") is 4760.0 ("60 minutes")
    fix = parse_rmc(derive(LEA4S, 3, "4759.99999999999999"))
    assert fix.valid and fix.lat_deg == pytest.approx(48.0, abs=1e-12)


def test_the_fastest_speed_taken_is_1000_knots() -> None:
    assert parse_rmc(derive(LEA4S, 7, "1000")).speed_mps == pytest.approx(MAX_SPEED_MPS)


def test_parse_rmc_and_the_stream_reader_agree_on_every_reject() -> None:
    from gpsnav.link.nmea import NmeaStreamReader

    for name, line, error in error_cases():
        reader = NmeaStreamReader()
        fixes = reader.feed(line.encode("utf-8", "surrogateescape") + b"\r\n") + reader.flush()
        assert fixes == [], name
        short = len(line) + 2 <= reader.max_line_bytes + 2
        if short and "\n" not in line and "$" not in line[1:] and line.startswith("$"):
            assert set(reader.counts) == {error.reason}, name
