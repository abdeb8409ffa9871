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
