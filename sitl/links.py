"""Transports for one vehicle's MAVLink endpoint (thin shells: asyncio sockets only).

- :class:`UdpLink` (PX4 SITL style): one ephemeral UDP socket; telemetry to the configured
  targets (127.0.0.1:14540 + id, an optional GCS port) and to any peer heard from in the last
  5 s; replies to whoever asked. A datagram is a whole number of frames, so each is parsed
  from a clean parser state.
- :class:`TcpServerLink` (ArduPilot SITL style): a listening socket; one client at a time is
  served (ArduPilot's SITL UARTDriver: "we only want 1 connection at a time"); later clients
  wait until it leaves, then the oldest is served. A stream needs a parser per connection.

Both hand parsed bytes to the endpoint with a ``peer`` handle and send what it gives back.
"""

from __future__ import annotations

import asyncio
from collections.abc import Iterable
from typing import cast

Address = tuple[str, int]
PEER_TIMEOUT_S = 5.0
TCP_WRITE_LIMIT = 256 * 1024  # a client that stops reading loses telemetry, as a full radio would


class UdpLink(asyncio.DatagramProtocol):
    def __init__(self, endpoint, targets: Iterable[Address], clock) -> None:
        self.endpoint = endpoint
        self.clock = clock
        self.targets: list[Address] = list(targets)
        self.peers: dict[Address, float] = {}
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)  # create_datagram_endpoint's

    def error_received(self, exc: Exception) -> None:
        pass  # ICMP port unreachable when nobody listens yet: normal for UDP

    @property
    def local_port(self) -> int | None:
        return None if self.transport is None else self.transport.get_extra_info("sockname")[1]

    def datagram_received(self, data: bytes, addr: Address) -> None:
        self.endpoint.receive_datagram(data, (self, addr))

    def heard(self, addr: Address) -> None:
        """A valid message came from ``addr``: it gets telemetry for the next few seconds."""
        if addr not in self.targets:
            self.peers[addr] = self.clock()

    def destinations(self) -> list[Address]:
        now = self.clock()
        for a in [a for a, seen in self.peers.items() if now - seen > PEER_TIMEOUT_S]:
            del self.peers[a]
        return self.targets + list(self.peers)

    def broadcast(self, packet: bytes, also: Address | None = None) -> int:
        addrs = self.destinations()
        if also is not None and also not in addrs:
            addrs.append(also)
        return sum(self.send(packet, a) for a in addrs)

    def broadcast_batch(self, packets: list[bytes]) -> int:
        """One datagram per message, as PX4 sends them."""
        addrs = self.destinations()
        return sum(self.send(p, a) for p in packets for a in addrs)

    def send(self, packet: bytes, addr: Address) -> int:
        if self.transport is None:
            return 0
        try:
            self.transport.sendto(packet, addr)
            return 1
        except (OSError, ValueError):
            return 0

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()


class _TcpClient(asyncio.Protocol):
    def __init__(self, server: TcpServerLink) -> None:
        self.server = server
        self.transport: asyncio.Transport | None = None
        self.parser = server.endpoint.personality.dialect.MAVLink(None)
        self.parser.robust_parsing = True

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.Transport, transport)  # create_server's: a stream transport
        self.server._joined(self)

    def data_received(self, data: bytes) -> None:
        if self.server.active is self:
            self.server.endpoint.receive_stream(data, self.parser, (self.server, self))

    def connection_lost(self, exc: Exception | None) -> None:
        self.server._left(self)


class TcpServerLink:
    """A TCP listener serving one MAVLink client at a time (ArduPilot SITL's SERIAL0)."""

    def __init__(self, endpoint) -> None:
        self.endpoint = endpoint
        self.server: asyncio.base_events.Server | None = None
        self.active: _TcpClient | None = None
        self.waiting: list[_TcpClient] = []

    async def start(self, host: str, port: int) -> None:
        loop = asyncio.get_running_loop()
        self.server = await loop.create_server(lambda: _TcpClient(self), host, port, reuse_address=True)

    @property
    def local_port(self) -> int | None:
        if self.server is None or not self.server.sockets:
            return None
        return self.server.sockets[0].getsockname()[1]

    def _joined(self, client: _TcpClient) -> None:
        if self.active is None:
            self.active = client
            self.endpoint.on_connect(self)
        else:
            assert client.transport is not None  # set by connection_made, which calls this
            client.transport.pause_reading()  # in the listen backlog, as far as the client can tell
            self.waiting.append(client)

    def _left(self, client: _TcpClient) -> None:
        if client in self.waiting:
            self.waiting.remove(client)
        if self.active is client:
            self.active = self.waiting.pop(0) if self.waiting else None
            if self.active is not None and self.active.transport is not None:
                self.active.transport.resume_reading()

    def heard(self, client: _TcpClient) -> None:
        pass  # the connection itself is the subscription

    def broadcast(self, packet: bytes, also: object = None) -> int:
        return self.send(packet, self.active)

    def broadcast_batch(self, packets: list[bytes]) -> int:
        """One write for the whole tick: a stream has no message boundaries to keep."""
        return len(packets) if self.send(b"".join(packets), self.active) else 0

    def send(self, packet: bytes, client: _TcpClient | None) -> int:
        if client is None or client is not self.active or client.transport is None or client.transport.is_closing():
            return 0
        if client.transport.get_write_buffer_size() > TCP_WRITE_LIMIT:
            return 0
        client.transport.write(packet)
        return 1

    def close(self) -> None:
        for client in [self.active, *self.waiting]:
            if client is not None and client.transport is not None:
                client.transport.close()
        if self.server is not None:
            self.server.close()
