"""GPS from the real gpsd: gpsfake replays receiver logs from tests/data/nmea into a private
gpsd on a free port; the fixes gpsnav's GpsdSource receives are checked against the log's
own RMC sentences (read by gpsnav's NMEA reader, an independent parser)."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator
from pathlib import Path

import pytest
from gpsd_fake import NMEA_DIR, Gpsfake, needs_gpsd
from helpers import until

from gpsnav.link.fix import KNOT_MPS, Fix
from gpsnav.link.gpsd import GpsdSource, fix_from_tpv, parse_gpsd
from gpsnav.link.nmea import iter_fixes


@pytest.fixture
def gpsfake(request: pytest.FixtureRequest) -> Iterator[Gpsfake]:
    fake = Gpsfake(NMEA_DIR / request.param)
    yield fake
    fake.stop()


def rmc_fixes(log: Path) -> list[Fix]:
    """The log's valid RMC fixes, by gpsnav's NMEA reader."""
    return [f for f in iter_fixes([log.read_bytes()]) if f.valid]


async def receive(
    gpsfake: Gpsfake, until_time: object, timeout_s: float = 60.0
) -> tuple[list[Fix], GpsdSource]:
    """Every fix from ``gpsfake``'s gpsd until one with ``until_time`` arrived."""
    fixes: list[Fix] = []
    source = GpsdSource(f"gpsd:127.0.0.1:{gpsfake.port}", lambda fix, _s: fixes.append(fix))
    await source.start()
    try:
        await gpsfake.feed(source)
        await until(
            lambda: any(f.time == until_time for f in fixes),
            timeout_s,
            f"gpsd's fix of {until_time}",
        )
    finally:
        source.close()
    return fixes, source


LOGS = ["sirfstarv-nmea.log", "ublox-zed-f9p-nmea.log"]
"""Logs long enough for gpsd to lock on (it hunts for the speed and protocol at first)."""


@needs_gpsd
@pytest.mark.timeout(90)
@pytest.mark.parametrize("gpsfake", LOGS, indirect=True)
def test_gpsd_fixes_match_the_logs_rmc_sentences(gpsfake: Gpsfake) -> None:
    log = Path(gpsfake.proc.args[-1])  # type: ignore[index]
    expected = rmc_fixes(log)
    assert len(expected) > 20, log
    # gpsd closes a cycle at the next one's first sentence: the log's last may stay open
    fixes, source = asyncio.run(receive(gpsfake, expected[-2].time))
    by_time = {f.time: f for f in fixes if f.valid}
    matched = [i for i, rmc in enumerate(expected) if rmc.time in by_time]
    # gpsd loses the first sentences while it finds the receiver's speed and protocol;
    # from then on every RMC of the log arrives as a fix
    assert len(matched) >= 0.7 * len(expected), (len(matched), len(expected))
    assert matched == list(range(matched[0], len(expected) - 1)) or matched == list(
        range(matched[0], len(expected))
    ), matched
    for i in matched:
        rmc, got = expected[i], by_time[expected[i].time]
        assert got.lat_deg == pytest.approx(rmc.lat_deg, abs=1e-6), rmc.time
        assert got.lon_deg == pytest.approx(rmc.lon_deg, abs=1e-6), rmc.time
        assert got.speed_mps == pytest.approx(rmc.speed_mps, abs=0.01), rmc.time
        if rmc.course_deg is not None:
            assert got.course_deg == pytest.approx(rmc.course_deg, abs=0.01), rmc.time
    assert source.counts["fix"] >= len(matched)
    assert source.counts["bad-json"] == 0


@needs_gpsd
@pytest.mark.timeout(90)
@pytest.mark.parametrize("gpsfake", ["GPSmap-76S.log"], indirect=True)
def test_gpsd_no_fix_reports_are_fixes_lost(gpsfake: Gpsfake) -> None:
    """A receiver in simulator mode (RMC status V): gpsd's TPV mode 1 arrives as
    Fix(valid=False). (Its GGA says quality 8, simulator, with a position: gpsd sometimes
    reports that as a fix of its own, so the test does not claim there is none.)"""
    fixes: list[Fix] = []

    async def go() -> None:
        source = GpsdSource(f"gpsd:127.0.0.1:{gpsfake.port}", lambda f, _s: fixes.append(f))
        await source.start()
        try:
            await gpsfake.feed(source)
            await until(lambda: any(not f.valid for f in fixes), 30.0, "a no-fix report")
        finally:
            source.close()

    asyncio.run(go())
    assert any(not f.valid for f in fixes)


@needs_gpsd
@pytest.mark.timeout(90)
def test_gpsd_source_reconnects_when_gpsd_restarts() -> None:
    log = NMEA_DIR / "sirfstarv-nmea.log"
    first = Gpsfake(log, cycle_s=0.02)
    states: list[tuple[bool, str]] = []
    fixes: list[Fix] = []

    async def go() -> GpsdSource:
        source = GpsdSource(
            f"gpsd:127.0.0.1:{first.port}",
            lambda f, _s: fixes.append(f),
            on_state=lambda up, why: states.append((up, why)),
            reconnect_min_s=0.1,
            reconnect_max_s=0.2,
        )
        await source.start()
        try:
            await first.feed(source)
            await until(lambda: len(fixes) >= 3, 30.0, "fixes before the restart")
            first.stop()
            await until(lambda: not source.up, 10.0, "the drop to be noticed")
            second = Gpsfake(log, cycle_s=0.02)  # a new gpsd, on another free port…
            try:
                reports = source.counts["reports"]
                source._port = second.port  # …where the restarted daemon listens
                n = len(fixes)
                await second.feed(source, reports)
                await until(lambda: len(fixes) > n + 3, 30.0, "fixes after the restart")
            finally:
                second.stop()
        finally:
            source.close()
        return source

    try:
        source = asyncio.run(go())
    finally:
        first.stop()
    assert source.counts["reconnects"] >= 1
    assert [up for up, _ in states][:3] == [True, False, True]


# --- TPV decoding and the source string, without gpsd ----------------------------------------


def test_tpv_fix_fields() -> None:
    fix = fix_from_tpv(
        {"class": "TPV", "mode": 3, "time": "2019-02-05T02:09:40.000Z", "lat": 44.06892,
         "lon": -121.3142616, "track": 359.11, "speed": 1.5}
    )  # fmt: skip
    assert fix is not None and fix.valid
    assert (fix.lat_deg, fix.lon_deg, fix.course_deg, fix.speed_mps) == (
        44.06892, -121.3142616, 359.11, 1.5,
    )  # fmt: skip
    assert fix.time is not None and fix.time.isoformat() == "2019-02-05T02:09:40+00:00"
    assert fix_from_tpv({"class": "TPV", "mode": 1}) == Fix(0.0, 0.0, None, 0.0, None, False)
    assert fix_from_tpv({"class": "TPV", "mode": 3, "epv": 20.7}) is None  # no position yet
    no_track = fix_from_tpv({"class": "TPV", "mode": 2, "lat": 1.0, "lon": 2.0})
    assert no_track is not None and no_track.course_deg is None and no_track.speed_mps == 0.0
    assert KNOT_MPS  # the NMEA side's unit, for the comparison above


def test_parse_gpsd() -> None:
    assert parse_gpsd("gpsd") == ("127.0.0.1", 2947)
    assert parse_gpsd("gpsd:pi.local") == ("pi.local", 2947)
    assert parse_gpsd("gpsd:10.0.0.2:3000") == ("10.0.0.2", 3000)
    for bad in ("gps", "gpsd:h:x", "gpsd:h:1:2", "gpsd:h:70000"):
        with pytest.raises(ValueError):
            parse_gpsd(bad)


def test_source_counts_bad_lines_and_never_raises() -> None:
    fixes: list[Fix] = []
    source = GpsdSource("gpsd", lambda f, _s: fixes.append(f))
    source.feed(b'not json\n{"class":"TPV","mode":3,"lat":1.0,', 0.0)
    source.feed(b'"lon":2.0}\n[1]\n\n{"class":"SKY"}\n', 0.0)
    assert len(fixes) == 1 and fixes[0].valid
    assert source.counts["bad-json"] == 2 and source.counts["fix"] == 1
