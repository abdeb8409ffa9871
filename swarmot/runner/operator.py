"""The operator's voice on the swarm channel: RETURN_ALL and LAND(drone), signed and broadcast.

`SwarmOperator` is what the live page's buttons and the runner's Ctrl-C call (structurally the
page's `Controls`: `return_all() -> str`, `land(drone) -> str`). Each command goes out as a few
copies, spaced (`repeats`, `spacing_s`: bounded), each with a fresh sequence number, so a lost
datagram does not lose the order; every drone relays the first copy it hears once
(`swarm/node.py`), so a drone out of this sender's radio range still hears it. Copies after the
first are sent from a timer thread: the caller (an asyncio page, a signal path) never blocks.

Authenticated as every packet: the flight key (HMAC mode: every member holds it, so any
drone's key holder could also send this; that is HMAC mode's limit), and on missions with
`[signatures]` the operator's own Ed25519 key over the whole packet, which no drone holds.
The encoding is pure (`command_datagrams`); the socket is this module's only I/O.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from swarmot.swarm.flight import flight_key, format_flight_id
from swarmot.swarm.packet import encode
from swarmot.swarm.replay import SequenceSource
from swarmot.swarm.reports import OPERATOR_SENDER, Operator, OperatorCommand
from swarmot.swarm.signatures import Ed25519PrivateKey, Signatures

DEFAULT_REPEATS = 3  # copies of each command (each relayed once by every drone that hears it)
DEFAULT_SPACING_S = 0.4  # between copies: longer than a burst loss, shorter than a decision
MAX_REPEATS = 10


def command_datagrams(order: Operator, *, key: bytes, mission: int, sequences: list[int],
                      signatures: Signatures | None = None) -> list[bytes]:
    """Pure: one datagram per sequence number for `order`, from the reserved operator sender;
    signed by the operator's key when `signatures` holds it (signed missions)."""
    out = []
    for seq in sequences:
        if signatures is None:
            out.append(encode(order, key=key, mission=mission, sender=OPERATOR_SENDER, seq=seq))
        else:
            def proof(envelope: bytes, s: Signatures = signatures) -> bytes:
                return s.sign(order.kind, order.payload(), envelope)
            out.append(encode(order, key=key, mission=mission, sender=OPERATOR_SENDER, seq=seq, signature=proof))
    return out


@dataclass
class SentCommand:
    """What was sent, for the run's results: the command, its target, when, how many copies."""

    command: str
    target: int
    t: float
    copies: int
    sent: int = 0

    def as_dict(self) -> dict[str, Any]:
        return {"command": self.command, "target": self.target, "t": round(self.t, 3), "copies": self.copies,
                "sent": self.sent}


@dataclass
class SwarmOperator:
    """Signs operator commands for one flight and broadcasts them on its swarm channel."""

    mission_key: bytes
    flight_id: bytes
    mission_id: int
    address: str
    port: int
    members: frozenset[int]
    private_key: Ed25519PrivateKey | None = None  # signed missions: the operator's key
    public_keys: dict[int, bytes] | None = None  # signed missions: the mission's table (with the operator's)
    repeats: int = DEFAULT_REPEATS
    spacing_s: float = DEFAULT_SPACING_S
    clock: Callable[[], float] = time.time
    sent: list[SentCommand] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not 1 <= self.repeats <= MAX_REPEATS:
            raise ValueError(f"repeats {self.repeats} outside 1..{MAX_REPEATS}")
        self._key = flight_key(self.mission_key, self.flight_id, mission_id=self.mission_id)
        self._signatures = None if self.public_keys is None else Signatures.for_flight(
            self.mission_id, self.flight_id, self.public_keys, self.private_key)
        self._sequence = SequenceSource(int(self.clock() * 1000))
        self._lock = threading.Lock()
        self._timers: list[threading.Timer] = []

    # -- the page's Controls ------------------------------------------------------------------

    def return_all(self) -> str:
        """Every drone leaves the swarm, returns to launch with its autopilot's RTL and lands."""
        return self._order(Operator(OperatorCommand.RETURN_ALL), "every drone")

    def land(self, drone: int) -> str:
        """Drone `drone` leaves the swarm and lands where it is."""
        if drone not in self.members:
            return f"no drone {drone} in this mission (drones: {', '.join(map(str, sorted(self.members)))})"
        return self._order(Operator(OperatorCommand.LAND, drone), f"drone {drone}")

    # -- sending --------------------------------------------------------------------------------

    def _order(self, order: Operator, whom: str) -> str:
        if self._signatures is not None and self._signatures.private_key is None:
            return (f"{OperatorCommand(order.command).name} not sent: this signed mission's operator key is not "
                    "here (the drones would refuse it)")
        with self._lock:
            now = self.clock()
            sequences = [self._sequence.next(int(now * 1000) + i) for i in range(self.repeats)]
        datagrams = command_datagrams(order, key=self._key, mission=self.mission_id, sequences=sequences,
                                      signatures=self._signatures)
        record = SentCommand(OperatorCommand(order.command).name, order.target, now, len(datagrams))
        self.sent.append(record)
        self._send(datagrams[0], record)
        for i, data in enumerate(datagrams[1:], start=1):
            timer = threading.Timer(i * self.spacing_s, self._send, (data, record))
            timer.daemon = True
            self._timers.append(timer)
            timer.start()
        return (f"{record.command} sent to {whom}: {record.copies} signed cop{'y' if record.copies == 1 else 'ies'} "
                f"{self.spacing_s:g} s apart on {self.address}:{self.port} (flight "
                f"{format_flight_id(self.flight_id)[:8]})")

    def _send(self, data: bytes, record: SentCommand) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            sock.sendto(data, (self.address, self.port))
            record.sent += 1
        except OSError:
            pass  # counted as not sent (`SentCommand.sent` < copies): the next copy may pass
        finally:
            sock.close()

    def wait_sent(self, timeout_s: float = 5.0) -> None:
        """Until every copy queued so far has gone out (tests; the Ctrl-C path before stopping)."""
        deadline = time.monotonic() + timeout_s
        for timer in list(self._timers):
            timer.join(max(0.0, deadline - time.monotonic()))

    def history(self) -> list[dict[str, Any]]:
        return [s.as_dict() for s in self.sent]


__all__ = ["DEFAULT_REPEATS", "DEFAULT_SPACING_S", "SentCommand", "SwarmOperator", "command_datagrams"]
