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
from swarmot.swarm.reports import NO_READING, Arrived, Dropout, Heading, Join, raw_to_reading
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
                 flight_start_ms: int | None = None) -> None:
        """`key`: the key packets are signed with, the flight's (`for_flight`) for real flights;
        `members` / `waypoints`: the mission's ids (None: any); `config`: the companions' node
        config (default: theirs, `LISTENER_CONFIG`), whose replay window and clock skew apply;
        `flight_start_ms`: the flight's start, which bounds status versions as at every node."""
        self.key = key
        self.mission_id = mission_id
        self.admission = Admission(mission=mission_id, key=key, config=config or LISTENER_CONFIG,
                                   members=members, waypoints=waypoints, flight_start_ms=flight_start_ms)
        self.state = MissionState()
        self.arrivals: list[ArrivalSeen] = []  # in the order first seen
        self._arrival_index: dict[tuple[int, int], int] = {}
        self.last_heard: dict[int, float] = {}  # sender -> unix time of its last valid packet
        self.first_heading: dict[int, float] = {}  # drone -> first HEADING seen
        self.rejected: Counter[str] = self.admission.rejections
        self.accepted = 0

    @classmethod
    def for_flight(cls, mission_key: bytes, flight_id: bytes, mission_id: int, *,
                   members: Collection[int] | None = None,
                   waypoints: Collection[int] | None = None) -> SwarmObserver:
        """An observer of one flight: packets of any other flight are rejected ("tag")."""
        return cls(flight_key(mission_key, flight_id, mission_id=mission_id), mission_id,
                   members=members, waypoints=waypoints, flight_start_ms=flight_started_ms(flight_id))

    def feed(self, data: bytes, t: float) -> Packet | None:
        """Admit one datagram received at unix time `t`; returns the packet, or None if refused."""
        packet = self.admission.admit(data, int(t * 1000))
        if isinstance(packet, Reason):
            return None
        self.accepted += 1
        self.last_heard[packet.sender] = t
        report = packet.report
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
