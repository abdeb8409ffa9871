"""The replicated mission state: a join-semilattice of report facts (pure, no clock, no I/O).

Every companion holds one `MissionState` built only from reports. Applying a report is a
*join* (least upper bound), so it is idempotent, commutative and associative: two replicas
that have applied the same set of reports, in any order and with any duplicates, are equal.

Facts kept
    * per drone, its latest *status*: the JOIN / HEADING / DROPOUT report with the highest key
      ``(version, rank, waypoint, cause)`` where rank is JOINED 0 < HEADING 1 < DROPPED 2. A
      drone bumps its own version for every status it issues, so the newest wins everywhere.
      A DROPOUT at the same version as a drone's current status beats it; that is how peers
      declare a silent drone dropped without being able to bump its counter (`node.py`).
      A JOIN with a higher version after a DROPOUT re-admits the drone, with no reservation.
    * per waypoint, the ARRIVED readings by drone; the same (drone, waypoint) reported with two
      readings keeps the larger raw value, so a real reading always beats NO_READING.

Derived views (recomputed, never stored, so they cannot disagree with the facts)
    * visited waypoints: any waypoint with an ARRIVED. The set only grows.
    * claims: active drones whose status is HEADING to a waypoint that is not visited. A
      visited waypoint cannot be reserved, and a dropped drone's claim is released.
    * reservations, the conflict rule: if several active drones claim the same unvisited
      waypoint, **the lowest drone id wins**; the others hold no reservation and must re-plan
      (their node emits `ReservationLost`). The rule uses only replicated facts, so every drone
      applies it identically.
    * readings per waypoint for the importance update: `readings()` gives one value per visited
      waypoint, the largest real reading among the drones that reported it (None if none did),
      in ascending waypoint order.

Equality is over the facts only (statuses and arrivals), never over local observations such as
when a peer was last heard; those live in the node.
"""

from __future__ import annotations

import enum
import hashlib
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

from .reports import INT32_MAX, NO_READING, Arrived, Dropout, Heading, Join, Report, StatusReport, raw_to_reading

NO_WAYPOINT = -1
_FACT = struct.Struct("!Biii")


class StatusKind(enum.IntEnum):
    """A drone's membership status; the value is its rank when versions tie."""

    JOINED = 0
    HEADING = 1
    DROPPED = 2


@dataclass(frozen=True, order=True)
class MemberStatus:
    """One drone's latest status. Field order is the merge order (the max wins)."""

    version: int
    kind: StatusKind
    waypoint: int = NO_WAYPOINT
    cause: int = 0

    @property
    def active(self) -> bool:
        return self.kind is not StatusKind.DROPPED

    def to_report(self, drone: int) -> StatusReport:
        if self.kind is StatusKind.JOINED:
            return Join(drone, self.version)
        if self.kind is StatusKind.HEADING:
            return Heading(drone, self.waypoint, self.version)
        return Dropout(drone, self.version, self.cause)

    @staticmethod
    def of(report: StatusReport) -> MemberStatus:
        if isinstance(report, Join):
            return MemberStatus(report.version, StatusKind.JOINED)
        if isinstance(report, Heading):
            return MemberStatus(report.version, StatusKind.HEADING, report.waypoint)
        return MemberStatus(report.version, StatusKind.DROPPED, NO_WAYPOINT, int(report.cause))


class MissionState:
    """Replicated mission facts plus the deterministic views the allocator needs."""

    def __init__(self) -> None:
        self._status: dict[int, MemberStatus] = {}
        self._arrivals: dict[int, dict[int, int]] = {}
        self._by_drone: dict[int, set[int]] = {}  # drone -> waypoints it reported arriving at
        self._hash = 0  # XOR of every fact's 64-bit hash: equal fact sets, equal hashes

    # -- building ---------------------------------------------------------------------------

    @classmethod
    def from_reports(cls, reports: Iterable[Report]) -> MissionState:
        """Rebuild a state from reports (e.g. a durable log); heartbeats are ignored."""
        state = cls()
        for report in reports:
            state.apply(report)
        return state

    def copy(self) -> MissionState:
        return MissionState.from_reports(self.facts())

    def apply(self, report: Report) -> bool:
        """Join one report into the state. Returns True if the state changed."""
        if isinstance(report, Arrived):
            readings = self._arrivals.setdefault(report.waypoint, {})
            old = readings.get(report.drone)
            if old is not None and old >= report.reading:
                return False
            if old is not None:
                self._hash ^= _fact_hash(Arrived(report.drone, report.waypoint, old))
            readings[report.drone] = report.reading
            self._by_drone.setdefault(report.drone, set()).add(report.waypoint)
        elif isinstance(report, (Join, Heading, Dropout)):
            new = MemberStatus.of(report)
            old_status = self._status.get(report.drone)
            if old_status is not None and old_status >= new:
                return False
            if old_status is not None:
                self._hash ^= _fact_hash(old_status.to_report(report.drone))
            self._status[report.drone] = new
            report = new.to_report(report.drone)  # the stored form (canonical cause)
        else:
            return False  # heartbeats and wants describe the exchange, they are not facts
        self._hash ^= _fact_hash(report)
        return True

    def holds(self, report: Report) -> bool:
        """True if `report` is exactly a fact of this state (not superseded, not unknown)."""
        if isinstance(report, Arrived):
            return self._arrivals.get(report.waypoint, {}).get(report.drone) == report.reading
        if isinstance(report, (Join, Heading, Dropout)):
            status = self._status.get(report.drone)
            return status is not None and status == MemberStatus.of(report)
        return False

    def merge(self, other: MissionState) -> bool:
        """Join every fact of `other` into this state. Returns True if anything changed."""
        changed = False
        for fact in other.facts():
            changed |= self.apply(fact)
        return changed

    # -- facts and summaries ----------------------------------------------------------------

    def facts(self) -> list[Report]:
        """The minimal report list that rebuilds this state, in canonical order."""
        out: list[Report] = [self._status[d].to_report(d) for d in sorted(self._status)]
        for waypoint in sorted(self._arrivals):
            readings = self._arrivals[waypoint]
            out.extend(Arrived(d, waypoint, readings[d]) for d in sorted(readings))
        return out

    def fact_count(self) -> int:
        return len(self._status) + sum(len(r) for r in self._by_drone.values())

    def digest(self) -> int:
        """A 32-bit signed hash of the facts: equal states have equal digests.

        Kept as the XOR of one hash per fact, so applying a report updates it in O(1) instead
        of re-hashing every fact (which made a busy swarm's receive path quadratic).
        """
        folded = (self._hash ^ (self._hash >> 32)) & 0xFFFFFFFF
        return folded - (1 << 32) if folded & 0x80000000 else folded

    def facts_of(self, drone: int) -> list[Report]:
        """The facts `drone` itself issued: its status (unless a peer's SILENT verdict) and arrivals."""
        out: list[Report] = []
        status = self._status.get(drone)
        if status is not None:
            out.append(status.to_report(drone))
        out.extend(Arrived(drone, w, self._arrivals[w][drone]) for w in sorted(self._by_drone.get(drone, ())))
        return out

    def own_summary(self, drone: int) -> tuple[int, int]:
        """(status version, arrival count) of `drone`'s own facts in this view."""
        return self.version_of(drone), len(self._by_drone.get(drone, ()))

    def weight(self) -> int:
        """A number that never decreases when facts are joined in (saturates at INT32_MAX).

        If this state contains another, its weight is at least the other's; anti-entropy uses
        that to decide who re-broadcasts (`node.py`).
        """
        total = sum(3 * s.version + s.kind for s in self._status.values()) + self.fact_count()
        return min(total, INT32_MAX)

    # -- membership -------------------------------------------------------------------------

    def status(self, drone: int) -> MemberStatus | None:
        return self._status.get(drone)

    def members(self) -> dict[int, MemberStatus]:
        """Every drone ever reported, ascending id, with its latest status."""
        return {d: self._status[d] for d in sorted(self._status)}

    def version_of(self, drone: int) -> int:
        """The drone's latest status version (0 if never seen): its next status uses +1."""
        status = self._status.get(drone)
        return 0 if status is None else status.version

    def active_drones(self) -> tuple[int, ...]:
        return tuple(d for d in sorted(self._status) if self._status[d].active)

    def dropped_drones(self) -> tuple[int, ...]:
        return tuple(d for d in sorted(self._status) if not self._status[d].active)

    # -- waypoints --------------------------------------------------------------------------

    def visited(self) -> frozenset[int]:
        return frozenset(self._arrivals)

    def visited_count(self) -> int:
        return len(self._arrivals)

    def is_visited(self, waypoint: int) -> bool:
        return waypoint in self._arrivals

    def arrivals(self) -> dict[int, dict[int, int]]:
        """waypoint -> {drone: raw reading}, both ascending; raw may be NO_READING."""
        return {w: {d: self._arrivals[w][d] for d in sorted(self._arrivals[w])} for w in sorted(self._arrivals)}

    def arrivals_at(self, waypoint: int) -> dict[int, int]:
        """{drone: raw reading} of the drones that reported arriving at `waypoint` (maybe empty)."""
        readings = self._arrivals.get(waypoint, {})
        return {d: readings[d] for d in sorted(readings)}

    def readings(self) -> dict[int, float | None]:
        """waypoint -> its reading (largest real one if several drones reported), ascending."""
        out: dict[int, float | None] = {}
        for waypoint in sorted(self._arrivals):
            best = max(self._arrivals[waypoint].values())
            out[waypoint] = raw_to_reading(best) if best != NO_READING else None
        return out

    def claims(self) -> dict[int, int]:
        """drone -> waypoint it is heading to, for active drones whose target is unvisited."""
        return {
            d: s.waypoint
            for d, s in sorted(self._status.items())
            if s.kind is StatusKind.HEADING and s.waypoint not in self._arrivals
        }

    def anchors(self) -> dict[int, int | None]:
        """Active drone -> the waypoint it is flying to or hovering at, None if it has had none.

        This is the reference position for γ (design §3): the waypoint of the drone's latest
        HEADING, reserved or already reached (then visited). A JOIN resets it to None (e.g.
        back at launch after a battery swap).
        """
        return {
            d: (s.waypoint if s.kind is StatusKind.HEADING else None)
            for d, s in sorted(self._status.items())
            if s.active
        }

    def _claimants(self) -> dict[int, list[int]]:
        by_waypoint: dict[int, list[int]] = {}
        for drone, waypoint in self.claims().items():
            by_waypoint.setdefault(waypoint, []).append(drone)
        return by_waypoint

    def reservations(self) -> dict[int, int]:
        """drone -> reserved waypoint after the conflict rule (lowest drone id wins)."""
        winners = {min(drones): w for w, drones in self._claimants().items()}
        return {d: winners[d] for d in sorted(winners)}

    def reservation_holder(self, waypoint: int) -> int | None:
        drones = self._claimants().get(waypoint)
        return min(drones) if drones else None

    def reserved_waypoints(self) -> frozenset[int]:
        return frozenset(self._claimants())

    def conflicts(self) -> dict[int, tuple[int, ...]]:
        """waypoint -> claimants (ascending, winner first) where more than one drone claims it."""
        return {w: tuple(sorted(ds)) for w, ds in sorted(self._claimants().items()) if len(ds) > 1}

    def free_waypoints(self, waypoints: Iterable[int]) -> tuple[int, ...]:
        """Those of `waypoints` that are neither visited nor reserved, ascending."""
        reserved = self.reserved_waypoints()
        return tuple(sorted(w for w in set(waypoints) if w not in self._arrivals and w not in reserved))

    # -- equality ---------------------------------------------------------------------------

    def snapshot(self) -> tuple[tuple[tuple[int, MemberStatus], ...], tuple[tuple[int, int, int], ...]]:
        """A hashable canonical value of the facts; equal snapshots mean equal states."""
        statuses = tuple(sorted(self._status.items()))
        arrivals = tuple((w, d, r) for w, rs in sorted(self._arrivals.items()) for d, r in sorted(rs.items()))
        return statuses, arrivals

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MissionState):
            return NotImplemented
        return self._status == other._status and self._arrivals == other._arrivals

    __hash__ = None  # type: ignore[assignment]  # mutable

    def __iter__(self) -> Iterator[Report]:
        return iter(self.facts())

    def __repr__(self) -> str:
        return (
            f"MissionState(active={list(self.active_drones())}, visited={sorted(self.visited())}, "
            f"reservations={self.reservations()})"
        )


def _fact_hash(report: Report) -> int:
    """A fact's 64-bit hash for the digest (blake2b: fast, and no fact can steer it)."""
    return int.from_bytes(hashlib.blake2b(_FACT.pack(report.kind, *report.payload()), digest_size=8).digest(), "big")
