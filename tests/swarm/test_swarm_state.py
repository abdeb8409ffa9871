"""Replicated mission state: idempotent, order-independent, with a deterministic conflict rule."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.swarm import NO_READING, Arrived, DropCause, Dropout, Heading, Heartbeat, Join, MissionState
from swarmot.swarm.state import StatusKind

from ..hypothesis_profiles import examples

small_drone = st.integers(1, 5)
small_wp = st.integers(0, 8)
small_version = st.integers(0, 6)
small_reports = st.one_of(
    st.builds(Arrived, small_drone, small_wp, st.sampled_from([NO_READING, 0, 1000, 2500])),
    st.builds(Heading, small_drone, small_wp, small_version),
    st.builds(Dropout, small_drone, small_version, st.sampled_from([0, 1, 4])),
    st.builds(Join, small_drone, small_version),
)


@settings(max_examples=examples(300))
@given(st.lists(small_reports, max_size=40), st.randoms(use_true_random=False))
def test_any_order_with_duplicates_gives_an_equal_state(reports, rnd):
    shuffled = reports + rnd.sample(reports, k=len(reports) // 2)
    rnd.shuffle(shuffled)
    a, b = MissionState.from_reports(reports), MissionState.from_reports(shuffled)
    assert a == b
    assert a.digest() == b.digest() and a.weight() == b.weight()
    assert a.reservations() == b.reservations() and a.readings() == b.readings()
    assert a.snapshot() == b.snapshot()


@given(st.lists(small_reports, max_size=40))
def test_applying_twice_changes_nothing_and_facts_rebuild_the_state(reports):
    state = MissionState.from_reports(reports)
    before = state.snapshot()
    assert not any(state.apply(r) for r in reports)
    assert state.snapshot() == before
    assert MissionState.from_reports(state.facts()) == state
    assert state.fact_count() == len(state.facts())


@given(st.lists(small_reports, max_size=30))
def test_visited_only_grows_and_weight_never_decreases(reports):
    state = MissionState()
    visited, weight = frozenset(), 0
    for report in reports:
        state.apply(report)
        assert visited <= state.visited()
        assert state.weight() >= weight
        visited, weight = state.visited(), state.weight()


@given(st.lists(small_reports, max_size=25), st.lists(small_reports, max_size=25))
def test_merge_is_commutative_and_contains_both(left, right):
    a, b = MissionState.from_reports(left), MissionState.from_reports(right)
    ab, ba = a.copy(), b.copy()
    ab.merge(b)
    ba.merge(a)
    assert ab == ba == MissionState.from_reports(left + right)
    assert ab.weight() >= max(a.weight(), b.weight())


@given(st.lists(small_reports, max_size=40))
def test_derived_views_respect_the_mission_rules(reports):
    state = MissionState.from_reports(reports)
    reservations = state.reservations()
    assert len(set(reservations.values())) == len(reservations)  # one drone per waypoint
    for drone, waypoint in reservations.items():
        assert not state.is_visited(waypoint)
        assert state.status(drone).active
        assert drone == min(d for d, w in state.claims().items() if w == waypoint)
    for drone in state.dropped_drones():
        assert drone not in state.claims()


def test_conflict_lowest_drone_id_wins():
    state = MissionState.from_reports([Join(1, 1), Join(2, 1), Heading(2, 5, 2), Heading(1, 5, 2)])
    assert state.reservations() == {1: 5}
    assert state.conflicts() == {5: (1, 2)}
    assert state.reservation_holder(5) == 1
    state.apply(Heading(1, 6, 3))  # the winner re-plans elsewhere: the loser now holds 5
    assert state.reservations() == {1: 6, 2: 5}


def test_visited_waypoint_cannot_be_reserved():
    state = MissionState.from_reports([Heading(1, 3, 1), Arrived(2, 3, 500)])
    assert state.claims() == {} and state.reservations() == {}
    assert state.free_waypoints(range(5)) == (0, 1, 2, 4)
    state.apply(Heading(4, 3, 1))
    assert state.reservations() == {}


def test_dropout_releases_and_join_after_dropout_readmits_without_reservation():
    state = MissionState.from_reports([Join(1, 1), Heading(1, 4, 2)])
    assert state.reservations() == {1: 4}
    state.apply(Dropout(1, 3, DropCause.LOW_BATTERY))
    assert state.reservations() == {} and state.dropped_drones() == (1,)
    assert state.free_waypoints([4]) == (4,)
    state.apply(Join(1, 4))
    assert state.active_drones() == (1,) and state.reservations() == {}
    state.apply(Heading(1, 2, 3))  # a stale heading from before the drop-out changes nothing
    assert state.reservations() == {} and state.version_of(1) == 4


def test_same_version_dropout_outranks_status_so_peers_can_declare_silence():
    state = MissionState.from_reports([Heading(3, 1, 7), Dropout(3, 7, DropCause.SILENT)])
    assert state.status(3).kind is StatusKind.DROPPED
    state.apply(Heading(3, 1, 8))  # the drone refutes with a higher version
    assert state.reservations() == {3: 1}


def test_readings_are_deterministic_and_real_readings_beat_no_reading():
    state = MissionState.from_reports(
        [Arrived(2, 5, NO_READING), Arrived(1, 9, 1250), Arrived(3, 5, 700), Arrived(2, 5, 300),
         Arrived(4, 6, NO_READING)]
    )
    assert list(state.readings()) == [5, 6, 9]
    assert state.readings() == {5: 0.7, 6: None, 9: 1.25}
    assert state.arrivals()[5] == {2: 300, 3: 700}


def test_heartbeats_are_not_facts():
    state = MissionState()
    assert not state.apply(Heartbeat(1, 2, 3))
    assert state == MissionState() and state.fact_count() == 0


def test_equality_is_semantic():
    assert MissionState.from_reports([Join(1, 1), Join(1, 2)]) == MissionState.from_reports([Join(1, 2)])
    assert MissionState.from_reports([Join(1, 1)]) != MissionState.from_reports([Join(1, 2)])
    assert MissionState() != object()


def test_anchors_give_each_active_drone_its_reference_waypoint():
    state = MissionState.from_reports(
        [Join(1, 1), Heading(2, 4, 1), Arrived(2, 4, 0), Heading(3, 5, 1), Dropout(4, 1)]
    )
    # 1 has not flown yet, 2 hovers at visited 4, 3 flies to 5, 4 dropped out
    assert state.anchors() == {1: None, 2: 4, 3: 5}
