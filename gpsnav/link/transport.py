"""MAVLink 2 transport over any pymavlink connection string, driven by the asyncio event loop.

pymavlink opens the connection (``udpin:``, ``udpout:``, ``udp:``, ``tcp:``, ``tcpin:``, a
serial device or pty path) and does the framing, CRC and signing. The link owns the file
descriptor: the loop calls it when bytes are readable, it reads them in one system call, parses
every packet and calls ``on_message(msg, arrival_s)`` for each good one, synchronously, so a
service can answer a fix before the callback returns. Sends go straight to the socket or port.

pymavlink's own reconnect (``autoreconnect``) sleeps and connects in the caller's thread and
its ``tcpin`` never notices a client that closed, so the link does that itself: on a read or
send error or end of stream it closes, backs off and reopens, reporting ``on_state(up, reason)``.
UDP has no connection to lose: silence there is found by the service from missing heartbeats.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import socket
import struct
import time
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any, TypeAlias

# MAVLink 2 framing (signing, RC channels 9-18): must be set before mavutil is imported.
os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from gpsnav.config import Config  # noqa: E402
from gpsnav.link.reconnect import (  # noqa: E402
    RECONNECT_MAX_S,
    RECONNECT_MIN_S,
    LinkError,
    OnState,
    Reconnecting,
)
from gpsnav.link.signing import setup_signing  # noqa: E402
from gpsnav.link.tlog import TlogWriter  # noqa: E402

__all__ = [
    "DATAGRAMS_PER_WAKEUP",
    "DIALECT",
    "HEARTBEAT_RATE_HZ",
    "OUT_BUFFER_MAX_BYTES",
    "READ_CHUNK_BYTES",
    "MavlinkTransport",
    "Message",
    "OnMessage",
    "count_rejected",
    "mavlink2",
    "mavutil",
    "open_connection",
]

DIALECT = "ardupilotmega"
mavutil.set_dialect(DIALECT)  # mavutil's default here is "all"; ArduPilot speaks this one

log = logging.getLogger(__name__)


Message: TypeAlias = Any
"""A pymavlink ``MAVLink_message`` (pymavlink ships no type information)."""
OnMessage = Callable[[Message, float], None]
HEARTBEAT_RATE_HZ = 1.0
"""Our own HEARTBEAT rate (Hz): lets a udpout peer learn our address; 0 disables it."""
OUT_BUFFER_MAX_BYTES = 16 * 1024
"""Bytes a stream link may queue while the peer is not reading; more are dropped (counted)."""
READ_CHUNK_BYTES = 65536
"""Most bytes taken from a stream in one read: far more than a wakeup's worth of MAVLink."""
DATAGRAMS_PER_WAKEUP = 64
"""Most UDP datagrams read in one wakeup before the loop gets to run other callbacks."""


def open_connection(url: str, baud: int, source_system: int, source_component: int) -> Any:
    """Open the pymavlink connection of connection string ``url``; LinkError when it cannot or
    when it is not a live link (it may block: run it in a worker thread)."""
    try:
        conn = mavutil.mavlink_connection(
            url,
            baud=baud,
            source_system=source_system,
            source_component=source_component,
            autoreconnect=False,
            retries=0,
        )
    except Exception as e:  # pymavlink raises OSError, SerialException, ValueError...
        raise LinkError(f"cannot open MAVLink connection {url!r}: {e}") from e
    live = (
        mavutil.mavudp,
        mavutil.mavmcast,
        mavutil.mavtcp,
        mavutil.mavtcpin,
        mavutil.mavserial,
    )
    if not isinstance(conn, live):
        with contextlib.suppress(Exception):
            conn.close()
        raise LinkError(
            f"{url!r} is not a live link (pymavlink opened it as {type(conn).__name__}):"
            " give udpin:/udpout:/tcp:/tcpin:HOST:PORT or a serial device"
        )
    return conn


def count_rejected(counts: Counter[str], msg: Message) -> None:
    """Tally a BAD_DATA or unknown message in ``counts`` by why it was refused."""
    if msg.get_msgId() == mavlink2.MAVLINK_MSG_ID_UNKNOWN:
        counts["unknown_msg"] += 1
        return
    reason = getattr(msg, "reason", "")
    data = msg.get_msgbuf()
    if reason == "Bad prefix":
        counts["junk_bytes"] += len(data)
    elif "CRC" in reason:
        counts["bad_crc"] += 1
    elif "signature" in reason:
        signed = len(data) > 2 and data[0] == 253 and data[2] & mavlink2.MAVLINK_IFLAG_SIGNED
        counts["bad_signature" if signed else "unsigned"] += 1
    else:
        counts["bad_data"] += 1


class MavlinkTransport(Reconnecting):
    """One MAVLink connection read and written from the asyncio event loop.

    ``on_message(msg, arrival_s)`` is called for every good message, ``arrival_s`` being
    ``clock()`` when its bytes were read. ``on_state(up, reason)`` is called on every change
    of ``up``. ``counts`` tallies received/sent messages and every kind of rejected input.
    """

    def __init__(
        self,
        url: str,
        *,
        on_message: OnMessage | None = None,
        on_state: OnState | None = None,
        baud: int = Config.baud,
        source_system: int = Config.source_system,
        source_component: int = Config.source_component,
        signing_key: bytes | None = None,
        require_signed: bool = False,
        signing_link_id: int = 0,
        tlog_path: str | os.PathLike[str] | None = None,
        heartbeat_rate_hz: float = HEARTBEAT_RATE_HZ,
        clock: Callable[[], float] = time.perf_counter,
        reconnect_min_s: float = RECONNECT_MIN_S,
        reconnect_max_s: float = RECONNECT_MAX_S,
    ) -> None:
        """Configure the link; nothing is opened until ``start()``."""
        if signing_key is not None and len(signing_key) != 32:
            raise ValueError(f"a MAVLink 2 signing key is 32 bytes, got {len(signing_key)}")
        if require_signed and signing_key is None:
            raise ValueError("require_signed needs a signing key")
        for name, value in (
            ("source_system", source_system),
            ("source_component", source_component),
        ):
            if not 1 <= value <= 255:
                raise ValueError(f"{name} must be 1..255, got {value}")
        self.url = url
        self.source_system = source_system
        self.source_component = source_component
        self.on_message = on_message
        self.on_batch_end: Callable[[], None] | None = None
        """Called once the messages of one read (a datagram burst, a stream chunk) are handled:
        where a service sends what they decided, without another event-loop turn."""
        self._init_reconnect(on_state, reconnect_min_s, reconnect_max_s)
        self.counts: Counter[str] = Counter()
        self._baud = baud
        self._signing_key = signing_key
        self._require_signed = require_signed
        self._signing_link_id = signing_link_id
        self._sign_timestamp = 0
        self._tlog_path = tlog_path
        self._tlog: TlogWriter | None = None
        self._heartbeat_period_s = 1.0 / heartbeat_rate_hz if heartbeat_rate_hz > 0 else 0.0
        self._clock = clock
        self._loop: asyncio.AbstractEventLoop | None = None
        self._conn: Any = None  # a pymavlink mavfile: mavudp, mavtcp, mavtcpin or mavserial
        self._mav: Any = None  # the pymavlink MAVLink parser/packer of the connection
        self._fd: int | None = None  # fd being read; None while down or waiting for a client
        self._listen_fd: int | None = None  # tcpin's listening socket
        self._datagram = False
        self._out = bytearray()  # bytes a stream could not take yet, in order
        self._waiters: dict[
            str, list[tuple[Callable[[Message], bool] | None, asyncio.Future[Message]]]
        ] = {}
        self._heartbeat_handle: asyncio.Handle | None = None
        self._alias_seq: dict[int, int] = {}  # send_as: each other system id's own sequence
        self._closing = False
        # what we are: a companion computer (not a ground station), from our own system id
        self._heartbeat_msg = mavlink2.MAVLink_heartbeat_message(
            mavlink2.MAV_TYPE_ONBOARD_CONTROLLER,
            mavlink2.MAV_AUTOPILOT_INVALID,
            0,
            0,
            mavlink2.MAV_STATE_ACTIVE,
            3,
        )

    # ---- life cycle -------------------------------------------------------------------------

    async def start(self) -> None:
        """Open the link; raises LinkError if this first open fails. Later drops reconnect."""
        self._loop = asyncio.get_running_loop()
        self._closing = False
        if self._tlog_path is not None and self._tlog is None:
            self._tlog = TlogWriter(self._tlog_path)
        try:
            await self._open()
        except BaseException:
            self.close()
            raise
        if self._heartbeat_period_s > 0:
            self._heartbeat_handle = self._loop.call_soon(self._send_heartbeat)

    def close(self) -> None:
        """Stop reading, cancel pending requests, close the connection and flush the tlog."""
        self._closing = True
        if self._heartbeat_handle is not None:
            self._heartbeat_handle.cancel()
            self._heartbeat_handle = None
        self._cancel_reconnect()
        for entries in self._waiters.values():
            for _, fut in entries:
                if not fut.done():
                    fut.set_exception(LinkError(f"link {self.url} closed"))
        if self._out and self._fd is not None:
            with contextlib.suppress(OSError):
                os.write(self._fd, self._out)
        self._detach()
        self._set_state(False, "closed")
        if self._tlog is not None:
            self._tlog.close()
            self._tlog = None

    @property
    def local_address(self) -> tuple[str, int] | None:
        """(host, port) our socket is bound to (tcpin: the listening one); None if not a socket."""
        conn = self._conn
        sock = getattr(conn, "listen", None) or getattr(conn, "port", None)
        if isinstance(sock, socket.socket):
            host, port = sock.getsockname()[:2]
            return host, port
        return None

    async def _open(self) -> None:
        assert self._loop is not None
        fut = self._loop.run_in_executor(
            None, open_connection, self.url, self._baud, self.source_system, self.source_component
        )
        try:
            conn = await asyncio.shield(fut)
        except asyncio.CancelledError:
            # closed while opening: close what the worker thread opens once it is done
            fut.add_done_callback(lambda f: f.exception() or f.result().close())
            raise
        if self._closing:
            conn.close()
            return
        self._attach(conn)

    def _attach(self, conn: Any) -> None:
        assert self._loop is not None
        self._conn = conn
        self._setup_parser(conn)
        if isinstance(conn, mavutil.mavtcpin):
            self._datagram = False
            self._listen_fd = conn.listen.fileno()
            self._loop.add_reader(self._listen_fd, self._on_accept)
            self.state_reason = f"listening on {self.url}"
            return
        self._datagram = isinstance(conn, mavutil.mavudp | mavutil.mavmcast)
        self._fd = conn.port.fileno()
        os.set_blocking(self._fd, False)
        reader = self._on_readable_datagram if self._datagram else self._on_readable_stream
        self._loop.add_reader(self._fd, reader)
        self._set_state(True, f"opened {self.url}")

    def _setup_parser(self, conn: Any) -> None:
        """Fresh parser on ``conn`` with our ids and signing; keeps signing time monotonic."""
        mav = mavlink2.MAVLink(
            conn, srcSystem=self.source_system, srcComponent=self.source_component
        )
        mav.robust_parsing = True  # junk and bad CRCs come back as BAD_DATA, never raise
        conn.mav = mav
        if self._signing_key is not None:
            setup_signing(
                conn,
                self._signing_key,
                require_signed=self._require_signed,
                link_id=self._signing_link_id,
                after_timestamp=self._sign_timestamp,
            )
        self._mav = mav

    def _detach(self) -> None:
        """Forget the connection: stop watching its fds and close it."""
        loop, conn = self._loop, self._conn
        if loop is not None:
            for fd in (self._fd, self._listen_fd):
                if fd is not None:
                    loop.remove_reader(fd)
                    loop.remove_writer(fd)
        if self._mav is not None:
            self._sign_timestamp = max(self._sign_timestamp, self._mav.signing.timestamp)
        if conn is not None:
            with contextlib.suppress(Exception):
                conn.close()
        self._conn = self._mav = None
        self._fd = self._listen_fd = None
        self._out.clear()

    def _lost(self, reason: str) -> None:
        """The connection failed: tcpin goes back to listening, others close and reopen."""
        if isinstance(self._conn, mavutil.mavtcpin) and not self._closing:
            self._drop_client(reason)
            return
        super()._lost(reason)

    def _count_reconnect(self) -> None:
        self.counts["reconnects"] += 1

    # ---- tcpin clients ------------------------------------------------------------------------

    def _on_accept(self) -> None:
        assert self._loop is not None and self._listen_fd is not None
        conn = self._conn
        try:
            sock, addr = conn.listen.accept()
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self.counts["accept_errors"] += 1
            return
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        mavutil.set_close_on_exec(sock.fileno())
        self._loop.remove_reader(self._listen_fd)
        conn.port, conn.fd = sock, sock.fileno()
        self._setup_parser(conn)  # no half packet left over from a previous client
        self._fd = sock.fileno()
        self._loop.add_reader(self._fd, self._on_readable_stream)
        self._set_state(True, f"client {addr[0]}:{addr[1]} connected to {self.url}")
        if self._heartbeat_period_s > 0:
            self.send(self._heartbeat_msg)  # introduce ourselves now, not at the next beat

    def _drop_client(self, reason: str) -> None:
        assert self._loop is not None and self._listen_fd is not None
        conn = self._conn
        if self._fd is not None:
            self._loop.remove_reader(self._fd)
            self._loop.remove_writer(self._fd)
        with contextlib.suppress(OSError):
            conn.port.close()
        conn.port, conn.fd = None, self._listen_fd
        self._fd = None
        self._out.clear()
        self._loop.add_reader(self._listen_fd, self._on_accept)
        self._set_state(False, reason)

    # ---- receive path -------------------------------------------------------------------------

    def _on_readable_stream(self) -> None:
        arrival_s = self._clock()
        assert self._fd is not None
        data = self._read_or_lose(self._fd, self.url, READ_CHUNK_BYTES)
        if data is not None:
            self._parse(data, arrival_s)
            if self.on_batch_end is not None:
                self.on_batch_end()

    def _on_readable_datagram(self) -> None:
        arrival_s = self._clock()
        recv = self._conn.recv  # mavudp.recv: one datagram, "" when none; remembers the sender
        for _ in range(DATAGRAMS_PER_WAKEUP):
            try:
                data = recv()
            except OSError:
                self.counts["recv_errors"] += 1
                break
            if not data:
                break
            self._parse(data, arrival_s)
            if self._conn is None:
                break
        if self.on_batch_end is not None:
            self.on_batch_end()

    def _parse(self, data: bytes, arrival_s: float) -> None:
        mav = self._mav
        assert mav is not None
        msg = mav.parse_char(data)
        while msg is not None:
            self._dispatch(msg, arrival_s)
            if self._mav is not mav or not mav.buf_len():  # closed, or nothing left to parse
                return
            msg = mav.parse_char(b"")

    def _dispatch(self, msg: Message, arrival_s: float) -> None:
        if msg.get_msgId() < 0:
            count_rejected(self.counts, msg)
            return
        self.counts["received"] += 1
        data = msg.get_msgbuf()
        if data[0] == 253 and data[2] & mavlink2.MAVLINK_IFLAG_SIGNED:
            if self._signing_key is None:
                self.counts["signed_no_key"] += 1  # the vehicle signs: it ignores us unsigned
            elif msg.get_signed():
                self.counts["signed_ok"] += 1
            else:  # taken as unsigned (no --require-signed), but signed with another key
                self.counts["bad_signature"] += 1
        if self._tlog is not None:
            self._tlog.write(msg.get_msgbuf())
        if self.on_message is not None:
            try:
                self.on_message(msg, arrival_s)
            except Exception:
                self.counts["callback_errors"] += 1
                log.exception("on_message failed on %s", msg.get_type())
        if self._waiters:
            entries = self._waiters.get(msg.get_type())
            if entries:
                for predicate, fut in entries:
                    if not fut.done() and (predicate is None or predicate(msg)):
                        fut.set_result(msg)

    # ---- send path ----------------------------------------------------------------------------

    def send(self, msg: Message) -> bool:
        """Pack (sign) and send ``msg`` now; False (counted, never raised) if it could not go."""
        mav = self._mav
        if mav is None:
            self.counts["send_dropped"] += 1
            return False
        try:
            buf = msg.pack(mav)
        except struct.error as e:
            raise ValueError(f"cannot pack {msg.get_type()}: {e}") from e
        mav.seq = (mav.seq + 1) & 0xFF
        return self._write(buf)

    def send_as(self, msg: Message, source_system: int) -> bool:
        """Send ``msg`` as system ``source_system`` with our component id, in a sequence of
        its own (``send`` otherwise). A companion's news goes as a component of the vehicle's
        system: ground stations show a vehicle's STATUSTEXT only from the vehicle's system
        id (QGroundControl drops every other system's), while overrides must come from the
        GCS id."""
        mav = self._mav
        if mav is None or source_system == self.source_system:
            return self.send(msg)
        own = (mav.srcSystem, mav.seq)
        mav.srcSystem, mav.seq = source_system, self._alias_seq.get(source_system, 0)
        try:
            return self.send(msg)
        finally:
            self._alias_seq[source_system] = mav.seq
            mav.srcSystem, mav.seq = own

    def _write(self, buf: bytes) -> bool:
        if self._datagram:
            self._conn.write(buf)  # mavudp: to the udpout address or every udpin client seen
        elif self._fd is None:  # down, or tcpin with no client
            self.counts["send_dropped"] += 1
            return False
        elif self._out:  # keep order behind what is already waiting
            if len(self._out) + len(buf) > OUT_BUFFER_MAX_BYTES:
                self.counts["send_dropped"] += 1
                return False
            self._out += buf
        else:
            try:
                n = os.write(self._fd, buf)
            except (BlockingIOError, InterruptedError):
                n = 0
            except OSError as e:
                self.counts["send_errors"] += 1
                self._lost(f"send failed on {self.url}: {e.strerror or e}")
                return False
            if n < len(buf):
                self._out += buf[n:]
                assert self._loop is not None
                self._loop.add_writer(self._fd, self._on_writable)
        self.counts["sent"] += 1
        if self._tlog is not None:
            self._tlog.write(buf)
        return True

    def _on_writable(self) -> None:
        assert self._loop is not None and self._fd is not None
        try:
            n = os.write(self._fd, self._out)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as e:
            self.counts["send_errors"] += 1
            self._lost(f"send failed on {self.url}: {e.strerror or e}")
            return
        del self._out[:n]
        if not self._out:
            self._loop.remove_writer(self._fd)

    def _send_heartbeat(self) -> None:
        if self._closing or self._loop is None:
            return
        if self._mav is not None:
            self.send(self._heartbeat_msg)
        self._heartbeat_handle = self._loop.call_later(
            self._heartbeat_period_s, self._send_heartbeat
        )

    # ---- waiting for an answer ----------------------------------------------------------------

    async def wait_message(
        self,
        msg_type: str | tuple[str, ...],
        predicate: Callable[[Message], bool] | None = None,
        timeout_s: float = 1.0,
        send: Message | Sequence[Message] | None = None,
    ) -> Message | None:
        """Next ``msg_type`` message (or one of several types) passing ``predicate`` within
        ``timeout_s`` (None if none).

        ``send`` (one message or a list) is sent after the waiter is in place, so a fast answer
        cannot be missed. The ``on_message`` callback keeps receiving everything meanwhile.
        """
        loop = asyncio.get_running_loop()
        fut: asyncio.Future[Message] = loop.create_future()
        entry = (predicate, fut)
        types = (msg_type,) if isinstance(msg_type, str) else msg_type
        for t in types:
            self._waiters.setdefault(t, []).append(entry)
        try:
            if send is not None:
                for msg in send if isinstance(send, list | tuple) else (send,):
                    self.send(msg)
            return await asyncio.wait_for(fut, timeout_s)
        except asyncio.TimeoutError:
            return None
        finally:
            for t in types:
                entries = self._waiters[t]
                entries.remove(entry)
                if not entries:
                    del self._waiters[t]
