"""Byte transports of the fake vehicle: UDP out/in, TCP server, pseudo-terminal.

Addresses use pymavlink's connection-string syntax: ``udpout:HOST:PORT`` (send to a
listener), ``udpin:HOST:PORT`` (listen; answer whoever sent), ``tcpin:HOST:PORT`` (TCP
server, any number of clients) and ``pty`` (a pseudo-terminal in raw mode, like a serial
port; clients open its slave path). Port 0 binds a free port; ``description`` holds the
resolved address. Every socket is non-blocking: a slow reader loses data, it never stalls
the simulation.
"""

from __future__ import annotations

import contextlib
import os
import select
import socket
import tty
from collections.abc import Callable
from typing import Any, Protocol

_MAX_PENDING_BYTES = 256 * 1024
"""A TCP client this far behind (bytes queued) is dropped rather than stall the vehicle."""

_RECV_BYTES = 65536


class Peer:
    """One party on a link: ``send`` reaches it; ``state`` is the owner's (e.g. a parser)."""

    __slots__ = ("send", "state", "name")

    def __init__(self, send: Callable[[bytes], None], name: str) -> None:
        self.send = send
        self.state: Any = None
        self.name = name


class Endpoint(Protocol):
    """A transport: file descriptors to select on, received bytes with their peer, broadcast."""

    description: str

    def fds(self) -> list[int]:
        """File descriptors to wait on for input."""
        ...

    def on_readable(self, fd: int) -> list[tuple[bytes, Peer]]:
        """Read what ``fd`` has (never blocks); the bytes with the peer they came from."""
        ...

    def broadcast(self, data: bytes) -> None:
        """Send ``data`` to every peer of this endpoint (dropped where it cannot go now)."""
        ...

    def forward(self, data: bytes, source: Peer) -> None:
        """Send ``data`` to every peer of this endpoint but ``source`` (MAVLink routing)."""
        ...

    def close(self) -> None:
        """Release the sockets / descriptors."""
        ...


def _host_port(rest: str, spec: str) -> tuple[str, int]:
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"bad address {spec!r}: expected KIND:HOST:PORT")
    return host or "127.0.0.1", int(port)


class UdpOut:
    """Sends to a fixed listener; accepts replies on its own (ephemeral) port."""

    def __init__(self, host: str, port: int) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        self._sock.bind(("0.0.0.0" if host not in ("127.0.0.1", "localhost") else host, 0))
        self._dest = (host, port)
        self._peer = Peer(self.broadcast, f"{host}:{port}")
        self.description = f"udpout:{host}:{port}"

    def fds(self) -> list[int]:
        return [self._sock.fileno()]

    def on_readable(self, fd: int) -> list[tuple[bytes, Peer]]:
        out: list[tuple[bytes, Peer]] = []
        while True:
            try:
                data = self._sock.recv(_RECV_BYTES)
            except (BlockingIOError, ConnectionRefusedError):
                return out
            out.append((data, self._peer))

    def broadcast(self, data: bytes) -> None:
        with contextlib.suppress(OSError):
            self._sock.sendto(data, self._dest)

    def forward(self, data: bytes, source: Peer) -> None:
        if source is not self._peer:
            self.broadcast(data)

    def close(self) -> None:
        self._sock.close()


class UdpIn:
    """Listens on HOST:PORT; every address that has sent something is a peer."""

    def __init__(self, host: str, port: int) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        self._sock.bind((host, port))
        self._peers: dict[tuple[str, int], Peer] = {}
        self.description = f"udpin:{host}:{self._sock.getsockname()[1]}"

    def fds(self) -> list[int]:
        return [self._sock.fileno()]

    def _peer(self, addr: tuple[str, int]) -> Peer:
        peer = self._peers.get(addr)
        if peer is None:

            def send(data: bytes, addr: tuple[str, int] = addr) -> None:
                with contextlib.suppress(OSError):
                    self._sock.sendto(data, addr)

            peer = self._peers[addr] = Peer(send, f"{addr[0]}:{addr[1]}")
        return peer

    def on_readable(self, fd: int) -> list[tuple[bytes, Peer]]:
        out: list[tuple[bytes, Peer]] = []
        while True:
            try:
                data, addr = self._sock.recvfrom(_RECV_BYTES)
            except (BlockingIOError, ConnectionRefusedError):
                return out
            out.append((data, self._peer(addr)))

    def broadcast(self, data: bytes) -> None:
        for peer in self._peers.values():
            peer.send(data)

    def forward(self, data: bytes, source: Peer) -> None:
        for peer in self._peers.values():
            if peer is not source:
                peer.send(data)

    def close(self) -> None:
        self._sock.close()


class _TcpClient:
    __slots__ = ("sock", "pending", "peer")

    def __init__(self, sock: socket.socket, name: str) -> None:
        self.sock = sock
        self.pending = bytearray()
        self.peer = Peer(self.send, name)

    def send(self, data: bytes) -> None:
        if self.pending:
            self.pending += data
            data = bytes(self.pending)
            self.pending.clear()
        try:
            sent = self.sock.send(data)
        except BlockingIOError:
            sent = 0
        except OSError:
            return
        if sent < len(data):
            self.pending += data[sent:]


class TcpIn:
    """A TCP server on HOST:PORT; every connected client is a peer and gets every message."""

    def __init__(self, host: str, port: int) -> None:
        self._listen = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listen.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listen.bind((host, port))
        self._listen.listen(4)
        self._listen.setblocking(False)
        self._clients: dict[int, _TcpClient] = {}
        self.description = f"tcpin:{host}:{self._listen.getsockname()[1]}"

    def fds(self) -> list[int]:
        return [self._listen.fileno(), *self._clients]

    def _drop(self, fd: int) -> None:
        client = self._clients.pop(fd, None)
        if client is not None:
            client.sock.close()

    def on_readable(self, fd: int) -> list[tuple[bytes, Peer]]:
        if fd == self._listen.fileno():
            with contextlib.suppress(BlockingIOError):
                sock, addr = self._listen.accept()
                sock.setblocking(False)
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                self._clients[sock.fileno()] = _TcpClient(sock, f"{addr[0]}:{addr[1]}")
            return []
        client = self._clients.get(fd)
        if client is None:
            return []
        try:
            data = client.sock.recv(_RECV_BYTES)
        except BlockingIOError:
            return []
        except OSError:
            data = b""
        if not data:
            self._drop(fd)
            return []
        return [(data, client.peer)]

    def broadcast(self, data: bytes) -> None:
        for fd, client in list(self._clients.items()):
            client.send(data)
            if len(client.pending) > _MAX_PENDING_BYTES:
                self._drop(fd)

    def forward(self, data: bytes, source: Peer) -> None:
        for fd, client in list(self._clients.items()):
            if client.peer is not source:
                client.send(data)
                if len(client.pending) > _MAX_PENDING_BYTES:
                    self._drop(fd)

    def close(self) -> None:
        for fd in list(self._clients):
            self._drop(fd)
        self._listen.close()


class Pty:
    """A pseudo-terminal in raw mode: the vehicle holds the master, clients open ``slave_path``.

    ``hold_slave=False`` (the NMEA outputs): the vehicle closes its own end of the slave, so
    that ``has_reader`` tells whether a client holds the terminal open. Bytes written while
    none does are lost, as on a serial line nobody listens to (and a client that opens the
    port flushes what was queued before, as pyserial does).
    """

    def __init__(self, hold_slave: bool = True) -> None:
        self._master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(self._master, False)
        self.slave_path = os.ttyname(slave)
        self._slave: int | None = slave
        if not hold_slave:
            os.close(slave)
            self._slave = None
        self._peer = Peer(self.broadcast, self.slave_path)
        self.description = f"pty:{self.slave_path}"

    def has_reader(self) -> bool:
        """True while a client holds the slave open (always while the vehicle holds it)."""
        if self._slave is not None:
            return True
        p = select.poll()
        p.register(self._master, select.POLLHUP)
        try:
            events = p.poll(0)
        except (OSError, ValueError):  # closed
            return False
        return not any(ev & select.POLLHUP for _, ev in events)

    def fds(self) -> list[int]:
        # no reader: the master reports a hang-up, readable at once, forever
        return [self._master] if self.has_reader() else []

    def on_readable(self, fd: int) -> list[tuple[bytes, Peer]]:
        try:
            data = os.read(self._master, _RECV_BYTES)
        except (BlockingIOError, OSError):
            return []
        return [(data, self._peer)] if data else []

    def broadcast(self, data: bytes) -> None:
        # a full terminal buffer (nobody reading) drops the data, as a serial line would
        with contextlib.suppress(BlockingIOError, OSError):
            os.write(self._master, data)

    def forward(self, data: bytes, source: Peer) -> None:
        if source is not self._peer:
            self.broadcast(data)

    def close(self) -> None:
        for fd in (self._master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)


def has_reader(ep: Endpoint) -> bool:
    """Whether what ``ep`` sends can reach a client now (only a ``Pty`` can tell it cannot)."""
    return ep.has_reader() if isinstance(ep, Pty) else True


def open_endpoint(spec: str, hold_pty: bool = True) -> Endpoint:
    """Open a transport from ``udpout:H:P``, ``udpin:H:P`` (or ``udp:``), ``tcpin:H:P``, ``pty``
    (``hold_pty``: as ``Pty``'s ``hold_slave``)."""
    kind, _, rest = spec.partition(":")
    kind = kind.lower()
    if kind == "pty" and not rest:
        return Pty(hold_slave=hold_pty)
    if kind == "udpout":
        return UdpOut(*_host_port(rest, spec))
    if kind in ("udpin", "udp"):
        return UdpIn(*_host_port(rest, spec))
    if kind == "tcpin":
        return TcpIn(*_host_port(rest, spec))
    raise ValueError(f"unsupported output {spec!r}: use udpout:, udpin:, tcpin:HOST:PORT or pty")


__all__ = ["Endpoint", "Peer", "Pty", "TcpIn", "UdpIn", "UdpOut", "has_reader", "open_endpoint"]
