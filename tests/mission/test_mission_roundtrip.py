"""Writing a mission (or an imported plan) as TOML and loading it back changes nothing."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.geo import GeoPoint
from swarmot.mission import (
    ImportedPlan,
    ImportedWaypoint,
    import_plan_file,
    load_mission,
    mission_toml,
    parse_mission_toml,
    plan_document,
    world_scenario_toml,
)
from swarmot.mission.writer import toml_document

from ..hypothesis_profiles import examples

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def test_import_write_load_gives_the_same_waypoints(tmp_path: Path) -> None:
    for sample in ("survey.plan", "survey.waypoints"):
        plan = import_plan_file(MISSIONS / "samples" / sample)
        text = toml_document(plan_document(plan, name="rt", drone_count=2))
        out = tmp_path / f"{sample}.toml"
        out.write_text(text)
        mission = load_mission(out)
        assert [(w.geo.lat, w.geo.lon) for w in mission.waypoints] == [(w.lat, w.lon) for w in plan.waypoints]
        assert mission.home == plan.home
        assert len(mission.drones) == 2
        direct = load_mission(MISSIONS / "samples" / sample, drone_count=2)
        assert direct.waypoints == mission.waypoints


def test_bundled_missions_survive_mission_toml(tmp_path: Path) -> None:
    for path in (MISSIONS / "default.toml", MISSIONS / "large.toml", MISSIONS / "case_study.toml"):
        original = load_mission(path)
        copy = tmp_path / path.name
        copy.write_text(mission_toml(original, base_dir=tmp_path))
        again = load_mission(copy)
        assert again.drones == original.drones and again.world.sensor == original.world.sensor
        assert again.swarm.key == original.swarm.key
        for a, b in zip(again.waypoints, original.waypoints, strict=True):
            assert (a.name, a.geo, a.importance) == (b.name, b.geo, b.importance)
            assert all(abs(x - y) < 1e-6 for x, y in zip(a.enu, b.enu, strict=True))


def test_world_scenario_format() -> None:
    mission = load_mission(MISSIONS / "default.toml")
    text = world_scenario_toml(mission)
    assert text.startswith('[sensor]\nname = "CHEM"\nrate_hz = 2.0\nmodel = "binary"\n[[sources]]\neast = -19.0\n'
                           "north = 72.0\nradius_m = 12.0\nstrength = 1.0\n")
    data = tomllib.loads(text)
    assert set(data) == {"sensor", "sources", "vehicles"}
    assert data["sources"][2] == {"east": 62.0, "north": 72.0, "radius_m": 12.0, "strength": 1.0}
    assert data["vehicles"] == [{"id": 1, "east": -5.0, "north": 5.0}, {"id": 2, "east": 5.0, "north": 5.0},
                                {"id": 3, "east": -5.0, "north": -5.0}]  # the launch grid


def test_world_scenario_without_sources_is_still_valid() -> None:
    mission = load_mission(MISSIONS / "samples" / "survey.plan")
    assert tomllib.loads(world_scenario_toml(mission)) == {
        "sensor": {"name": "CHEM", "rate_hz": 2.0, "model": "binary"},
        "vehicles": [{"id": 1, "east": -5.0, "north": 5.0}, {"id": 2, "east": 5.0, "north": 5.0},
                     {"id": 3, "east": -5.0, "north": -5.0}]}


# Waypoints within a few km of a home anywhere but the poles; names with awkward characters.
# Points sit on a 2e-4 degree grid (>= 7 m apart below 70 degrees latitude) plus jitter, so no
# two fall within the 2 m acceptance radius.
homes = st.builds(GeoPoint, st.floats(-70, 70), st.floats(-179, 179), st.floats(-100, 3000))
cells = st.tuples(st.integers(-100, 100), st.integers(-100, 100))
jitter = st.floats(-4e-5, 4e-5)
names = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=12).filter(str.strip)


@settings(max_examples=examples(60), deadline=None)
@given(home=homes, points=st.lists(st.tuples(cells, jitter, jitter, names), min_size=1, max_size=40,
                                   unique_by=(lambda p: p[0], lambda p: p[3])))
def test_random_waypoint_sets_round_trip_through_toml(home: GeoPoint, points) -> None:
    waypoints = tuple(ImportedWaypoint(home.lat + i * 2e-4 + dlat, home.lon + j * 2e-4 + dlon, 30.0, name)
                      for (i, j), dlat, dlon, name in points)
    plan = ImportedPlan("gen", "generated", home, waypoints)
    mission = parse_mission_toml(toml_document(plan_document(plan, name="h", drone_count=1)), "gen.toml", Path("."))
    assert [(w.geo.lat, w.geo.lon, w.name) for w in mission.waypoints] == [(w.lat, w.lon, w.name) for w in waypoints]
    assert mission.home == home
    assert all(w.geo.alt == home.alt + 30.0 for w in mission.waypoints)


def test_simulator_reads_the_default_world_as_designed() -> None:
    """Contract with sitl/: its scenario parser accepts our file and exactly WP5, 7, 8 read 1."""
    scenario = pytest.importorskip("sitl.scenario")
    mission = load_mission(MISSIONS / "default.toml")
    world = scenario.parse_scenario(tomllib.loads(world_scenario_toml(mission)))
    readings = {w.id: world.sample(w.east, w.north) for w in mission.waypoints}
    assert [i for i, r in readings.items() if r == 1.0] == [5, 7, 8]
    assert all(r in (0.0, 1.0) for r in readings.values())


def test_direct_load_of_a_small_plan_uses_one_drone_per_waypoint(tmp_path: Path) -> None:
    wpl = tmp_path / "two.waypoints"
    wpl.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t41.39\t-73.95\t50\t1\n"
                   "1\t0\t3\t16\t0\t0\t0\t0\t41.3905\t-73.95\t20\t1\n"
                   "2\t0\t3\t16\t0\t0\t0\t0\t41.391\t-73.95\t20\t1\n")
    assert len(load_mission(wpl).drones) == 2
    assert len(load_mission(wpl, drone_count=1).drones) == 1
