"""RMC sentences/s through ``NmeaStreamReader`` vs pynmea2 doing the same work.

Input: every ``*.log`` in ``shared/nmea/`` beside the checkout (gpsd's regression logs: many
receivers, binary junk, bad checksums), or the copies in ``tests/data/nmea`` in a lone clone.
The same work on both sides: bytes in, a ``Fix`` (latitude, longitude, course, speed in m/s,
UTC time, valid) out, the checksum checked. The reader gets the bytes as a stream (it also
cuts the lines and joins those split over two reads); pynmea2 gets them already cut into
``bytes`` lines, and each is decoded, ``pynmea2.parse(line, check=True)`` and its RMC's
attributes read into a ``Fix`` (``pynmea2_fix``). Two comparisons, in RMC sentences/s:

- ``rmc_lines`` (the target's figure): only the RMC lines of the logs (``$xxRMC`` at the
  start), CR LF joined and fed to the reader in 4096-byte chunks as a file or serial read
  would deliver them; pynmea2 on each of those lines.
- ``whole_logs``: the logs as they are, every line, fed the same way; pynmea2 on every line
  (errors caught), since pynmea2 must parse a sentence to know its type, while the reader
  skips non-RMC lines from their type bytes.

``parse_only`` keeps the easier reference of earlier runs: ``pynmea2.parse(str)`` alone on
the RMC lines already decoded, no checksum (pynmea2's default) and no field read; the reader
also validates every field, which pynmea2 does not even then.

Target: the reader ≥ 1× pynmea2 on RMC lines (the same work).
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pynmea2

from benchmarks._stats import REPEATS, REPO, emit, nmea_dir, paired, result, scaled, stats
from gpsnav.link.fix import KNOT_MPS, Fix
from gpsnav.link.nmea import NmeaStreamReader

CHUNK_BYTES = 4096
"""Bytes per ``feed`` call: one file or serial read."""
REPEAT_TIME_S = scaled(0.5, 0.05)
"""Wall time (s) each side of one repeat runs for, about (whole passes over the input)."""
TARGET_RATIO = 1.0


def load_logs() -> list[bytes]:
    """The bytes of every log, in name order."""
    logs = sorted(nmea_dir().glob("*.log"))
    if not logs:
        raise FileNotFoundError(f"no NMEA logs in {nmea_dir()}")
    return [p.read_bytes() for p in logs]


def _shown(path: Path) -> str:
    """``path`` relative to the checkout when inside it (tests/data/nmea), else as it is."""
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path)


def rmc_lines(logs: list[bytes]) -> list[bytes]:
    """Lines that start with an RMC sentence's ``$xxRMC``, from all logs."""
    return [ln for log in logs for ln in log.splitlines() if ln[:1] == b"$" and ln[3:6] == b"RMC"]


def chunks(data: bytes) -> list[bytes]:
    """The input cut in CHUNK_BYTES pieces, as successive reads return it."""
    return [data[i : i + CHUNK_BYTES] for i in range(0, len(data), CHUNK_BYTES)]


def reader_pass(pieces: list[list[bytes]]) -> int:
    """Feed every stream to a fresh reader; the number of Fixes it returned."""
    n = 0
    for stream in pieces:
        reader = NmeaStreamReader()
        for piece in stream:
            n += len(reader.feed(piece))
        n += len(reader.flush())
    return n


def pynmea2_fix(line: bytes) -> Fix | None:
    """One bytes line → a Fix by pynmea2 (checksum checked), as the reader builds one; None
    for another sentence type or a sentence pynmea2 refuses or cannot convert."""
    try:
        msg = pynmea2.parse(line.decode("ascii"), check=True)
        if not isinstance(msg, pynmea2.RMC):
            return None
        speed_kn = msg.spd_over_grnd
        return Fix(
            msg.latitude,
            msg.longitude,
            msg.true_course,
            speed_kn * KNOT_MPS if speed_kn else 0.0,
            msg.datetime,
            msg.status == "A",
        )
    except (ValueError, TypeError, AttributeError, UnicodeDecodeError):
        return None  # pynmea2.ParseError and ChecksumError are ValueErrors


def pynmea2_pass(lines: list[bytes]) -> int:
    """``pynmea2_fix`` on every line; the number of Fixes."""
    n = 0
    for line in lines:
        if pynmea2_fix(line) is not None:
            n += 1
    return n


def pynmea2_parse_pass(lines: list[str]) -> int:
    """``pynmea2.parse`` alone on every (decoded) line; the number it parsed without an error
    (``parse_only``: the reference of earlier runs)."""
    n = 0
    parse = pynmea2.parse
    for line in lines:
        try:
            parse(line)
        except pynmea2.ParseError:
            continue
        n += 1
    return n


def rate(one_pass: Callable[[], object], sentences: int, passes: int) -> float:
    """RMC sentences/s over ``passes`` passes of ``one_pass``."""
    t0 = time.perf_counter()
    for _ in range(passes):
        one_pass()
    return sentences * passes / (time.perf_counter() - t0)


def passes_for(one_pass: Callable[[], object]) -> int:
    """Passes that take about REPEAT_TIME_S, from one timed pass."""
    t0 = time.perf_counter()
    one_pass()
    return max(1, round(REPEAT_TIME_S / (time.perf_counter() - t0)))


@dataclass
class Comparison:
    """Reader vs pynmea2 on one input: RMC/s per repeat, their ratios, and the counts."""

    reader: list[float]
    pynmea2: list[float]
    ratio: list[float]
    lines: int
    rmc: int
    fixes: int
    pynmea2_parsed: int

    def counts(self) -> dict[str, int]:
        """Lines in, RMC lines among them, Fixes out, lines pynmea2 parsed without error."""
        return {"lines": self.lines, "rmc": self.rmc, "fixes": self.fixes,
                "pynmea2_parsed": self.pynmea2_parsed}  # fmt: skip


def compare(
    name: str,
    streams: list[bytes],
    lines: list[bytes],
    rmc_count: int,
    repeats: int,
    theirs_pass: Callable[[list[Any]], int] = pynmea2_pass,
) -> Comparison:
    """Reader over ``streams`` vs ``theirs_pass`` (pynmea2) over ``lines``, RMC/s over
    ``repeats``."""
    pieces = [chunks(s) for s in streams]

    def ours() -> int:
        return reader_pass(pieces)

    def theirs() -> int:
        return theirs_pass(lines)

    n_ours, n_theirs = passes_for(ours), passes_for(theirs)
    print(f"nmea_ingest {name}: {len(lines)} lines, {rmc_count} RMC", file=sys.stderr)
    reader_rate, ref_rate, ratios = paired(
        lambda: rate(ours, rmc_count, n_ours), lambda: rate(theirs, rmc_count, n_theirs), repeats
    )
    return Comparison(reader_rate, ref_rate, ratios, len(lines), rmc_count, ours(), theirs())


def run(repeats: int = REPEATS) -> dict[str, object]:
    """Measure and return the JSON object."""
    logs = load_logs()
    rmc = rmc_lines(logs)
    rmc_stream = [b"\r\n".join(rmc) + b"\r\n"]
    only = compare("RMC lines", rmc_stream, rmc, len(rmc), repeats)
    all_lines = [ln for log in logs for ln in log.splitlines() if ln]
    whole = compare("whole logs", logs, all_lines, len(rmc), repeats)
    rmc_text: list[Any] = [ln.decode("ascii", "replace") for ln in rmc]
    parse = compare(
        "RMC lines, parse only", rmc_stream, rmc_text, len(rmc), repeats, pynmea2_parse_pass
    )
    return result(
        "nmea_ingest",
        what=f"RMC sentences/s through NmeaStreamReader: the {len(rmc)} RMC lines of "
        f"{len(logs)} gpsd logs, fed {CHUNK_BYTES} bytes at a time",
        input=_shown(nmea_dir()),
        unit="RMC/s",
        value=only.reader,
        reference={
            "what": "pynmea2 on the same RMC lines, bytes → Fix: decode, "
            "parse(line, check=True), its fields read into a Fix",
            "value": only.pynmea2,
        },
        ratio=only.ratio,
        target=f"≥ {TARGET_RATIO:g}× pynmea2 (RMC lines, the same work)",
        met=statistics.median(only.ratio) >= TARGET_RATIO,
        rmc_lines=only.counts(),
        whole_logs={
            "what": f"all {whole.lines} lines of the logs, every sentence type and the junk; "
            "reference pynmea2 bytes → Fix on every line (errors caught); rate in RMC "
            "sentences/s",
            "reader": stats(whole.reader),
            "pynmea2": stats(whole.pynmea2),
            "ratio": stats(whole.ratio),
            **whole.counts(),
        },
        parse_only={
            "what": "the RMC lines; reference pynmea2.parse(str) alone: decoded beforehand, no "
            "checksum, no field read (earlier runs' reference)",
            "reader": stats(parse.reader),
            "pynmea2": stats(parse.pynmea2),
            "ratio": stats(parse.ratio),
            **parse.counts(),
        },
    )


if __name__ == "__main__":
    emit(run())
