"""UDP broadcast / multicast transport for swarm datagrams (asyncio): the only module with sockets.

Every companion binds the same port with SO_REUSEADDR and SO_REUSEPORT and sends to a
broadcast address or a multicast group on that port, so each datagram reaches every companion
on the subnet, including several companions on one host.

What works on Linux loopback (measured on this project's CI machine):

* **broadcast**: bind ``0.0.0.0`` (or the broadcast address itself) and send to
  ``127.255.255.255`` with SO_BROADCAST; every socket sharing the port receives a copy.
  Binding ``127.0.0.1`` receives no broadcasts.
* **multicast**: bind ``0.0.0.0``, join the group (e.g. ``239.255.42.99``) on interface
  ``127.0.0.1`` and send with IP_MULTICAST_IF ``127.0.0.1`` and IP_MULTICAST_LOOP on; every
  member receives a copy.
* plain unicast to ``127.0.0.1`` with SO_REUSEPORT is load-balanced to *one* of the sockets,
  so it is not a way to reach several companions.

On a real mesh radio use the subnet's broadcast address (e.g. ``10.42.255.255``) with ``bind``
left at ``0.0.0.0``, or a multicast group with ``interface`` set to the radio's address.
Each node also receives its own broadcasts; `SwarmNode` ignores them.

Fault injection (`FaultConfig`) is applied on the sending side: a dropped datagram is never
sent, a duplicate is sent twice, a delayed one later via the event loop.
"""

from __future__ import annotations

import asyncio
import random
import socket
import struct
from collections import Counter
from collections.abc import Callable

from .faults import plan_delivery
from .radio import DEFAULT_GROUP, DEFAULT_PORT, TransportConfig

__all__ = ["DEFAULT_GROUP", "DEFAULT_PORT", "MAX_BATCH", "RECEIVE_BUFFER_BYTES", "SwarmTransport", "TransportConfig",
           "open_socket"]

RECEIVE_BUFFER_BYTES = 4 << 20


def open_socket(config: TransportConfig) -> socket.socket:
    """A non-blocking UDP socket bound and configured for `config`."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if hasattr(socket, "SO_REUSEPORT"):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
        # A flood of hostile datagrams must not crowd honest reports out of the kernel's queue:
        # ask for a deep receive buffer (the kernel caps it at net.core.rmem_max).
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        if config.multicast:
            interface = socket.inet_aton(config.interface or "0.0.0.0")
            sock.bind((config.bind, config.port))
            membership = struct.pack("4s4s", socket.inet_aton(config.address), interface)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, interface)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, config.ttl)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, int(config.loop))
        else:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            sock.bind((config.bind, config.port))
        sock.setblocking(False)
    except BaseException:
        sock.close()
        raise
    return sock


MAX_BATCH = 2048  # datagrams read per wake-up before the loop gets a turn


class SwarmTransport:
    """Sends datagrams to the configured broadcast address / group; hands received ones over in batches.

    The socket is read directly on readiness until it is empty (or `MAX_BATCH`), and the whole
    batch goes to `on_batch` at once: a companion that fell behind digests its backlog in one
    pass (heartbeats superseded by newer ones are skipped, the state and log are updated once)
    instead of one event-loop turn per datagram, which is what let queues grow to tens of
    seconds in a 20-drone swarm on two cores.
    """

    def __init__(
        self, config: TransportConfig, on_batch: Callable[[list[bytes]], None], *, rng: random.Random | None = None
    ) -> None:
        self.config = config
        self._on_batch = on_batch
        self._rng = rng if rng is not None else config.faults.rng()
        self._sock: socket.socket | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._delayed: set[asyncio.TimerHandle] = set()
        self.stats: Counter[str] = Counter()

    @classmethod
    async def open(
        cls, config: TransportConfig, on_batch: Callable[[list[bytes]], None], *, rng: random.Random | None = None
    ) -> SwarmTransport:
        """Bind the socket and start receiving. `rng` overrides the faults' seeded RNG."""
        self = cls(config, on_batch, rng=rng)
        self._loop = asyncio.get_running_loop()
        self._sock = open_socket(config)
        self._loop.add_reader(self._sock.fileno(), self._readable)
        return self

    def _readable(self) -> None:
        sock = self._sock
        if sock is None:
            return
        batch: list[bytes] = []
        while len(batch) < MAX_BATCH:
            try:
                data = sock.recv(2048)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self.stats["errors"] += 1
                break
            batch.append(data)
        if batch:
            self.stats["received"] += len(batch)
            self.stats["batches"] += 1
            self.stats["largest_batch"] = max(self.stats["largest_batch"], len(batch))
            self._on_batch(batch)

    def send(self, data: bytes) -> None:
        """Broadcast one datagram, subject to the configured faults."""
        delays = plan_delivery(self.config.faults, self._rng) if self.config.faults.active else [0.0]
        if not delays:
            self.stats["dropped"] += 1
        if len(delays) > 1:
            self.stats["duplicated"] += 1
        for delay in delays:
            if delay > 0 and self._loop is not None:
                self.stats["delayed"] += 1
                handle = self._loop.call_later(delay, self._send_now, data)
                self._delayed.add(handle)
            else:
                self._send_now(data)

    def _send_now(self, data: bytes) -> None:
        if self._sock is None:
            return
        try:
            self._sock.sendto(data, (self.config.address, self.config.port))
        except (BlockingIOError, InterruptedError):
            self.stats["send_full"] += 1  # the kernel's send queue is full: the radio loses it
            return
        except OSError:
            self.stats["errors"] += 1
            return
        self.stats["sent"] += 1
        self.stats["sent_bytes"] += len(data)

    def close(self) -> None:
        for handle in self._delayed:
            handle.cancel()
        self._delayed.clear()
        if self._sock is not None:
            if self._loop is not None:
                self._loop.remove_reader(self._sock.fileno())
            self._sock.close()
            self._sock = None
