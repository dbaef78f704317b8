"""RMC sentences/s through ``NmeaStreamReader`` vs ``pynmea2.parse`` on the same lines.

Input: every ``*.log`` in ``shared/nmea/`` beside the checkout (gpsd's regression logs: many
receivers, binary junk, bad checksums), or the copies in ``tests/data/nmea`` in a lone clone.
Two comparisons, both counted in RMC sentences per second:

- ``rmc_lines`` (the target's figure): only the RMC lines of the logs (``$xxRMC`` at the
  start), CR LF joined and fed to the reader in 4096-byte chunks as a file or serial read
  would deliver them; the reference is ``pynmea2.parse(line)`` on each of those lines,
  already decoded to ``str`` (pynmea2's default: no checksum check; the reader checks it,
  validates every field and builds a ``Fix``).
- ``whole_logs``: the logs as they are, every line, fed the same way; the reference is
  ``pynmea2.parse`` on every line (errors caught), since pynmea2 alone must parse a sentence
  to know its type, while the reader skips non-RMC lines from their type bytes.

Target: the reader ≥ 0.8× pynmea2 alone on RMC lines.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pynmea2

from benchmarks._stats import REPEATS, REPO, emit, nmea_dir, paired, result, scaled, stats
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


def pynmea2_pass(lines: list[str]) -> int:
    """``pynmea2.parse`` on every line; the number it parsed without an error."""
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
    name: str, streams: list[bytes], lines: list[str], rmc_count: int, repeats: int
) -> Comparison:
    """Reader over ``streams`` vs pynmea2 over ``lines``, RMC/s over ``repeats``."""
    pieces = [chunks(s) for s in streams]

    def ours() -> int:
        return reader_pass(pieces)

    def theirs() -> int:
        return pynmea2_pass(lines)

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
    rmc_text = [ln.decode("ascii", "replace") for ln in rmc]
    only = compare("RMC lines", [b"\r\n".join(rmc) + b"\r\n"], rmc_text, len(rmc), repeats)
    all_lines = [ln.decode("ascii", "replace") for log in logs for ln in log.splitlines() if ln]
    whole = compare("whole logs", logs, all_lines, len(rmc), repeats)
    return result(
        "nmea_ingest",
        what=f"RMC sentences/s through NmeaStreamReader: the {len(rmc)} RMC lines of "
        f"{len(logs)} gpsd logs, fed {CHUNK_BYTES} bytes at a time",
        input=_shown(nmea_dir()),
        unit="RMC/s",
        value=only.reader,
        reference={"what": "pynmea2.parse(line) on the same RMC lines", "value": only.pynmea2},
        ratio=only.ratio,
        target=f"≥ {TARGET_RATIO:g}× pynmea2 alone (RMC lines)",
        met=statistics.median(only.ratio) >= TARGET_RATIO,
        rmc_lines=only.counts(),
        whole_logs={
            "what": f"all {whole.lines} lines of the logs, every sentence type and the junk; "
            "reference pynmea2.parse on every line (errors caught); rate in RMC sentences/s",
            "reader": stats(whole.reader),
            "pynmea2": stats(whole.pynmea2),
            "ratio": stats(whole.ratio),
            **whole.counts(),
        },
    )


if __name__ == "__main__":
    emit(run())
