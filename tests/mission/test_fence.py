"""The mission's geofence: schema, derived fences, the pre-flight containment check, QGC geoFence
import and export, and the bundled and generated surveys inside their fences."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from swarmot.mission import MissionError, load_mission, mission_toml, parse_qgc_plan
from swarmot.mission.containment import fence_problems, refuse_outside_fence
from swarmot.mission.fence import DEFAULT_FENCE_MARGIN_M, derive_fence
from swarmot.mission.loader import parse_mission_toml
from swarmot.mission.synthetic import survey_mission
from swarmot.mission.writer import plan_json

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"
DEFAULT = (MISSIONS / "default.toml").read_text(encoding="utf-8")
SQUARE = "[fence]\n\n[[fence.polygons]]\npoints_m = [[-80.0, 160.0], [85.0, 160.0], [85.0, -30.0], [-80.0, -30.0]]\n"


def _mission(text: str):
    return parse_mission_toml(text, "x.toml", MISSIONS)


def _with_fence(fence: str, text: str = DEFAULT) -> str:
    start = text.index("[fence]")
    end = text.index("[swarm]")
    return text[:start] + fence + "\n" + text[end:]


def test_the_default_mission_has_its_fence_and_case_study_a_derived_one():
    default = load_mission(MISSIONS / "default.toml")
    assert default.fence is not None and not default.geofence.derived
    assert default.geofence.ceiling_m == default.max_altitude_m
    case = load_mission(MISSIONS / "case_study.toml")
    assert case.fence is None and case.geofence.derived
    assert "derived" in case.geofence.describe()[0] and "20 m margin" in case.geofence.describe()[0]


@pytest.mark.parametrize("name", ["default", "case_study", "large", "swarm50"])
def test_bundled_missions_stay_inside_their_fences(name):
    assert fence_problems(load_mission(MISSIONS / f"{name}.toml")) == []


@pytest.mark.parametrize("drones,waypoints,seed", [(10, 40, 1), (30, 120, 2), (50, 200, 3)])
def test_generated_surveys_carry_a_fence_around_field_and_grid(drones, waypoints, seed):
    mission = survey_mission(drones, waypoints, seed=seed)
    assert mission.fence is not None
    assert fence_problems(mission) == []
    fence = mission.geofence
    for d in mission.drones:  # the launch grid is inside, with its margin
        assert fence.allowed.exterior.distance(__import__("shapely").Point(mission.slot(d.id))) >= 20.0


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-500, 500), st.floats(-500, 500)), min_size=1, max_size=60),
       st.floats(5.0, 60.0))
@example([(0.0, 0.0), (0.0, 1.0), (1e-14, 100.1)], 11.0)  # a sliver: GEOS bevelled its corners onto the points
def test_a_derived_fence_holds_every_point_with_its_margin(points, margin):
    fence = derive_fence(points, 120.0, margin)
    assert fence.item_count <= 24
    import shapely

    for p in points:
        assert fence.outside_m(*p) == 0.0
        assert fence.allowed.exterior.distance(shapely.Point(p)) >= margin - 1e-6


def test_a_waypoint_outside_is_named_with_its_distance():
    text = DEFAULT.replace('name = "WP12"\neast = 20.0\nnorth = 135.0', 'name = "WP12"\neast = 20.0\nnorth = 190.0')
    mission = _mission(text)
    problems = fence_problems(mission)
    assert problems == ["waypoints[12] ('WP12') is 30.0 m outside the fence"]
    with pytest.raises(MissionError, match=r"x.toml: leaves its fence .*waypoints\[12\] \('WP12'\) is 30.0 m outside"):
        refuse_outside_fence(mission)


def test_a_slot_outside_and_a_leg_through_an_exclusion_are_refused():
    fence = SQUARE + "\n[[fence.circles]]\neast = 0.0\nnorth = 65.0\nradius_m = 8.0\ninclusion = false\n"
    problems = fence_problems(_mission(_with_fence(fence)))
    assert problems and all("straight leg" in p for p in problems[:-1])
    assert any("waypoints[5]" in p and "waypoints[6]" in p for p in problems)  # WP5 (-15,65) - WP6 (25,72)
    small = "[fence]\n\n[[fence.polygons]]\npoints_m = [[-70.0, 150.0], [70.0, 150.0], [70.0, -2.0], [-70.0, -2.0]]\n"
    problems = fence_problems(_mission(_with_fence(small)))
    assert any("drone 3's launch slot" in p and "3.0 m outside" in p for p in problems)


@pytest.mark.parametrize("fence,error", [
    ("[fence]\n[[fence.polygons]]\npoints_m = [[0.0, 0.0], [10.0, 0.0]]\n", "at least 3 vertices"),
    ("[fence]\n[[fence.polygons]]\npoints_m = [[0, 0], [100, 100], [100, 0], [0, 100]]\n", "not simple"),
    ("[fence]\n[[fence.polygons]]\npoints_m = [[0, 0], [100, 0], [0, 100]]\ninclusion = false\n",
     "at least one inclusion"),
    (SQUARE.replace("[fence]\n", "[fence]\nmargin_m = 30.0\n"), "applies only to a derived fence"),
    ("[fence]\n[[fence.polygons]]\npoints = [[41.39, -73.95], [41.39, -73.94]]\npoints_m = [[0, 0]]\n",
     "one of the two"),
    ("[fence]\n[[fence.polygons]]\npoints_m = [[0, 0], [100, 0], [0, 'x']]\n", r"points_m\[2\]"),
    ("[fence]\nfloor_m = 25.0\n", "must be below altitude_m"),
    ("[fence]\nmargin_m = 1.0\n", "margin_m"),
    ("[fence]\n[[fence.circles]]\neast = 0.0\nnorth = 0.0\nradius_m = 0.0\n", "radius_m"),
    ("[fence]\n[[fence.polygons]]\npoints_m = " + str([[i, (i * 7) % 13] for i in range(70)]) + "\n", "at most 64"),
    ("[fence]\nfences = 1\n", "unknown key"),
])
def test_bad_fences_are_refused_naming_the_field(fence, error):
    with pytest.raises(MissionError, match=error) as info:
        _mission(_with_fence(fence))
    assert str(info.value).startswith("x.toml: ")


def test_a_written_mission_keeps_its_fence_bit_for_bit(tmp_path):
    for name in ("default", "case_study", "swarm50"):
        mission = load_mission(MISSIONS / f"{name}.toml")
        back = parse_mission_toml(mission_toml(mission, MISSIONS), "w.toml", MISSIONS)
        assert back.fence == mission.fence and back.geofence == mission.geofence


PLAN = {
    "fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
    "geoFence": {"version": 2, "breachReturn": [41.3906, -73.957, 60],
                 "polygons": [{"inclusion": True, "version": 1, "polygon": [
                     [41.3920, -73.9585], [41.3920, -73.9555], [41.3900, -73.9555], [41.3900, -73.9585]]},
                     {"inclusion": False, "version": 1, "polygon": [
                         [41.3915, -73.9563], [41.3915, -73.9560], [41.3912, -73.9560]]}],
                 "circles": [{"inclusion": True, "version": 1,
                              "circle": {"center": [41.3905, -73.9570], "radius": 40}}]},
    "mission": {"version": 2, "firmwareType": 12, "plannedHomePosition": [41.3905, -73.957, 55], "items": [
        {"type": "SimpleItem", "command": 16, "frame": 3,
         "params": [0, 0, 0, None, 41.3908 + k * 0.0002, -73.9572, 20]} for k in range(5)]},
    "rallyPoints": {"version": 2, "points": []},
}


def _zones(plan: dict) -> list:
    fence = plan["geoFence"]
    return ([(p["inclusion"], [tuple(v[:2]) for v in p["polygon"]]) for p in fence["polygons"]]
            + [(c["inclusion"], tuple(c["circle"]["center"][:2]), c["circle"]["radius"]) for c in fence["circles"]])


def test_a_plan_geofence_round_trips_through_import_and_export(tmp_path):
    source = tmp_path / "survey.plan"
    source.write_text(json.dumps(PLAN), encoding="utf-8")
    mission = load_mission(source)
    assert mission.fence is not None and len(mission.fence.zones) == 3
    assert [z.inclusion for z in mission.fence.zones] == [True, False, True]
    out = subprocess.run([sys.executable, "-m", "swarmot", "mission", "import", str(source), "-o",
                          str(tmp_path / "survey.toml")], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    exported = tmp_path / "back.plan"
    out = subprocess.run([sys.executable, "-m", "swarmot", "mission", "export", str(tmp_path / "survey.toml"),
                          "-o", str(exported)], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    back = json.loads(exported.read_text(encoding="utf-8"))
    assert parse_qgc_plan(exported.read_text(encoding="utf-8"), str(exported)).fence
    for a, b in zip(_zones(PLAN), _zones(back), strict=True):
        assert a[0] == b[0]
        if len(a) == 3:
            assert max(abs(x - y) for x, y in zip(a[1], b[1], strict=True)) < 1e-9 and abs(a[2] - b[2]) < 1e-9
        else:
            assert max(abs(x - y) for p, q in zip(a[1], b[1], strict=True) for x, y in zip(p, q, strict=True)) < 1e-9


@pytest.mark.parametrize("fence,error", [
    ({"version": 1, "polygons": []}, "geoFence.version"),
    ({"version": 2, "polygons": [{"inclusion": True, "polygon": [[41.0, -73.0]]}]}, r"geoFence.polygons\[0\].polygon"),
    ({"version": 2, "circles": [{"inclusion": "yes", "circle": {"center": [41.0, -73.0], "radius": 5}}]},
     "inclusion"),
    ({"version": 2, "circles": [{"circle": {"center": [41.0, -73.0], "radius": -5}}]}, "radius"),
    ({"version": 2, "polygons": [{"polygon": [[41.0, -73.0], [91.0, -73.0], [41.1, -73.1]]}]}, "latitude"),
])
def test_bad_plan_geofences_are_refused(fence, error):
    plan = {**PLAN, "geoFence": fence}
    with pytest.raises(MissionError, match=error):
        parse_qgc_plan(json.dumps(plan), "p.plan")


def test_plan_export_writes_the_derived_fence_as_drawn():
    mission = load_mission(MISSIONS / "case_study.toml")
    doc = plan_json(mission)
    assert doc["fileType"] == "Plan" and doc["geoFence"]["version"] == 2
    assert len(doc["geoFence"]["polygons"]) == 1 and doc["geoFence"]["polygons"][0]["inclusion"] is True
    assert len(doc["mission"]["items"]) == len(mission.waypoints)


def test_mission_check_refuses_a_waypoint_outside_with_exit_2(tmp_path):
    text = DEFAULT.replace('name = "WP12"\neast = 20.0\nnorth = 135.0', 'name = "WP12"\neast = 20.0\nnorth = 190.0')
    path = tmp_path / "out.toml"
    path.write_text(text.replace('key_file = "default.key"', f'key_file = "{MISSIONS / "default.key"}"'),
                    encoding="utf-8")
    out = subprocess.run([sys.executable, "-m", "swarmot", "mission", "check", str(path)], capture_output=True,
                         text=True)
    assert out.returncode == 2
    assert "waypoints[12] ('WP12') is 30.0 m outside the fence" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    ok = subprocess.run([sys.executable, "-m", "swarmot", "mission", "check", str(MISSIONS / "case_study.toml")],
                        capture_output=True, text=True)
    assert ok.returncode == 0 and "fence      derived" in ok.stdout


def test_default_margin_is_documented_in_the_schema():
    assert f"margin_m [{DEFAULT_FENCE_MARGIN_M}]" in (ROOT / "swarmot/mission/loader.py").read_text(encoding="utf-8")


def test_inclusion_zones_intersect_as_the_autopilots_judge_them():
    two = SQUARE + "\n[[fence.circles]]\neast = 0.0\nnorth = 60.0\nradius_m = 100.0\n"
    fence = _mission(_with_fence(two)).geofence
    assert fence.outside_m(-75.0, 155.0) > 0.0  # inside the square, outside the circle: outside
    assert fence.outside_m(0.0, 60.0) == 0.0
    apart = SQUARE + "\n[[fence.circles]]\neast = 500.0\nnorth = 500.0\nradius_m = 50.0\n"
    with pytest.raises(MissionError, match="allows nowhere"):
        _mission(_with_fence(apart))
