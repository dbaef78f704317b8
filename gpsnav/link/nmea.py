"""NMEA 0183 input: RMC sentences → ``Fix``, and a byte-stream reader for serial, UDP, TCP, files.

``parse_rmc`` parses one sentence and guards pynmea2's pitfalls (SPEC §4): it reads the raw
fields itself instead of pynmea2's ``latitude`` (0.0 for an empty hemisphere) and
``is_valid`` (false for a good fix whose NMEA 4.1 navigational status is V). The common
sentence is read by one regular expression (faster than pynmea2's own parse, checksum
included); pynmea2 splits the rest and names what is wrong with a malformed one. Every failure
is an ``NmeaError`` subclass whose ``reason`` is its counter key in ``NmeaStreamReader``:

- ``MalformedSentenceError`` "malformed": not ``$``-framed, pynmea2 cannot split it, or
  fewer than the 11 fields of NMEA 2.0 RMC.
- ``ChecksumError`` "checksum": ``*HH`` is not the XOR of the characters between ``$``
  and ``*``; its subclass ``MissingChecksumError`` "no-checksum": there is no ``*HH``.
- ``NotRmcError`` "not-rmc": another sentence type (``$P…`` proprietary included).
- ``MalformedFieldError`` "bad-field": a field that is not what RMC says (``.field``
  names it); its subclass ``ImpossibleCoordinateError`` "impossible-coordinate": minutes
  ≥ 60, latitude > 90° or longitude > 180°.
- ``ImpossibleSpeedError`` "impossible-speed": a speed no receiver reports (over 1000 kn).
- ``EmptyPositionError`` "empty-position": a latitude, longitude or hemisphere is empty.
- ``NotTextError`` "binary": a character that is not printable ASCII inside the sentence
  (a line feed, NUL, non-ASCII), as the stream reader counts it.
"""

from __future__ import annotations

import collections
import functools
import math
import re
from collections.abc import Iterable, Iterator
from datetime import datetime, timezone
from typing import ClassVar

import pynmea2

from gpsnav.guidance.geodesy import ddmm_to_degrees, wrap360
from gpsnav.link.fix import KNOT_MPS, Fix

NMEA_MAX_SENTENCE_BYTES = 82
"""Longest NMEA 0183 sentence (bytes), counting the ``$`` and the CR LF."""

READER_MAX_SENTENCE_BYTES = 102
"""The reader's default bound (bytes with CR LF): gpsd's NMEA_MAX. RTK receivers (u-blox F9P
high-precision mode, Trimble) send RMC of 86–90 bytes, over NMEA 0183's 82; the bound still
stops a runaway line (a receiver at the wrong baud rate, binary without line ends)."""

MAX_SPEED_MPS = 1000.0 * KNOT_MPS
"""Fastest speed (m/s) a fix may report: 1000 knots, the export-control (COCOM) limit above
which GPS receivers stop giving fixes; far beyond any vehicle gpsnav steers."""

VALID_MODES = frozenset("ADFPR")
"""RMC mode indicators (NMEA 2.3 field 12) of a measured position: A autonomous, D differential,
F float RTK, P precise, R RTK fixed. E (dead reckoning), M (manual input) and S (simulator)
are not measurements of where the vehicle is now, and N is no fix: those fixes are not valid."""

RMC_MODES = VALID_MODES | frozenset("EMNS")
"""Every RMC mode indicator NMEA 0183 defines; any other letter is a bad field."""

_NUMBER = re.compile(r"(?:\d+(?:\.\d*)?|\.\d+)\Z", re.ASCII)
_TIME = re.compile(r"(\d\d)(\d\d)(\d\d)(\.\d+)?\Z", re.ASCII)
_TALKER = re.compile(r"\$[A-Z]{2}RMC", re.ASCII)
_RMC_SENTENCE = re.compile(r"\$[A-Z]{2}RMC,([^*]*)\*([0-9A-Fa-f]{2})\s*\Z", re.ASCII)
"""A framed RMC sentence as pynmea2 reads it: its fields, ``*``, the checksum, white space."""
_DATE = re.compile(r"(\d\d)(\d\d)(\d\d)\Z", re.ASCII)
_TEXT = bytes(range(32, 127))
"""Printable ASCII, the only bytes a sentence may hold between ``$`` and CR LF."""


class NmeaError(ValueError):
    """A sentence that yields no Fix; ``reason`` is its key in ``NmeaStreamReader.counts``."""

    reason: ClassVar[str] = "nmea"


class MalformedSentenceError(NmeaError):
    """Not a ``$``-framed sentence that pynmea2 can split, or too few RMC fields."""

    reason = "malformed"


class ChecksumError(NmeaError):
    """The ``*HH`` checksum does not match the XOR of the characters between ``$`` and ``*``."""

    reason = "checksum"


class MissingChecksumError(ChecksumError):
    """The sentence has no ``*HH`` checksum (pynmea2 accepts that unless ``check=True``)."""

    reason = "no-checksum"


class NotRmcError(NmeaError):
    """A well-framed sentence of another type than RMC."""

    reason = "not-rmc"


class MalformedFieldError(NmeaError):
    """An RMC field that does not hold what NMEA 0183 says; ``field`` names it."""

    reason = "bad-field"

    def __init__(self, field: str, value: str, why: str) -> None:
        super().__init__(f"RMC {field} {value!r}: {why}")
        self.field = field
        self.value = value


class ImpossibleCoordinateError(MalformedFieldError):
    """A latitude or longitude off the earth: minutes ≥ 60, beyond 90° or 180°."""

    reason = "impossible-coordinate"


class ImpossibleSpeedError(MalformedFieldError):
    """A speed over MAX_SPEED_MPS (1000 knots): no receiver reports one."""

    reason = "impossible-speed"


class NotTextError(NmeaError):
    """A character that is not printable ASCII inside the sentence (LF, NUL, non-ASCII)."""

    reason = "binary"


class EmptyPositionError(NmeaError):
    """A position field is empty; pynmea2 would turn that into 0.0 ("Null Island")."""

    reason = "empty-position"


def parse_rmc(sentence: str) -> Fix:
    """One RMC sentence of any talker (``$GPRMC``, ``$GNRMC``, ``$BDRMC``…) → Fix.

    The checksum is required; leading and trailing white space (CR LF) is ignored; anything
    the stream reader refuses is refused here too (a character that is not printable ASCII,
    a ``$`` inside, a talker that is not two capital letters).
    ``valid`` is status A and a mode indicator, when sent, in ``VALID_MODES`` and a position
    other than exactly 0,0 (the zeros some receivers send without a fix); the NMEA 4.1
    navigational status is ignored. An empty speed is 0 m/s, an empty course None.
    Raises an ``NmeaError`` subclass naming the reason for anything else.
    """
    text = sentence.strip()
    if not text.startswith("$"):
        raise MalformedSentenceError(f"does not start with '$': {sentence[:20]!r}")
    if not (text.isascii() and text.isprintable()):
        raise NotTextError(f"a character that is not printable ASCII in {text[:20]!r}…")
    if "$" in text[1:]:
        raise MalformedSentenceError("a '$' inside: two sentences run together")
    if text[3:6] != "RMC" or text[1:2] == "P":
        raise NotRmcError(f"not an RMC sentence: {text[:6]!r}")
    return _rmc_fix(text)


def _xor8(data: bytes) -> int:
    """The NMEA checksum of ``data`` (≤ 128 bytes): the XOR of its bytes, folded in one
    integer (a third of the time of a byte loop, which pynmea2's check runs)."""
    x = int.from_bytes(data, "little")
    x ^= x >> 512
    x ^= x >> 256
    x ^= x >> 128
    x ^= x >> 64
    x ^= x >> 32
    x ^= x >> 16
    x ^= x >> 8
    return x & 0xFF


def _rmc_fix(text: str) -> Fix:
    """``$ttRMC,…*HH`` (already framed and typed) → Fix, or an NmeaError.

    The common sentence (every field in its usual form, the checksum right) is read at once
    by ``_fast_fix``; any other goes to ``_slow_fix``. Both ways give the same Fix:
    ``_fast_fix`` takes only what ``_rmc_fields`` accepts, and computes it the same way."""
    fix = _fast_fix(text.encode("ascii"))
    return fix if fix is not None else _slow_fix(text)


def _slow_fix(text: str) -> Fix:
    """A sentence ``_fast_fix`` did not take: split as pynmea2 splits it (the fields after
    ``$ttRMC,`` up to ``*``) when well-formed and its checksum matches, else by pynmea2,
    whose errors say what is wrong, and its fields checked one by one by ``_rmc_fields``."""
    m = _RMC_SENTENCE.match(text)
    if m is not None and _xor8(text[1 : m.end(1)].encode("ascii")) == int(m[2], 16):
        return _rmc_fields(m[1].split(","))
    return _rmc_fields(_pynmea2_fields(text))


_RMC_FAST = re.compile(
    rb"\$(?!P)[A-Z]{2}RMC,"  # not proprietary
    rb"(\d\d)(\d\d)(\d\d)(\.\d+)?,"  # 1-4 time hhmmss[.ss]
    rb"([AV]),"  # 5 status
    rb"(\d\d)([0-5]\d(?:\.\d*)?),([NS]),"  # 6-8 latitude ddmm.mmmm, N/S
    rb"(\d\d\d)([0-5]\d(?:\.\d*)?),([EW]),"  # 9-11 longitude dddmm.mmmm, E/W
    rb"(\d+(?:\.\d*)?|\.\d+)?,"  # 12 speed (knots)
    rb"(\d+(?:\.\d*)?|\.\d+)?,"  # 13 course (deg)
    rb"(\d{6}),"  # 14 date ddmmyy
    rb"[ -#%-)+\--~]*,[ -#%-)+\--~]*"  # magnetic variation and its direction: not read
    rb"(?:,([ -#%-)+\--~]*))?"  # 15 mode indicator (NMEA 2.3)
    rb"(?:,[ -#%-)+-~]*)?"  # navigational status (NMEA 4.1) and beyond: not read
    rb"\*([0-9A-Fa-f]{2}) *\Z",  # 16 checksum
)
"""An RMC sentence (bytes) with every field in its usual form (``_fast_fix``): printable
ASCII with no ``$`` but the first, not proprietary (``$P…``), so a line it matches is one the
stream reader's checks pass (its field classes: printable ASCII but ``$ * ,``)."""

_RMC_MODE_BYTES = frozenset(m.encode("ascii") for m in RMC_MODES)
_VALID_MODE_BYTES = frozenset(m.encode("ascii") for m in VALID_MODES)
_DATES: dict[bytes, tuple[int, int, int] | None] = {}
"""``ddmmyy`` bytes → (year, month, day), or None for an impossible date: ``_date`` once per
date seen (the date changes once a day; the dict is bounded in ``_fast_fix``)."""


def _fast_fix(raw: bytes) -> Fix | None:
    """The Fix of an RMC line (bytes) whose every field is in its usual form, or None when
    it is not, or any value is one that ``_rmc_fields`` would refuse or treat otherwise (it
    then says why). Works on the bytes the stream reader holds: ``int`` and ``float`` read
    ASCII digits from bytes as from str, so the line is never decoded on this path."""
    m = _RMC_FAST.match(raw)
    if m is None:
        return None
    hh, mm, ss, fraction, status, la_d, la_m, ns, lo_d, lo_m, ew, knots, course, date, mode, cs = (
        m.groups()
    )
    if _xor8(raw[1 : m.start(16) - 1]) != int(cs, 16):
        return None
    hour, minute, second = int(hh), int(mm), int(ss)
    if hour > 23 or minute > 59 or second > 59:
        return None
    lat_deg = float(la_d) + float(la_m) / 60.0
    lon_deg = float(lo_d) + float(lo_m) / 60.0
    if lat_deg > 90.0 or lon_deg > 180.0:
        return None
    if ns == b"S":
        lat_deg = -lat_deg
    if ew == b"W":
        lon_deg = -lon_deg
    speed_mps = float(knots) * KNOT_MPS if knots else 0.0
    if not speed_mps <= MAX_SPEED_MPS:
        return None
    course_deg = None
    if course:
        course_deg = float(course)
        if not course_deg < 360.0:  # 360 is 0 (wrap360), beyond is refused: both rare
            return None
    if mode and mode not in _RMC_MODE_BYTES:
        return None
    if date in _DATES:
        ymd = _DATES[date]
    else:
        try:
            ymd = _date(date.decode("ascii"))
        except MalformedFieldError:
            ymd = None
        if len(_DATES) > 64:
            _DATES.clear()
        _DATES[date] = ymd
    if ymd is None:
        return None
    micro = min(round(float(fraction) * 1e6), 999_999) if fraction else 0
    valid = (
        status == b"A"
        and (not mode or mode in _VALID_MODE_BYTES)
        and not (lat_deg == 0.0 and lon_deg == 0.0)
    )
    when = datetime(*ymd, hour, minute, second, micro, timezone.utc)
    return Fix(lat_deg, lon_deg, course_deg, speed_mps, when, valid)


def _pynmea2_fields(text: str) -> list[str]:
    """The RMC fields of ``text`` by pynmea2, or the NmeaError that names what is wrong."""
    if _TALKER.match(text) is None:
        raise MalformedSentenceError(f"talker {text[1:3]!r} is not two capital letters")
    if "*" not in text:
        raise MissingChecksumError("no '*HH' checksum")
    try:
        msg = pynmea2.parse(text, check=True)
    except pynmea2.ChecksumError as exc:
        raise ChecksumError(str(exc.args[0][0])) from None
    except ValueError as exc:  # pynmea2.ParseError and its subclasses
        raise MalformedSentenceError(f"pynmea2: {exc.args[0][0]}") from None
    if not isinstance(msg, pynmea2.RMC):
        raise NotRmcError(f"not an RMC sentence: {type(msg).__name__}")
    fields: list[str] = msg.data
    return fields


def _rmc_fields(f: list[str]) -> Fix:
    """The fields after ``$ttRMC,`` → Fix, or an NmeaError naming the field.

    Raw fields, not pynmea2's attributes: those swallow conversion errors and return the
    string, and its latitude/longitude are 0.0 when a hemisphere is empty (SPEC §4)."""
    if len(f) < 11:
        raise MalformedSentenceError(f"RMC has {len(f)} fields, NMEA 0183 2.0 has 11")
    status = f[1]
    if status != "A" and status != "V":
        raise MalformedFieldError("status", status, "expected A (valid) or V (void)")
    if not (f[2] and f[3] and f[4] and f[5]):
        raise EmptyPositionError(f"empty position fields: {','.join(f[2:6])!r}")
    lat_deg = _coordinate("latitude", f[2], f[3], ("N", "S"))
    lon_deg = _coordinate("longitude", f[4], f[5], ("E", "W"))
    speed_mps = _number("speed", f[6]) * KNOT_MPS if f[6] else 0.0
    if speed_mps > MAX_SPEED_MPS:
        raise ImpossibleSpeedError("speed", f[6], "over 1000 knots: no receiver reports it")
    course_deg = None
    if f[7]:
        course_deg = _number("course", f[7])
        if course_deg > 360.0:
            raise MalformedFieldError("course", f[7], "beyond 360 degrees")
        course_deg = wrap360(course_deg)
    mode = f[11] if len(f) > 11 else ""
    if mode and mode not in RMC_MODES:
        raise MalformedFieldError("mode", mode, "not an NMEA 0183 mode indicator")
    # Zeros are what many receivers send instead of empty fields when they have no fix.
    valid = (
        status == "A"
        and (not mode or mode in VALID_MODES)
        and not (lat_deg == 0.0 and lon_deg == 0.0)
    )
    return Fix(lat_deg, lon_deg, course_deg, speed_mps, _utc(f[0], f[8]), valid)


def _number(field: str, value: str) -> float:
    """An unsigned decimal RMC field → float; MalformedFieldError for anything else."""
    if _NUMBER.match(value) is None:
        raise MalformedFieldError(field, value, "not an unsigned decimal number")
    number = float(value)
    if not math.isfinite(number):
        raise MalformedFieldError(field, value, "too large to be a number")
    return number


def _coordinate(field: str, value: str, hemisphere: str, hemispheres: tuple[str, str]) -> float:
    """NMEA ``(D)DDMM.MMMM`` and its hemisphere → signed degrees (eq. 2); S and W negative."""
    if hemisphere not in hemispheres:
        raise MalformedFieldError(f"{field} hemisphere", hemisphere, f"expected {hemispheres}")
    if _NUMBER.match(value) is None:
        raise MalformedFieldError(field, value, "not a (D)DDMM.MMMM number")
    try:
        return ddmm_to_degrees(value, hemisphere)
    except ValueError as exc:  # the number is well-formed: only its range can be wrong
        raise ImpossibleCoordinateError(field, value, str(exc)) from None


def _utc(time_s: str, date_s: str) -> datetime | None:
    """RMC ``hhmmss[.ss]`` and ``ddmmyy`` → aware UTC datetime; None when either is empty.

    The time is checked with or without a date: hours 0..23, minutes 0..59, seconds 0..59,
    and 60 at 23:59 (a leap second), given as 23:59:59.999999 (datetime has no second 60).
    """
    t = _TIME.match(time_s)
    if time_s and t is None:
        raise MalformedFieldError("time", time_s, "not hhmmss[.ss]")
    ymd = _date(date_s) if date_s else None
    if t is None:
        return None
    hour, minute, second = (int(x) for x in t.groups()[:3])
    fraction = t.group(4)
    leap = second == 60 and (hour, minute) == (23, 59)
    if hour > 23 or minute > 59 or (second > 59 and not leap):
        raise MalformedFieldError("time", time_s, "not a time of day (23:59:60 at most)")
    if ymd is None:
        return None
    micro = min(round(float(fraction) * 1e6), 999_999) if fraction else 0
    if leap:
        second, micro = 59, 999_999
    return datetime(*ymd, hour, minute, second, micro, timezone.utc)


@functools.lru_cache(maxsize=16)
def _date(date_s: str) -> tuple[int, int, int]:
    """RMC ``ddmmyy`` → (year, month, day); cached, since the date changes once a day.

    Two-digit years 80–99 are 1980–1999 and 00–79 are 2000–2079: GPS time starts in 1980.
    """
    d = _DATE.match(date_s)
    if d is None:
        raise MalformedFieldError("date", date_s, "not ddmmyy")
    year = int(d[3])
    year += 1900 if year >= 80 else 2000
    ymd = (year, int(d[2]), int(d[1]))
    try:
        datetime(*ymd)
    except ValueError as exc:
        raise MalformedFieldError("date", date_s, str(exc)) from None
    return ymd


class NmeaStreamReader:
    """Bytes from a serial port, UDP, TCP or a file → Fixes, counting every line by outcome.

    ``feed`` is incremental: a line split over two calls is joined, and at most one
    sentence's worth of an unterminated line is kept. Lines end at CR, LF or CR LF; a line
    is parsed from its last ``$`` (no sentence holds one inside, so junk before it, such as
    binary UBX or a doubled ``$$``, is dropped and counted in ``resyncs``). Every non-empty
    line adds one to ``lines`` and to exactly one key of ``counts``: ``fix`` (a valid Fix)
    or ``void`` (a Fix with valid False; both are returned), ``no-start`` (text without
    ``$``), ``binary`` (non-text bytes with no ``$``, or in an RMC line), ``too-long``
    (over ``max_sentence_bytes`` with CR LF), ``not-rmc`` (decided from the sentence type in
    the bytes, before any checksum), or an ``NmeaError.reason``. It never raises on input.
    """

    def __init__(self, max_sentence_bytes: int = READER_MAX_SENTENCE_BYTES) -> None:
        self.max_line_bytes = max_sentence_bytes - 2  # the line without its CR LF
        self.counts: collections.Counter[str] = collections.Counter()
        self.lines = 0
        self.resyncs = 0
        self._pending = b""
        self._dropped = False  # bytes of the pending line were already dropped...
        self._dropped_binary = False  # ...and some of them were not text

    def feed(self, data: bytes) -> list[Fix]:
        """Append received bytes; return the Fixes of the lines they complete, in order."""
        buf = self._pending + data
        if not buf:
            return []
        lines = buf.splitlines()
        if buf[-1] in b"\r\n":
            self._pending = b""
        else:
            self._pending = lines.pop()
        fixes: list[Fix] = []
        if lines:
            first = 0
            if self._dropped:
                first = 1
                self._line(lines[0], fixes)
                self._dropped = self._dropped_binary = False
            counts = self.counts
            max_len = self.max_line_bytes
            seen = good = void = 0  # counted once after the loop: this runs per line
            for i in range(first, len(lines)):
                line = lines[i]
                if not line:
                    continue
                if len(line) <= max_len:  # the common line first: _RMC_FAST implies the checks
                    fix = _fast_fix(line)
                    if fix is not None:
                        seen += 1
                        if fix.valid:
                            good += 1
                        else:
                            void += 1
                        fixes.append(fix)
                        continue
                if line.rfind(b"$"):  # not exactly one "$", at the start
                    self._line(line, fixes)
                    continue
                seen += 1
                if len(line) > max_len:
                    counts["too-long"] += 1
                elif line[3:6] != b"RMC" or line[1] == 80:  # 80 is "P", proprietary
                    counts["not-rmc"] += 1
                elif line.translate(None, _TEXT):
                    counts["binary"] += 1
                else:  # _parse, inlined; _fast_fix did not take it
                    try:
                        fix = _slow_fix(line.decode("ascii"))
                    except NmeaError as exc:
                        counts[exc.reason] += 1
                        continue
                    if fix.valid:
                        good += 1
                    else:
                        void += 1
                    fixes.append(fix)
            self.lines += seen
            if good:
                counts["fix"] += good
            if void:
                counts["void"] += void
        if len(self._pending) > self.max_line_bytes:
            self._trim()
        return fixes

    @property
    def buffered_bytes(self) -> int:
        """Bytes of the unterminated line kept for the next ``feed``; at most one sentence."""
        return len(self._pending)

    def flush(self) -> list[Fix]:
        """End of stream: take an unterminated last line as complete."""
        if self._pending or self._dropped:
            return self.feed(b"\n")
        return []

    def _line(self, line: bytes, fixes: list[Fix]) -> None:
        """The slow path: a line that does not start with its only ``$``, or after a trim."""
        self.lines += 1
        k = line.rfind(b"$")
        if k < 0:
            binary = self._dropped_binary or line.translate(None, _TEXT)
            self.counts["binary" if binary else "no-start"] += 1
            return
        if k > 0 or self._dropped:
            self.resyncs += 1
            line = line[k:]
        if len(line) > self.max_line_bytes:
            self.counts["too-long"] += 1
        elif line[3:6] != b"RMC" or line[1:2] == b"P":
            self.counts["not-rmc"] += 1
        else:
            self._parse(line, fixes)

    def _parse(self, line: bytes, fixes: list[Fix]) -> None:
        """An RMC line → a Fix appended to ``fixes``, or its reject counted."""
        if line.translate(None, _TEXT):
            self.counts["binary"] += 1
            return
        try:
            fix = _rmc_fix(line.decode("ascii"))
        except NmeaError as exc:
            self.counts[exc.reason] += 1
            return
        self.counts["fix" if fix.valid else "void"] += 1
        fixes.append(fix)

    def _trim(self) -> None:
        """Bound the unterminated line to one sentence, keeping what decides its outcome.

        Only the part from the last ``$`` can become a sentence, and past the length limit
        it is too long whatever follows; flags remember what was dropped so the line is
        counted as if it had arrived whole.
        """
        pending = self._pending
        k = pending.rfind(b"$")
        if k < 0:
            self._dropped = True
            self._dropped_binary = self._dropped_binary or bool(pending.translate(None, _TEXT))
            self._pending = b""
        else:
            self._dropped = self._dropped or k > 0
            self._pending = pending[k : k + self.max_line_bytes + 1]


def iter_fixes(chunks: Iterable[bytes], reader: NmeaStreamReader | None = None) -> Iterator[Fix]:
    """Fixes from an iterable of byte chunks (a file, socket reads), the last line included.

    Pass a ``reader`` to read its ``counts`` afterwards.
    """
    reader = NmeaStreamReader() if reader is None else reader
    for chunk in chunks:
        yield from reader.feed(chunk)
    yield from reader.flush()
