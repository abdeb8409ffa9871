"""Sequence numbers that carry their send time, and the receiver-side guard against replays.

Sender side (`SequenceSource`)
    ``seq = (t_ms << COUNTER_BITS) | counter`` as an unsigned 64-bit number, ``COUNTER_BITS =
    20``, where ``t_ms`` is the sender's clock in milliseconds when the packet was made
    (`next(now_ms)`). Each number is at least one above the previous one, so numbers never
    repeat and never go back, even if the clock does; a companion restarted after a SIGKILL
    starts above everything it sent before as long as its clock moved on (pass the last
    sequence it logged as ``floor`` if the clock is unsure). 44 bits of milliseconds last
    until the year 2527.

    Because every packet says when it was made, a receiver can tell how old it is: the swarm
    measures report latency on the wire, a companion starved of CPU knows its queue is stale,
    and packets from the far past or the far future are refused (below).

Receiver side (`ReplayGuard`)
    Per sender, the highest sequence accepted and the set of sequences accepted within the last
    `window_ms` below it. A sequence above the highest is accepted; one within the window is
    accepted once ("replay" the second time), so reordering by up to `window_ms` is harmless;
    one below the window is "stale". With the receiver's clock the window ends at the earlier
    of the highest sequence's time and the receiver's now: a key holder who gets one sequence
    accepted from just inside the skew (say 2 minutes ahead) cannot make the real sender's
    packets, made now, look stale. With the receiver's clock (`now_ms`) and a `skew_ms`
    bound, a packet made more than `skew_ms` in the future is "future" (an insider's sequence
    of 2**64 - 1 would otherwise mute that sender for good) and one made more than `skew_ms`
    in the past is "stale" even from a sender never heard before (a capture from an earlier
    flight). The guard is only updated for packets whose tag verified, so forgeries cannot
    poison it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

COUNTER_BITS = 20
COUNTER_MASK = (1 << COUNTER_BITS) - 1
SEQ_MAX = 2**64 - 1
WINDOW_MS = 30_000


def sequence_time_ms(seq: int) -> int:
    """When the packet with sequence `seq` was made (sender's clock, ms)."""
    return seq >> COUNTER_BITS


class SequenceSource:
    """Hands out strictly increasing 64-bit sequence numbers stamped with the send time."""

    def __init__(self, boot_ms: int, floor: int | None = None) -> None:
        """`boot_ms`: the clock now; `floor`: the last sequence a previous boot used, if known."""
        start = max(int(boot_ms), 0) << COUNTER_BITS
        if floor and 0 < floor < SEQ_MAX:
            start = max(start, floor + 1)
        self._next = min(start, SEQ_MAX)
        self.last: int | None = None

    @property
    def epoch(self) -> int:
        """The millisecond the next sequence number will at least carry."""
        return self._next >> COUNTER_BITS

    def next(self, now_ms: int | None = None) -> int:
        """The next sequence number, stamped `now_ms` unless that would not be above the last.

        Raises OverflowError only when all 2**64 numbers are used up, which a valid clock
        cannot reach before the year 2527.
        """
        seq = self._next
        if now_ms is not None and now_ms > 0:
            seq = max(seq, min(int(now_ms), SEQ_MAX >> COUNTER_BITS) << COUNTER_BITS)
        if seq > SEQ_MAX or (self.last is not None and seq <= self.last):
            raise OverflowError("sequence space exhausted")
        self._next = seq + 1
        self.last = seq
        return seq


@dataclass
class _Window:
    highest: int
    recent: set[int] = field(default_factory=set)  # accepted sequences within the window below highest
    floor: int = -1  # everything up to here counts as used (seeded after a restart)
    prune_at: int = 64  # prune `recent` when it grows past this (then to twice what is left)


@dataclass
class ReplayGuard:
    """Per-sender replay detection by send time. `check` records only the receiver's clock (the
    window ends at the earlier of it and the highest sequence); `accept` records the sequence.
    With `skew_ms`, give `check` the clock every time: a window pruned without it (by the
    highest sequence alone) and judged later with it (earlier) would let a pruned one through."""

    window_ms: int = WINDOW_MS
    skew_ms: int | None = None  # None: do not judge packets by the receiver's clock
    _senders: dict[int, _Window] = field(default_factory=dict)
    _now_ms: int | None = None  # the receiver's clock at the last check that gave one

    def _horizon_ms(self, highest: int) -> int:
        """Sequences made before this are stale (their records may have been pruned)."""
        newest = sequence_time_ms(highest)
        if self._now_ms is not None and self.skew_ms is not None:
            newest = min(newest, self._now_ms)
        return newest - self.window_ms

    def check(self, sender: int, seq: int, now_ms: int | None = None) -> str | None:
        """None if (sender, seq) is fresh, else the reason: "replay", "stale" or "future"."""
        if now_ms is not None and self.skew_ms is not None:
            self._now_ms = max(now_ms, self._now_ms or now_ms)
            made = sequence_time_ms(seq)
            if made > now_ms + self.skew_ms:
                return "future"
            if made < now_ms - self.skew_ms:
                return "stale"
        state = self._senders.get(sender)
        if state is None:
            return None
        if seq <= state.floor:
            return "replay"
        if seq > state.highest:
            return None
        if sequence_time_ms(seq) < self._horizon_ms(state.highest):
            return "stale"
        return "replay" if seq in state.recent or seq == state.highest else None

    def accept(self, sender: int, seq: int) -> None:
        """Record (sender, seq) as used. Call only after `check` returned None."""
        state = self._senders.get(sender)
        if state is None:
            self._senders[sender] = _Window(seq)
            return
        if seq > state.highest:
            state.recent.add(state.highest)
            state.highest = seq
            if len(state.recent) > state.prune_at:  # amortised: each entry is looked at O(1) times
                horizon = self._horizon_ms(seq) << COUNTER_BITS
                state.recent = {s for s in state.recent if s >= horizon}
                state.prune_at = max(64, 2 * len(state.recent))
        else:
            state.recent.add(seq)

    def floor(self, sender: int, seq: int) -> None:
        """Treat every sequence up to `seq` from `sender` as used (seeding after a restart)."""
        state = self._senders.get(sender)
        if state is None:
            self._senders[sender] = _Window(seq, floor=seq)
        else:
            state.floor = max(state.floor, seq)
            if seq > state.highest:
                state.recent.add(state.highest)
                state.highest = seq

    def senders(self) -> dict[int, int]:
        """sender -> highest sequence accepted, for persisting across a restart."""
        return {s: w.highest for s, w in sorted(self._senders.items())}

    def highest(self, sender: int) -> int | None:
        state = self._senders.get(sender)
        return None if state is None else state.highest
