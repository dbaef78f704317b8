"""NMEA sources over a real pty, UDP and TCP sockets on 127.0.0.1, and real receiver logs."""

from __future__ import annotations

import asyncio
import os
import socket
import time
import tty
from collections.abc import Awaitable
from pathlib import Path

import pytest
from helpers import until

from gpsnav.link.fix import Fix
from gpsnav.link.mavlink import LinkError
from gpsnav.link.nmea import NmeaStreamReader
from gpsnav.link.sources import NmeaSource, open_nmea_source, parse_source

pytestmark = pytest.mark.timeout(30)

# Adafruit MT3339, Bend, Oregon (gpsd regression log, copied into tests/data/nmea)
LOG = Path(__file__).resolve().parent / "data" / "nmea" / "mt3339.log"
RMC = [line + b"\r\n" for line in LOG.read_bytes().splitlines() if line.startswith(b"$GPRMC")]
CHUNK = b"".join(RMC[:5])  # five real fixes, one per second


def run(coro: Awaitable[None]) -> None:
    asyncio.run(coro)  # type: ignore[arg-type]


def expected(data: bytes) -> list[Fix]:
    return NmeaStreamReader().feed(data)


class Sink:
    def __init__(self) -> None:
        self.fixes: list[Fix] = []
        self.arrivals: list[float] = []
        self.states: list[tuple[bool, str]] = []

    def on_fix(self, fix: Fix, arrival_s: float) -> None:
        self.fixes.append(fix)
        self.arrivals.append(arrival_s)

    def on_state(self, up: bool, why: str) -> None:
        self.states.append((up, why))


def test_the_log_gives_real_fixes() -> None:
    fixes = expected(CHUNK)
    assert len(fixes) == 5 and all(f.valid for f in fixes)
    assert fixes[0].lat_deg == pytest.approx(44 + 4.1306 / 60)
    assert fixes[0].lon_deg == pytest.approx(-(121 + 18.8515 / 60))


def test_parse_source() -> None:
    assert parse_source("udpin:0.0.0.0:10110") == ("udp", "0.0.0.0", 10110)
    assert parse_source("udp::10110") == ("udp", "0.0.0.0", 10110)
    assert parse_source("tcp:192.168.1.5:2947") == ("tcp", "192.168.1.5", 2947)
    assert parse_source(str(LOG)) == ("file", str(LOG), 0)
    assert parse_source("/dev/ttyACM0") == ("serial", "/dev/ttyACM0", 0)
    for bad in ("udpin:10110", "tcp:host:port", "udpin:h:70000"):
        with pytest.raises(ValueError, match="expected"):
            parse_source(bad)


def test_pty_serial_source_and_hangup() -> None:
    async def main() -> None:
        sink = Sink()
        master, slave = os.openpty()
        tty.setraw(slave)
        src = await open_nmea_source(
            os.ttyname(slave), sink.on_fix, on_state=sink.on_state, baud=4800
        )
        os.close(slave)
        try:
            t0 = time.perf_counter()
            os.write(master, CHUNK[:50])  # a sentence split across writes
            os.write(master, CHUNK[50:])
            await until(lambda: len(sink.fixes) == 5)
            assert sink.fixes == expected(CHUNK)
            assert all(t0 <= t <= time.perf_counter() for t in sink.arrivals)
            assert src.counts["fix"] == 5 and src.counts["bytes"] == len(CHUNK)
            os.close(master)  # receiver unplugged
            await until(lambda: not src.up)
            assert sink.states[0][0] is True and sink.states[-1][0] is False
            assert "/dev/" in sink.states[-1][1]
        finally:
            src.close()

    run(main())


def test_udp_source() -> None:
    async def main() -> None:
        sink = Sink()
        src = await open_nmea_source("udpin:127.0.0.1:0", sink.on_fix, on_state=sink.on_state)
        try:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
                for line in RMC[:5]:
                    tx.sendto(line, src.local_address)  # type: ignore[arg-type]
                tx.sendto(b"$GPRMC,garbage*00\r\n", src.local_address)  # type: ignore[arg-type]
                await until(lambda: len(sink.fixes) == 5 and src.counts["checksum"] == 1)
            assert sink.fixes == expected(CHUNK)
            assert sink.states == [(True, "opened udpin:127.0.0.1:0")]
        finally:
            src.close()
        assert sink.states[-1] == (False, "closed")

    run(main())


@pytest.mark.timeout(20)
def test_tcp_source_reconnects_after_the_server_drops_it() -> None:
    async def main() -> None:
        sink = Sink()
        writers: list[asyncio.StreamWriter] = []

        async def serve(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
            writers.append(writer)
            writer.write(b"".join(RMC[:3]) if len(writers) == 1 else b"".join(RMC[3:5]))
            await writer.drain()

        server = await asyncio.start_server(serve, "127.0.0.1", 0)
        port = server.sockets[0].getsockname()[1]
        src = await open_nmea_source(
            f"tcp:127.0.0.1:{port}",
            sink.on_fix,
            on_state=sink.on_state,
            reconnect_min_s=0.05,
            reconnect_max_s=0.2,
        )
        try:
            await until(lambda: len(sink.fixes) == 3)
            writers[0].close()  # the server hangs up
            await until(lambda: len(sink.fixes) == 5, timeout_s=5.0)
            assert sink.fixes == expected(CHUNK)
            assert [up for up, _ in sink.states] == [True, False, True]
            assert "closed by the other end" in sink.states[1][1]
            assert src.counts["reconnects"] == 1
        finally:
            src.close()
            server.close()
            await server.wait_closed()

    run(main())


def test_file_replays_a_whole_receiver_log() -> None:
    async def main() -> None:
        sink = Sink()
        src = await open_nmea_source(str(LOG), sink.on_fix, on_state=sink.on_state)
        await asyncio.wait_for(src.finished.wait(), 5.0)
        data = LOG.read_bytes()
        reader = NmeaStreamReader()
        assert sink.fixes == reader.feed(data) + reader.flush()
        assert len(sink.fixes) == len(RMC) == 30
        assert src.counts["not-rmc"] > 0  # GGA, GSA, ZDA... counted, not fixes
        assert src.counts["bytes"] == len(data)
        assert sink.states == [(True, f"replaying {LOG}"), (False, f"end of {LOG}")]
        src.close()

    run(main())


def test_file_paced_at_a_rate(tmp_path: Path) -> None:
    path = tmp_path / "five.nmea"
    path.write_bytes(CHUNK)

    async def main() -> None:
        sink = Sink()
        t0 = time.perf_counter()
        src = await open_nmea_source(str(path), sink.on_fix, rate_hz=50.0)
        await asyncio.wait_for(src.finished.wait(), 5.0)
        gaps = [b - a for a, b in zip(sink.arrivals, sink.arrivals[1:], strict=False)]
        assert len(sink.fixes) == 5
        assert sink.arrivals[-1] - t0 >= 5 / 50.0 - 0.005  # 5 fixes at 50 Hz: 0.1 s
        assert min(gaps) >= 0.015
        src.close()

    run(main())


def test_open_errors_are_clear() -> None:
    async def main() -> None:
        with pytest.raises(LinkError, match="cannot open NMEA source '/dev/ttyNOPE9'"):
            await open_nmea_source("/dev/ttyNOPE9", lambda f, t: None)
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        with pytest.raises(LinkError, match=f"cannot open NMEA source 'tcp:127.0.0.1:{port}'"):
            await open_nmea_source(f"tcp:127.0.0.1:{port}", lambda f, t: None)

    run(main())


def test_a_failing_callback_is_counted_and_reading_goes_on() -> None:
    async def main() -> None:
        got: list[Fix] = []

        def on_fix(fix: Fix, arrival_s: float) -> None:
            got.append(fix)
            if len(got) == 1:
                raise RuntimeError("service bug")

        src = NmeaSource("udpin:127.0.0.1:0", on_fix)
        await src.start()
        try:
            src.feed(CHUNK, time.perf_counter())
            assert len(got) == 5 and src.counts["callback_errors"] == 1
        finally:
            src.close()

    run(main())
