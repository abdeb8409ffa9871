"""Who gives way to whom, and how (the pure rules of `companion/separation.py`)."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from swarmot.companion.separation import (
    Manoeuvre,
    OwnState,
    SeparationRules,
    Track,
    Traffic,
    choose,
    clearances,
    column_clear,
    outranks,
    predict_own,
)
from swarmot.swarm import Motion, Position, PositionHeard, SequenceSource, SwarmNode
from swarmot.swarm.reports import Kind, report_from_payload

RULES = SeparationRules(separation_m=5.0)
LAYER, BAND = 25.0, 31.0
OPTIONS = [Manoeuvre(True, LAYER), Manoeuvre(True, BAND), Manoeuvre(False, LAYER), Manoeuvre(False, BAND)]


def track(drone, pos, vel=(0.0, 0.0, 0.0), motion=Motion.CRUISE, cruise=LAYER, heard=0.0):
    return Track(drone, pos, vel, motion, heard, cruise)


def test_head_on_in_one_layer_the_higher_id_passes_over():
    a = OwnState(1, (0.0, 0.0, LAYER), (0.0, 8.0, 0.0), 8.0)
    b = OwnState(2, (0.0, 80.0, LAYER), (0.0, -8.0, 0.0), 8.0)
    seen_by_a = track(2, b.position, b.velocity)
    seen_by_b = track(1, a.position, a.velocity)
    assert choose(a, (0.0, 200.0), OPTIONS, [seen_by_a], 0.0, RULES) == Manoeuvre(True, LAYER)
    chosen = choose(b, (0.0, -200.0), OPTIONS, [seen_by_b], 0.0, RULES)
    assert (chosen.go, chosen.altitude_m) == (True, BAND) and chosen.reason == "drone 1"


def test_a_hovering_drone_is_flown_over_whatever_its_id():
    cruiser = OwnState(1, (0.0, 0.0, LAYER), (0.0, 8.0, 0.0), 8.0)
    dwelling = track(9, (0.0, 40.0, LAYER), motion=Motion.HOVER)
    chosen = choose(cruiser, (0.0, 100.0), OPTIONS, [dwelling], 0.0, RULES)
    assert (chosen.go, chosen.altitude_m) == (True, BAND)


def test_a_climbing_drone_is_waited_for():
    # we have just reached our layer; a neighbour 12 m away climbs through it to its own higher one
    own = OwnState(5, (0.0, 0.0, LAYER), (0.0, 0.0, 0.0), 8.0)
    climber = track(1, (12.0, 0.0, 20.0), (0.0, 0.0, 3.0), Motion.CLIMB, cruise=61.0)
    chosen = choose(own, (200.0, 0.0), OPTIONS, [climber], 0.0, RULES)
    assert not chosen.go
    assert outranks(climber, Motion.HOVER, 5)  # climbing beats hovering


def test_a_drone_its_autopilot_flies_home_is_given_way_by_everyone():
    # its companion fell back to the autopilot's own return: it will not turn for anyone, so even
    # drone 1, which every cruising drone gives way to, and a dwelling drone give way to it
    returning = track(9, (0.0, 40.0, LAYER), (0.0, -8.0, 0.0), Motion.AUTOPILOT)
    for motion in (Motion.CRUISE, Motion.HOLD, Motion.HOVER):
        assert outranks(returning, motion, 1)
    own = OwnState(1, (0.0, 0.0, LAYER), (0.0, 8.0, 0.0), 8.0)
    chosen = choose(own, (0.0, 200.0), OPTIONS, [returning], 0.0, RULES)
    assert (chosen.go, chosen.altitude_m) != (True, LAYER) and chosen.reason == "drone 9"


def test_sped_up_rules_brake_as_the_sped_up_simulator_does():
    # --speed-up 4: the simulator flies 24 m/s and brakes at 12 m/s2, stopping in 24 m; unscaled
    # rules predicted 3 m/s2 (96 m), found no hold clear and flew on over a landing neighbour
    fast = RULES.sped_up(4.0)
    assert fast.accel_m_s2 == 12.0 and fast.horizon_s == 2.0 and len(fast.times) == len(RULES.times)
    own = OwnState(1, (0.0, 0.0, LAYER), (0.0, 24.0, 0.0), 24.0)
    stop = predict_own(own, Manoeuvre(False, LAYER), (0.0, 200.0), fast)[-1][1]
    assert 20.0 < stop < 28.0
    assert predict_own(own, Manoeuvre(False, LAYER), (0.0, 200.0), RULES)[-1][1] > 60.0  # still braking
    assert RULES.sped_up(1.0) is RULES


def test_back_to_the_layer_only_when_it_is_clear_of_everyone():
    own = OwnState(1, (0.0, 0.0, BAND), (0.0, 8.0, 0.0), 8.0)
    lower_priority_below = track(7, (0.0, 30.0, LAYER), (0.0, -8.0, 0.0))
    options = [Manoeuvre(True, LAYER), Manoeuvre(True, BAND), Manoeuvre(False, BAND)]
    assert choose(own, (0.0, 200.0), options, [lower_priority_below], 0.0, RULES).altitude_m == LAYER
    stay = choose(own, (0.0, 200.0), options, [lower_priority_below], 0.0, RULES, settle_from=BAND)
    assert (stay.go, stay.altitude_m) == (True, BAND)


def test_far_traffic_costs_nothing_and_changes_nothing():
    own = OwnState(3, (0.0, 0.0, LAYER), (0.0, 8.0, 0.0), 8.0)
    far = track(1, (2000.0, 0.0, LAYER), (-8.0, 0.0, 0.0))
    assert choose(own, (0.0, 100.0), OPTIONS, [far], 0.0, RULES) is OPTIONS[0]


def test_layer_and_band_never_conflict():
    own = OwnState(3, (0.0, 0.0, LAYER), (0.0, 8.0, 0.0), 8.0)
    over = track(1, (0.0, 20.0, BAND), (0.0, -8.0, 0.0))
    assert choose(own, (0.0, 100.0), OPTIONS, [over], 0.0, RULES).altitude_m == LAYER


def test_an_old_track_gets_more_room():
    own = OwnState(3, (0.0, 0.0, LAYER), (0.0, 0.0, 0.0), 8.0)
    beside = track(1, (9.5, 0.0, LAYER), heard=0.0, motion=Motion.HOVER)
    path = predict_own(own, Manoeuvre(False, LAYER), (0.0, 0.0), RULES)
    fresh = clearances(path, beside.path(0.0, RULES, 8.0), 0.0, RULES)
    old = clearances(path, beside.path(2.0, RULES, 8.0), 2.0, RULES)
    assert min(fresh) >= 1.0 and min(old) < 1.0  # heard 2 s ago: it may have moved


def test_column_clear_before_landing():
    own = OwnState(4, (0.0, 0.0, 49.0), (0.0, 0.0, 0.0), 8.0)
    passing_low = track(2, (-30.0, 0.0, 25.0), (8.0, 0.0, 0.0))
    assert column_clear(own, 49.0, [passing_low], 0.0, RULES) == 2
    gone = track(2, (30.0, 0.0, 25.0), (8.0, 0.0, 0.0))
    assert column_clear(own, 49.0, [gone], 0.0, RULES) is None
    high_above = track(2, (0.0, 0.0, 90.0), (8.0, 0.0, 0.0))
    assert column_clear(own, 49.0, [high_above], 0.0, RULES) is None


def test_predicted_path_brakes_to_a_hold_and_reaches_its_altitude():
    own = OwnState(1, (0.0, 0.0, LAYER), (0.0, 6.0, 0.0), 8.0)
    path = predict_own(own, Manoeuvre(False, BAND), (0.0, 500.0), RULES)
    assert path[-1][1] - path[-4][1] < 1e-6  # stopped
    assert abs(path[-1][1] - 6.0 ** 2 / (2 * RULES.accel_m_s2)) < 1.0  # at its braking distance
    assert path[-1][2] == BAND


def test_traffic_keeps_the_newest_and_forgets_the_silent():
    traffic = Traffic(RULES)
    traffic.note(2, Position.of(1.0, 2.0, 3.0, (0.0, 0.0, 0.0), Motion.CRUISE), 0.0, LAYER)
    traffic.note(2, Position.of(5.0, 2.0, 3.0, (1.0, 0.0, 0.0), Motion.HOVER), 1.0, LAYER)
    (tr,) = traffic.tracks(1.0)
    assert tr.position == (5.0, 2.0, 3.0) and tr.motion is Motion.HOVER
    assert traffic.tracks(1.0 + RULES.forget_s + 0.1) == []


def test_a_track_flies_to_its_waypoint_and_stops_there():
    tr = Track(2, (0.0, 0.0, LAYER), (0.0, 0.0, 0.0), Motion.CRUISE, 0.0, LAYER, goal=(0.0, 20.0))
    path = tr.path(0.0, RULES, 8.0)
    assert path[4][1] > 0.5  # a drone at rest that announced its waypoint is seen setting off
    assert abs(path[-1][1] - 20.0) < 0.5


def test_setting_off_waits_for_a_neighbour_passing_close_whatever_the_ids():
    dwelt = OwnState(2, (0.0, 0.0, LAYER), (0.0, 0.0, 0.0), 8.0)  # just done dwelling, lower id
    coming = track(9, (0.0, 35.0, LAYER), (0.0, -8.0, 0.0))  # head-on, 35 m away
    chosen = choose(dwelt, (0.0, 100.0), OPTIONS, [coming], 0.0, RULES)
    assert (chosen.go, chosen.altitude_m) != (True, LAYER) and chosen.reason == "drone 9"  # not into its face
    flying = OwnState(2, (0.0, 0.0, LAYER), (0.0, 8.0, 0.0), 8.0)
    assert choose(flying, (0.0, 100.0), OPTIONS, [coming], 0.0, RULES) == Manoeuvre(True, LAYER)  # 9 gives way


def test_two_drones_too_close_may_always_move_apart():
    own = OwnState(4, (0.0, 0.0, LAYER), (0.0, 0.0, 0.0), 8.0)
    holding = track(2, (3.0, 0.0, LAYER), motion=Motion.HOLD)  # already too close, lower id
    chosen = choose(own, (-100.0, 0.0), OPTIONS, [holding], 0.0, RULES)
    assert chosen.go and chosen.altitude_m == LAYER  # away from it: allowed, not a deadlock


@given(st.floats(-13_000, 13_000), st.floats(-13_000, 13_000), st.floats(-3_000, 3_000),
       st.floats(-80, 80), st.floats(-80, 80), st.floats(-40, 40), st.sampled_from(list(Motion)))
def test_position_fits_three_integers_and_round_trips(e, n, u, ve, vn, vu, motion):
    p = Position.of(e, n, u, (ve, vn, vu), motion)
    a, b, c = p.payload()
    assert all(-2**31 <= x < 2**31 for x in (a, b, c))
    q = report_from_payload(Kind.POSITION, a, b, c)
    assert q == p
    assert math.isclose(q.enu[0], e, abs_tol=0.05 + 1e-9) and math.isclose(q.velocity[2], vu, abs_tol=0.005 + 1e-9)


def test_a_position_is_heard_not_stored():
    key = bytes(range(32))
    a = SwarmNode(1, mission=7, key=key, sequence=SequenceSource(boot_ms=0), members=(1, 2))
    b = SwarmNode(2, mission=7, key=key, sequence=SequenceSource(boot_ms=0), members=(1, 2))
    before = b.state.digest()
    a.share_position(Position.of(10.0, -20.0, 25.0, (1.0, 2.0, 0.0), Motion.CRUISE), 0.0)
    events = b.receive_datagrams(a.datagrams_to_send(0.0), 0.1)
    (heard,) = [e for e in events if isinstance(e, PositionHeard)]
    assert heard.sender == 1 and heard.position.enu == (10.0, -20.0, 25.0)
    assert b.state.digest() == before and b.state.fact_count() == 0
