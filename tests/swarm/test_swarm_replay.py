"""Sequence numbers across restarts and the sliding replay window."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from swarmot.swarm import Arrived, PacketError, Reason, ReplayGuard, SequenceSource, decode, encode
from swarmot.swarm.replay import COUNTER_BITS
from swarm_strategies import KEY, MISSION

import pytest


def test_sequence_is_strictly_increasing_across_counter_rollover():
    source = SequenceSource(boot_ms=5)
    source._counter = (1 << COUNTER_BITS) - 2
    seqs = [source.next() for _ in range(4)]
    assert seqs == sorted(set(seqs))
    assert source.epoch == 6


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


@given(st.lists(st.integers(0, 600), min_size=1, max_size=200))
def test_guard_accepts_each_sequence_at_most_once(seqs):
    guard = ReplayGuard(window=64)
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
