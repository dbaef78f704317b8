"""MavlinkLink against plain pymavlink peers over real UDP/TCP sockets on 127.0.0.1 and a pty."""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import os
import random
import socket
import time
import tty
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import pytest
from helpers import until

from gpsnav.link.mavlink import (
    Heartbeat,
    LinkError,
    LinkTimeout,
    MavlinkLink,
    mavlink2,
    mavutil,
    signing_key_from_arg,
)

pytestmark = pytest.mark.timeout(30)

VEHICLE = (1, 1)  # the peer's system and component ids
KEY = hashlib.sha256(b"gpsnav test key").digest()
# ch1 steered, ch4 released (0), others unchanged (65535); ch18 released (65534, MAVLink 2 ext.)
OVERRIDE = [1600, 65535, 65535, 0] + [65535] * 13 + [65534]


def run(coro: Awaitable[None]) -> None:
    asyncio.run(coro)  # type: ignore[arg-type]


class PtyEnd:
    """The master side of a pty spoken to with a bare pymavlink MAVLink object."""

    def __init__(self, fd: int) -> None:
        os.set_blocking(fd, False)
        self.fd = fd
        self.mav = mavlink2.MAVLink(self, *VEHICLE)
        self.mav.robust_parsing = True

    def write(self, buf: bytes) -> None:
        os.write(self.fd, buf)

    def recv_msg(self) -> Any:
        msg = self.mav.parse_char(b"")
        if msg is not None:
            return msg
        try:
            data = os.read(self.fd, 4096)
        except OSError:
            return None
        return self.mav.parse_char(data) if data else None

    def close(self) -> None:
        os.close(self.fd)


class Peer:
    """A plain pymavlink endpoint (the 'vehicle'), read by the test's event loop."""

    def __init__(self, conn: Any) -> None:
        self.conn = conn
        self.received: list[Any] = []
        self.handlers: list[Callable[[Any], None]] = []
        self._event = asyncio.Event()
        self._fd: int | None = None
        self._hb: asyncio.TimerHandle | None = None
        self._watch()

    def _watch(self) -> None:
        loop = asyncio.get_running_loop()
        if self._fd is not None:
            loop.remove_reader(self._fd)
        self._fd = self.conn.fd
        loop.add_reader(self._fd, self._drain)

    def _drain(self) -> None:
        while (msg := self.conn.recv_msg()) is not None:
            if msg.get_msgId() >= 0:
                self.received.append(msg)
                for handler in self.handlers:
                    handler(msg)
                self._event.set()
        if self.conn.fd != self._fd:  # tcpin peer accepted its client
            self._watch()

    async def wait(self, pred: Callable[[Any], bool], timeout_s: float = 3.0) -> Any:
        deadline = time.monotonic() + timeout_s
        seen = 0
        while True:
            for msg in self.received[seen:]:
                if pred(msg):
                    return msg
            seen = len(self.received)
            self._event.clear()
            remaining_s = deadline - time.monotonic()
            assert remaining_s > 0, "peer: expected message did not arrive"
            with contextlib.suppress(asyncio.TimeoutError):
                await asyncio.wait_for(self._event.wait(), remaining_s)

    def heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(
            mavlink2.MAV_TYPE_GROUND_ROVER, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, 1, 0, 4
        )

    def beat(self, period_s: float = 0.05) -> None:
        """Send a vehicle heartbeat now and every ``period_s``, like an autopilot does."""
        self.heartbeat()
        self._hb = asyncio.get_running_loop().call_later(period_s, self.beat, period_s)

    def close(self) -> None:
        if self._hb is not None:
            self._hb.cancel()
        if self._fd is not None:
            asyncio.get_running_loop().remove_reader(self._fd)
            self._fd = None
        self.conn.close()


def is_override_from_link(msg: Any) -> bool:
    return msg.get_type() == "RC_CHANNELS_OVERRIDE" and msg.get_srcSystem() == 255


def mavutil_peer(url: str, **kw: Any) -> Any:
    return mavutil.mavlink_connection(url, source_system=1, source_component=1, **kw)


async def open_pair(kind: str, **link_kw: Any) -> tuple[MavlinkLink, Peer]:
    """A started link of the given transport and a peer connected to it."""
    link_kw.setdefault("reconnect_min_s", 0.05)
    link_kw.setdefault("reconnect_max_s", 0.2)
    link_kw.setdefault("heartbeat_rate_hz", 20.0)
    if kind == "udpin":
        link = MavlinkLink("udpin:127.0.0.1:0", **link_kw)
        await link.start()
        port = link.local_address[1]  # type: ignore[index]
        return link, Peer(mavutil_peer(f"udpout:127.0.0.1:{port}"))
    if kind == "udpout":
        conn = mavutil_peer("udpin:127.0.0.1:0")
        link = MavlinkLink(f"udpout:127.0.0.1:{conn.port.getsockname()[1]}", **link_kw)
    elif kind == "tcp":
        conn = mavutil_peer("tcpin:127.0.0.1:0")
        link = MavlinkLink(f"tcp:127.0.0.1:{conn.listen.getsockname()[1]}", **link_kw)
    elif kind == "tcpin":
        link = MavlinkLink("tcpin:127.0.0.1:0", **link_kw)
        await link.start()
        port = link.local_address[1]  # type: ignore[index]
        return link, Peer(mavutil_peer(f"tcp:127.0.0.1:{port}", retries=0))
    elif kind == "pty":
        master, slave = os.openpty()
        tty.setraw(slave)
        link_kw.setdefault("baud", 115200)
        link = MavlinkLink(os.ttyname(slave), **link_kw)
        await link.start()
        os.close(slave)  # the link holds its own open of the slave
        return link, Peer(PtyEnd(master))
    else:
        raise AssertionError(kind)
    await link.start()
    return link, Peer(conn)


@pytest.mark.parametrize("kind", ["udpin", "udpout", "tcp", "tcpin", "pty"])
def test_heartbeats_and_override_over_every_transport(kind: str) -> None:
    async def main() -> None:
        states: list[tuple[bool, str]] = []
        link, peer = await open_pair(kind, on_state=lambda up, why: states.append((up, why)))
        try:
            peer.beat()
            hb = await link.wait_heartbeat(timeout_s=3.0)
            assert hb == Heartbeat(1, 1, mavlink2.MAV_TYPE_GROUND_ROVER, 3, 1, 0)
            assert link.vehicle == hb
            ours = await peer.wait(
                lambda m: m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 255
            )
            assert (ours.get_srcComponent(), ours.type) == (
                mavlink2.MAV_COMP_ID_ONBOARD_COMPUTER,
                mavlink2.MAV_TYPE_ONBOARD_CONTROLLER,
            )
            assert link.send_override(*VEHICLE, OVERRIDE)
            msg = await peer.wait(is_override_from_link)
            assert msg.get_srcComponent() == mavlink2.MAV_COMP_ID_ONBOARD_COMPUTER
            assert (msg.target_system, msg.target_component) == VEHICLE
            assert [getattr(msg, f"chan{i}_raw") for i in range(1, 19)] == OVERRIDE
            assert link.up and states and states[0][0] is True
            assert link.counts["received"] >= 1 and link.counts["sent"] >= 2
        finally:
            link.close()
            peer.close()
        assert not link.up and states[-1] == (False, "closed")
        dropped = link.counts["send_dropped"]
        assert not link.send_override(*VEHICLE, OVERRIDE)  # closed: refused, not raised
        assert link.counts["send_dropped"] == dropped + 1

    run(main())


def test_callback_sees_every_message_while_a_request_waits() -> None:
    async def main() -> None:
        got: list[tuple[str, float]] = []
        link, peer = await open_pair("udpin", on_message=lambda m, t: got.append((m.get_type(), t)))
        try:
            peer.beat()
            t0 = time.monotonic()
            await link.wait_heartbeat(timeout_s=3.0)
            assert got and got[0][0] == "HEARTBEAT" and t0 <= got[0][1] <= time.monotonic()
            peer.conn.mav.gps_raw_int_send(0, 3, 155000000, 325000000, 0, 100, 100, 500, 9000, 9)
            await until(lambda: any(kind == "GPS_RAW_INT" for kind, _ in got))
        finally:
            link.close()
            peer.close()

    run(main())


def test_wait_heartbeat_times_out_with_a_clear_message() -> None:
    async def main() -> None:
        link, peer = await open_pair("udpin")
        try:
            t0 = time.monotonic()
            with pytest.raises(LinkTimeout, match=r"no vehicle heartbeat on udpin:127\.0\.0\.1:0"):
                await link.wait_heartbeat(timeout_s=0.2)
            assert time.monotonic() - t0 >= 0.2  # it waited its timeout (no upper bound)
            # a ground station's heartbeat is not the vehicle's, and says so in the error
            peer.conn.mav.heartbeat_send(
                mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0
            )
            with pytest.raises(LinkTimeout, match=r"heartbeats ignored: 1/1 \(type 6\) x1"):
                await link.wait_heartbeat(timeout_s=0.3)
        finally:
            link.close()
            peer.close()

    run(main())


@pytest.mark.parametrize("answer", ["accepted", "unsupported", "silent"])
def test_request_message_interval(answer: str) -> None:
    async def main() -> None:
        link, peer = await open_pair("udpin")
        result = {
            "accepted": mavlink2.MAV_RESULT_ACCEPTED,
            "unsupported": mavlink2.MAV_RESULT_UNSUPPORTED,
        }.get(answer)

        def autopilot(msg: Any) -> None:
            if msg.get_type() == "COMMAND_LONG" and result is not None:
                peer.conn.mav.command_ack_send(msg.command, result, 0, 0, 255, 191)

        peer.handlers.append(autopilot)
        try:
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            how = await link.request_message_interval(
                mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT, 5.0, ack_timeout_s=0.2, attempts=2
            )
            cmds = [m for m in peer.received if m.get_type() == "COMMAND_LONG"]
            assert cmds[0].command == mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL
            assert (cmds[0].param1, cmds[0].param2) == (24, 200000.0)  # id 24, 1e6/5 µs
            assert (cmds[0].target_system, cmds[0].target_component) == VEHICLE
            if answer == "accepted":
                assert how == "interval" and len(cmds) == 1
                return
            assert how == "data_stream"
            assert len(cmds) == (2 if answer == "silent" else 1)
            req = await peer.wait(lambda m: m.get_type() == "REQUEST_DATA_STREAM")
            assert (req.req_stream_id, req.req_message_rate, req.start_stop) == (
                mavlink2.MAV_DATA_STREAM_EXTENDED_STATUS,
                5,
                1,
            )
        finally:
            link.close()
            peer.close()

    run(main())


@pytest.mark.parametrize("ignore_first", [False, True])
def test_read_param(ignore_first: bool) -> None:
    async def main() -> None:
        link, peer = await open_pair("udpin")
        asked: list[str] = []

        def autopilot(msg: Any) -> None:
            if msg.get_type() == "PARAM_REQUEST_READ":
                asked.append(msg.param_id)
                if msg.param_id == "SYSID_MYGCS" and not (ignore_first and len(asked) == 1):
                    peer.conn.mav.param_value_send(b"SYSID_MYGCS", 254.0, 2, 900, 12)

        peer.handlers.append(autopilot)
        try:
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            assert await link.read_param("SYSID_MYGCS", timeout_s=0.9) == 254.0
            assert len(asked) == (2 if ignore_first else 1)
            t0 = time.monotonic()
            assert await link.read_param("NO_SUCH_PARAM", timeout_s=0.3) is None
            assert time.monotonic() - t0 >= 0.3  # it waited its timeout (no upper bound)
            assert asked.count("NO_SUCH_PARAM") == 3
        finally:
            link.close()
            peer.close()

    run(main())


def test_requests_need_a_target() -> None:
    async def main() -> None:
        link, peer = await open_pair("udpin")
        try:
            with pytest.raises(LinkError, match="wait_heartbeat"):
                await link.read_param("SYSID_MYGCS")
        finally:
            link.close()
            peer.close()

    run(main())


@pytest.mark.timeout(20)
def test_tcp_client_reconnects_after_the_peer_closes_and_comes_back() -> None:
    async def main() -> None:
        states: list[tuple[bool, str]] = []
        link, peer = await open_pair("tcp", on_state=lambda up, why: states.append((up, why)))
        port = peer.conn.listen.getsockname()[1]
        try:
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            peer.close()
            await until(lambda: not link.up)
            assert "closed by the other end" in states[-1][1]
            assert not link.send_override(*VEHICLE, OVERRIDE)  # down: counted, not raised
            peer = Peer(mavutil_peer(f"tcpin:127.0.0.1:{port}"))
            await until(lambda: link.up, timeout_s=5.0)
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            assert link.send_override(*VEHICLE, OVERRIDE)
            await peer.wait(is_override_from_link)
            assert [up for up, _ in states] == [True, False, True]
            assert link.counts["reconnects"] == 1
        finally:
            link.close()
            peer.close()

    run(main())


def test_tcpin_takes_the_next_client_after_one_leaves() -> None:
    async def main() -> None:
        states: list[tuple[bool, str]] = []
        link, peer = await open_pair("tcpin", on_state=lambda up, why: states.append((up, why)))
        port = link.local_address[1]  # type: ignore[index]
        try:
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            peer.close()
            await until(lambda: not link.up)
            peer = Peer(mavutil_peer(f"tcp:127.0.0.1:{port}", retries=0))
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            assert link.send_override(*VEHICLE, OVERRIDE)
            await peer.wait(is_override_from_link)
            assert [up for up, _ in states] == [True, False, True]
            assert "connected to tcpin:" in states[0][1]
        finally:
            link.close()
            peer.close()

    run(main())


def test_pty_hangup_marks_the_link_down() -> None:
    async def main() -> None:
        states: list[tuple[bool, str]] = []
        link, peer = await open_pair("pty", on_state=lambda up, why: states.append((up, why)))
        try:
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            peer.close()
            await until(lambda: not link.up)
            assert states[-1][0] is False and "/dev/" in states[-1][1]  # EOF or EIO
        finally:
            link.close()

    run(main())


def test_corrupt_bytes_between_good_packets_are_counted_never_raised() -> None:
    async def main() -> None:
        got: list[Any] = []
        link = MavlinkLink("tcpin:127.0.0.1:0", on_message=lambda m, t: got.append(m))
        await link.start()
        rng = random.Random(4)
        enc = mavlink2.MAVLink(None, *VEHICLE)

        def packet(i: int) -> bytes:
            msg = mavlink2.MAVLink_gps_raw_int_message(i, 3, i, 325000000, 0, 100, 100, 500, 0, 9)
            buf = msg.pack(enc)
            enc.seq = (enc.seq + 1) & 0xFF
            return buf

        stream = bytearray()
        junk_bytes = bad_crc = 0
        not_magic = [b for b in range(256) if b not in (0xFD, 0xFE)]  # no start-of-frame byte
        for i in range(30):
            stream += packet(i)
            if i % 5 == 0:  # the same packet with its CRC broken
                bad = bytearray(packet(1000 + i))
                bad[-1] ^= 0x55
                stream += bad
                bad_crc += 1
            junk = bytes(rng.choice(not_magic) for _ in range(rng.randint(1, 40)))
            stream += junk
            junk_bytes += len(junk)
        # then junk that holds start-of-frame bytes: it may swallow what follows it, up to the
        # longest frame (280 bytes), so pad with zeros before the last good packets
        stream += bytes(rng.randrange(256) for _ in range(500)) + bytes(300)
        stream += b"".join(packet(100 + i) for i in range(5))
        sock = socket.create_connection(link.local_address)  # type: ignore[arg-type]
        try:
            for k in range(0, len(stream), 97):  # odd-sized chunks split packets across reads
                sock.sendall(stream[k : k + 97])
            await until(lambda: len(got) >= 35 and got[-1].time_usec == 104)
            assert [m.time_usec for m in got] == list(range(30)) + list(range(100, 105))
            assert link.counts["bad_crc"] >= bad_crc
            assert link.counts["junk_bytes"] >= junk_bytes
            assert link.up
        finally:
            sock.close()
            link.close()

    run(main())


def test_signed_link_accepts_signed_and_ignores_unsigned_input() -> None:
    async def main() -> None:
        got: list[Any] = []
        link = MavlinkLink(
            "udpin:127.0.0.1:0",
            signing_key=KEY,
            require_signed=True,
            on_message=lambda m, t: got.append(m),
        )
        await link.start()
        url = f"udpout:127.0.0.1:{link.local_address[1]}"  # type: ignore[index]
        signed, spoofer, wrong_key = (Peer(mavutil_peer(url)) for _ in range(3))
        signed.conn.setup_signing(KEY, sign_outgoing=True)
        wrong_key.conn.setup_signing(hashlib.sha256(b"not it").digest(), sign_outgoing=True)
        try:
            spoofer.heartbeat()
            spoofer.conn.mav.gps_raw_int_send(0, 3, 1, 1, 0, 100, 100, 500, 0, 9)
            await until(lambda: link.counts["unsigned"] == 2)
            wrong_key.heartbeat()
            await until(lambda: link.counts["bad_signature"] == 1)
            with pytest.raises(LinkTimeout):
                await link.wait_heartbeat(timeout_s=0.1)
            signed.heartbeat()
            hb = await link.wait_heartbeat(timeout_s=3.0)
            assert hb.system == 1 and [m.get_type() for m in got] == ["HEARTBEAT"]
            assert got[0].get_signed()
            assert link.send_override(*VEHICLE, OVERRIDE)
            # the signed peer refuses unsigned input, so getting it proves the signature
            msg = await signed.wait(is_override_from_link)
            assert msg.get_signed() and msg.chan1_raw == 1600
        finally:
            link.close()
            for p in (signed, spoofer, wrong_key):
                p.close()

    run(main())


def test_key_without_require_signed_still_accepts_unsigned_input() -> None:
    async def main() -> None:
        link, peer = await open_pair("udpin", signing_key=KEY)
        try:
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            assert link.counts["unsigned"] == 0
        finally:
            link.close()
            peer.close()

    run(main())


def test_tlog_records_both_directions_readably(tmp_path: Path) -> None:
    path = tmp_path / "flight.tlog"

    async def main() -> None:
        link, peer = await open_pair("udpin", tlog_path=path, signing_key=KEY)
        try:
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            link.send_override(*VEHICLE, OVERRIDE)
            await peer.wait(is_override_from_link)
        finally:
            link.close()
            peer.close()

    t0 = time.time()
    run(main())
    log = mavutil.mavlink_connection(str(path))
    seen: dict[tuple[str, int], Any] = {}
    while (msg := log.recv_msg()) is not None:
        assert msg.get_type() != "BAD_DATA"
        assert t0 - 1 <= msg._timestamp <= time.time() + 1
        seen.setdefault((msg.get_type(), msg.get_srcSystem()), msg)
    log.close()
    assert {("HEARTBEAT", 1), ("HEARTBEAT", 255), ("RC_CHANNELS_OVERRIDE", 255)} <= set(seen)
    assert seen[("RC_CHANNELS_OVERRIDE", 255)].chan18_raw == 65534


def test_open_errors_are_clear(tmp_path: Path) -> None:
    async def main() -> None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        with pytest.raises(
            LinkError, match=rf"cannot open MAVLink connection 'tcp:127.0.0.1:{port}'"
        ):
            await MavlinkLink(f"tcp:127.0.0.1:{port}").start()
        with pytest.raises(LinkError, match="cannot open MAVLink connection '/dev/ttyNOPE9'"):
            await MavlinkLink("/dev/ttyNOPE9").start()
        log = tmp_path / "old.tlog"
        log.write_bytes(b"")
        with pytest.raises(LinkError, match="not a live link"):
            await MavlinkLink(str(log)).start()

    run(main())


def test_constructor_refuses_bad_settings() -> None:
    with pytest.raises(ValueError, match="32 bytes"):
        MavlinkLink("udpin:127.0.0.1:0", signing_key=b"short")
    with pytest.raises(ValueError, match="needs a signing key"):
        MavlinkLink("udpin:127.0.0.1:0", require_signed=True)
    with pytest.raises(ValueError, match="source_system"):
        MavlinkLink("udpin:127.0.0.1:0", source_system=0)


def test_override_needs_18_values() -> None:
    async def main() -> None:
        link, peer = await open_pair("udpin")
        try:
            with pytest.raises(ValueError, match="18 values"):
                link.send_override(1, 1, [1500] * 8)
            with pytest.raises(ValueError, match="cannot pack"):
                link.send_override(1, 1, [70000] * 18)
        finally:
            link.close()
            peer.close()

    run(main())


def test_signing_key_from_arg(tmp_path: Path) -> None:
    hex_key = KEY.hex()
    assert signing_key_from_arg(hex_key) == KEY
    assert signing_key_from_arg(hex_key.upper()) == KEY
    # a passphrase is hashed as MAVProxy's "signing setup" does
    assert signing_key_from_arg("correct horse") == hashlib.sha256(b"correct horse").digest()
    (tmp_path / "k.hex").write_text(hex_key + "\n")
    assert signing_key_from_arg(f"@{tmp_path / 'k.hex'}") == KEY
    (tmp_path / "k.bin").write_bytes(KEY)
    assert signing_key_from_arg(f"@{tmp_path / 'k.bin'}") == KEY
    (tmp_path / "bad").write_bytes(b"123")
    with pytest.raises(ValueError, match="expected 64 hex digits or 32 raw bytes, got 3 bytes"):
        signing_key_from_arg(f"@{tmp_path / 'bad'}")
    with pytest.raises(ValueError, match="cannot read signing key file"):
        signing_key_from_arg(f"@{tmp_path / 'missing'}")
    with pytest.raises(ValueError, match="empty"):
        signing_key_from_arg("")


def test_concurrent_interval_requests_get_their_own_answers() -> None:
    async def main() -> None:
        link, peer = await open_pair("udpin")
        rc_channels = mavlink2.MAVLINK_MSG_ID_RC_CHANNELS

        def autopilot(msg: Any) -> None:  # accepts RC_CHANNELS, refuses everything else
            if msg.get_type() == "COMMAND_LONG":
                ok = msg.param1 == rc_channels
                result = mavlink2.MAV_RESULT_ACCEPTED if ok else mavlink2.MAV_RESULT_DENIED
                peer.conn.mav.command_ack_send(msg.command, result, 0, 0, 255, 191)

        peer.handlers.append(autopilot)
        try:
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            how = await asyncio.gather(
                link.request_message_interval(rc_channels, 10.0, ack_timeout_s=0.5),
                link.request_message_interval(mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT, 5.0),
            )
            assert how == ["interval", "data_stream"]
        finally:
            link.close()
            peer.close()

    run(main())


def test_command_takes_only_the_ack_of_its_target() -> None:
    """COMMAND_ACK names only the command: the same command's ack from another system is not
    the answer, and the command is resent until the target's own ack comes."""

    async def main() -> None:
        link, peer = await open_pair("udpin")

        def autopilot(msg: Any) -> None:
            if msg.get_type() == "COMMAND_LONG":
                mav = peer.conn.mav
                mav.srcSystem = 7  # another vehicle on the link refuses the same command
                mav.command_ack_send(msg.command, mavlink2.MAV_RESULT_DENIED, 0, 0, 255, 191)
                mav.srcSystem = VEHICLE[0]
                if msg.confirmation == 1:  # the target answers only the resent command
                    mav.command_ack_send(msg.command, mavlink2.MAV_RESULT_ACCEPTED, 0, 0, 255, 191)

        peer.handlers.append(autopilot)
        try:
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            arm = mavlink2.MAV_CMD_COMPONENT_ARM_DISARM
            result = await link.command(arm, (1.0,), ack_timeout_s=0.5, attempts=2)
            assert result == mavlink2.MAV_RESULT_ACCEPTED
            cmds = [m for m in peer.received if m.get_type() == "COMMAND_LONG"]
            assert [(m.command, m.confirmation, m.param1) for m in cmds] == [
                (arm, 0, 1),
                (arm, 1, 1),
            ]
        finally:
            link.close()
            peer.close()

    run(main())


def test_read_params_asks_together_and_again_only_for_the_missing() -> None:
    async def main() -> None:
        link, peer = await open_pair("udpin")
        values = {"SYSID_MYGCS": 255.0, "RCMAP_ROLL": 1.0, "RCMAP_YAW": 4.0}
        asked: list[str] = []

        def autopilot(msg: Any) -> None:
            if msg.get_type() == "PARAM_REQUEST_READ":
                asked.append(msg.param_id)
                if msg.param_id == "RCMAP_YAW" and asked.count("RCMAP_YAW") == 1:
                    return  # the first request for this one is lost
                if msg.param_id in values:
                    value = values[msg.param_id]
                    peer.conn.mav.param_value_send(msg.param_id.encode(), value, 9, 900, 1)

        peer.handlers.append(autopilot)
        try:
            peer.beat()
            await link.wait_heartbeat(timeout_s=3.0)
            got = await link.read_params([*values, "NO_SUCH_PARAM"], timeout_s=1.5, attempts=3)
            assert got == {**values, "NO_SUCH_PARAM": None}
            assert asked[:4] == [*values, "NO_SUCH_PARAM"]  # all four asked at once
            assert asked.count("RCMAP_YAW") >= 2
            assert asked.count("NO_SUCH_PARAM") == 3  # asked once per attempt, no more
        finally:
            link.close()
            peer.close()

    run(main())
