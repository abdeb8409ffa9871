"""The pure report core: synthetic truth records and companion logs -> Table I and results."""

from __future__ import annotations

import itertools
import json
import math

import pytest

from swarmot.audit.truth import arrival_indices, between_waypoints_distance, landed, takeoff_t, touchdown_t
from swarmot.jsonl import read_jsonl
from swarmot.log_kinds import LogKind
from swarmot.mission import load_mission
from swarmot.runner import results
from swarmot.runner.results import DroneRun, StrategyRun, Visit
from swarmot.swarm.reports import NO_READING


def rec(t, east, north, in_air=True, up=10.0, armed=True, battery=90.0):
    return {"t": t, "east": east, "north": north, "up": up if in_air else 0.0, "mode": "HOLD",
            "armed": armed, "in_air": in_air, "battery_pct": battery, "killed": False}


def line(points, t0=0.0, dt=1.0, step=1.0):
    """Records every `step` metres along straight segments through `points`, all in the air."""
    out, t = [], t0
    for (e0, n0), (e1, n1) in itertools.pairwise(points):
        n = max(1, int(math.hypot(e1 - e0, n1 - n0) / step))
        for k in range(n):
            out.append(rec(t, e0 + (e1 - e0) * k / n, n0 + (n1 - n0) * k / n))
            t += dt
    out.append(rec(t, *points[-1]))
    return out


def flight(points, t0=1.0):
    """On the ground at home, fly `points`, land: like a truth file."""
    air = line(points, t0=t0)
    ground_before = [rec(0.0, *points[0], in_air=False, armed=False)]
    ground_after = [rec(air[-1]["t"] + 1, *points[-1], in_air=False)]
    return ground_before + air + ground_after


def test_takeoff_touchdown_and_landed():
    truth = flight([(0, 0), (0, 30), (0, 0)])
    assert takeoff_t(truth) == 1.0
    assert touchdown_t(truth) == truth[-1]["t"]
    assert landed(truth)
    still_flying = truth[:-1]
    assert touchdown_t(still_flying) is None and not landed(still_flying)
    assert takeoff_t([rec(0, 0, 0, in_air=False)]) is None


def test_between_waypoints_measures_from_first_to_last_arrival():
    # home -> A(0,30) -> B(40,30) -> C(40,0) -> home: 30 + 40 + 30 + 40
    truth = flight([(0, 0), (0, 30), (40, 30), (40, 0), (0, 0)])
    points = [(0, 30), (40, 30), (40, 0)]
    assert between_waypoints_distance(truth, points, 0.5) == pytest.approx(70.0, abs=1e-6)
    assert between_waypoints_distance(truth, points[:1], 0.5) == 0.0
    assert between_waypoints_distance([], points, 0.5) == 0.0
    # the whole flight is flown_distance
    from sitl.truth import flown_distance

    assert flown_distance(truth) == pytest.approx(140.0, abs=1e-6)


def test_arrival_indices_respect_visit_order():
    # passes B on the way to A, then comes back to B: B's arrival must be the later one
    truth = flight([(0, 0), (10, 0), (20, 0), (10, 0)])
    idx = arrival_indices(truth, [(20, 0), (10, 0)], 0.5)
    assert truth[idx[0]]["east"] == pytest.approx(20.0)
    assert idx[1] > idx[0] and truth[idx[1]]["east"] == pytest.approx(10.0)
    assert arrival_indices(truth, [(99, 99), (10, 0)], 0.5) == [None, None]


def test_visits_from_companion_log_use_raw_fixed_point_readings():
    events = [
        {"t": 100.0, "kind": LogKind.BOOT, "drone": 2},
        {"t": 101.0, "kind": LogKind.REPORT_SENT, "report": "Heading", "drone": 2, "waypoint": 2, "version": 1},
        {"t": 105.0, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 2, "waypoint": 2, "reading": 1000},
        {"t": 106.0, "kind": LogKind.REPORT_RECEIVED, "report": "Arrived", "drone": 1, "waypoint": 1, "reading": 0},
        {"t": 109.0, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 2, "waypoint": 5,
         "reading": NO_READING},
        {"t": 110.0, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 2, "waypoint": 5, "reading": 0},
        {"t": "bad", "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 2, "waypoint": 6, "reading": 0},
    ]
    visits = results.visits_from_log(2, events)
    assert visits == [Visit(2, 2, 105.0, 1.0, "log"), Visit(2, 5, 109.0, None, "log")]


def test_read_jsonl_skips_torn_lines(tmp_path):
    path = tmp_path / "log.jsonl"
    path.write_text('{"t": 1, "kind": "a"}\n[1, 2]\nnot json\n{"t": 2, "kind": "b"}\n{"t": 3, "ki')
    assert [e["kind"] for e in read_jsonl(path)] == ["a", "b"]
    assert read_jsonl(tmp_path / "missing.jsonl") == []


def test_merge_visits_keeps_earliest_time_and_real_reading():
    swarm = [Visit(1, 3, 10.2, None), Visit(2, 4, 12.0, 0.0)]
    logs = [Visit(1, 3, 10.0, 1.0, "log"), Visit(1, 5, 15.0, 0.0, "log")]
    merged = results.merge_visits(swarm, logs)
    assert [(v.drone, v.waypoint, v.t, v.reading) for v in merged] == [
        (1, 3, 10.0, 1.0), (2, 4, 12.0, 0.0), (1, 5, 15.0, 0.0)]


@pytest.fixture
def mission(small_mission):
    return load_mission(small_mission)


def _run(strategy, mission, routes, sim_start=1000.0, errors=(), exit_codes=None):
    """A StrategyRun where drone d flies home -> its route -> home, one metre per second."""
    pos = {w.id: (w.east, w.north) for w in mission.waypoints}
    drones, visits = {}, []
    for d, route in routes.items():
        # each drone in its own altitude layer, taking off after the one before it is up
        truth = flight([(0.0, 0.0), *[pos[w] for w in route], (0.0, 0.0)], t0=1.0 + 4.0 * (d - 1))
        for r in truth:
            r["up"] = 12.0 * d if r["in_air"] else 0.0
        drones[d] = DroneRun(d, truth=truth, exit_code=(exit_codes or {}).get(d, 0))
        for w, k in zip(route, arrival_indices(truth, [pos[w] for w in route], 0.5), strict=False):
            chem = 1.0 if w == 3 else 0.0
            visits.append(Visit(d, w, sim_start + truth[k]["t"] + 0.05, chem))
    return StrategyRun(strategy, drones, visits=visits, sim_start=sim_start, launched_at=sim_start - 2,
                       errors=list(errors))


def test_strategy_summary_distances_times_and_finds(mission):
    run = _run("ot", mission, {1: [1, 3], 2: [2]})
    s = results.strategy_summary(mission, run)
    d1 = s["drones"]["1"]
    leg = math.hypot(20, 20)  # WP1 (-20, 20) -> WP3 (0, 40)
    assert d1["between_waypoints_m"] == pytest.approx(leg, abs=0.2)
    assert d1["distance_m"] == pytest.approx(leg * 2 + 40.0, abs=0.2)  # + home legs (28.3 + 40)
    assert s["drones"]["2"]["between_waypoints_m"] == 0.0
    assert [v["waypoint"] for v in d1["visited"]] == [1, 3]
    assert d1["visited"][0]["t_s"] == pytest.approx(math.hypot(20, 20), abs=1.2)
    assert s["complete"] and s["unvisited"] == []
    assert [f["waypoint"] for f in s["chemical_finds"]] == [3]
    assert s["chemical_finds"][0]["drone"] == 1
    assert s["mission_time_s"] > s["survey_time_s"] > 0
    assert s["total_distance_m"] == pytest.approx(d1["distance_m"] + s["drones"]["2"]["distance_m"], abs=0.2)


def test_incomplete_when_a_waypoint_is_missing_or_a_companion_crashed(mission):
    s = results.strategy_summary(mission, _run("ot", mission, {1: [1], 2: [2]}))
    assert not s["complete"] and s["unvisited"] == [3] and s["chemical_finds"] == []
    crashed = _run("ot", mission, {1: [1, 3], 2: [2]}, exit_codes={2: 1})
    crashed.drones[2].stderr_tail = "boom"
    s = results.strategy_summary(mission, crashed)
    assert not s["complete"] and s["crashed_drones"] == [2] and s["drones"]["2"]["stderr_tail"] == "boom"


def test_results_document_table_and_ratio(mission):
    runs = [_run("ot", mission, {1: [1, 3], 2: [2]}), _run("greedy", mission, {1: [1, 2], 2: [3]})]
    doc = results.results_document(mission, runs)
    json.dumps(doc)  # serialisable
    ot, greedy = doc["strategies"]["ot"], doc["strategies"]["greedy"]
    ratio = ot["total_distance_m"] / greedy["total_distance_m"]
    assert doc["comparison"]["ratio_flown"] == pytest.approx(ratio, abs=1e-3)
    assert doc["comparison"]["ratio_between_waypoints"] == pytest.approx(
        ot["total_between_waypoints_m"] / greedy["total_between_waypoints_m"], abs=1e-3)
    assert doc["complete"]
    assert [w["chemical"] for w in doc["mission"]["waypoints"]] == [False, False, True]
    table = results.table_one(doc)
    lines = table.splitlines()
    assert "greedy" in lines[2] and "OT" in lines[2]
    assert any(line.startswith("Total") for line in lines)
    assert "OT/greedy:" in table and "paper: 346 m / 426 m = 0.81" in table
    assert "WP3" in table and "by UAV 1" in table and "by UAV 2" in table
    row1 = next(line for line in lines if line.startswith("1 "))
    assert f"{greedy['drones']['1']['between_waypoints_m']:.0f} m" in row1


def test_table_for_one_strategy_and_for_nothing(mission):
    doc = results.results_document(mission, [_run("greedy", mission, {1: [1], 2: [2]})])
    table = results.table_one(doc)
    assert "OT/greedy" not in table and "INCOMPLETE" in table and "not visited: 3" in table
    assert "not found" in table
    assert results.table_one({"strategies": {}}) == "no strategy was flown"


def test_table_lists_routes(mission):
    doc = results.results_document(mission, [_run("ot", mission, {1: [1, 3], 2: [2]}),
                                            _run("greedy", mission, {1: [2, 1], 2: [3]})])
    table = results.table_one(doc)
    assert "  greedy UAV 1: 2 > 1;  UAV 2: 3" in table
    assert "  OT     UAV 1: 1 > 3;  UAV 2: 2" in table


def test_concentration_finds_need_more_than_a_trace(small_mission):
    text = small_mission.read_text().replace(
        "[[world.sources]]", '[world.sensor]\nmodel = "concentration"\n\n[[world.sources]]')
    small_mission.write_text(text.replace("radius_m = 5.0", "radius_m = 5.0\nstrength = 2.0"))
    mission = load_mission(small_mission)
    assert results.find_threshold(mission) == pytest.approx(2.0 * math.exp(-0.5))
    run = _run("ot", mission, {1: [1, 3], 2: [2]})
    run.visits = [Visit(v.drone, v.waypoint, v.t, 0.01 if v.waypoint != 3 else 1.9) for v in run.visits]
    s = results.strategy_summary(mission, run)
    assert [f["waypoint"] for f in s["chemical_finds"]] == [3]
    assert s["find_threshold"] == pytest.approx(1.2131, abs=1e-3)


def test_one_arrival_reader_for_runner_drill_and_audit():
    """`log_schema.arrivals` decides what an ARRIVED record is, for every reader of the log."""
    from swarmot.companion.log_schema import arrivals, arrivals_from_logs, first_arrivals
    from swarmot.drill.checker import arrivals as checker_arrivals

    log = [
        {"t": 5.0, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 1, "waypoint": 3, "reading": 1500,
         "sequence": 7},
        {"t": 5.0, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 1, "waypoint": 3, "reading": 1500,
         "sequence": 7},
        # no companion writes this one
        {"t": 6.0, "kind": LogKind.REPORT_SENT, "report": "ARRIVED", "drone": 1, "waypoint": 4, "sequence": 8},
        {"t": 7.0, "kind": LogKind.REPORT_RECEIVED, "report": "Arrived", "drone": 2, "waypoint": 5, "sequence": 3},
        {"t": 8.0, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 1, "waypoint": 3, "reading": NO_READING,
         "sequence": 9},
        {"t": None, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 1, "waypoint": 6, "sequence": 10},
        {"t": 9.0, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 1, "waypoint": "6", "sequence": 11},
    ]
    every = arrivals(log)
    assert [(a.waypoint, a.t, a.reading, a.sequence) for a in every] == [(3, 5.0, 1.5, 7), (3, 8.0, None, 9)]
    assert checker_arrivals is arrivals
    assert [(a.waypoint, a.t) for a in first_arrivals(log, 1)] == [(3, 5.0)]
    assert first_arrivals(log, 2) == []
    assert arrivals_from_logs({1: log}) == [(1, 3, 5.0)]
    assert results.visits_from_log(1, log) == [Visit(1, 3, 5.0, 1.5, "log")]


def test_results_json_holds_the_fence_and_a_run_without_breach_is_complete(mission):
    doc = results.results_document(mission, [_run("ot", mission, {1: [1, 3], 2: [2]})])
    fence = json.loads(json.dumps(doc))["strategies"]["ot"]["fence"]
    assert fence["derived"] is True and fence["margin_m"] == mission.geofence.margin_m
    assert fence["ceiling_m"] == mission.max_altitude_m and fence["floor_m"] is None
    [zone] = fence["zones"]
    assert zone["inclusion"] and zone["shape"] == "polygon" and len(zone["points"]) == len(zone["points_geo"]) >= 3
    lat, lon = zone["points_geo"][0]
    east, north, _ = mission.frame.to_enu(type(mission.home)(lat, lon, mission.home.alt))
    assert (east, north) == pytest.approx(tuple(zone["points"][0]), abs=0.01)
    assert fence["ok"] and fence["breaches"] == [] and fence["broken"] == []
    assert doc["strategies"]["ot"]["complete"]
    assert "  OT     fence: derived, 1 zone(s), no breach" in results.table_one(doc)


def test_a_fence_breach_makes_the_run_incomplete_and_is_printed(mission):
    run = _run("ot", mission, {1: [1, 3], 2: [2]})
    far = mission.geofence.allowed.bounds[2] + 30.0  # 30 m east of the fence's easternmost point
    truth = run.drones[2].truth
    k = len(truth) // 2
    truth[k:k] = [dict(truth[k], t=truth[k]["t"] - 0.5, east=far, north=0.0, mode="RTL")]
    s = results.strategy_summary(mission, run)
    assert not s["complete"]
    assert s["incomplete_because"][-1].startswith("fence broken by 1 breach of 1 drone (worst: drone 2, ")
    [b] = s["fence"]["breaches"]
    assert b["drone"] == 2 and b["kinds"] == ["horizontal"] and b["east"] == pytest.approx(far)
    # the mode changed on the breach's first record: that is the response, at once
    assert b["autopilot"]["mode_at_start"] == "RTL" and b["autopilot"]["response_mode"] == "RTL"
    assert b["autopilot"]["response_delay_s"] == 0.0
    assert b["autopilot"]["landed_from_launch_m"] == pytest.approx(0.0, abs=0.01)
    table = results.table_one(results.results_document(mission, [run]))
    assert "OT     fence: 1 breach — drone 2 " in table and "OT: FENCE BROKEN: drone 2 " in table


def test_a_forged_arrival_is_reported_not_flown_and_the_run_is_not_complete(mission):
    """#23: a signed `Arrived(2, 3)` heard by the listener while drone 2's track never went near
    WP3 (drone 1 flew WP1 only): not a visit, listed with drone, waypoint and time, and said."""
    run = _run("ot", mission, {1: [1], 2: [2]})
    run.visits.append(Visit(2, 3, run.sim_start + 12.0, 0.0))  # the forgery, 12 s into the truth clock
    s = results.strategy_summary(mission, run)
    assert not s["complete"]
    assert [(u["drone"], u["waypoint"], u["why"]) for u in s["reported_not_flown"]] == [(2, 3, "not flown")]
    assert s["reported_not_flown"][0]["t_s"] is not None and s["reported_not_flown"][0]["closest_m"] > 2.5
    assert "reported, not flown: WP3 by drone 2" in s["incomplete_because"]
    assert s["unvisited"] == [3] and [v["waypoint"] for v in s["drones"]["2"]["visited"]] == [2]
    table = results.table_one(results.results_document(mission, [run]))
    assert "REPORTED, NOT FLOWN: WP3 by UAV 2" in table
    # the same visit, flown, counts
    honest = _run("ot", mission, {1: [1], 2: [2, 3]})
    assert results.strategy_summary(mission, honest)["complete"]


def test_a_drone_without_a_track_has_its_visits_listed_as_no_track(mission):
    run = _run("ot", mission, {1: [1, 3], 2: [2]})
    run.drones[2].truth = []  # e.g. --vehicles and its tlog is missing
    s = results.strategy_summary(mission, run)
    assert not s["complete"] and [(u["drone"], u["why"]) for u in s["reported_not_flown"]] == [(2, "no track")]
    assert "reported, no track: WP2 by drone 2" in s["incomplete_because"]


def test_chemical_table_says_no_reading_when_the_visit_took_none(mission):
    run = _run("ot", mission, {1: [1, 3], 2: [2]})
    run.visits = [Visit(v.drone, v.waypoint, v.t, None if v.waypoint == 3 else v.reading) for v in run.visits]
    table = results.table_one(results.results_document(mission, [run]))
    row = next(line for line in table.splitlines() if line.strip().startswith("WP3"))
    assert "no reading" in row and "not found" not in row
