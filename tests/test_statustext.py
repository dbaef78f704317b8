"""STATUSTEXT chunking, the bounded queue and its rate (pure), and the sender on a real socket."""

from __future__ import annotations

import asyncio
import os

os.environ["MAVLINK20"] = "1"

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav2  # noqa: E402

from gpsnav.link.statustext import (  # noqa: E402
    BURST,
    MAX_CHUNKS,
    PREFIX,
    RATE_HZ,
    TEXT_BYTES,
    StatusTextSender,
    TextQueue,
    chunk_text,
    to_ascii,
)
from gpsnav.link.transport import MavlinkTransport  # noqa: E402

INFO, WARNING, CRITICAL = (
    mav2.MAV_SEVERITY_INFO,
    mav2.MAV_SEVERITY_WARNING,
    mav2.MAV_SEVERITY_CRITICAL,
)


def reassemble(chunks: list[tuple[int, int, bytes]]) -> str:
    """As a ground station joins chunks: by id, in chunk_seq order, up to the short one."""
    out = b""
    for _, _, text in sorted(chunks, key=lambda c: c[1]):
        out += text
        if len(text) < TEXT_BYTES:
            break
    return out.decode("ascii")


def test_text_field_is_fifty_bytes() -> None:
    assert TEXT_BYTES == 50


def test_short_text_is_one_chunk_with_id_zero() -> None:
    (c,) = chunk_text(INFO, "gpsnav: waypoint #2 reached (area)", 7)
    assert (c.severity, c.text, c.id, c.chunk_seq) == (
        INFO,
        b"gpsnav: waypoint #2 reached (area)",
        0,
        0,
    )
    (c,) = chunk_text(INFO, "x" * 50, 7)  # exactly 50: still one chunk, no terminator needed
    assert (len(c.text), c.id) == (50, 0)


def test_long_text_is_chunked_with_a_shared_id() -> None:
    text = (
        "gpsnav: "
        + "standby: takeover switch channel 7 reads high (1900 us) and was never seen low"
    )
    chunks = chunk_text(WARNING, text, 42)
    assert [c.chunk_seq for c in chunks] == [0, 1]
    assert {c.id for c in chunks} == {42}
    assert [len(c.text) for c in chunks] == [50, len(text) - 50]
    assert reassemble([(c.id, c.chunk_seq, c.text) for c in chunks]) == text


def test_a_whole_number_of_chunks_ends_with_an_empty_one() -> None:
    chunks = chunk_text(INFO, "y" * 100, 3)
    assert [len(c.text) for c in chunks] == [50, 50, 0]
    assert [c.chunk_seq for c in chunks] == [0, 1, 2]


def test_too_long_is_cut_to_max_chunks_ending_in_dots() -> None:
    chunks = chunk_text(INFO, "z" * 1000, 1)
    assert len(chunks) == MAX_CHUNKS
    assert len(chunks[-1].text) == TEXT_BYTES - 1  # room for the terminator
    assert chunks[-1].text.endswith(b"...")


def test_ascii_only() -> None:
    assert to_ascii("30° → 1900 µs × 2") == "30 deg -> 1900 us x 2"
    assert to_ascii("ñ") == "?"
    (c,) = chunk_text(INFO, "90°", 1)
    assert c.text == b"90 deg"


def test_severity_checked() -> None:
    with pytest.raises(ValueError):
        chunk_text(8, "x", 1)


def test_rate_limit_and_burst() -> None:
    q = TextQueue(capacity=100)
    for i in range(20):
        q.push(INFO, f"t{i}")
    assert len(q.due(0.0)) == BURST  # a burst at once
    assert q.due(0.0) == []
    assert q.next_due_s(0.0) == pytest.approx(1.0 / RATE_HZ)
    got = q.due(1.0)  # one second later: RATE_HZ more
    assert [c.text for c in got] == [f"t{i}".encode() for i in range(BURST, BURST + int(RATE_HZ))]
    # the long run: 10 s after that, at most RATE_HZ a second (and the burst cap)
    sent = sum(len(q.due(1.0 + 0.1 * k)) for k in range(1, 101))
    assert sent <= RATE_HZ * 10 + 1


def test_chunks_of_a_text_leave_in_order_one_token_each() -> None:
    q = TextQueue(burst=2, rate_hz=1.0)
    q.push(INFO, "a" * 120)  # three chunks
    q.push(INFO, "b")
    first = q.due(0.0)
    assert [c.chunk_seq for c in first] == [0, 1]
    second = q.due(1.0)
    assert [(c.chunk_seq, c.text[:1]) for c in second] == [(2, b"a")]
    assert [c.text for c in q.due(2.0)] == [b"b"]


def test_overflow_keeps_the_most_important() -> None:
    q = TextQueue(capacity=3)
    q.push(INFO, "info 1")
    q.push(CRITICAL, "critical")
    q.push(INFO, "info 2")
    q.push(WARNING, "warning")  # full: the oldest INFO goes
    assert q.dropped == 1
    q.push(mav2.MAV_SEVERITY_DEBUG, "debug")  # less important than all waiting: refused
    assert q.dropped == 2
    assert [c.text for c in q.drain()] == [b"critical", b"info 2", b"warning"]


def test_overflow_never_cuts_a_half_sent_text() -> None:
    q = TextQueue(capacity=2, burst=1, rate_hz=1.0)
    q.push(INFO, "a" * 60)  # two chunks
    assert [c.chunk_seq for c in q.due(0.0)] == [0]
    q.push(INFO, "b")
    q.push(WARNING, "c")  # full: "b" goes, not the rest of "a"
    assert [c.text[:1] for c in q.drain()] == [b"a", b"c"]


def test_ids_are_never_zero() -> None:
    q = TextQueue()
    q._next_id = 0xFFFF - 1
    for _ in range(3):
        q.push(INFO, "w" * 60)
    ids = [c.id for c in q.drain() if c.chunk_seq == 0]
    assert ids == [0xFFFF, 1, 2]


# --- the sender on a real UDP socket ---------------------------------------------------------


def test_sender_on_a_real_socket_chunked_and_rate_limited() -> None:
    """gpsnav's link (udpin) sends STATUSTEXT to a pymavlink peer that spoke first; the peer
    reassembles the chunks and sees at most the burst and then RATE_HZ a second."""

    async def main() -> list[tuple[float, object]]:
        link = MavlinkTransport("udpin:127.0.0.1:0", heartbeat_rate_hz=0)
        await link.start()
        assert link.local_address is not None
        peer = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{link.local_address[1]}", source_system=1, source_component=1
        )
        seen_peer = asyncio.Event()
        link.on_message = lambda msg, t: seen_peer.set()
        peer.mav.heartbeat_send(
            mav2.MAV_TYPE_GROUND_ROVER, mav2.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0
        )
        await asyncio.wait_for(seen_peer.wait(), 5)
        sender = StatusTextSender(link)
        sender.system = 1  # as a component of the vehicle's system
        long = "standby: takeover switch channel 7 reads high and was never seen low"
        sender.say(WARNING, long)
        for i in range(8):
            sender.say(INFO, f"text {i}")
        got: list[tuple[float, object]] = []
        loop = asyncio.get_running_loop()
        deadline = loop.time() + 10.0
        while len(got) < 2 + 8 and loop.time() < deadline:
            msg = await loop.run_in_executor(
                None, lambda: peer.recv_match(type="STATUSTEXT", blocking=True, timeout=0.5)
            )
            if msg is not None:
                got.append((loop.time(), msg))
        sender.close()
        link.close()
        peer.close()
        return got

    got = asyncio.run(asyncio.wait_for(main(), 20))
    msgs = [m for _, m in got]
    assert len(msgs) == 10, [m.text for m in msgs]
    long_chunks = [m for m in msgs if m.id != 0]
    assert [m.chunk_seq for m in long_chunks] == [0, 1]
    joined = reassemble([(m.id, m.chunk_seq, m._text_raw.rstrip(b"\0")) for m in long_chunks])
    assert joined == PREFIX + "standby: takeover switch channel 7 reads high and was never seen low"
    assert [m.text for m in msgs if m.id == 0] == [f"{PREFIX}text {i}" for i in range(8)]
    assert all(m.severity in (INFO, WARNING) for m in msgs)
    # from the vehicle's system id with our component, in a sequence of their own
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in msgs} == {
        (1, mav2.MAV_COMP_ID_ONBOARD_COMPUTER)
    }
    assert [m.get_seq() for m in msgs] == list(range(10))
    # 10 chunks at a burst of BURST then RATE_HZ: the last arrives ≥ (10 − BURST) / RATE_HZ in
    times = [t for t, _ in got]
    assert times[-1] - times[0] >= (10 - BURST) / RATE_HZ * 0.8
