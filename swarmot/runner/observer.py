"""A passive listener on the swarm channel: it admits every datagram exactly as the companions
do (`swarmot.swarm.admission`: the flight's key, the mission's drones and waypoints, the
sequence window and clock skew, the payload) and keeps the same replicated `MissionState` the
companions keep, but never sends. What the companions refuse is refused here too, counted by
reason in `rejected`, so it never becomes a visit in results.json.

`SwarmObserver` is the pure part (datagrams and times in, state and first-seen times out);
`SwarmListener` is the thin socket shell around it (non-blocking, drained by `poll`).
"""

from __future__ import annotations

import socket
from collections import Counter
from collections.abc import Callable, Collection
from dataclasses import dataclass

from swarmot.swarm.admission import Admission
from swarmot.swarm.flight import flight_key, flight_started_ms
from swarmot.swarm.node import FIELD_CLOCK_SKEW_S, NodeConfig
from swarmot.swarm.packet import Packet, Reason
from swarmot.swarm.reports import NO_READING, Arrived, Dropout, Heading, Join, Operator, raw_to_reading
from swarmot.swarm.signatures import Signatures, is_fact_signed, is_verdict
from swarmot.swarm.state import MissionState
from swarmot.swarm.transport import TransportConfig, open_socket


@dataclass(frozen=True)
class ArrivalSeen:
    """The first time the observer learnt that `drone` reached `waypoint` (unix seconds)."""

    t: float
    drone: int
    waypoint: int
    raw_reading: int

    @property
    def reading(self) -> float | None:
        return raw_to_reading(self.raw_reading)


# The companions' node config (`swarmot.companion.process`): the same sequence window and skew.
LISTENER_CONFIG = NodeConfig(max_clock_skew_s=FIELD_CLOCK_SKEW_S)


class SwarmObserver:
    """Pure: feed it datagrams with their receive time; read the mission as the swarm sees it."""

    def __init__(self, key: bytes, mission_id: int, *, members: Collection[int] | None = None,
                 waypoints: Collection[int] | None = None, config: NodeConfig | None = None,
                 flight_start_ms: int | None = None, signatures: Signatures | None = None,
                 silence_timeout_s: float = 5.0) -> None:
        """`key`: the key packets are signed with, the flight's (`for_flight`) for real flights;
        `members` / `waypoints`: the mission's ids (None: any); `config`: the companions' node
        config (default: theirs, `LISTENER_CONFIG`), whose replay window and clock skew apply;
        `flight_start_ms`: the flight's start, which bounds status versions as at every node;
        `signatures`: a signed mission's public keys (no private key: the listener never sends)."""
        self.key = key
        self.mission_id = mission_id
        self.signatures = signatures
        self.silence_timeout_s = silence_timeout_s
        self.admission = Admission(mission=mission_id, key=key, config=config or LISTENER_CONFIG,
                                   members=members, waypoints=waypoints, flight_start_ms=flight_start_ms,
                                   signatures=signatures)
        self.state = MissionState()
        self.arrivals: list[ArrivalSeen] = []  # in the order first seen
        self._arrival_index: dict[tuple[int, int], int] = {}
        self.last_heard: dict[int, float] = {}  # sender -> unix time of its last valid packet
        self.orders: list[tuple[float, Operator]] = []  # operator commands heard (copies and relays too)
        self.first_heading: dict[int, float] = {}  # drone -> first HEADING seen
        self.rejected: Counter[str] = self.admission.rejections
        self.accepted = 0

    @classmethod
    def for_flight(cls, mission_key: bytes, flight_id: bytes, mission_id: int, *,
                   members: Collection[int] | None = None,
                   waypoints: Collection[int] | None = None, public_keys: dict[int, bytes] | None = None,
                   silence_timeout_s: float = 5.0) -> SwarmObserver:
        """An observer of one flight: packets of any other flight are rejected ("tag"); with
        `public_keys` (a mission with [signatures]) every report must carry its drone's signature."""
        signatures = None if public_keys is None else Signatures.for_flight(mission_id, flight_id, public_keys)
        return cls(flight_key(mission_key, flight_id, mission_id=mission_id), mission_id,
                   members=members, waypoints=waypoints, flight_start_ms=flight_started_ms(flight_id),
                   signatures=signatures, silence_timeout_s=silence_timeout_s)

    def feed(self, data: bytes, t: float) -> Packet | None:
        """Admit one datagram received at unix time `t`; returns the packet, or None if refused."""
        packet = self.admission.admit(data, int(t * 1000))
        if isinstance(packet, Reason):
            return None
        report = packet.report
        if self.signatures is not None and isinstance(report, Dropout) and is_verdict(report) \
                and not self._verdict_admissible(report, t):
            self.accepted += 1  # genuine, signed by its sender, but advisory: we hear the drone
            return packet
        self.accepted += 1
        if isinstance(report, Operator):
            self.orders.append((t, report))  # the operator's command (and every drone's relay of it)
            return packet
        if self.signatures is None or not is_fact_signed(report.kind, report.payload()):
            self.last_heard[packet.sender] = t  # signed: only what the sender itself signed says it is alive
        if isinstance(report, (Arrived, Heading, Dropout, Join)):
            self.state.apply(report)
        if isinstance(report, Heading):
            self.first_heading.setdefault(report.drone, t)
        if isinstance(report, Arrived):
            key = (report.drone, report.waypoint)
            index = self._arrival_index.get(key)
            if index is None:
                self._arrival_index[key] = len(self.arrivals)
                self.arrivals.append(ArrivalSeen(t, report.drone, report.waypoint, report.reading))
            else:
                old = self.arrivals[index]
                if report.reading > old.raw_reading:  # a real reading beats NO_READING
                    self.arrivals[index] = ArrivalSeen(old.t, old.drone, old.waypoint, report.reading)
        return packet

    def _verdict_admissible(self, report: Dropout, t: float) -> bool:
        """A peer's SILENT verdict counts only if we have not heard the drone either (as on a node)."""
        heard = self.last_heard.get(report.drone)
        return report.version <= self.state.version_of(report.drone) and (
            heard is None or t - heard > self.silence_timeout_s)

    # -- views ------------------------------------------------------------------------------

    def visited(self) -> frozenset[int]:
        return self.state.visited()

    def targets(self) -> dict[int, int]:
        """drone -> waypoint it holds a reservation for (conflict rule applied)."""
        return self.state.reservations()

    def visited_count(self, drone: int) -> int:
        return sum(1 for a in self.arrivals if a.drone == drone)

    def dropped(self) -> tuple[int, ...]:
        return self.state.dropped_drones()

    def positive_finds(self) -> list[ArrivalSeen]:
        """Arrivals with a positive reading, first-seen order (a waypoint once, earliest)."""
        seen: set[int] = set()
        out = []
        for a in sorted(self.arrivals, key=lambda a: a.t):
            if a.raw_reading != NO_READING and a.raw_reading > 0 and a.waypoint not in seen:
                seen.add(a.waypoint)
                out.append(a)
        return out


class SwarmListener:
    """The socket shell: binds the swarm port (shared with the companions) and only receives."""

    def __init__(self, observer: SwarmObserver, address: str, port: int) -> None:
        self.observer = observer
        self.config = TransportConfig(address=address, port=port)
        self.sock: socket.socket | None = open_socket(self.config)

    def poll(self, now: float, max_packets: int = 10_000,
             on_packet: Callable[[Packet | None, float], None] | None = None) -> int:
        """Drain what has arrived; returns how many datagrams were read. `on_packet` is told
        of each one as admitted (None: refused), e.g. the live page's model."""
        count = 0
        while self.sock is not None and count < max_packets:
            try:
                data, _ = self.sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            packet = self.observer.feed(data, now)
            if on_packet is not None:
                on_packet(packet, now)
            count += 1
        return count

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def __enter__(self) -> SwarmListener:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
