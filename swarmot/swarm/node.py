"""The sans-IO swarm protocol for one companion: bytes and time in, events and bytes out.

In the style of h11 / wsproto, `SwarmNode` never touches a socket or a clock: the caller
feeds it datagrams with `receive_datagram(data, now)`, calls `tick(now)` periodically, and
sends whatever `datagrams_to_send(now)` returns. Local reports (`join`, `head_to`,
`arrived`, `drop_out`) are applied to the node's own `state` at once and queued for broadcast.

Reliability of own reports
    Each own report is broadcast at once and repeated `report_repeats` times (default once),
    one copy per following heartbeat, with fresh sequence numbers, while it is still current.
    At 30 % loss a peer then misses a report with probability 0.09 instead of 0.3; anti-entropy
    catches the rest.

Anti-entropy (push on a persistent heartbeat mismatch)
    Every `heartbeat_interval` the node broadcasts HEARTBEAT(weight, digest, facts) of its
    state. When a peer's heartbeat digest differs from ours -- and is not one of the digests we
    ourselves had in the last two heartbeat intervals, which only means our latest news is still
    in flight to it -- we count a mismatch for that peer. After `mismatches_before_push` of
    them in a row, and only if the peer's weight is not larger than ours, the next tick
    re-broadcasts facts (`state.facts()`: one report per drone status and per arrival) that
    changed in a recent window: 4 heartbeat intervals, doubling with every further mismatch,
    and all facts after `full_push_after` mismatches or when the peer knows nothing (restart).
    Pushes are rate-limited to one per `resync_interval`, staggered by a per-drone delay
    within one heartbeat, and a node that hears another node relaying facts while its own push
    waits skips that push once (Trickle-style suppression; never twice in a row, so a node
    holding a fact nobody else has cannot be starved).

    Why it converges: weight never decreases when facts are joined in, so a node holding a
    superset of a peer's facts has at least its weight and is the one that pushes. If two views
    are incomparable, the lighter learns the heavier's facts first, becomes the heavier, and
    pushes back. While digests differ, pushes repeat with a widening window until a full
    re-broadcast, so every missing fact is re-sent infinitely often and any loss rate below
    100 % only delays convergence (measured in `simulation.py`). Relayed reports are signed by
    the relaying node with its own sequence numbers, so they are never mistaken for replays.

Silence and refutation
    Peers last heard more than `silence_timeout` ago (by header sender, any kind) and still
    active in the state are declared dropped: the node issues DROPOUT(peer, peer's current
    version, SILENT), which outranks the peer's status at that version and is replicated like
    any report, so all drones agree. A live drone that finds itself declared silent re-asserts
    its own status with version + 1 (as in SWIM's incarnation numbers).
"""

from __future__ import annotations

from collections import Counter, deque
from dataclasses import dataclass
from typing import Iterable, Mapping, Union

from .packet import PACKET_SIZE, PacketError, Reason, decode, encode
from .replay import ReplayGuard, SequenceSource
from .reports import Arrived, DropCause, Dropout, Heading, Heartbeat, Join, Report, StatusReport, reading_to_raw
from .state import MissionState, StatusKind

_SENDER = slice(8, 10)
RESTART_SYNC_HEARTBEATS = 3


@dataclass(frozen=True)
class NodeConfig:
    """Protocol timing, in the caller's time unit (seconds in the shells)."""

    heartbeat_interval: float = 1.0
    resync_interval: float = 2.0
    silence_timeout: float | None = 10.0
    refute_silence: bool = True
    mismatches_before_push: int = 3  # consecutive differing heartbeats from one peer
    full_push_after: int = 6  # ... and after this many, re-broadcast every fact
    report_repeats: int = 1  # extra copies of each own report, one per following heartbeat
    max_suppressed_pushes: int = 1  # pushes a node may skip in a row after hearing another's


# -- events ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReportApplied:
    """A report changed the mission state (re-run the allocator)."""

    report: Report
    sender: int


@dataclass(frozen=True)
class ReservationLost:
    """This drone's reservation of `waypoint` went to `winner` (None: someone visited it)."""

    waypoint: int
    winner: int | None


@dataclass(frozen=True)
class PeerSilent:
    """`drone` was not heard for the silence timeout and was declared dropped."""

    drone: int


@dataclass(frozen=True)
class SilenceRefuted:
    """Peers declared this drone silent; it re-asserted its status at `version`."""

    version: int


@dataclass(frozen=True)
class PacketRejected:
    reason: Reason


Event = Union[ReportApplied, ReservationLost, PeerSilent, SilenceRefuted, PacketRejected]


def _fact_key(report: Report) -> tuple[int, ...]:
    """Identity of the fact a report updates: one per drone status, one per (waypoint, drone)."""
    if isinstance(report, Arrived):
        return (0, report.waypoint, report.drone)
    return (1, getattr(report, "drone", -1))


class SwarmNode:
    """Replicated mission state plus the gossip that keeps it equal on every drone."""

    def __init__(
        self,
        drone: int,
        *,
        mission: int,
        key: bytes,
        sequence: SequenceSource,
        config: NodeConfig = NodeConfig(),
        reports: Iterable[Report] = (),
        peer_sequences: Mapping[int, int] | None = None,
    ) -> None:
        self.drone = drone
        self.mission = mission
        self.config = config
        self._key = key
        self._sequence = sequence
        self._guard = ReplayGuard()
        # After a restart, what peers sent before it stays used: a capture can't be replayed.
        for sender, seq in (peer_sequences or {}).items():
            self._guard.floor(sender, seq)
        self.state = MissionState.from_reports(reports)
        # A node rebuilt from its log after a restart may have missed facts while it was down:
        # its first heartbeats advertise an empty view, which peers answer with a full push at
        # the first mismatch instead of after several (see `_note_peer_view`).
        self._ask_full_sync = RESTART_SYNC_HEARTBEATS if self.state.fact_count() else 0
        self._peer_digests: dict[int, tuple[int, float]] = {}
        own = self.state.status(drone)
        self._intent: StatusReport | None = own.to_report(drone) if own is not None else None
        self._lost_notified: int | None = None
        self._outbox: list[bytes] = []
        self._last_heard: dict[int, float] = {}
        self._next_heartbeat: float | None = None
        self._next_push = float("-inf")
        self._push_pending = False
        self._push_due = float("-inf")
        self._heard_push = False
        self._suppressed = 0  # pushes skipped in a row
        self._push_level = 0
        self._push_full = False
        self._mismatches: dict[int, int] = {}
        self._changed_at: dict[tuple[int, ...], float] = {}
        self._digest_history: deque[tuple[float, int]] = deque()
        self._repeats: list[tuple[Report, int]] = []
        # a per-drone delay in [0, heartbeat) so that nodes ahead do not all push at once
        self._stagger = (drone * 0.6180339887) % 1.0 * config.heartbeat_interval
        self.rejections: Counter[str] = Counter()
        self.stats: Counter[str] = Counter()

    # -- local reports ------------------------------------------------------------------------

    def send_report(self, report: Report, now: float) -> bytes:
        """Apply `report` locally and return it signed, for a caller that sends it itself.

        Unlike `publish`, nothing is queued and the report is not repeated.
        """
        self._local(report, now)
        return self._encode(report)

    def publish(self, report: Report, now: float) -> list[Event]:
        """Apply `report` locally and queue it (and its repeats) for broadcast."""
        events = self._local(report, now)
        self._outbox.append(self._encode(report))
        if self.config.report_repeats > 0:
            self._repeats.append((report, self.config.report_repeats))
        return events

    def join(self, now: float) -> list[Event]:
        return self.publish(Join(self.drone, self.state.version_of(self.drone) + 1), now)

    def head_to(self, waypoint: int, now: float) -> list[Event]:
        """Reserve `waypoint`. Check `state.reservations()` / events: a lower id may win it."""
        report = Heading(self.drone, waypoint, self.state.version_of(self.drone) + 1)
        self._lost_notified = None
        events = self.publish(report, now)
        return events + self._check_reservation()

    def arrived(self, waypoint: int, reading: float | None, now: float) -> list[Event]:
        return self.publish(Arrived(self.drone, waypoint, reading_to_raw(reading)), now)

    def drop_out(self, now: float, cause: int = DropCause.LOW_BATTERY) -> list[Event]:
        return self.publish(Dropout(self.drone, self.state.version_of(self.drone) + 1, cause), now)

    # -- network input ------------------------------------------------------------------------

    def receive_datagram(self, data: bytes, now: float) -> list[Event]:
        """Feed one received datagram. Invalid ones are counted in `rejections` by reason."""
        self.stats["received"] += 1
        if len(data) == PACKET_SIZE and int.from_bytes(data[_SENDER], "big") == self.drone:
            self.stats["own_echo"] += 1  # our own broadcast looped back
            return []
        try:
            packet = decode(data, self._key, mission=self.mission, replay=self._guard)
        except PacketError as exc:
            self.rejections[exc.reason.value] += 1
            return [PacketRejected(exc.reason)]
        self._last_heard[packet.sender] = now
        report = packet.report
        if getattr(report, "drone", packet.sender) != packet.sender:
            self._heard_push = True  # a relayed fact: another node is re-broadcasting
        if isinstance(report, Heartbeat):
            self.stats["heartbeats"] += 1
            self._note_peer_view(packet.sender, report, now)
            return []
        return self._apply(report, packet.sender, now)

    # -- time ---------------------------------------------------------------------------------

    def tick(self, now: float) -> list[Event]:
        """Heartbeats, silence detection and pending re-broadcasts. Call often (e.g. 10 Hz)."""
        events: list[Event] = []
        if self._next_heartbeat is None or now >= self._next_heartbeat:
            state = self.state
            facts = 0 if self._ask_full_sync > 0 else state.fact_count()
            self._ask_full_sync = max(self._ask_full_sync - 1, 0)
            self._outbox.append(self._encode(Heartbeat(state.weight(), state.digest(), facts)))
            self._next_heartbeat = now + self.config.heartbeat_interval
            self._send_repeats()
        if self.config.silence_timeout is not None:
            events += self._declare_silent(now)
        if self._push_pending and now >= max(self._next_push, self._push_due):
            if self._heard_push and self._suppressed < self.config.max_suppressed_pushes:
                # someone else just re-broadcast: give it a heartbeat to work (Trickle-style)
                self._push_pending = self._push_full = False
                self._suppressed += 1
                self.stats["suppressed_pushes"] += 1
                return events
            self._suppressed = 0
            facts = self._facts_to_push(now)
            if facts:
                self._outbox.extend(self._encode(fact) for fact in facts)
                self.stats["pushes"] += 1
                self.stats["pushed_facts"] += len(facts)
            self._push_pending = self._push_full = False
            self._push_level = 0
            self._next_push = now + self.config.resync_interval
        return events

    def datagrams_to_send(self, now: float) -> list[bytes]:
        """Drain the queue of signed datagrams to broadcast."""
        del now  # the queue does not depend on time; kept for a uniform sans-IO interface
        out, self._outbox = self._outbox, []
        self.stats["sent"] += len(out)
        return out

    # -- views --------------------------------------------------------------------------------

    def export_reports(self) -> list[Report]:
        """Every fact this node knows, minimal and canonical: persist it to rebuild `state`."""
        return self.state.facts()

    def silent_drones(self, now: float) -> frozenset[int]:
        """Active peers not heard for longer than the silence timeout.

        A drone never heard yet starts its silence clock at the first call that sees it.
        """
        timeout = self.config.silence_timeout
        if timeout is None:
            return frozenset()
        return frozenset(
            d
            for d in self.state.active_drones()
            if d != self.drone and now - self._last_heard.setdefault(d, now) > timeout
        )

    def in_step_with(self, peers: Iterable[int], since: float) -> bool:
        """Each of `peers` sent, after `since`, a heartbeat whose digest equals our view's now."""
        ours = self.state.digest()
        return all(
            (view := self._peer_digests.get(p)) is not None and view[1] >= since and view[0] == ours
            for p in peers
        )

    def peer_sequences(self) -> dict[int, int]:
        """Highest sequence accepted per sender: persist it, pass it back after a restart."""
        return self._guard.senders()

    def peer_sequence(self, sender: int) -> int | None:
        """Highest sequence number accepted from `sender` (None if never heard)."""
        return self._guard.highest(sender)

    @property
    def last_sequence(self) -> int | None:
        """The last sequence number used: persist it as `SequenceSource` floor if clocks are unsure."""
        return self._sequence.last

    # -- internals ----------------------------------------------------------------------------

    def _encode(self, report: Report) -> bytes:
        return encode(report, key=self._key, mission=self.mission, sender=self.drone, seq=self._sequence.next())

    def _local(self, report: Report, now: float) -> list[Event]:
        events = self._apply(report, self.drone, now)
        if isinstance(report, (Join, Heading, Dropout)) and report.drone == self.drone:
            self._intent = report
        return events

    def _apply(self, report: Report, sender: int, now: float) -> list[Event]:
        drone = getattr(report, "drone", None)
        was_active = drone is not None and drone in self.state.active_drones()
        if not self.state.apply(report):
            self.stats["duplicates"] += 1
            return []
        self.stats["applied"] += 1
        self._changed_at[_fact_key(report)] = now
        self._remember_digest(now)
        events: list[Event] = [ReportApplied(report, sender)]
        own = self.state.status(self.drone)
        if drone == self.drone and own is not None and own.cause != DropCause.SILENT:
            self._intent = own.to_report(self.drone)  # e.g. restored from an older log: follow peers
        if drone is not None and not was_active and drone in self.state.active_drones():
            self._last_heard[drone] = max(self._last_heard.get(drone, now), now)  # grace on (re)join
        events += self._refute_if_declared_silent(now)
        events += self._check_reservation()
        return events

    def _send_repeats(self) -> None:
        """Re-send own recent reports that are still current (fresh sequence numbers)."""
        kept = []
        for report, remaining in self._repeats:
            if report in self.state.facts():
                self._outbox.append(self._encode(report))
                self.stats["repeats"] += 1
                if remaining > 1:
                    kept.append((report, remaining - 1))
        self._repeats = kept

    def _remember_digest(self, now: float) -> None:
        history = self._digest_history
        history.append((now, self.state.digest()))
        horizon = now - 2 * self.config.heartbeat_interval
        while len(history) > 1 and history[0][0] < horizon:
            history.popleft()

    def _note_peer_view(self, peer: int, heartbeat: Heartbeat, now: float) -> None:
        """Schedule a push once a peer's view has differed from ours for several heartbeats.

        A peer whose digest equals ours, or one we had in the last two heartbeat intervals, is
        only missing reports still in flight: no push. Otherwise each further differing
        heartbeat from that peer doubles the window of recent facts the next push re-sends,
        up to a full re-broadcast after `full_push_after` of them.
        """
        self._peer_digests[peer] = (heartbeat.digest, now)
        horizon = now - 2 * self.config.heartbeat_interval
        if heartbeat.digest == self.state.digest() or any(
            t >= horizon and d == heartbeat.digest for t, d in self._digest_history
        ):
            self._mismatches.pop(peer, None)
            return
        count = self._mismatches[peer] = self._mismatches.get(peer, 0) + 1
        restarted = heartbeat.facts == 0 and heartbeat.weight > 0  # a view rebuilt from a log
        needed = 1 if restarted else self.config.mismatches_before_push
        if count >= needed and heartbeat.weight <= self.state.weight():
            if not self._push_pending:
                self._push_pending, self._heard_push = True, False
                self._push_due = now + self._stagger
            self._push_level = max(self._push_level, count - self.config.mismatches_before_push)
            if heartbeat.facts == 0 or count >= self.config.full_push_after:
                self._push_full = True  # a peer that knows nothing, or long out of step

    def _facts_to_push(self, now: float) -> list[Report]:
        """Facts changed between half a heartbeat and `window` ago, or all of them.

        Lost reports are almost always recent ones, so a push is usually a handful of
        datagrams; facts younger than half a heartbeat are probably still in flight.
        """
        if self._push_full:
            return self.state.facts()
        window = self.config.heartbeat_interval * 2 ** (self._push_level + 2)
        newest = now - self.config.heartbeat_interval / 2
        changed = self._changed_at
        return [
            f for f in self.state.facts()
            if now - window <= changed.get(_fact_key(f), float("-inf")) <= newest
        ]

    def _refute_if_declared_silent(self, now: float) -> list[Event]:
        own = self.state.status(self.drone)
        intent = self._intent
        if (
            not self.config.refute_silence
            or own is None
            or own.kind is not StatusKind.DROPPED
            or own.cause != DropCause.SILENT
            or intent is None
            or isinstance(intent, Dropout)
        ):
            return []
        version = own.version + 1
        if isinstance(intent, Heading) and not self.state.is_visited(intent.waypoint):
            report: StatusReport = Heading(self.drone, intent.waypoint, version)
        else:
            report = Join(self.drone, version)
        self._intent = report
        self.state.apply(report)
        self._changed_at[_fact_key(report)] = now
        self._remember_digest(now)
        self._outbox.append(self._encode(report))
        if self.config.report_repeats > 0:
            self._repeats.append((report, self.config.report_repeats))
        self.stats["refutations"] += 1
        return [SilenceRefuted(version)]

    def _check_reservation(self) -> list[Event]:
        intent = self._intent
        if not isinstance(intent, Heading) or self._lost_notified == intent.version:
            return []
        waypoint = intent.waypoint
        if self.state.is_visited(waypoint):
            if self.drone in self.state.arrivals_at(waypoint):
                return []
            self._lost_notified = intent.version
            return [ReservationLost(waypoint, None)]
        holder = self.state.reservation_holder(waypoint)
        if holder is not None and holder != self.drone:
            self._lost_notified = intent.version
            return [ReservationLost(waypoint, holder)]
        return []

    def _declare_silent(self, now: float) -> list[Event]:
        events: list[Event] = []
        for drone in sorted(self.silent_drones(now)):
            report = Dropout(drone, self.state.version_of(drone), DropCause.SILENT)
            events += self._apply(report, self.drone, now)
            self._outbox.append(self._encode(report))
            events.append(PeerSilent(drone))
        return events
