"""Closest approach and highest altitude from ground truth (`swarmot.audit.separation`), and
how results.json, Table I and the in-memory fleet's summary report them."""

from __future__ import annotations

import itertools
import json
import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.audit import (
    Approach,
    Peak,
    SeparationVerdict,
    closest_approach,
    highest_altitude,
    pairs_within,
    separation_verdict,
)

from ..hypothesis_profiles import examples


def rec(t, east, north, up, in_air=True):
    return {"t": t, "east": east, "north": north, "up": up, "in_air": in_air, "armed": in_air}


def straight(t0, dt, n, start, velocity, in_air=True):
    """`n` samples every `dt` s from `t0` of a drone moving from `start` at `velocity`."""
    return [rec(t0 + k * dt, *(s + v * k * dt for s, v in zip(start, velocity, strict=True)), in_air=in_air)
            for k in range(n)]


# --------------------------------------------------------------------------- hand-made tracks


def crossing():
    """Drone 1 flies east along north = 0 at 10 m/s, 10 m up, sampled at 0, 0.2, ...; drone 2
    flies north along east = 0 at 10 m/s, 13 m up, sampled 0.07 s later each time. Relative
    position (10t - 100, 100.5 - 10t, -3): closest at t = 10.025 s (between every sample of
    both), sqrt(2 * 0.25**2 + 9) m apart, around (0.125, -0.125, 11.5)."""
    a = straight(0.0, 0.2, 101, (-100.0, 0.0, 10.0), (10.0, 0.0, 0.0))
    b = straight(0.07, 0.2, 101, (0.0, -99.8, 13.0), (0.0, 10.0, 0.0))
    return {1: a, 2: b}


def test_crossing_at_right_angles_finds_the_minimum_between_samples():
    tracks = crossing()
    c = closest_approach(tracks)
    assert c is not None and c.drones == (1, 2)
    assert c.distance_m == pytest.approx(math.sqrt(2 * 0.25 ** 2 + 9), abs=1e-6)
    assert c.t == pytest.approx(10.025, abs=1e-6)
    assert (c.east, c.north, c.up) == pytest.approx((0.125, -0.125, 11.5), abs=1e-6)
    # at every sample instant (the other drone interpolated) they were further apart: 3.041 m at 10.0 s
    at_samples = min(math.hypot(10 * t - 100, 100.5 - 10 * t, 3) for t in [r["t"] for r in tracks[1] + tracks[2]])
    assert at_samples == pytest.approx(math.hypot(0.5, 3.0)) and c.distance_m < at_samples - 0.02
    assert c.as_dict() == {"drones": [1, 2], "distance_m": round(c.distance_m, 3), "t": 10.025, "east": 0.125,
                           "north": -0.125, "up": 11.5}
    # the order of records and a duplicated instant do not change it
    shuffled = {2: list(reversed(tracks[2])), 1: tracks[1] + [tracks[1][10]]}
    assert closest_approach(shuffled).distance_m == pytest.approx(c.distance_m, abs=1e-9)


def test_a_drone_on_the_ground_is_no_collision_risk():
    a = straight(0.0, 0.2, 50, (0.0, 0.0, 10.0), (1.0, 0.0, 0.0))
    parked = [rec(0.1 + 0.2 * k, 2.0, 0.0, 0.0, in_air=False) for k in range(50)]
    assert closest_approach({1: a, 2: parked}) is None
    assert closest_approach({1: a, 2: parked}, airborne_only=False).distance_m == pytest.approx(10.0, abs=1e-9)
    # the take-off span counts: between its last sample on the ground and its first in the air
    takeoff = [rec(0.0, 2.0, 0.0, 0.0, in_air=False), rec(0.2, 2.0, 0.0, 0.0, in_air=False),
               rec(0.4, 2.0, 0.0, 1.0, in_air=True), rec(0.6, 2.0, 0.0, 2.0, in_air=True)]
    hover = straight(0.0, 0.2, 4, (2.0, 0.0, 5.0), (0.0, 0.0, 0.0))
    c = closest_approach({1: hover, 2: takeoff})
    assert c.distance_m == pytest.approx(3.0) and c.t == pytest.approx(0.6)
    c = closest_approach({1: [*hover[:2], rec(0.3, 2.0, 0.0, 5.0, in_air=False)], 2: takeoff})
    assert c.distance_m == pytest.approx(4.5) and c.t == pytest.approx(0.3)  # both counted on (0.2, 0.3)


def test_tracks_that_never_overlap_in_time_have_no_approach():
    early = straight(0.0, 0.2, 10, (0.0, 0.0, 10.0), (0.0, 0.0, 0.0))
    late = straight(5.0, 0.2, 10, (0.0, 0.0, 10.0), (0.0, 0.0, 0.0))
    assert closest_approach({1: early, 2: late}) is None
    assert closest_approach({1: early}) is None and closest_approach({}) is None
    assert pairs_within({1: early, 2: late}, 100.0) == []
    assert closest_approach({1: early, 2: [rec(1.0, 3.0, 4.0, 10.0)]}).distance_m == pytest.approx(5.0)  # one sample


def test_altitude_is_from_the_mission_home_and_a_breach_breaks_the_verdict():
    low = straight(0.0, 1.0, 20, (0.0, 0.0, 30.0), (5.0, 0.0, 0.0))
    climb = straight(0.5, 1.0, 20, (0.0, 100.0, 30.0), (0.0, 0.0, 6.0))  # 30 -> 144 m
    peak = highest_altitude({1: low, 2: climb})
    assert peak == Peak(2, pytest.approx(144.0), pytest.approx(19.5), 0.0, 100.0)
    assert highest_altitude({}) is None
    v = separation_verdict({1: low, 2: climb}, 5.0, 120.0)
    assert not v.ok and not v.violations and [b.drone for b in v.breaches] == [2]
    assert v.breaches[0].up == pytest.approx(144.0)
    assert v.summary().startswith("BROKEN: ceiling 120 m broken by 1 drone (highest: drone 2, 144.0 m")
    assert separation_verdict({1: low, 2: climb}, 5.0, 150.0).ok
    doc = v.as_dict()
    json.dumps(doc)
    assert doc["ok"] is False and doc["altitude_breaches"][0]["drone"] == 2 and doc["highest"]["up"] == 144.0
    assert doc["broken"] == v.reasons() and len(doc["broken"]) == 1


def test_pairs_within_lists_every_violating_pair_closest_first():
    # four drones hovering on a line at east 0, 3, 7, 30 (10 m up): pairs 1-2 3 m, 2-3 4 m, 1-3 7 m
    tracks = {d: straight(0.05 * d, 0.2, 30, (e, 0.0, 10.0), (0.0, 0.0, 0.0)) for d, e in
              ((1, 0.0), (2, 3.0), (3, 7.0), (4, 30.0))}
    within = pairs_within(tracks, 7.5)
    assert [(a.drones, round(a.distance_m, 6)) for a in within] == [((1, 2), 3.0), ((2, 3), 4.0), ((1, 3), 7.0)]
    assert [a.drones for a in pairs_within(tracks, 7.0)] == [(1, 2), (2, 3)]  # strictly below
    assert pairs_within(tracks, 3.0) == []
    v = separation_verdict(tracks, 5.0, 120.0)
    assert [a.drones for a in v.violations] == [(1, 2), (2, 3)] and v.closest == v.violations[0]
    assert v.summary().startswith("BROKEN: separation 5 m broken by 2 pairs (closest: drones 1 and 2, 3.0 m")
    ok = separation_verdict({1: tracks[1], 4: tracks[4]}, 5.0, 120.0)
    assert ok.ok and ok.closest.drones == (1, 4)
    assert ok.summary() == ("closest approach 30.0 m (drones 1 and 4 at 0.2 s, 15 m E 0 m N 10 m up); "
                            "highest 10.0 m (drone 1); separation 5 m and ceiling 120 m held")


def test_summary_without_anything_airborne():
    v = separation_verdict({1: [rec(0.0, 0.0, 0.0, 0.0, in_air=False)]}, 5.0, 120.0)
    assert v.ok and v.closest is None
    assert v.summary() == "no two drones in the air together; highest 0.0 m (drone 1); " \
                          "separation 5 m and ceiling 120 m held"
    assert isinstance(v, SeparationVerdict) and v.as_dict()["closest_approach"] is None


def test_records_without_a_position_are_skipped():
    a = straight(0.0, 0.2, 10, (0.0, 0.0, 10.0), (0.0, 0.0, 0.0))
    b = straight(0.0, 0.2, 10, (6.0, 0.0, 10.0), (0.0, 0.0, 0.0))
    b.insert(3, {"t": 0.5, "east": None, "north": 0.0, "up": 10.0, "in_air": True})
    b.insert(4, {"t": 0.55, "east": 0.0, "in_air": True})
    assert closest_approach({1: a, 2: b}).distance_m == pytest.approx(6.0)


# --------------------------------------------------------------------------- properties


def _fine_minimum(tracks, steps=20_001):
    """Brute force: the smallest distance on a fine time grid (plus every sample time) over the
    span both tracks cover, and a bound on how far the grid can be above the true minimum."""
    best, slack = math.inf, 0.0
    ids = sorted(tracks)
    arrays = {d: np.array([[r["t"], r["east"], r["north"], r["up"]] for r in tracks[d]]) for d in ids}
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            pa, pb = arrays[a], arrays[b]
            lo, hi = max(pa[0, 0], pb[0, 0]), min(pa[-1, 0], pb[-1, 0])
            if lo > hi:
                continue
            times = np.unique(np.concatenate([np.linspace(lo, hi, steps), pa[:, 0], pb[:, 0]]))
            times = times[(times >= lo) & (times <= hi)]
            at = [np.column_stack([np.interp(times, p[:, 0], p[:, k]) for k in (1, 2, 3)]) for p in (pa, pb)]
            best = min(best, float(np.linalg.norm(at[0] - at[1], axis=1).min()))
            speed = max(float(np.max(np.linalg.norm(np.diff(p[:, 1:], axis=0), axis=1) / np.diff(p[:, 0])))
                        for p in (pa, pb))
            if len(times) > 1:  # each drone is at most speed * step / 2 from a grid point
                slack = max(slack, speed * float(np.max(np.diff(times))))
    return best, slack


coordinate = st.floats(-60.0, 60.0, allow_nan=False, allow_infinity=False)


@st.composite
def linear_tracks(draw):
    """2-4 drones, each a few straight legs sampled at its own irregular instants, all airborne."""
    tracks = {}
    for drone in range(1, draw(st.integers(2, 4)) + 1):
        n = draw(st.integers(2, 8))
        gaps = draw(st.lists(st.floats(0.05, 3.0), min_size=n - 1, max_size=n - 1))
        t0 = draw(st.floats(0.0, 2.0))
        times = np.concatenate([[t0], t0 + np.cumsum(gaps)])
        points = [(draw(coordinate), draw(coordinate), draw(st.floats(0.0, 40.0))) for _ in range(n)]
        tracks[drone] = [rec(float(t), *p) for t, p in zip(times, points, strict=True)]
    return tracks


@settings(max_examples=examples(150), deadline=None)
@given(linear_tracks())
def test_the_closest_approach_is_the_exact_minimum_of_the_interpolated_tracks(tracks):
    c = closest_approach(tracks)
    best, slack = _fine_minimum(tracks)
    if c is None:
        assert best == math.inf
        return
    assert c.distance_m <= best + 1e-9  # never above any distance of the two paths
    assert best - c.distance_m <= slack + 1e-6  # and no lower than the paths really came
    for drone, track in tracks.items():  # in particular, never above a sampled distance
        for other, other_track in tracks.items():
            if other == drone:
                continue
            ts = np.array([r["t"] for r in other_track])
            for r in track:
                if ts[0] <= r["t"] <= ts[-1]:
                    there = [np.interp(r["t"], ts, [s[k] for s in other_track]) for k in ("east", "north", "up")]
                    assert c.distance_m <= math.dist((r["east"], r["north"], r["up"]), there) + 1e-9
    within = pairs_within(tracks, c.distance_m + 1e-3)
    assert within and within[0].distance_m == pytest.approx(c.distance_m, abs=1e-9)
    assert all(x.distance_m <= y.distance_m for x, y in itertools.pairwise(within))


@settings(max_examples=examples(100), deadline=None)
@given(linear_tracks(), st.data())
def test_pruning_never_misses_a_pair(tracks, data):
    """Every pair's own minimum, from `pairs_within` with a generous threshold, equals the
    brute-force minimum of that pair alone; and ground spans only ever raise the figure."""
    within = {a.drones: a.distance_m for a in pairs_within(tracks, 1e6)}
    for pair, distance in within.items():
        alone, slack = _fine_minimum({d: tracks[d] for d in pair})
        assert distance <= alone + 1e-9 and alone - distance <= slack + 1e-6
    grounded = {d: [dict(r, in_air=data.draw(st.booleans())) for r in track] for d, track in tracks.items()}
    c, g = closest_approach(tracks), closest_approach(grounded)
    assert g is None or c.distance_m <= g.distance_m + 1e-9


def test_fifty_drones_of_two_thousand_samples_are_fast():
    rng = np.random.default_rng(7)
    tracks = {}
    for d in range(1, 51):
        t = rng.uniform(0.0, 0.2) + 0.2 * np.arange(2000)
        p = np.cumsum(rng.normal(0.0, 1.5, (2000, 3)), axis=0) + rng.uniform(-400.0, 400.0, 3)
        p[:, 2] = np.abs(p[:, 2]) % 100.0
        tracks[d] = [rec(float(a), float(e), float(n), float(u)) for a, (e, n, u) in zip(t, p, strict=True)]
    start = time.perf_counter()
    c = closest_approach(tracks)
    elapsed = time.perf_counter() - start
    assert c is not None and elapsed < 5.0  # ~0.1 s on an idle core; generous for a loaded machine
    # the pruned answer is the pairwise exact one
    within = pairs_within(tracks, c.distance_m + 1.0)
    assert within[0] == c


# --------------------------------------------------------------------------- wiring


def test_results_json_and_table_report_separation(tmp_path):
    from swarmot.mission import load_mission
    from swarmot.runner import results
    from swarmot.runner.results import DroneRun, StrategyRun
    from tests.runner.runner_support import write_small_mission

    mission = load_mission(write_small_mission(tmp_path))

    def run(strategy, tracks):
        return StrategyRun(strategy, {d: DroneRun(d, truth=t, exit_code=0) for d, t in tracks.items()},
                           sim_start=1000.0, launched_at=998.0)

    apart = {1: straight(1.0, 0.2, 50, (-20.0, 0.0, 10.0), (0.0, 1.0, 0.0)),
             2: straight(1.1, 0.2, 50, (20.0, 0.0, 10.0), (0.0, 1.0, 0.0))}
    close = {1: apart[1], 2: straight(1.1, 0.2, 50, (-18.0, 0.0, 10.0), (0.0, 1.0, 0.0))}
    doc = results.results_document(mission, [run("ot", apart), run("greedy", close)])
    json.dumps(doc)
    assert doc["mission"]["min_separation_m"] == mission.min_separation_m == 5.0
    assert doc["mission"]["max_altitude_m"] == mission.max_altitude_m == 120.0
    ot, greedy = doc["strategies"]["ot"]["separation"], doc["strategies"]["greedy"]["separation"]
    assert ot["ok"] and ot["closest_approach"]["drones"] == [1, 2]
    assert ot["closest_approach"]["distance_m"] == pytest.approx(40.0, abs=1e-3)
    assert not greedy["ok"] and greedy["violations"][0]["distance_m"] == pytest.approx(2.0, abs=0.01)
    assert not doc["strategies"]["greedy"]["complete"] and not doc["complete"]
    because = doc["strategies"]["greedy"]["incomplete_because"]
    assert any(r.startswith("separation 5 m broken by 1 pair") for r in because)
    table = results.table_one(doc)
    assert "Separation and ceiling" in table
    assert "OT     closest approach 40.0 m (drones 1 and 2" in table and "held" in table
    assert "greedy BROKEN: separation 5 m broken by 1 pair" in table
    assert "greedy: SEPARATION BROKEN: UAV 1 and UAV 2 2.0 m apart" in table


def test_incomplete_because_names_every_reason(tmp_path):
    from swarmot.mission import load_mission
    from swarmot.runner import results
    from swarmot.runner.results import DroneRun, StrategyRun
    from tests.runner.runner_support import write_small_mission

    mission = load_mission(write_small_mission(tmp_path))
    high = {1: straight(1.0, 0.5, 40, (0.0, 0.0, 100.0), (0.0, 0.0, 2.0))}  # up to 139 m
    r = StrategyRun("ot", {1: DroneRun(1, truth=high, exit_code=None)}, timed_out=True, errors=["boom"])
    r.drones[1].truth = high[1]
    s = results.strategy_summary(mission, r)
    assert not s["complete"]
    assert s["incomplete_because"][:4] == ["waypoints not visited: 1, 2, 3", "timed out",
                                           "companions did not exit cleanly: 1", "error: boom"]
    assert s["incomplete_because"][4].startswith("ceiling 120 m broken by 1 drone (highest: drone 1, 139.0 m")
    assert s["separation"]["altitude_breaches"][0]["drone"] == 1
    assert "CEILING BROKEN: UAV 1 at 139.0 m" in results.table_one(results.results_document(mission, [r]))


def test_maps_mark_the_closest_approach_and_violations(tmp_path):
    from swarmot.runner.maps import draw_maps

    tracks = {1: straight(0.0, 0.2, 50, (-20.0, 0.0, 10.0), (0.0, 1.0, 0.0)),
              2: straight(0.1, 0.2, 50, (-18.0, 0.0, 10.0), (0.0, 1.0, 0.0)),
              3: straight(0.1, 0.2, 50, (-16.0, 0.0, 10.0), (0.0, 1.0, 0.0)),
              4: straight(0.1, 0.2, 50, (30.0, 0.0, 130.0), (0.0, 1.0, 0.0))}
    sep = separation_verdict(tracks, 5.0, 120.0).as_dict()
    assert len(sep["violations"]) == 3 and len(sep["altitude_breaches"]) == 1
    panels = {"ot": {d: [(r["east"], r["north"]) for r in t] for d, t in tracks.items()}}
    out = draw_maps(tmp_path / "maps.png", [{"id": 1, "name": "WP1", "east": 0.0, "north": 10.0}], panels,
                    separation={"ot": sep})
    assert out.stat().st_size > 10_000


def test_fleet_result_reports_separation():
    from swarmot.audit.fence import FenceVerdict
    from swarmot.virtual.fleet import DroneTrack, FleetResult

    tracks = {1: DroneTrack(truth=straight(0.0, 0.2, 10, (0.0, 0.0, 10.0), (1.0, 0.0, 0.0))),
              2: DroneTrack(truth=straight(0.0, 0.2, 10, (3.0, 0.0, 10.0), (1.0, 0.0, 0.0)))}
    verdict = separation_verdict({d: t.truth for d, t in tracks.items()}, 5.0, 120.0)
    result = FleetResult(mission="m", drones=2, waypoints=0, duration_s=2.0, tracks=tracks, visited=set(),
                         repeated_by_reports={}, repeated_by_truth={}, latency={}, timed_out=False,
                         separation=verdict, fence=FenceVerdict())
    assert not result.complete  # exits are missing too, and separation is broken
    summary = result.summary()
    assert summary["closest_approach_m"] == 3.0 and summary["highest_m"] == 10.0
    assert summary["separation"]["ok"] is False
    assert isinstance(verdict.closest, Approach)
