"""A passive listener on the swarm channel: it decodes and verifies every report with the flight's
key and keeps the same replicated `MissionState` the companions keep, but never sends.

`SwarmObserver` is the pure part (datagrams and times in, state and first-seen times out);
`SwarmListener` is the thin socket shell around it (non-blocking, drained by `poll`).
"""

from __future__ import annotations

import socket
from collections import Counter
from dataclasses import dataclass

from swarmot.swarm.flight import flight_key
from swarmot.swarm.packet import Packet, PacketError, decode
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


class SwarmObserver:
    """Pure: feed it datagrams with their receive time; read the mission as the swarm sees it."""

    def __init__(self, key: bytes, mission_id: int) -> None:
        """`key`: the key packets are signed with, the flight's (`for_flight`) for real flights."""
        self.key = key
        self.mission_id = mission_id
        self.state = MissionState()
        self.arrivals: list[ArrivalSeen] = []  # in the order first seen
        self._arrival_index: dict[tuple[int, int], int] = {}
        self.last_heard: dict[int, float] = {}  # sender -> unix time of its last valid packet
        self.first_heading: dict[int, float] = {}  # drone -> first HEADING seen
        self.rejected: Counter[str] = Counter()
        self.accepted = 0

    @classmethod
    def for_flight(cls, mission_key: bytes, flight_id: bytes, mission_id: int) -> SwarmObserver:
        """An observer of one flight: packets of any other flight are rejected ("tag")."""
        return cls(flight_key(mission_key, flight_id, mission_id=mission_id), mission_id)

    def feed(self, data: bytes, t: float) -> Packet | None:
        """Decode one datagram received at `t`; returns the packet, or None if rejected."""
        try:
            packet = decode(data, self.key, mission=self.mission_id)
        except PacketError as exc:
            self.rejected[exc.reason.value] += 1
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

    def poll(self, now: float, max_packets: int = 10_000) -> int:
        """Drain what has arrived; returns how many datagrams were read."""
        count = 0
        while self.sock is not None and count < max_packets:
            try:
                data, _ = self.sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            self.observer.feed(data, now)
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
