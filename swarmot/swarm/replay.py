"""Sequence numbers that survive a SIGKILL, and the receiver-side guard against replays.

Sender side (`SequenceSource`)
    ``seq = (epoch << COUNTER_BITS) | counter`` as an unsigned 64-bit number, with
    ``COUNTER_BITS = 20``. The epoch is the wall-clock time in milliseconds when the companion
    started (44 bits last until the year 2527). A companion that is killed and restarted picks a
    new epoch that is later than the old one, so its first fresh packet is numerically above
    everything it sent before: peers accept it (no false "replay") and no sequence number is
    ever reused. If the counter is exhausted (2**20 packets in one epoch) the epoch simply moves
    on by one; that can only push the epoch ahead of the clock by 1 ms per million packets.
    Companions without a trustworthy clock (no RTC, clock stepped back) should persist the last
    sequence they used and pass it as ``floor``: the epoch is then at least one above it.

Receiver side (`ReplayGuard`)
    Per sender, the highest sequence seen plus a `WINDOW`-bit bitmap of the ones just below it,
    as in IPsec/DTLS. A sequence above the highest is accepted and slides the window; one inside
    the window is accepted once ("replay" the second time); one below the window is "stale".
    The guard is only updated for packets whose tag verified, so forgeries cannot poison it.
    After the *receiver* restarts its guard is empty and an old packet could be accepted once;
    that is harmless because every report is an idempotent, versioned fact (`state.py`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

COUNTER_BITS = 20
COUNTER_MASK = (1 << COUNTER_BITS) - 1
SEQ_MAX = 2**64 - 1
WINDOW = 256


class SequenceSource:
    """Hands out strictly increasing 64-bit sequence numbers for one companion boot."""

    def __init__(self, boot_ms: int, floor: int | None = None) -> None:
        """`floor`: the last sequence a previous boot used, if known (None / 0: unknown)."""
        self._epoch = max(int(boot_ms), (floor >> COUNTER_BITS) + 1 if floor else 0)
        self._counter = 0
        self.last: int | None = None

    @property
    def epoch(self) -> int:
        return self._epoch

    def next(self) -> int:
        """The next sequence number (never repeats, always larger than the previous one)."""
        if self._counter > COUNTER_MASK:
            self._epoch += 1
            self._counter = 0
        seq = (self._epoch << COUNTER_BITS) | self._counter
        if seq > SEQ_MAX:
            raise OverflowError("sequence space exhausted")
        self._counter += 1
        self.last = seq
        return seq


@dataclass
class _Window:
    highest: int
    seen: int = 1  # bit i set: sequence (highest - i) was accepted


@dataclass
class ReplayGuard:
    """Per-sender sliding-window replay detection. `check` is pure; `accept` records."""

    window: int = WINDOW
    _senders: dict[int, _Window] = field(default_factory=dict)

    def check(self, sender: int, seq: int) -> str | None:
        """None if (sender, seq) is fresh, else the reason: "replay" or "stale"."""
        state = self._senders.get(sender)
        if state is None or seq > state.highest:
            return None
        offset = state.highest - seq
        if offset >= self.window:
            return "stale"
        return "replay" if state.seen >> offset & 1 else None

    def accept(self, sender: int, seq: int) -> None:
        """Record (sender, seq) as used. Call only after `check` returned None."""
        state = self._senders.get(sender)
        if state is None:
            self._senders[sender] = _Window(seq)
        elif seq > state.highest:
            shift = seq - state.highest
            state.seen = ((state.seen << shift) | 1) & ((1 << self.window) - 1) if shift < self.window else 1
            state.highest = seq
        else:
            state.seen |= 1 << (state.highest - seq)

    def floor(self, sender: int, seq: int) -> None:
        """Treat every sequence up to `seq` from `sender` as used (seeding after a restart)."""
        state = self._senders.get(sender)
        if state is None or seq >= state.highest:
            self._senders[sender] = _Window(seq, (1 << self.window) - 1)

    def senders(self) -> dict[int, int]:
        """sender -> highest sequence accepted, for persisting across a restart."""
        return {s: w.highest for s, w in sorted(self._senders.items())}

    def highest(self, sender: int) -> int | None:
        state = self._senders.get(sender)
        return None if state is None else state.highest
