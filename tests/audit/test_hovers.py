"""Ground-truth visits: a stop at a waypoint, not a climb over it or a wait in one's own column."""

from __future__ import annotations

from swarmot.audit import hover_visits

WP = {7: (10.0, 0.0)}


def rec(t, east, up, in_air=True):
    return {"t": t, "east": east, "north": 0.0, "up": up, "in_air": in_air}


def test_a_dwell_is_a_visit():
    truth = [rec(0.0, 0.0, 20.0)] + [rec(1.0 + 0.2 * k, 10.0, 20.0) for k in range(20)]
    ((w, start, end),) = hover_visits(truth, WP, radius_m=1.5, min_s=2.0)
    assert w == 7 and start == 1.0 and abs(end - 4.8) < 1e-9


def test_climbing_over_a_waypoint_is_not_a_visit():
    truth = [rec(0.0, 0.0, 20.0)] + [rec(1.0 + 0.2 * k, 10.0, 20.0 + 0.6 * k) for k in range(20)]
    assert hover_visits(truth, WP, radius_m=1.5, min_s=2.0) == []


def test_holding_over_the_own_take_off_point_is_not_a_visit():
    """A waypoint right over a drone's launch slot: the drone waiting there to climb on or to
    land is in its column, not at the waypoint."""
    truth = [rec(0.0, 10.0, 0.0, in_air=False)] + [rec(1.0 + 0.2 * k, 10.0, 25.0) for k in range(30)]
    assert hover_visits(truth, WP, radius_m=1.5, min_s=2.0) == []


def test_turning_back_inside_the_radius_is_not_a_visit():
    """A battery failure on the way in: the vehicle brakes inside the radius and flies home. Its
    speed passes through zero for one sample interval, which is no stop (the drill saw it as a
    second visit when the drone came back to survey the waypoint)."""
    speeds = [6.0, 4.0, 2.0, 0.2, 2.4, 4.5, 6.8]  # m/s over each 0.1 s interval, braking and back
    east, truth = 8.0, [rec(0.0, 0.0, 20.0)]
    for k, v in enumerate(speeds):
        east += (0.1 * v) if k < 3 else (-0.1 * v)
        truth.append(rec(1.0 + 0.1 * k, east, 20.0))
    assert hover_visits(truth, WP, radius_m=1.5, min_s=0.4) == []
    dwell = truth[:4] + [rec(1.3 + 0.1 * k, truth[3]["east"], 20.0) for k in range(1, 7)]
    assert [w for w, _, _ in hover_visits(dwell, WP, radius_m=1.5, min_s=0.4)] == [7]


def test_a_vertical_wobble_in_place_does_not_split_one_stay_into_two_visits():
    """swarm50 on a loaded host: a drone held 33 s at its waypoint, began a descent and took it
    back after 2 s, in place; the audit saw two visits of one drone, "visited more than once"."""
    hold = [rec(1.0 + 0.25 * k, 10.0, 79.0) for k in range(50)]
    dip = [rec(13.5 + 0.25 * k, 10.0, 79.0 - 0.5 * min(k, 8 - k)) for k in range(1, 8)]
    again = [rec(15.5 + 0.25 * k, 10.0, 79.0) for k in range(60)]
    visits = hover_visits([rec(0.0, 0.0, 79.0), *hold, *dip, *again], WP, radius_m=1.5, min_s=1.6)
    assert [(w, s, round(e, 2)) for w, s, e in visits] == [(7, 1.0, 30.25)]
