"""Admission of a datagram (pure): the one place that decides whether a received datagram is a
packet of this flight that the mission can contain, and if not, why.

Every receiver on the swarm channel uses it: each companion's `SwarmNode` and the runner's
passive listener (`swarmot.runner.observer.SwarmObserver`), so the listener refuses exactly what
the companions refuse and a flood of reports for waypoints 0, 13, 99 or 2**31 - 1 becomes a
count of rejections there too, not visits. The checks, in order:

1. `decode`: size, magic, version, kind, tag (the flight's key), mission id, payload;
2. sender: a drone of the mission;
3. content: the drone a report is about, and its waypoint, exist in the mission;
4. status versions: given the flight's start, none further than a drone can have counted since
   ("jump", `versions.py`), so one packet cannot use up a drone's versions;
5. signature (missions with `[signatures]`, `signatures.py`): a fact signed by its origin,
   anything else by its sender ("signature"); the one verify of the receive path, after the
   cheap checks (~100 µs), skipped for a fact whose signature was verified before (same bytes);
6. freshness: nothing made before the flight began ("stale": a capture of an earlier flight under
   a reused id), the sender's sequence window, and (with `max_clock_skew_s`) the clock skew. On
   signed missions a fact packet's envelope (sender, sequence) is vouched for by the flight HMAC
   only, which every member holds: its sequence is not recorded as the named sender's (only the
   clock applies), or a captured drone could take a peer's sequence numbers by relaying any old
   fact under its name. The fact itself is signed and idempotent.

7. operator commands (OPERATOR, `reports.Operator`): only from the reserved sender
   `OPERATOR_SENDER`, which sends nothing else ("operator"); on signed missions signed by the
   mission's operator key; fresh by the flight's start and the clock skew (`_check_operator`).

A sequence is recorded as used only once everything else passed: a key holder's packet that is
refused (a non-member, a drone or waypoint the mission has not) must not use up a real sender's
sequence numbers, which are predictable, `(t_ms << 20) | 0`, and would then be refused as
replays. Every check of what a received packet may claim belongs here, so both receivers apply it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Collection, Mapping
from typing import Protocol

from .packet import Packet, PacketError, Reason, decode
from .replay import COUNTER_BITS, COUNTER_MASK, ReplayGuard, sequence_time_ms
from .reports import (
    OPERATOR_SENDER,
    OPERATOR_TARGET_ALL,
    Dropout,
    Heading,
    Heartbeat,
    Join,
    Kind,
    Operator,
    Report,
    Want,
)
from .signatures import FactSignatures, Signatures, is_fact_signed, verify_packet
from .versions import version_limit


class AdmissionConfig(Protocol):
    """What admission reads of a node's config (`node.NodeConfig` has it)."""

    @property
    def max_clock_skew_s(self) -> float | None: ...

    @property
    def replay_window_s(self) -> float: ...


class Admission:
    """The checks a datagram passes before anything in it is believed; refusals counted by reason."""

    def __init__(self, *, mission: int, key: bytes, config: AdmissionConfig,
                 members: Collection[int] | None = None, waypoints: Collection[int] | None = None,
                 flight_start_ms: int | None = None, signatures: Signatures | None = None,
                 known_signatures: FactSignatures | None = None) -> None:
        """`members` / `waypoints`: the mission's drone and waypoint ids (None: any);
        `flight_start_ms`: when the flight started (`flight.flight_started_ms`; None: versions are
        bounded by the cap only and packets of any age within the skew are fresh);
        `signatures`: a signed mission's keys (None: HMAC only); `known_signatures`: the node's
        store of verified fact signatures, so repeats and relays are not verified again."""
        self.signatures = signatures
        self._known = known_signatures
        self.stats: Counter[str] = Counter()
        self.mission = mission
        self.config = config
        self._key = key
        self.members = frozenset(members) if members is not None else None
        self.waypoints = frozenset(waypoints) if waypoints is not None else None
        self._skew_ms = None if config.max_clock_skew_s is None else int(config.max_clock_skew_s * 1000)
        self.flight_start_ms = flight_start_ms
        self.guard = ReplayGuard(window_ms=int(config.replay_window_s * 1000), skew_ms=self._skew_ms)
        self.rejections: Counter[str] = Counter()

    def restore(self, peer_sequences: Mapping[int, int], epoch_ms: int) -> int:
        """After a restart, what peers sent before it stays used: a capture can't be replayed.

        A journaled sequence from the future (a key holder's packet from just inside the skew,
        or from beyond it before that was refused) would mute its sender until our clock got
        there: the floor stops at our own clock (`epoch_ms`), and one from beyond the skew is
        left out. Returns how many were left out. (A peer whose clock runs ahead may then have
        its packets of the last moments before our restart replayed to us once: facts are
        idempotent.)
        """
        now_seq = (epoch_ms << COUNTER_BITS) | COUNTER_MASK
        latest = None if self._skew_ms is None else (epoch_ms + self._skew_ms) << COUNTER_BITS
        left_out = 0
        for sender, seq in peer_sequences.items():
            if latest is not None and seq > latest:
                left_out += 1
                continue
            self.guard.floor(sender, seq if self._skew_ms is None else min(seq, now_seq))
        return left_out

    def admit(self, data: bytes, now_ms: int) -> Packet | Reason:
        """The packet if it is genuine, fresh and admissible, else why not (and counted)."""
        verdict = self._check(data, now_ms)
        if isinstance(verdict, Reason):
            self.rejections[verdict.value] += 1
        return verdict

    def _check(self, data: bytes, now_ms: int) -> Packet | Reason:
        try:
            packet = decode(data, self._key, mission=self.mission, signed=self.signatures is not None)
        except PacketError as exc:
            return exc.reason
        if (packet.kind == Kind.OPERATOR) != (packet.sender == OPERATOR_SENDER):
            return Reason.OPERATOR  # only the operator's id commands, and it does nothing else
        if packet.kind == Kind.OPERATOR:
            return self._check_operator(packet, now_ms)
        if self.members is not None and packet.sender not in self.members:
            return Reason.SENDER
        problem = self.admissible(packet.report, packet.sender) or self.jump(packet.report, now_ms)
        if problem is not None:
            return problem
        if self.signatures is not None and not self._check_signature(packet):
            return Reason.SIGNATURE
        start = self.flight_start_ms
        if start is not None and sequence_time_ms(packet.seq) < start - (self._skew_ms or 0):
            return Reason.STALE  # made before this flight began: a capture of an earlier one
        if self.signatures is not None and is_fact_signed(packet.kind, packet.report.payload()):
            return self._check_fact_time(packet, now_ms)
        verdict = self.guard.check(packet.sender, packet.seq,
                                   now_ms if self.config.max_clock_skew_s is not None else None)
        if verdict is not None:
            return Reason(verdict)
        self.guard.accept(packet.sender, packet.seq)
        return packet

    def _check_operator(self, packet: Packet, now_ms: int) -> Packet | Reason:
        """An operator command (7 in the module docstring): the flight key, and on signed missions
        the operator's own signature over the whole envelope (a drone's key cannot make it); made
        in this flight (not before it began) and within the clock skew. Its sequence is not
        recorded: the same command arrives again relayed by every drone (same bytes), and
        every command is idempotent, so a copy within the flight only repeats an order already
        obeyed (the node hears each command once, by its sequence)."""
        target = packet.report.target if isinstance(packet.report, Operator) else 0
        if target != OPERATOR_TARGET_ALL and self.members is not None and target not in self.members:
            return Reason.DRONE
        if self.signatures is not None and not verify_packet(self.signatures, packet):
            return Reason.SIGNATURE
        start = self.flight_start_ms
        if start is not None and sequence_time_ms(packet.seq) < start - (self._skew_ms or 0):
            return Reason.STALE
        return self._check_fact_time(packet, now_ms)

    def _check_signature(self, packet: Packet) -> bool:
        """Signed missions: the flight HMAC says "someone of this flight", this says "this drone"."""
        assert self.signatures is not None
        known = self._known
        if known is not None and packet.signature and known.get(packet.report) == packet.signature:
            self.stats["signatures_known"] += 1  # a repeat or relay of a fact verified before: same bytes
            return True
        return verify_packet(self.signatures, packet)

    def _check_fact_time(self, packet: Packet, now_ms: int) -> Packet | Reason:
        """A signed fact's envelope: the clock check only (see the module docstring, 6)."""
        skew = self._skew_ms
        if skew is not None:
            made = sequence_time_ms(packet.seq)
            if made > now_ms + skew:
                return Reason.FUTURE
            if made < now_ms - skew:
                return Reason.STALE
        return packet

    def admissible(self, report: Report, sender: int) -> Reason | None:
        """Why the mission cannot contain `report` (a drone or waypoint it does not have)."""
        drone = report.origin if isinstance(report, Want) else getattr(report, "drone", sender)
        if self.members is not None and drone not in self.members:
            return Reason.DRONE
        waypoint = getattr(report, "waypoint", None)
        if waypoint is not None and self.waypoints is not None and waypoint not in self.waypoints:
            return Reason.WAYPOINT
        return None

    def jump(self, report: Report, now_ms: int) -> Reason | None:
        """JUMP if `report` claims a status version no drone can have counted to by `now_ms`."""
        limit = self.version_limit(now_ms)
        if limit is None or not isinstance(report, (Join, Heading, Dropout, Heartbeat)):
            return None
        return Reason.JUMP if report.version > limit else None

    def version_limit(self, now_ms: int) -> int | None:
        """The highest status version admitted now (None: only the cap, no flight start known)."""
        if self.flight_start_ms is None:
            return None
        return version_limit(now_ms, self.flight_start_ms, self._skew_ms or 0)
