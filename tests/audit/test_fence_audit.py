"""Geofence breaches from tracks (`swarmot.audit.fence`): which drone, when, how far out, and
what the autopilot did about it."""

from __future__ import annotations

import itertools
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.audit.fence import FENCE_TOLERANCE_M, drone_breaches, fence_breaches, fence_verdict, mode_of
from swarmot.mission.fence import FenceZone, Geofence

from ..hypothesis_profiles import examples

SQUARE = Geofence((FenceZone(True, ((-100.0, -100.0), (-100.0, 100.0), (100.0, 100.0), (100.0, -100.0))),),
                  ceiling_m=40.0, derived=True)
DT = 0.2


def rec(t, east, north, up=20.0, in_air=True, mode="MISSION", **extra):
    return {"t": round(t, 3), "east": east, "north": north, "up": up if in_air else 0.0, "in_air": in_air,
            "mode": mode, **extra}


def flight_east(to_east: float, n: int = 50, **extra) -> list[dict]:
    """Take off at the origin, fly east to `to_east` in `n` records, land there."""
    track = [rec(0.0, 0.0, 0.0, in_air=False)]
    track += [rec(DT * (k + 1), to_east * k / (n - 1), 0.0, **extra) for k in range(n)]
    track.append(rec(DT * (n + 1), to_east, 0.0, in_air=False))
    return track


def test_a_flight_inside_the_fence_has_no_breach():
    verdict = fence_verdict({1: flight_east(90.0), 2: flight_east(-90.0)}, SQUARE)
    assert verdict.ok and verdict.breaches == () and verdict.reasons() == []
    assert verdict.summary() == "fence: derived, 1 zone(s), no breach"
    assert json.loads(json.dumps(verdict.to_dict()))["breach_count"] == 0


def test_a_breach_outward_then_rtl_and_landing_is_reported_with_what_the_autopilot_did():
    # east at 5 m/s: out at x > 100, the autopilot switches to RTL 0.6 s after the first record out,
    # flies back inside and lands 1.1 m from where it took off
    track = [rec(0.0, 0.0, 0.0, in_air=False, fence_breach=False)]
    x, t, mode = 0.0, 0.0, "MISSION"
    while x < 112.0:
        t += DT
        x += 1.0
        if x >= 104.0 - 1e-9:  # first out at 101 (> 100.5): RTL three records later
            mode = "RTL"
        rec_ = rec(t, x, 0.0, mode=mode, fence_breach=x > 100.5)
        track.append(rec_)
    for x_back in (111.0, 105.0, 99.0, 60.0, 20.0, 1.1):
        t += DT
        track.append(rec(t, x_back, 0.0, mode="RTL", fence_breach=x_back > 100.0))
    t += DT
    track.append(rec(t, 1.1, 0.0, in_air=False, mode="RTL"))
    [b] = fence_breaches({3: track}, SQUARE)
    assert b.drone == 3 and b.kinds == ("horizontal",)
    assert b.start_t == pytest.approx(101 * DT) and b.outside_m == pytest.approx(12.0)
    assert (b.east, b.north) == (112.0, 0.0) and b.farthest_t == pytest.approx(112 * DT)
    assert b.end_t == pytest.approx(t - 4 * DT)  # the record at 99 m is back inside
    assert b.mode_before == "MISSION" and b.mode_at_start == "MISSION"
    assert b.response_mode == "RTL" and b.response_delay_s == pytest.approx(0.6)
    assert b.landed_from_launch_m == pytest.approx(1.1) and b.landed_t == pytest.approx(t)
    assert b.autopilot_flag is True
    line = fence_verdict({3: track}, SQUARE).summary()
    assert line == ("fence: 1 breach — drone 3 12.0 m out at t=22.4 s, autopilot RTL after 0.6 s, its fence flag "
                    "raised, landed 1.1 m from its launch point")
    d = b.as_dict()
    assert d["autopilot"]["response_mode"] == "RTL" and d["duration_s"] == pytest.approx(b.end_t - b.start_t)


def test_an_autopilot_that_answers_on_the_line_is_credited_with_its_answer():
    """ArduCopter switches to RTL the moment it crosses the line; the audit's breach starts a
    sample later, past its tolerance. The switch inside that lead-in is the answer (delay 0),
    not a drone that "stayed in RTL" (CI: the ardupilot companion-died fence test)."""
    track = [rec(0.0, 0.0, 0.0, in_air=False)]
    for k, (x, mode) in enumerate([(99.0, "GUIDED"), (100.3, "RTL"), (102.0, "RTL"), (104.0, "RTL"),
                                   (101.0, "RTL"), (90.0, "RTL")]):
        track.append(rec(DT * (k + 1), x, 0.0, mode=mode, fence_breach=mode == "RTL"))
    track.append(rec(DT * 8, 0.0, 0.0, in_air=False, mode="RTL"))
    [b] = fence_breaches({1: track}, SQUARE)
    assert b.start_t == pytest.approx(3 * DT) and b.mode_at_start == "RTL"
    assert b.mode_before == "GUIDED" and b.response_mode == "RTL" and b.response_delay_s == 0.0


def test_an_altitude_breach_above_the_ceiling():
    track = [rec(0.0, 0.0, 0.0, in_air=False)] + [rec(DT * k, 10.0, 10.0, up=u) for k, u in
                                                   enumerate([10, 30, 39.9, 40.4, 41.0, 43.5, 42.0, 39.0, 35.0], 1)]
    [b] = fence_breaches({1: track}, SQUARE)
    assert b.kinds == ("ceiling",) and b.outside_m == 0.0
    assert b.above_ceiling_m == pytest.approx(3.5) and b.farthest_t == pytest.approx(6 * DT)
    assert b.start_t == pytest.approx(5 * DT) and b.end_t == pytest.approx(8 * DT)  # 40.4 is within tolerance
    assert b.response_mode is None and b.landed_t is None and b.autopilot_flag is None
    assert "3.5 m above the ceiling" in b.describe() and "stayed in MISSION" in b.describe()
    assert "above the ceiling" in fence_verdict({1: track}, SQUARE).reasons()[0]


def test_the_floor_counts_only_once_the_drone_has_climbed_above_it():
    fence = Geofence(SQUARE.zones, ceiling_m=40.0, floor_m=10.0)
    track = [rec(0.0, 0.0, 0.0, in_air=False)] + [rec(DT * k, 0.0, 0.0, up=u) for k, u in
                                                   enumerate([2, 5, 9, 12, 20, 8, 6, 12], 1)]
    [b] = fence_breaches({1: track}, fence)
    assert b.kinds == ("floor",) and b.below_floor_m == pytest.approx(4.0) and b.start_t == pytest.approx(6 * DT)


def test_an_exclusion_zone_inside_the_fence_is_a_breach():
    fence = Geofence((*SQUARE.zones, FenceZone(False, center=(50.0, 0.0), radius_m=10.0)), ceiling_m=40.0)
    [b] = fence_breaches({1: flight_east(90.0, n=91)}, fence)  # one record a metre
    # the allowed region ends at the circle's edge: the centre is 10 m outside it
    assert b.outside_m == pytest.approx(10.0, abs=0.05) and b.east == pytest.approx(50.0)
    assert b.start_t == pytest.approx(DT * 42)  # 41 m east (record 42): 1 m inside the circle
    assert fence_verdict({1: flight_east(90.0, n=91)}, fence).summary().startswith("fence: 1 breach — drone 1 ")


def test_a_track_that_ends_outside_has_no_end():
    track = flight_east(150.0)[:-1]  # no landing record: the recording stopped out there
    [b] = fence_breaches({4: track}, SQUARE)
    assert b.end_t is None and b.landed_t is None and b.outside_m == pytest.approx(50.0)
    assert b.describe().endswith("track ended outside") and b.as_dict()["duration_s"] is None


def test_landing_outside_ends_the_breach_at_touch_down():
    [b] = fence_breaches({4: flight_east(150.0)}, SQUARE)
    assert b.end_t == b.landed_t and b.landed_from_launch_m == pytest.approx(150.0)


@pytest.mark.parametrize(("east", "breached"), [(100.0 + FENCE_TOLERANCE_M, False), (100.0 + FENCE_TOLERANCE_M + 0.01,
                                                                                     True)])
def test_the_tolerance_edge(east, breached):
    track = [rec(0.0, 95.0, 0.0), rec(DT, east, 0.0), rec(2 * DT, 95.0, 0.0)]
    assert bool(drone_breaches(1, track, SQUARE)) is breached


def test_a_drone_outside_on_the_ground_is_no_breach_and_several_breaches_sort_worst_first():
    parked = [rec(k * DT, 300.0, 0.0, in_air=False) for k in range(5)]
    two = [rec(0.0, 0.0, 0.0), rec(DT, 103.0, 0.0), rec(2 * DT, 0.0, 0.0), rec(3 * DT, 0.0, 120.0),
           rec(4 * DT, 0.0, 0.0)]
    verdict = fence_verdict({1: parked, 2: two, 3: flight_east(-105.0)}, SQUARE)
    assert [(b.drone, round(b.outside_m)) for b in verdict.breaches] == [(2, 20), (3, 5), (2, 3)]
    assert verdict.drones == (2, 3) and verdict.count == 3 and verdict.worst_m == pytest.approx(20.0)
    assert verdict.reasons() == ["fence broken by 3 breaches of 2 drones (worst: drone 2, 20.0 m outside at 0.6 s)"]


def test_mode_names_prefer_a_tlogs_decoded_name_and_bad_records_are_skipped():
    assert mode_of({"mode": 4, "mode_name": "GUIDED"}) == "GUIDED" and mode_of({"mode": "RTL"}) == "RTL"
    assert mode_of({}) is None
    track = [{"t": 0.0, "east": None, "north": 0.0, "up": 5.0, "in_air": True}, {"t": 0.2}, rec(0.4, 200.0, 0.0)]
    [b] = drone_breaches(1, track, SQUARE)
    assert b.start_t == 0.4 and b.mode_before is None


@settings(max_examples=examples(50), deadline=None)
@given(st.lists(st.tuples(st.floats(-99.0, 99.0), st.floats(-99.0, 99.0), st.floats(0.0, 40.0)), min_size=1,
                max_size=40))
def test_a_track_entirely_inside_a_convex_fence_never_breaches(points):
    track = [rec(k * DT, e, n, up=u) for k, (e, n, u) in enumerate(points)]
    assert fence_breaches({1: track}, SQUARE) == []


@settings(max_examples=examples(50), deadline=None)
@given(st.lists(st.tuples(st.floats(-300.0, 300.0), st.floats(-300.0, 300.0), st.booleans()), min_size=1,
                max_size=40))
def test_breaches_are_disjoint_airborne_stretches_outside(points):
    track = [rec(k * DT, e, n, in_air=air) for k, (e, n, air) in enumerate(points)]
    breaches = drone_breaches(1, track, SQUARE)
    outside = [r["in_air"] and SQUARE.outside_m(r["east"], r["north"]) > FENCE_TOLERANCE_M for r in track]
    runs = sum(1 for k, o in enumerate(outside) if o and (k == 0 or not outside[k - 1]))
    assert len(breaches) == runs
    for a, b in itertools.pairwise(breaches):
        assert a.end_t is not None and a.end_t <= b.start_t
    assert all(b.outside_m > FENCE_TOLERANCE_M for b in breaches)
