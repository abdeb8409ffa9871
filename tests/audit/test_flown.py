"""A reported visit counts only when the reporter's own track flew it (`swarmot.audit.flown`)."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from swarmot.audit.flown import NO_TRACK, NOT_FLOWN, REPORT_SLACK_S, UNKNOWN_WAYPOINT, Claim, flown_verdict
from swarmot.audit.hovers import HOVER_SLACK_M

WAYPOINTS = {1: (0.0, 50.0), 2: (30.0, 108.0)}
RADIUS = 2.0


def track(points, in_air=True, dt=0.2):
    """Records along `points`, one every `dt` s from t = 0."""
    return [{"t": round(k * dt, 3), "east": e, "north": n, "up": 10.0, "in_air": in_air}
            for k, (e, n) in enumerate(points)]


def line(north_from, north_to, steps):
    return [(0.0, north_from + (north_to - north_from) * k / steps) for k in range(steps + 1)]


def verdict(claims, tracks):
    return flown_verdict(claims, tracks, WAYPOINTS, radius_m=RADIUS)


def test_a_flown_visit_counts_and_a_forged_one_is_listed_with_its_closest_approach():
    tracks = {1: track(line(0.0, 60.0, 60)), 3: track(line(0.0, 105.0, 105))}  # drone 3 stops 105 m north
    v = verdict([Claim(1, 1, 12.0), Claim(3, 2, 12.0)], tracks)
    assert v.flown == (Claim(1, 1, 12.0),)
    assert [(u.claim, u.why) for u in v.unflown] == [(Claim(3, 2, 12.0), NOT_FLOWN)]
    assert v.unflown[0].closest_m is not None and v.unflown[0].closest_m > RADIUS
    assert not v.ok and v.reasons() == ["reported, not flown: WP2 by drone 3"]


def test_another_drones_track_does_not_back_a_report():
    tracks = {1: track(line(0.0, 60.0, 60)), 2: track([(0.0, 0.0)] * 50)}
    v = verdict([Claim(2, 1, 20.0)], tracks)  # drone 1 flew WP1; drone 2 claims it
    assert [u.why for u in v.unflown] == [NOT_FLOWN]


def test_time_the_track_must_reach_the_waypoint_by_the_report_with_a_little_slack():
    tracks = {1: track(line(0.0, 60.0, 60), dt=1.0)}  # 1 m/s: within 2.5 m of WP1 (50 m north) from t = 48 s
    assert verdict([Claim(1, 1, 50.0)], tracks).ok
    assert verdict([Claim(1, 1, 48.0 - REPORT_SLACK_S + 0.5)], tracks).ok  # a little early: telemetry slack
    assert not verdict([Claim(1, 1, 48.0 - REPORT_SLACK_S - 0.5)], tracks).ok
    early = verdict([Claim(1, 1, 10.0)], tracks)  # reported long before it got there
    assert [u.why for u in early.unflown] == [NOT_FLOWN]
    assert verdict([Claim(1, 1, None)], tracks).ok  # no report time: where only


def test_on_the_ground_under_a_waypoint_is_no_visit():
    tracks = {1: track([(0.0, 50.0)] * 20, in_air=False)}
    assert [u.why for u in verdict([Claim(1, 1, 10.0)], tracks).unflown] == [NOT_FLOWN]


def test_altitude_is_not_checked():
    recs = track([(0.0, 50.0)] * 5)
    for r in recs:
        r["up"] = 37.0  # a high separation layer
    assert verdict([Claim(1, 1, 1.0)], {1: recs}).ok


def test_no_track_and_unknown_waypoints_are_said_not_trusted():
    v = verdict([Claim(4, 1, 5.0), Claim(1, 99, 5.0)], {1: track(line(0.0, 60.0, 60)), 4: []})
    assert [(u.claim.drone, u.why) for u in v.unflown] == [(4, NO_TRACK), (1, UNKNOWN_WAYPOINT)]
    assert v.reasons() == ["reported, no track: WP1 by drone 4", "reported, unknown waypoint: WP99 by drone 1"]


def test_malformed_records_are_skipped_not_raised():
    recs = [{"t": "x"}, {"east": 0.0}, {"t": float("nan"), "east": 0.0, "north": 50.0, "in_air": True},
            *track([(0.0, 50.0)])]
    assert verdict([Claim(1, 1, 1.0)], {1: recs}).ok


@given(st.floats(-200, 200), st.floats(-200, 200), st.floats(0, 100))
def test_a_visit_counts_exactly_when_some_airborne_record_was_within_the_radius(east, north, t):
    recs = track([(east, north)])
    v = verdict([Claim(1, 1, t)], {1: recs})
    near = ((east - 0.0) ** 2 + (north - 50.0) ** 2) ** 0.5 <= RADIUS + HOVER_SLACK_M
    assert v.ok == near
