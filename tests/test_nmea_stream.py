"""NmeaStreamReader on real receiver logs, on chunked, cut, spliced and corrupted bytes."""

from __future__ import annotations

import os
import random
import socket
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpsnav.link.fix import Fix
from gpsnav.link.nmea import (
    NMEA_MAX_SENTENCE_BYTES,
    READER_MAX_SENTENCE_BYTES,
    NmeaError,
    NmeaStreamReader,
    iter_fixes,
    parse_rmc,
)

FUZZ = settings(derandomize=True, max_examples=60, deadline=None, database=None)

DATA = Path(__file__).resolve().parent / "data" / "nmea"
SHARED = (
    Path(os.environ.get("GPSNAV_SHARED") or Path(__file__).resolve().parents[1].parent / "shared")
    / "nmea"
)
LOCAL_LOGS = sorted(DATA.glob("*.log"))
SHARED_LOGS = sorted(SHARED.glob("*.log")) if SHARED.is_dir() else []


def read(name: str) -> bytes:
    return (DATA / name).read_bytes()


def run(
    data: bytes, chunk_sizes: list[int] | None = None, **kw: int
) -> tuple[list[Fix], NmeaStreamReader]:
    """Feed ``data`` whole or cut into chunks of the given sizes (cycled); flush at the end."""
    reader = NmeaStreamReader(**kw)
    if not chunk_sizes:
        return list(iter_fixes([data], reader)), reader
    chunks, i, k = [], 0, 0
    while i < len(data):
        size = chunk_sizes[k % len(chunk_sizes)]
        chunks.append(data[i : i + size])
        i, k = i + size, k + 1
    return list(iter_fixes(chunks, reader)), reader


def assert_adds_up(reader: NmeaStreamReader) -> None:
    assert sum(reader.counts.values()) == reader.lines
    assert all(n > 0 for n in reader.counts.values())
    assert reader.buffered_bytes <= READER_MAX_SENTENCE_BYTES


def line_by_line(data: bytes) -> list[Fix]:
    """Independent oracle: every line's text from its last '$', parsed if it can be RMC."""
    fixes = []
    for line in data.splitlines():
        k = line.rfind(b"$")
        if k < 0 or len(line) - k > READER_MAX_SENTENCE_BYTES - 2:
            continue
        try:
            fixes.append(parse_rmc(line[k:].decode("ascii")))
        except (UnicodeDecodeError, NmeaError):
            continue
    return fixes


@pytest.mark.parametrize(
    "path", LOCAL_LOGS + SHARED_LOGS, ids=lambda p: f"{p.parent.name}/{p.name}"
)
def test_every_log_streams_without_error_and_the_counts_add_up(path: Path) -> None:
    data = path.read_bytes()
    fixes, reader = run(data)
    assert_adds_up(reader)
    assert reader.lines == sum(1 for line in data.splitlines() if line)
    assert reader.counts["fix"] + reader.counts["void"] == len(fixes)
    assert sum(f.valid for f in fixes) == reader.counts["fix"]
    assert fixes == line_by_line(data)
    assert run(data, [1, 7, 64, 3, 200])[0] == fixes


def test_shared_logs_are_found_when_present() -> None:
    if not SHARED.is_dir():
        pytest.skip(f"{SHARED} is absent")
    assert len(SHARED_LOGS) >= 50


EXPECTED = {
    # log: (valid fixes, void fixes, some other counts)
    "mtk-3329.log": (5, 0, {"not-rmc": 23}),
    "ublox-zed-f9p-nmea.log": (29, 0, {}),
    "ublox-lea-4s.log": (3, 0, {"binary": 1}),
    "sirfstarv-nmea.log": (59, 0, {}),
    "beidou-bd.log": (5, 0, {"empty-position": 5}),
    "telit-pls83-w.log": (20, 0, {}),
    "rgm3800.log": (2, 2, {}),
    "tn200.log": (0, 0, {"impossible-coordinate": 19}),
    "GPSmap-76S.log": (0, 12, {}),
    "blumax-gps009.log": (4, 1, {"empty-position": 3}),
    "meinberg-gps164.log": (70, 20, {"no-checksum": 1}),  # "$GPRMC." in a comment line
    "st-teseo-liv4f.log": (12, 0, {}),  # every RMC starts "$$GNRMC"
    "ublox-zed-f9r.log": (30, 0, {}),  # RMC right after UBX binary on the same line
    "nmea-fuzzy-cases.log": (14, 0, {}),  # Trimble RTK: 86-89 bytes, over NMEA's 82
    "ublox-f9p-hpnmea.log": (9, 0, {}),  # u-blox F9P high-precision mode: 7 decimals
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_known_counts_of_real_logs(name: str) -> None:
    valid, void, others = EXPECTED[name]
    _, reader = run(read(name))
    assert (reader.counts["fix"], reader.counts["void"]) == (valid, void)
    for key, n in others.items():
        assert reader.counts[key] == n, key


def test_doubled_dollar_and_binary_prefix_are_resyncs() -> None:
    assert run(read("st-teseo-liv4f.log"))[1].resyncs >= 12
    fixes, reader = run(read("ublox-zed-f9r.log"))
    assert reader.resyncs > 0 and reader.counts["binary"] > 0
    assert fixes[0] == parse_rmc(
        "$GNRMC,231408.00,A,4503.94632,N,00739.54368,E,0.013,,110425,,,F,V*17"
    )


def test_galileo_talker_and_cr_cr_lf_endings() -> None:
    fixes, _ = run(read("telit-pls83-w.log"))
    galileo = parse_rmc("$GARMC,043539.00,A,4333.190206,N,00127.618380,E,0.0,,040925,1.7,W,A,V*6D")
    assert galileo in fixes


def test_rtk_sentences_over_82_bytes_are_taken_by_default_and_a_runaway_line_is_not() -> None:
    data = read("nmea-fuzzy-cases.log")  # Trimble RTK: every RMC is 86-89 bytes
    fixes, reader = run(data)
    assert reader.counts["fix"] == 14 and len(fixes) == 14 and "too-long" not in reader.counts
    assert fixes[0].lat_deg == pytest.approx(41 + 34.49821229 / 60)
    strict, reader = run(data, max_sentence_bytes=NMEA_MAX_SENTENCE_BYTES)  # NMEA 0183's 82
    assert strict == [] and reader.counts["too-long"] == 28
    runaway = b"$GPRMC," + b"1" * 200 + b"\r\n"
    _, reader = run(runaway + data)
    assert reader.counts["too-long"] == 1 and reader.counts["fix"] == 14


@pytest.mark.parametrize("ending", [b"\r\n", b"\n", b"\r", b"\r\r\n"])
def test_line_endings(ending: bytes) -> None:
    lines = read("mtk-3329.log").splitlines()
    fixes, reader = run(ending.join(lines) + ending)
    assert len(fixes) == 5 and reader.lines == sum(1 for line in lines if line)


def test_last_line_without_terminator_is_taken_by_flush() -> None:
    line = b"$GPRMC,102127.000,A,5129.0623,N,00632.2911,E,0.33,30.68,210211,,,A*51"
    reader = NmeaStreamReader()
    assert reader.feed(line) == []
    assert reader.buffered_bytes == len(line)
    assert reader.flush() == [parse_rmc(line.decode())]
    assert reader.flush() == [] and reader.lines == 1


def test_buffer_stays_bounded_on_endless_garbage() -> None:
    rng = random.Random(7)
    reader = NmeaStreamReader()
    for _ in range(200):
        junk = bytes(rng.choice(b"$ABCxyz,*\x00\xff") for _ in range(997))
        assert reader.feed(junk) == []
        assert reader.buffered_bytes <= READER_MAX_SENTENCE_BYTES
    line = b"$GPRMC,102127.000,A,5129.0623,N,00632.2911,E,0.33,30.68,210211,,,A*51\r\n"
    assert reader.feed(line) == [parse_rmc(line.decode())]
    assert reader.lines == 1 and reader.resyncs == 1 and reader.counts == Counter(fix=1)


def test_udp_datagrams_on_loopback() -> None:
    data = read("ublox-zed-f9p-nmea.log")
    expected, _ = run(data)
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    with rx, tx:
        rx.bind(("127.0.0.1", 0))
        rx.settimeout(5.0)
        reader = NmeaStreamReader()
        fixes: list[Fix] = []
        for i in range(0, len(data), 1000):  # a datagram does not keep to line boundaries
            tx.sendto(data[i : i + 1000], rx.getsockname())
            fixes += reader.feed(rx.recv(2048))
        fixes += reader.flush()
    assert fixes == expected and len(fixes) == 29


CORPUS = read("ublox-zed-f9p-nmea.log")[:6000] + read("sirfstarv-nmea.log")[:4000]
CORPUS_FIXES, CORPUS_READER = run(CORPUS)


@FUZZ
@given(st.lists(st.integers(1, 300), min_size=1, max_size=30))
def test_fixes_and_counts_do_not_depend_on_chunking(sizes: list[int]) -> None:
    fixes, reader = run(CORPUS, sizes)
    assert fixes == CORPUS_FIXES
    assert reader.counts == CORPUS_READER.counts and reader.resyncs == CORPUS_READER.resyncs


@FUZZ
@given(st.binary(max_size=3000), st.lists(st.integers(1, 200), min_size=1, max_size=10))
def test_random_bytes_never_raise_and_do_not_depend_on_chunking(
    data: bytes, sizes: list[int]
) -> None:
    fixes, reader = run(data)
    assert_adds_up(reader)
    chunked, chunked_reader = run(data, sizes)
    assert chunked == fixes and chunked_reader.counts == reader.counts


LINES = [line + b"\r\n" for line in CORPUS.splitlines() if line]


@FUZZ
@given(
    st.lists(st.tuples(st.sampled_from(LINES), st.integers(0, 90), st.integers(0, 90)), max_size=40)
)
def test_truncated_and_spliced_sentences(pieces: list[tuple[bytes, int, int]]) -> None:
    data = b"".join(line[a:b] for line, a, b in pieces)
    fixes, reader = run(data)
    assert_adds_up(reader)
    assert set(fixes) <= set(CORPUS_FIXES)  # a fix out is one that was sent, never a hybrid
    assert run(data, [5, 1, 33])[0] == fixes


@FUZZ
@given(st.integers(0, len(CORPUS) * 8 - 1))
def test_a_flipped_bit_loses_at_most_its_sentence(bit: int) -> None:
    data = bytearray(CORPUS)
    data[bit // 8] ^= 1 << (bit % 8)
    fixes, reader = run(bytes(data))
    assert_adds_up(reader)
    assert set(fixes) <= set(CORPUS_FIXES)
    assert len(fixes) >= len(CORPUS_FIXES) - 1  # its own line, or the one its line end ends


@FUZZ
@given(st.lists(st.integers(0, len(CORPUS) * 8 - 1), min_size=1, max_size=200))
def test_many_flipped_bits_never_raise(bits: list[int]) -> None:
    data = bytearray(CORPUS)
    for bit in bits:
        data[bit // 8] ^= 1 << (bit % 8)
    assert_adds_up(run(bytes(data), [17, 64])[1])


RMC_LINE = b"$GPRMC,102127.000,A,5129.0623,N,00632.2911,E,0.33,30.68,210211,,,A*51"


@pytest.mark.parametrize(
    "data",
    [
        b"\x00\xff" * 60 + b"A" * 100 + b"\n",  # binary dropped early, text at the end
        b"junk " * 40 + RMC_LINE + b"\r\n",  # long junk before a sentence
        b"$" + b"A" * 200 + RMC_LINE + b"\n",  # too-long start, then a sentence
        b"$GPRMC," + b"1" * 300 + b"\r\n",  # a sentence that never ends in time
        b"\xb5b" * 70 + b"\r\n" + RMC_LINE + b"\r\n",  # UBX-like bytes, then a line
    ],
    ids=["binary-then-text", "junk-then-rmc", "long-then-rmc", "endless", "ubx"],
)
def test_long_lines_count_the_same_in_any_chunking(data: bytes) -> None:
    whole_fixes, whole = run(data)
    for size in (1, 3, 10, 81, 82, 83):
        fixes, chunked = run(data, [size])
        assert fixes == whole_fixes
        assert (chunked.counts, chunked.resyncs, chunked.lines) == (
            whole.counts,
            whole.resyncs,
            whole.lines,
        ), size


TOKENS = st.sampled_from(
    [b"$", b"$$", b"\r\n", b"\n", b"\r", b"A" * 50, b"\x00", b"\xff" * 30, b"GPRMC,", b"*51"]
    + LINES[:40]
)


@FUZZ
@given(st.lists(TOKENS, max_size=60), st.lists(st.integers(1, 120), min_size=1, max_size=8))
def test_structured_junk_counts_the_same_in_any_chunking(
    tokens: list[bytes], sizes: list[int]
) -> None:
    data = b"".join(tokens)
    whole_fixes, whole = run(data)
    assert_adds_up(whole)
    fixes, chunked = run(data, sizes)
    assert fixes == whole_fixes
    assert (chunked.counts, chunked.resyncs) == (whole.counts, whole.resyncs)
