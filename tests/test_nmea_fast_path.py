"""The RMC fast path (``_fast_fix``) gives exactly what the field-by-field path gives.

``_rmc_fix`` reads the common sentence with one regular expression and falls back to the
field-by-field checks (``_rmc_fields``, fed by pynmea2's split) for anything unusual. The two
must agree on every sentence: the same Fix to the last bit, or the same NmeaError. Checked on
every RMC line of the real logs in tests/data/nmea and on seeded generated sentences whose
fields sit on and around every limit (minutes 59.99, 90° / 180°, second 60, course 360,
1000 knots, modes, hemispheres, empty fields).
"""

from __future__ import annotations

import functools
import operator
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from gpsnav.link.fix import Fix
from gpsnav.link.nmea import NmeaError, _pynmea2_fields, _rmc_fields, _rmc_fix

DATA = Path(__file__).parent / "data" / "nmea"


def _outcome(fn: object, text: str) -> Fix | tuple[str, str]:
    try:
        return fn(text)  # type: ignore[operator, no-any-return]
    except NmeaError as exc:
        return (type(exc).__name__, str(exc))


def _field_by_field(text: str) -> Fix:
    return _rmc_fields(_pynmea2_fields(text))


def _agree(text: str) -> None:
    fast, slow = _outcome(_rmc_fix, text), _outcome(_field_by_field, text)
    assert fast == slow, text
    if isinstance(fast, Fix) and isinstance(slow, Fix):  # == on floats: also the signs of 0
        assert [repr(v) for v in fast] == [repr(v) for v in slow], text


def test_real_logs_agree() -> None:
    lines = [
        raw.decode("ascii")
        for log in sorted(DATA.glob("*.log"))
        for raw in log.read_bytes().splitlines()
        if raw.startswith(b"$") and raw[3:6] == b"RMC" and raw.isascii()
    ]
    assert len(lines) > 100
    for text in lines:
        _agree(text)


def _sentence(body: str, checksum_delta: int = 0) -> str:
    cs = functools.reduce(operator.xor, body.encode("ascii"), 0) ^ checksum_delta
    return f"${body}*{cs:02X}"


_digits = st.text(alphabet="0123456789", min_size=0, max_size=3)
_time = st.one_of(
    st.tuples(
        st.sampled_from([0, 12, 23, 24]),
        st.sampled_from([0, 35, 59, 60]),
        st.sampled_from([0, 19, 59, 60]),
        _digits,
    ).map(lambda t: f"{t[0]:02d}{t[1]:02d}{t[2]:02d}" + (f".{t[3]}" if t[3] else "")),
    st.sampled_from(["", "235960", "235960.5", "1235", "12a519"]),
)
_minutes = st.sampled_from(["59.9999", "00", "07.038", "60.0", "60", "5", "07.", "31.000"])
_lat = st.tuples(st.sampled_from([0, 1, 48, 89, 90, 91]), _minutes)
_lon = st.tuples(st.sampled_from([0, 11, 179, 180, 181]), _minutes)
_number = st.one_of(
    st.sampled_from(["", "0", "360", "360.0", "359.99", "1944.0", "1943.8", ".5", "5.", "-1"]),
    st.floats(0, 2000, allow_nan=False).map(lambda x: f"{x:.1f}"),
)
_mode = st.sampled_from(["", "A", "D", "E", "N", "R", "F", "P", "S", "M", "X", "AA"])


@settings(max_examples=1500, derandomize=True, deadline=None)
@given(
    talker=st.sampled_from(["GP", "GN", "BD"]),
    t=_time,
    status=st.sampled_from(["A", "V", "X"]),
    lat=_lat,
    ns=st.sampled_from(["N", "S", "", "E"]),
    lon=_lon,
    ew=st.sampled_from(["E", "W", ""]),
    speed=_number,
    course=_number,
    date=st.sampled_from(["230394", "010100", "310299", "", "3103", "290224"]),
    mode=_mode,
    tail=st.sampled_from([None, "", "V", "A,extra"]),
    bad_checksum=st.booleans(),
)
def test_generated_sentences_agree(
    talker: str, t: str, status: str, lat: tuple[int, str], ns: str, lon: tuple[int, str],
    ew: str, speed: str, course: str, date: str, mode: str, tail: str | None,
    bad_checksum: bool,
) -> None:  # fmt: skip
    fields = [
        t, status, f"{lat[0]:02d}{lat[1]}", ns, f"{lon[0]:03d}{lon[1]}", ew, speed, course, date,
        "003.1", "W",
    ]  # fmt: skip
    if mode or tail is not None:
        fields.append(mode)
    if tail is not None:
        fields.append(tail)
    _agree(_sentence(f"{talker}RMC," + ",".join(fields), 1 if bad_checksum else 0))


def test_the_readers_fast_loop_agrees_with_its_line_by_line_path() -> None:
    """``feed`` takes the common RMC line by ``_fast_fix`` on its bytes before any other
    check; every line, real or corrupted (seeded flips of tabs, ``$ * ,``, ``P``, NUL,
    non-ASCII, digits), gets the same count and the same Fix as ``_line``'s checks in order."""
    import random

    from gpsnav.link.nmea import NmeaStreamReader

    real = [
        raw
        for log in sorted(DATA.glob("*.log"))
        for raw in log.read_bytes().splitlines()
        if raw.startswith(b"$") and raw[3:6] == b"RMC"
    ]
    rng = random.Random(23)
    lines = list(real)
    for _ in range(3000):
        line = bytearray(rng.choice(real))
        for _ in range(rng.randint(1, 3)):
            line[rng.randrange(len(line))] = rng.choice(b"\t $*,P.0123456789ABNSEW\x00\x80")
        lines.append(bytes(line))
    for line in lines:
        fast, slow = NmeaStreamReader(), NmeaStreamReader()
        got = fast.feed(line + b"\r\n")
        want: list[Fix] = []
        slow._line(line, want)
        assert [repr(f) for f in got] == [repr(f) for f in want], line
        assert (fast.counts, fast.lines, fast.resyncs) == (slow.counts, slow.lines, slow.resyncs)
