"""Sequence numbers across restarts and the sliding replay window."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from swarmot.swarm import Arrived, PacketError, Reason, ReplayGuard, SequenceSource, decode, encode
from swarmot.swarm.replay import COUNTER_BITS, sequence_time_ms

from .swarm_strategies import KEY, MISSION


def test_sequence_is_strictly_increasing_and_carries_the_send_time():
    source = SequenceSource(boot_ms=5)
    seqs = [source.next(now_ms) for now_ms in (5, 5, 4, 9, 9, 2)]  # the clock may stall or step back
    assert seqs == sorted(set(seqs))
    assert [sequence_time_ms(s) for s in seqs] == [5, 5, 5, 9, 9, 9]
    assert source.epoch == 9


def test_a_full_millisecond_spills_into_the_next():
    source = SequenceSource(boot_ms=5)
    seqs = [source.next(5) for _ in range((1 << COUNTER_BITS) + 2)]
    assert seqs[-1] > seqs[-2] and sequence_time_ms(seqs[-1]) == 6


def test_an_exhausted_sequence_space_is_an_overflow_error_not_a_wrap():
    source = SequenceSource(boot_ms=0, floor=2**64 - 2)
    assert source.next() == 2**64 - 1
    with pytest.raises(OverflowError):
        source.next()


def test_restarted_companion_is_accepted_and_never_reuses_a_sequence():
    """SIGKILL mid-mission, restart a few ms later: fresh packets pass, old ones stay rejected."""
    guard = ReplayGuard()
    before = SequenceSource(boot_ms=1_765_000_000_000)
    old = [encode(Arrived(1, w, 0), key=KEY, mission=MISSION, sender=1, seq=before.next()) for w in range(300)]
    for data in old:
        decode(data, KEY, replay=guard)
    after = SequenceSource(boot_ms=1_765_000_000_004)  # new process, counter back at 0
    fresh = encode(Arrived(1, 999, 0), key=KEY, mission=MISSION, sender=1, seq=after.next())
    assert decode(fresh, KEY, replay=guard).report.waypoint == 999
    assert after.last > before.last
    with pytest.raises(PacketError) as info:
        decode(old[-1], KEY, replay=guard)
    assert info.value.reason in (Reason.REPLAY, Reason.STALE)


def test_clock_stepped_back_is_covered_by_the_persisted_floor():
    before = SequenceSource(boot_ms=2_000_000)
    last = [before.next() for _ in range(10)][-1]
    after = SequenceSource(boot_ms=1_000, floor=last)  # clock went back
    assert after.next() > last


@given(st.lists(st.integers(0, 600).map(lambda ms: ms << COUNTER_BITS), min_size=1, max_size=200))
def test_guard_accepts_each_sequence_at_most_once(seqs):
    guard = ReplayGuard(window_ms=64)
    accepted = []
    for seq in seqs:
        if guard.check(7, seq) is None:
            guard.accept(7, seq)
            accepted.append(seq)
    assert len(accepted) == len(set(accepted))
    assert guard.highest(7) == max(seqs)
    # the highest sequence always gets through
    assert max(seqs) in accepted


def test_senders_have_independent_windows():
    guard = ReplayGuard()
    guard.accept(1, 100)
    assert guard.check(2, 100) is None
    assert guard.check(1, 100) == "replay"
    assert guard.check(1, 101) is None


def test_unknown_floor_is_accepted():
    assert SequenceSource(7, floor=None).epoch == SequenceSource(7).epoch == 7
