"""The sans-IO swarm protocol for one companion: bytes and time in, events and bytes out.

In the style of h11 / wsproto, `SwarmNode` never touches a socket or a clock: the caller
feeds it datagrams with `receive_datagrams(batch, now)`, calls `tick(now)` periodically, and
sends whatever `datagrams_to_send(now)` returns. Local reports (`join`, `head_to`,
`arrived`, `drop_out`) are applied to the node's own `state` at once and queued for broadcast.

Reliability of own reports
    Each own report is broadcast at once and repeated `report_repeats` times, one copy per
    following heartbeat, with fresh sequence numbers, while it is still current. With three
    repeats a peer misses all four copies at 30 % loss with probability 0.8 %; anti-entropy
    catches the rest.

Anti-entropy by origin (what keeps traffic linear in the swarm)
    Every fact has an origin: the drone that issued it (its statuses and its arrivals). Each
    `heartbeat_interval` a node broadcasts HEARTBEAT(version, arrivals, digest): how many of
    its *own* facts exist (its status version, its arrival count) and a hash of its whole view.
    A peer that holds fewer of that drone's own facts knows exactly whose facts it is missing
    and broadcasts WANT(origin, what it has); the origin answers with its facts, or, if the
    origin is gone, the first other holder to get to it (staggered by drone id; a holder that
    hears the facts re-sent meanwhile stays quiet). A node holding *more* of a drone's facts
    than that drone's heartbeat claims re-sends them the same way (the drone lost them, or a
    key holder forged some). Facts nobody alive speaks for -- those of drones that left or
    died, and peers' SILENT verdicts -- are caught by the digest: a peer whose digest has
    differed from ours for `orphan_mismatches` heartbeats in a row while the origin counts
    agree gets those "orphan" facts pushed, rate-limited and suppressed in the same way.
    Nothing is ever re-sent because reports are merely in flight, so a busy 50-drone swarm
    sends what it reports plus one heartbeat per drone per interval, and repairs cost in
    proportion to what was lost, not to the size of the swarm.

Time-stamped sequences
    Sequence numbers carry the send time (`replay.py`). With `max_clock_skew_s` set, packets
    made further than that in the past or future are refused (a capture from an earlier
    flight, an insider's sequence of 2**64 - 1), and each accepted packet tells how late it
    is: `receive_lag_s` is the newest batch's lateness beyond the fastest delivery seen from
    each sender in the last minute or two, so clock offsets between drones cancel out (and one
    packet stamped in the future cannot make a sender look late for good).

Staleness
    `stale(now)` says why this node's view is known to be behind, or None: facts a live peer
    claims that we lack, a receive queue running late, or no peer heard for several
    heartbeats while peers are active. The companion waits for a fresh view before choosing a
    waypoint or reporting an arrival.

Silence and refutation
    Peers last heard more than `silence_timeout` ago (by header sender, any kind) and still
    active in the state are declared dropped: the node issues DROPOUT(peer, peer's current
    version, SILENT), which outranks the peer's status at that version and is replicated like
    any report, so all drones agree. A live drone that finds itself declared silent re-asserts
    its own status with version + 1 (as in SWIM's incarnation numbers).

Per-drone signatures (missions with `[signatures]`, `signatures.py`)
    Facts are signed by their origin and kept with their signature (`FactSignatures`), so
    answers and pushes relay the origin's proof; heartbeats, WANT, POSITION and SILENT verdicts
    are signed by their sender. Verification is one step of `admission.Admission`
    (`_check_signature`), after the cheap checks. A fact packet's envelope is only HMAC'd, so it updates neither the
    sender's sequences nor its liveness; a peer's SILENT verdict is advisory
    (`_verdict_admissible`). The rules, and why: swarm/README.md "Per-drone signatures".

Hostile input
    Nothing received can raise: every datagram is verified (tag, mission, replay, freshness)
    and checked against the mission's drone and waypoint ids before it is applied; rejections
    are counted by reason. Those checks are `admission.Admission`, the one owner the runner's
    listener shares. Status versions are capped (`reports.VERSION_MAX`), so a forged
    status cannot make the victim's next one overflow; and, given the flight's start
    (`flight_start_ms`), bounded by time (`versions.py`): a status or heartbeat claiming a
    version further than any drone can have counted since then is refused as "jump", so no
    single packet uses up a drone's versions. Should a drone's counter ever be used up all the
    same, the node says so (`CannotReport`) instead of raising.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass

from .admission import Admission
from .events import (
    CannotReport,
    Event,
    OperatorOrdered,
    PacketRejected,
    PeerSilent,
    PositionHeard,
    ReportApplied,
    ReservationLost,
    SilenceRefuted,
)
from .packet import Packet, Reason, claimed_sender, encode
from .replay import SequenceSource, sequence_time_ms
from .reports import (
    VERSION_MAX,
    Arrived,
    DropCause,
    Dropout,
    Heading,
    Heartbeat,
    Join,
    Operator,
    Position,
    Report,
    StatusReport,
    Want,
    reading_to_raw,
)
from .signatures import FactSignatures, Signatures, is_fact_signed, is_verdict
from .state import MissionState, StatusKind

__all__ = ["CannotReport", "Event", "NodeConfig", "PacketRejected", "PeerSilent", "ReportApplied",
           "ReservationLost", "SilenceRefuted", "SwarmNode"]



DEFAULT_HEARTBEAT_S = 1.0  # a mission's [swarm] heartbeat_s unless it says otherwise
DEFAULT_SILENCE_TIMEOUT_S = 5.0  # ... and its silence_timeout_s
FIELD_CLOCK_SKEW_S = 120.0  # how far apart companions' clocks may be (GPS time or NTP)


# How long the fastest delivery from a sender is remembered (60-120 s, two buckets). Bounded so
# that one packet stamped in the future (a key holder's, from just inside the clock skew) cannot
# make every later packet from that sender look late, and the view stale, for the rest of the
# flight; long enough that a companion starved for tens of seconds still sees its lag.
OFFSET_MEMORY_MS = 60_000


class _RecentMinimum:
    """The minimum of the values added in the last `memory_ms` to `2 * memory_ms` (two buckets)."""

    def __init__(self, memory_ms: int) -> None:
        self._memory_ms = memory_ms
        self._bucket_start: int | None = None
        self._current: int | None = None
        self._previous: int | None = None

    def add(self, value: int, now_ms: int) -> int:
        age = None if self._bucket_start is None else now_ms - self._bucket_start
        if age is None or age >= self._memory_ms:  # a new bucket; the last one counts if recent
            self._previous = self._current if age is not None and age < 2 * self._memory_ms else None
            self._bucket_start, self._current = now_ms, value
        else:
            assert self._current is not None  # set with _bucket_start
            self._current = min(self._current, value)
        return self._current if self._previous is None else min(self._current, self._previous)


MAX_ORDERS_HEARD = 1024  # operator command copies remembered (for relaying once): a flood cannot grow memory


@dataclass(frozen=True)
class NodeConfig:
    """Protocol timing, in the caller's time unit (seconds in the shells)."""

    heartbeat_interval: float = DEFAULT_HEARTBEAT_S
    silence_timeout: float | None = DEFAULT_SILENCE_TIMEOUT_S
    refute_silence: bool = True
    report_repeats: int = 1  # extra copies of each own report, one per following heartbeat
    orphan_mismatches: int = 3  # heartbeats in a row with a foreign digest before orphans are pushed
    orphan_push_interval: float = 4.0  # at most one orphan push per node per this long
    max_clock_skew_s: float | None = None  # refuse packets made further than this from our clock
    replay_window_s: float = 30.0  # how far out of order a sender's packets may arrive
    stale_lag_s: float = 1.0  # a receive queue later than this makes the view stale
    silent_radio_heartbeats: float = 3.0  # no peer heard for this many heartbeats: stale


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
        members: Collection[int] | None = None,
        waypoints: Collection[int] | None = None,
        wall_offset_s: float = 0.0,
        flight_start_ms: int | None = None,
        signatures: Signatures | None = None,
    ) -> None:
        """`members` / `waypoints`: the mission's drone and waypoint ids (None: any);
        `wall_offset_s`: add to `now` to get the wall-clock seconds that sequence numbers carry;
        `flight_start_ms`: when the flight started on that clock (`flight.flight_started_ms`),
        None for no time bound on versions and no "stamped before the flight" check;
        `signatures`: the flight's per-drone keys, holding this drone's private key (signed
        missions: see "Per-drone signatures" above)."""
        if signatures is not None and not signatures.holds_key_of(drone):
            raise ValueError(f"the private key given to drone {drone} is not the one the mission lists for it")
        self.drone = drone
        self._signatures = signatures
        self._fact_signatures = FactSignatures()
        self.mission = mission
        self.stats: Counter[str] = Counter()
        self.config = config
        self._key = key
        self._sequence = sequence
        self._wall_offset = wall_offset_s
        # What a received datagram must pass (shared with the runner's listener: `admission`).
        self.admission = Admission(mission=mission, key=key, config=config, members=members, waypoints=waypoints,
                                   flight_start_ms=flight_start_ms, signatures=signatures,
                                   known_signatures=self._fact_signatures)
        future_floors = self.admission.restore(peer_sequences or {}, sequence.epoch)
        if future_floors:
            self.stats["future_floors"] += future_floors
        self.state = MissionState()
        # Operator commands heard in this flight: by sequence (each is heard once, relayed once),
        # and the orders themselves, journaled so a restarted companion still obeys them.
        self._orders_heard: set[tuple[int, Operator]] = set()
        self.orders: list[Operator] = []
        for report in reports:  # a journal edited, or written before versions were bounded
            admission = self.admission
            if isinstance(report, Operator):
                if report not in self.orders:
                    self.orders.append(report)
                continue
            if admission.admissible(report, self.drone) is None and admission.jump(report, sequence.epoch) is None:
                self.state.apply(report)
            else:
                self.stats["journal_refused"] += 1
        own = self.state.status(drone)
        self._intent: StatusReport | None = own.to_report(drone) if own is not None else None
        self._lost_notified: int | None = None
        self._outbox: list[bytes] = []
        self._repeats: list[tuple[Report, int]] = []
        self._next_heartbeat: float | None = None
        self._last_heard: dict[int, float] = {}
        self._last_peer_heard = -float("inf")
        self._claims: dict[int, tuple[int, int, int, float]] = {}  # peer -> (version, arrivals, digest, at)
        self._wanted_at: dict[int, float] = {}  # origin -> when we last asked for its facts
        self._relay_due: dict[int, float] = {}  # origin -> when to re-send its facts (answer / relay)
        self._relayed_at: dict[int, float] = {}  # origin -> when its facts were last re-sent by anyone
        self._foreign: dict[int, int] = {}  # peer -> heartbeats in a row with a foreign digest
        self._ahead: dict[int, int] = {}  # peer -> heartbeats in a row claiming less than we hold of it
        self._orphan_due: float | None = None
        self._orphans_heard = False
        self._last_orphan_push = -float("inf")
        self._digest_history: deque[tuple[float, int]] = deque()
        self._fastest: dict[int, _RecentMinimum] = {}  # per sender: its fastest recent delivery
        self.rejections: Counter[str] = self.admission.rejections
        self._lag_s = 0.0
        # a per-drone delay in [0, heartbeat) so that holders do not all answer at once
        self._stagger = (drone * 0.6180339887) % 1.0 * config.heartbeat_interval

    # -- local reports ------------------------------------------------------------------------

    def send_report(self, report: Report, now: float) -> bytes:
        """Apply `report` locally and return it signed, for a caller that sends it itself.

        Unlike `publish`, nothing is queued and the report is not repeated.
        """
        self._local(report, now)
        data = self._encode(report, now)
        assert data is not None  # our own reports we can always sign
        return data

    def publish(self, report: Report, now: float) -> list[Event]:
        """Apply `report` locally and queue it (and its repeats) for broadcast."""
        events = self._local(report, now)
        self._send(report, now)
        if self.config.report_repeats > 0:
            self._repeats.append((report, self.config.report_repeats))
        return events

    def share_position(self, position: Position, now: float) -> None:
        """Queue where our vehicle is (sent once: the next one supersedes it)."""
        self.stats["positions_sent"] += 1
        self._send(position, now)

    def _next_version(self) -> int | None:
        version = self.state.version_of(self.drone) + 1
        return version if version <= VERSION_MAX else None

    def join(self, now: float) -> list[Event]:
        version = self._next_version()
        if version is None:
            return [self._exhausted()]
        return self.publish(Join(self.drone, version), now)

    def head_to(self, waypoint: int, now: float) -> list[Event]:
        """Reserve `waypoint`. Check `state.reservations()` / events: a lower id may win it."""
        version = self._next_version()
        if version is None:
            return [self._exhausted()]
        self._lost_notified = None
        events = self.publish(Heading(self.drone, waypoint, version), now)
        return events + self._check_reservation()

    def arrived(self, waypoint: int, reading: float | None, now: float) -> list[Event]:
        return self.publish(Arrived(self.drone, waypoint, reading_to_raw(reading)), now)

    def drop_out(self, now: float, cause: int = DropCause.LOW_BATTERY) -> list[Event]:
        version = self._next_version()
        if version is None:
            return [self._exhausted()]
        return self.publish(Dropout(self.drone, version, cause), now)

    def _exhausted(self) -> CannotReport:
        self.stats["version_exhausted"] += 1
        return CannotReport(f"status version of drone {self.drone} is at its limit {VERSION_MAX} "
                            "(only a forged report can do that: someone holds the mission key)")

    # -- network input ------------------------------------------------------------------------

    def receive_datagram(self, data: bytes, now: float) -> list[Event]:
        """Feed one received datagram. Invalid ones are counted in `rejections` by reason."""
        return self.receive_datagrams([data], now)

    def receive_datagrams(self, batch: Iterable[bytes], now: float) -> list[Event]:
        """Feed every datagram that arrived since the last call, oldest first.

        Facts are applied in order; of each sender's heartbeats only the newest is read (the
        older ones are superseded), and requests are answered after the facts, from the
        newest view. A companion that fell behind catches up in one pass.
        """
        events: list[Event] = []
        heartbeats: dict[int, tuple[int, Heartbeat]] = {}
        wants: list[tuple[int, Want]] = []
        now_ms = self._now_ms(now)
        newest_lag = 0.0
        for data in batch:
            self.stats["received"] += 1
            if claimed_sender(data) == self.drone:
                self.stats["own_echo"] += 1  # our own broadcast looped back
                continue
            packet = self.admission.admit(data, now_ms)
            if isinstance(packet, Reason):
                events.append(PacketRejected(packet))
                continue
            if self._sender_vouched(packet):
                newest_lag = self._note_arrival(packet, now, now_ms)
            report = packet.report
            if isinstance(report, Heartbeat):
                self.stats["heartbeats"] += 1
                if packet.sender not in heartbeats or heartbeats[packet.sender][0] < packet.seq:
                    heartbeats[packet.sender] = (packet.seq, report)
            elif isinstance(report, Want):
                self.stats["wants_heard"] += 1
                wants.append((packet.sender, report))
            elif isinstance(report, Position):
                self.stats["positions_heard"] += 1
                events.append(PositionHeard(packet.sender, report))
            elif isinstance(report, Operator):
                events += self._receive_order(report, packet.seq, data)
            else:
                events += self._receive_fact(report, packet.sender, now, packet.signature)
        self._lag_s = newest_lag
        for sender, (_, heartbeat) in sorted(heartbeats.items()):
            self._note_heartbeat(sender, heartbeat, now)
        for sender, want in wants:
            self._note_want(sender, want, now)
        return events

    def _receive_order(self, order: Operator, seq: int, data: bytes) -> list[Event]:
        """An operator command: the first copy of each (by sequence) is relayed once, verbatim
        (the operator's signature covers its envelope), so a drone out of the operator's radio
        range hears it from a peer; later copies (the operator's repeats, others' relays) are
        only counted. A new order is an event; the same order sent again is heard, not obeyed twice."""
        heard = (seq, order)
        if heard in self._orders_heard:
            self.stats["orders_repeated"] += 1
            return []
        self.stats["orders_heard"] += 1
        if len(self._orders_heard) < MAX_ORDERS_HEARD:  # beyond it (a key holder's flood): obeyed, not relayed
            self._orders_heard.add(heard)
            self.stats["orders_relayed"] += 1
            self._outbox.append(bytes(data))
        if order in self.orders:
            return []
        self.orders.append(order)
        return [OperatorOrdered(order)]

    def _sender_vouched(self, packet: Packet) -> bool:
        """The packet's sender and sequence are the sender's own (always, without signatures)."""
        return self._signatures is None or not is_fact_signed(packet.kind, packet.report.payload())

    def version_limit(self, now: float) -> int | None:
        """The highest status version this node accepts now (None: only the cap)."""
        return self.admission.version_limit(self._now_ms(now))

    def _note_arrival(self, packet: Packet, now: float, now_ms: int) -> float:
        """Remember the sender as alive; return how late this packet is beyond its fastest."""
        sender = packet.sender
        self._last_heard[sender] = now
        self._last_peer_heard = now
        offset = now_ms - sequence_time_ms(packet.seq)
        fastest = self._fastest.get(sender)
        if fastest is None:
            fastest = self._fastest[sender] = _RecentMinimum(OFFSET_MEMORY_MS)
        best = fastest.add(offset, now_ms)
        return max((offset - best) / 1000.0, 0.0)

    def _receive_fact(self, report: Report, sender: int, now: float, signature: bytes = b"") -> list[Event]:
        if self._signatures is not None:
            if is_verdict(report):
                if not self._verdict_admissible(report, sender, now):
                    self.stats["verdicts_ignored"] += 1
                    return []
            elif not self.state.holds(report):
                events = self._receive_relayable(report, sender, now)
                if self.state.holds(report):
                    self._fact_signatures.keep(report, signature)
                return events
            elif self._fact_signatures.get(report) is None:
                self._fact_signatures.keep(report, signature)  # e.g. a fact restored from the journal
        return self._receive_relayable(report, sender, now)

    def _verdict_admissible(self, report: Report, sender: int, now: float) -> bool:
        """Signed missions: a peer's SILENT verdict about drone D is advisory.

        Applied only where it tells nothing new to the receiver's own judgement: on D itself
        (which refutes it with version + 1, as always) and on a node that has not heard D for
        the silence timeout either (it would declare D silent itself any moment). A node that
        hears D ignores it, so a captured drone cannot retire drones the others hear. Its
        version may not exceed what the receiver knows of D: a verdict says "silent at the
        version I know", never more (so it cannot push D's counter towards its cap)."""
        assert isinstance(report, Dropout)
        drone = report.drone
        if drone == sender or report.version > self.state.version_of(drone):
            return False
        return drone == self.drone or not self._alive(drone, now)

    def _receive_relayable(self, report: Report, sender: int, now: float) -> list[Event]:
        origin = getattr(report, "drone", sender)
        if origin != sender:  # someone re-sent another drone's fact: answers are under way
            self._relayed_at[origin] = now
            self._relay_due.pop(origin, None)
            if self._is_orphan(origin, report, now):
                self._orphans_heard = True
        return self._apply(report, sender, now)

    # -- time ---------------------------------------------------------------------------------

    def tick(self, now: float) -> list[Event]:
        """Heartbeats, silence detection, requests and re-sends. Call often (e.g. 10 Hz)."""
        events: list[Event] = []
        if self._next_heartbeat is None or now >= self._next_heartbeat:
            version, arrivals = self.state.own_summary(self.drone)
            self._send(Heartbeat(version, arrivals, self.state.digest()), now)
            self._next_heartbeat = now + self.config.heartbeat_interval
            self._send_repeats(now)
            self._ask_for_missing(now)
        if self.config.silence_timeout is not None:
            events += self._declare_silent(now)
        for origin, due in sorted(self._relay_due.items()):
            if now >= due:
                del self._relay_due[origin]
                self._resend_facts_of(origin, now)
        if self._orphan_due is not None and now >= self._orphan_due:
            self._orphan_due = None
            if self._orphans_heard:
                self.stats["suppressed_pushes"] += 1  # someone else just pushed them
            else:
                self._push_orphans(now)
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

    def missing_from(self) -> dict[int, tuple[int, int]]:
        """Peers whose last heartbeat claims own facts we lack: peer -> (statuses, arrivals) short."""
        out = {}
        for peer, (version, arrivals, _, _) in self._claims.items():
            have_version, have_arrivals = self.state.own_summary(peer)
            if have_version < version or have_arrivals < arrivals:
                out[peer] = (max(version - have_version, 0), max(arrivals - have_arrivals, 0))
        return out

    def caught_up(self, since: float, now: float) -> bool:
        """After a restart at `since`: has the swarm had time to fill us in, and did it?

        At least two heartbeats have passed; every active peer heard since holds no own fact
        we lack; and our digest equals some peer's, or four heartbeats have passed (time for
        orphan facts to be pushed). Peers not heard at all since are probably gone: silence
        detection deals with them.
        """
        hb = self.config.heartbeat_interval
        if now - since < 2 * hb:
            return False
        missing = self.missing_from()
        heard = [p for p, c in self._claims.items() if c[3] >= since and p != self.drone
                 and p in self.state.active_drones()]
        if any(p in missing for p in heard):
            return False
        ours = self.state.digest()
        return now - since >= 4 * hb or any(self._claims[p][2] == ours for p in heard)

    def in_step_with(self, peers: Iterable[int], since: float) -> bool:
        """Each of `peers` sent, after `since`, a heartbeat whose digest equals our view's now."""
        ours = self.state.digest()
        return all((c := self._claims.get(p)) is not None and c[3] >= since and c[2] == ours for p in peers)

    @property
    def receive_lag_s(self) -> float:
        """How late the newest batch of datagrams was, beyond each sender's fastest delivery."""
        return self._lag_s

    def stale(self, now: float) -> str | None:
        """Why our view is known to be behind the swarm's, or None if nothing says so."""
        missing = {p: m for p, m in self.missing_from().items() if self._alive(p, now)}
        if missing:
            peer, (statuses, arrivals) = min(missing.items())
            return (f"missing {statuses} status(es) and {arrivals} arrival(s) of drone {peer}"
                    + (f" and facts of {len(missing) - 1} more drone(s)" if len(missing) > 1 else ""))
        if self._lag_s > self.config.stale_lag_s:
            return f"receiving {self._lag_s:.1f} s late"
        peers = [d for d in self.state.active_drones() if d != self.drone]
        quiet = now - self._last_peer_heard
        if peers and quiet > self.config.silent_radio_heartbeats * self.config.heartbeat_interval \
                and self._last_peer_heard > -float("inf"):
            return f"no peer heard for {quiet:.1f} s"
        return None

    def peer_sequences(self) -> dict[int, int]:
        """Highest sequence accepted per sender: persist it, pass it back after a restart."""
        return self.admission.guard.senders()

    def peer_sequence(self, sender: int) -> int | None:
        """Highest sequence number accepted from `sender` (None if never heard)."""
        return self.admission.guard.highest(sender)

    @property
    def last_sequence(self) -> int | None:
        """The last sequence number used: persist it as `SequenceSource` floor if clocks are unsure."""
        return self._sequence.last

    # -- internals ----------------------------------------------------------------------------

    def _now_ms(self, now: float) -> int:
        return int((now + self._wall_offset) * 1000)

    def _encode(self, report: Report, now: float) -> bytes | None:
        """The datagram for `report`; None for another drone's fact whose signature we lack
        (signed missions: heard before a restart, from the journal), which we cannot relay."""
        signatures = self._signatures
        if signatures is None:
            seq = self._sequence.next(self._now_ms(now))
            return encode(report, key=self._key, mission=self.mission, sender=self.drone, seq=seq)
        kind, payload = report.kind, report.payload()
        proof: bytes | None
        if not is_fact_signed(kind, payload):
            def proof_of(envelope: bytes) -> bytes:
                return signatures.sign(kind, payload, envelope)
            seq = self._sequence.next(self._now_ms(now))
            return encode(report, key=self._key, mission=self.mission, sender=self.drone, seq=seq,
                          signature=proof_of)
        proof = self._fact_signatures.get(report)
        if proof is None:
            if getattr(report, "drone", None) != self.drone:
                self.stats["unsigned_not_relayed"] += 1
                return None
            proof = signatures.sign(kind, payload)
            self._fact_signatures.keep(report, proof)
        seq = self._sequence.next(self._now_ms(now))
        return encode(report, key=self._key, mission=self.mission, sender=self.drone, seq=seq, signature=proof)

    def _send(self, report: Report, now: float) -> None:
        data = self._encode(report, now)
        if data is not None:
            self._outbox.append(data)

    def _relay(self, fact: Report, now: float) -> None:
        """Re-send a fact we hold (an answer, a push). Signed missions: a SILENT verdict goes
        with the drone's own last signed status before it, so that a node that never heard the
        drone learns the version the verdict is about (and judges the verdict by it)."""
        if self._signatures is not None and is_verdict(fact):
            assert isinstance(fact, Dropout)
            last = self._fact_signatures.status_of(fact.drone)
            if last is not None:
                self._send(last[0], now)
        self._send(fact, now)

    def _alive(self, drone: int, now: float) -> bool:
        """Heard within the silence timeout (or three heartbeats when silence is off)."""
        heard = self._last_heard.get(drone)
        limit = self.config.silence_timeout or 3 * self.config.heartbeat_interval
        return heard is not None and now - heard <= limit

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

    def _send_repeats(self, now: float) -> None:
        """Re-send own recent reports that are still current (fresh sequence numbers)."""
        kept = []
        for report, remaining in self._repeats:
            if self.state.holds(report):
                self._send(report, now)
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

    # -- anti-entropy -------------------------------------------------------------------------

    def _note_heartbeat(self, peer: int, heartbeat: Heartbeat, now: float) -> None:
        """Compare a peer's claim about its own facts, and its digest, with our view."""
        self._claims[peer] = (heartbeat.version, heartbeat.arrivals, heartbeat.digest, now)
        have_version, have_arrivals = self.state.own_summary(peer)
        if have_version < heartbeat.version or have_arrivals < heartbeat.arrivals:
            self._want(peer, now)
            self._foreign.pop(peer, None)
            return
        if have_version > heartbeat.version or have_arrivals > heartbeat.arrivals:
            # It lacks some of its own facts (lost its log, or a key holder forged some). A
            # heartbeat made just before its latest report looks the same, so act on the
            # second one in a row only.
            ahead = self._ahead[peer] = self._ahead.get(peer, 0) + 1
            if ahead >= 2 and peer not in self._relay_due:
                self._relay_due[peer] = now + self._stagger
        else:
            self._ahead.pop(peer, None)
        horizon = now - 2 * self.config.heartbeat_interval
        ours = self.state.digest()
        if heartbeat.digest == ours or any(t >= horizon and d == heartbeat.digest for t, d in self._digest_history):
            self._foreign.pop(peer, None)
            return
        count = self._foreign[peer] = self._foreign.get(peer, 0) + 1
        if count >= self.config.orphan_mismatches and self._orphan_due is None \
                and now - self._last_orphan_push >= self.config.orphan_push_interval:
            self._orphan_due = now + self._stagger
            self._orphans_heard = False

    def _want(self, origin: int, now: float) -> None:
        """Ask for `origin`'s facts, at most once per heartbeat per origin."""
        last = self._wanted_at.get(origin, -float("inf"))
        if now - last < self.config.heartbeat_interval:
            return
        self._wanted_at[origin] = now
        version, arrivals = self.state.own_summary(origin)
        self._send(Want(origin, version, arrivals), now)
        self.stats["wants"] += 1

    def _ask_for_missing(self, now: float) -> None:
        for peer in self.missing_from():
            self._want(peer, now)

    def _note_want(self, sender: int, want: Want, now: float) -> None:
        origin = want.origin
        have_version, have_arrivals = self.state.own_summary(origin)
        if have_version <= want.version and have_arrivals <= want.arrivals:
            return  # nothing to give
        if origin != self.drone and self._alive(origin, now) and (status := self.state.status(origin)) is not None \
                and status.active:
            return  # the origin itself answers
        if origin in self._relay_due:
            return  # an answer is already scheduled; one broadcast serves every asker
        if now - self._relayed_at.get(origin, -float("inf")) < self.config.heartbeat_interval / 2:
            return  # its facts were just re-sent
        delay = 0.0 if origin == self.drone else self._stagger
        self._relay_due[origin] = now + delay

    def _resend_facts_of(self, origin: int, now: float) -> None:
        facts = self.state.facts_of(origin)
        for fact in facts:
            self._relay(fact, now)
        self._relayed_at[origin] = now
        self.stats["answers"] += 1
        self.stats["answered_facts"] += len(facts)

    def _is_orphan(self, origin: int, report: Report, now: float) -> bool:
        status = self.state.status(origin)
        silent_verdict = isinstance(report, Dropout) and report.cause == DropCause.SILENT
        return silent_verdict or not self._alive(origin, now) or (status is not None and not status.active)

    def _orphan_facts(self, now: float) -> list[Report]:
        """Facts nobody alive speaks for: of drones gone or silent, and peers' SILENT verdicts."""
        out: list[Report] = []
        for drone, status in self.state.members().items():
            if drone == self.drone:
                continue
            if not self._alive(drone, now) or not status.active:
                out.extend(self.state.facts_of(drone))
            elif status.kind is StatusKind.DROPPED:
                out.append(status.to_report(drone))
        return out

    def _push_orphans(self, now: float) -> None:
        self._last_orphan_push = now
        facts = self._orphan_facts(now)
        if facts:
            for fact in facts:
                self._relay(fact, now)
            self.stats["pushes"] += 1
            self.stats["pushed_facts"] += len(facts)

    # -- membership ---------------------------------------------------------------------------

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
        if version > VERSION_MAX:
            return [self._exhausted()]
        if isinstance(intent, Heading) and not self.state.is_visited(intent.waypoint):
            report: StatusReport = Heading(self.drone, intent.waypoint, version)
        else:
            report = Join(self.drone, version)
        self._intent = report
        self.state.apply(report)
        self._remember_digest(now)
        self._send(report, now)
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
            self._send(report, now)
            events.append(PeerSilent(drone))
        return events
