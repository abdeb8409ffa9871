"""What a radio is to a companion: where datagrams go (`TransportConfig`) and the two calls a
radio answers (`Radio`). Two radios implement it: `transport.SwarmTransport` (UDP broadcast or
multicast, the real one) and `virtual_radio.VirtualAirspace` (in memory, for tests), so the
companion's process runs unchanged on either (python-can's bus / virtual-bus split).
Pure: no socket, no event loop.
"""

from __future__ import annotations

import ipaddress
from collections import Counter
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from typing import Protocol

from .faults import FaultConfig

DEFAULT_PORT = 14650
DEFAULT_GROUP = "239.255.42.99"


@dataclass(frozen=True)
class TransportConfig:
    """Where swarm datagrams go and how the socket is set up."""

    address: str = "255.255.255.255"  # broadcast address or multicast group to send to
    port: int = DEFAULT_PORT
    bind: str = "0.0.0.0"  # local address to bind (0.0.0.0 is needed to receive broadcasts)
    interface: str | None = None  # multicast: address of the interface to join and send on
    ttl: int = 1  # multicast hops
    loop: bool = True  # multicast loopback, needed for several companions on one host
    faults: FaultConfig = field(default_factory=FaultConfig)

    def __post_init__(self) -> None:
        for name in ("address", "bind") + (("interface",) if self.interface else ()):
            try:
                ipaddress.IPv4Address(getattr(self, name))
            except ValueError:
                raise ValueError(f"swarm {name} {getattr(self, name)!r} is not an IPv4 address") from None
        if not 0 < self.port < 65536:
            raise ValueError(f"swarm port {self.port} outside 1..65535")
        if not 0 <= self.ttl <= 255:
            raise ValueError(f"multicast ttl {self.ttl} outside 0..255")

    @property
    def multicast(self) -> bool:
        return ipaddress.ip_address(self.address).is_multicast

    @classmethod
    def from_cli(
        cls, address: str, *, interface: str | None = None, bind: str = "0.0.0.0", faults: str = ""
    ) -> TransportConfig:
        """Build from CLI strings: ``ADDRESS[:PORT]`` plus a fault string such as ``drop=0.3``."""
        host, colon, port = address.rpartition(":") if ":" in address else (address, "", "")
        try:
            port_number = int(port) if colon else DEFAULT_PORT
        except ValueError:
            raise ValueError(f"swarm port {port!r} is not a number") from None
        return cls(address=host, port=port_number, bind=bind, interface=interface, faults=FaultConfig.parse(faults))

    @classmethod
    def loopback_broadcast(cls, port: int, faults: FaultConfig = FaultConfig()) -> TransportConfig:
        return cls(address="127.255.255.255", port=port, faults=faults)

    @classmethod
    def loopback_multicast(cls, port: int, group: str = DEFAULT_GROUP,
                           faults: FaultConfig = FaultConfig()) -> TransportConfig:
        return cls(address=group, port=port, interface="127.0.0.1", faults=faults)


class Radio(Protocol):
    """An open radio: broadcasts datagrams; hands received ones, in batches, to the callback
    it was opened with (`on_batch(list[bytes])`)."""

    stats: Counter[str]

    def send(self, data: bytes) -> None: ...

    def close(self) -> None: ...


OnBatch = Callable[[list[bytes]], None]
RadioOpener = Callable[[TransportConfig, OnBatch], Awaitable[Radio]]
