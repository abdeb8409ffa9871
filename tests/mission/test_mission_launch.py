"""Launch slots, min_separation_m and max_altitude_m: defaults, explicit slots, errors, writing.

Every drone gets its own slot (its vehicle's home) so no two drones stand on one spot; the
loader always fills `Mission.launch`, and a `Mission` built directly falls back to the same grid.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import pytest

import swarmot.cli
from swarmot.geo import GeoPoint
from swarmot.mission import MissionError, load_mission, mission_toml, world_scenario_toml
from swarmot.mission.model import (
    DEFAULT_MAX_ALTITUDE_M,
    DEFAULT_MIN_SEPARATION_M,
    Drone,
    LaunchLayout,
    Mission,
    Waypoint,
    layout_positions,
)
from swarmot.mission.summary import summarize

from .mission_texts import VALID

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def with_drones(count: int, extra: str = "", mission: str = "") -> str:
    """VALID with `count` drones (and as many waypoints), `mission` keys and `extra` tables."""
    text = VALID.replace("count = 2", f"count = {count}").replace("id = 7", "id = 7\n" + mission)
    waypoints = "".join(f"\n[[waypoints]]\neast = {10.0 * k}\nnorth = 300.0\n" for k in range(count))
    return text.replace("[world.sensor]", waypoints + extra + "\n[world.sensor]")


def slots(mission: Mission) -> dict[int, tuple[float, float]]:
    return {s.drone: (s.east, s.north) for s in mission.launch}


def closest(points: list[tuple[float, float]]) -> float:
    return min(math.dist(a, b) for i, a in enumerate(points) for b in points[i + 1:])


# --------------------------------------------------------------------------- defaults


def test_defaults_give_a_grid_at_twice_the_separation(write_mission) -> None:
    m = load_mission(write_mission(VALID))
    assert (m.min_separation_m, m.max_altitude_m) == (DEFAULT_MIN_SEPARATION_M, DEFAULT_MAX_ALTITUDE_M) == (5.0, 120.0)
    assert slots(m) == {1: (-5.0, 0.0), 2: (5.0, 0.0)}  # 2 columns, one row, centred on home
    assert m.launch_layout == LaunchLayout("grid", 10.0, 0.0)
    for s in m.launch:
        assert s.enu == (s.east, s.north, 0.0) and s.geo.alt == m.home.alt
        assert all(abs(a - b) < 1e-6 for a, b in zip(m.frame.to_enu(s.geo), s.enu, strict=True))
    assert m.slot(2) == (5.0, 0.0)
    with pytest.raises(KeyError):
        m.slot(9)


@pytest.mark.parametrize("count,expected", [
    (1, {1: (0.0, 0.0)}),
    (3, {1: (-5.0, 5.0), 2: (5.0, 5.0), 3: (-5.0, -5.0)}),  # 2 columns, rows north to south
    (4, {1: (-5.0, 5.0), 2: (5.0, 5.0), 3: (-5.0, -5.0), 4: (5.0, -5.0)}),
    (5, {1: (-10.0, 5.0), 2: (0.0, 5.0), 3: (10.0, 5.0), 4: (-10.0, -5.0), 5: (0.0, -5.0)}),
])
def test_grid_is_ceil_sqrt_columns_in_id_order_centred_on_home(write_mission, count, expected) -> None:
    assert slots(load_mission(write_mission(with_drones(count)))) == expected


def test_grid_of_many_drones_is_centred_and_separated() -> None:
    positions = layout_positions(range(1, 51), "grid", 12.0)
    assert len(positions) == 50 and closest(list(positions.values())) == pytest.approx(12.0)
    easts = [e for e, _ in positions.values()]
    norths = [n for _, n in positions.values()]
    assert max(easts) == -min(easts) == 3.5 * 12.0  # 8 columns
    assert max(norths) == -min(norths) == 3.0 * 12.0  # 7 rows, the last one partly filled


def test_grid_follows_drone_ids_not_their_order(write_mission) -> None:
    m = load_mission(write_mission(with_drones(3).replace("count = 3", "ids = [9, 2, 5]")))
    assert slots(m) == {2: (-5.0, 5.0), 5: (5.0, 5.0), 9: (-5.0, -5.0)}
    assert [s.drone for s in m.launch] == [9, 2, 5]  # Mission.launch is in drone order


def test_line_spacing_and_heading(write_mission) -> None:
    m = load_mission(write_mission(with_drones(3, '[launch]\nlayout = "line"\nspacing_m = 7.5\n')))
    assert slots(m) == {1: (-7.5, 0.0), 2: (0.0, 0.0), 3: (7.5, 0.0)}
    turned = load_mission(write_mission(with_drones(3, '[launch]\nlayout = "line"\nheading_deg = 90\n')))
    assert slots(turned) == {1: (0.0, 10.0), 2: (0.0, 0.0), 3: (0.0, -10.0)}  # clockwise: east -> south
    m = load_mission(write_mission(with_drones(4, "[launch]\nheading_deg = 30\n")))
    points = list(slots(m).values())
    assert closest(points) == pytest.approx(10.0)
    assert sum(e for e, _ in points) == pytest.approx(0.0, abs=1e-9)
    assert sum(n for _, n in points) == pytest.approx(0.0, abs=1e-9)


def test_default_spacing_follows_min_separation(write_mission) -> None:
    m = load_mission(write_mission(with_drones(2, mission="min_separation_m = 8\n")))
    assert m.min_separation_m == 8.0 and slots(m) == {1: (-8.0, 0.0), 2: (8.0, 0.0)}


def test_mission_built_directly_falls_back_to_the_loaders_grid(write_mission) -> None:
    loaded = load_mission(write_mission(with_drones(5)))
    direct = Mission(name="d", id=1, home=loaded.home, drones=loaded.drones, waypoints=loaded.waypoints)
    assert direct.launch == ()
    assert {d.id: direct.slot(d.id) for d in direct.drones} == slots(loaded)
    spaced = dataclasses.replace(direct, min_separation_m=4.0)
    assert spaced.slot(1) == (-8.0, 4.0)
    with pytest.raises(KeyError):
        direct.slot(42)


def test_mission_built_directly_with_one_drone() -> None:
    home = GeoPoint(41.0, -73.0, 10.0)
    m = Mission(name="one", id=1, home=home, drones=(Drone(4),),
                waypoints=(Waypoint(1, "WP1", home, (0.0, 0.0, 20.0)),))
    assert m.slot(4) == (0.0, 0.0)


# --------------------------------------------------------------------------- explicit slots


EXPLICIT = """
[[launch.slots]]
drone = 2
lat = 41.3901
lon = -73.9502

[[launch.slots]]
drone = 1
east = -20.0
north = -3.5
"""


def test_explicit_slots_in_both_position_forms(write_mission) -> None:
    m = load_mission(write_mission(with_drones(2, EXPLICIT)))
    assert [s.drone for s in m.launch] == [1, 2]  # drone order, whatever the file's order
    one, two = m.launch
    assert one.enu == (-20.0, -3.5, 0.0)
    assert (two.geo.lat, two.geo.lon, two.geo.alt) == (41.3901, -73.9502, 50.0)
    east, north, _ = m.frame.to_enu(two.geo)
    assert m.slot(2) == (east, north) and north == pytest.approx(11.1, abs=0.1)
    assert m.launch_layout.kind == "slots"


def text_with_slots(*entries: tuple[int, float, float], count: int = 2) -> str:
    tables = "".join(f"\n[[launch.slots]]\ndrone = {d}\neast = {e}\nnorth = {n}\n" for d, e, n in entries)
    return with_drones(count, tables)


ERRORS = [
    # (text, field, problem)
    (with_drones(2, mission="min_separation_m = 0.5\n"), "mission.min_separation_m", "between 1 and 100, got 0.5"),
    (with_drones(2, mission="min_separation_m = 101\n"), "mission.min_separation_m", "between 1 and 100"),
    (with_drones(2, mission="min_separation_m = true\n"), "mission.min_separation_m", "got boolean True"),
    (with_drones(2, mission="max_altitude_m = 0\n"), "mission.max_altitude_m", "greater than 0 and at most 500"),
    (with_drones(2, mission="max_altitude_m = 600\n"), "mission.max_altitude_m", "at most 500, got 600.0"),
    (with_drones(2, mission="max_altitude_m = 20\n"), "mission.max_altitude_m",
     "max_altitude_m (20) must be above altitude_m (20)"),
    (with_drones(2, mission="altitude_m = 150\n"), "mission.altitude_m",
     "max_altitude_m (120) must be above altitude_m (150)"),
    (with_drones(2, '[launch]\nlayout = "circle"\n'), "launch.layout", "expected 'grid' or 'line', got 'circle'"),
    (with_drones(2, "[launch]\nspacing_m = 4.0\n"), "launch.spacing_m",
     "4 m is less than min_separation_m (5 m)"),
    (with_drones(2, "[launch]\nspacing_m = 0\n"), "launch.spacing_m", "greater than 0 and at most 1000"),
    (with_drones(2, "[launch]\nheading_deg = 400\n"), "launch.heading_deg", "between -360 and 360"),
    (with_drones(2, "[launch]\nspacing = 10.0\n"), "launch.spacing", "unknown key (did you mean 'spacing_m'?"),
    (with_drones(2, "[launch]\nspacing_m = 10.0\n" + EXPLICIT),
     "launch.spacing_m", "give either [[launch.slots]] or a generated layout"),
    (with_drones(2, "[launch]\nslots = 3\n"), "launch.slots", "expected an array of tables"),
    (text_with_slots((1, 0, 0), (3, 10, 0)), "launch.slots[2].drone",
     "no drone with id 3 in this mission (drones are [1, 2])"),
    (text_with_slots((1, 0, 0), (1, 10, 0)), "launch.slots[2].drone", "drone 1 already has a slot (launch.slots[1])"),
    (text_with_slots((2, 0, 0), count=2), "launch.slots", "no slot for drone(s) 1: give every drone exactly one"),
    (text_with_slots((1, 0, 0), (2, 3, 0), (3, 0, 4.0), count=3), "launch.slots[2]",
     "drone 2's slot is 3.00 m from drone 1's (launch.slots[1]), closer than min_separation_m (5)"),
    (text_with_slots((1, 0, 0), (2, 30, 0), (3, 3, 4.0 - 1e-3), count=3), "launch.slots[3]",
     "drone 3's slot is 4.99 m from drone 1's (launch.slots[1])"),  # 4.9992 m: too close, shown so
    (text_with_slots((1, 0, 0), (2, 0, 10_001)), "launch.slots[2].east",
     "point is 10.0 km from home; it must be within 10 km"),
    (with_drones(2, "\n[[launch.slots]]\ndrone = 1\neast = 1.0\n[[launch.slots]]\ndrone = 2\neast = 9\nnorth = 0\n"),
     "launch.slots[1].north", "missing (required)"),
    (with_drones(2, "\n[[launch.slots]]\ndrone = 1\neast = 1.0\nnorth = 0\nlat = 41.0\n"),
     "launch.slots[1]", "either lat/lon or east/north"),
    (with_drones(2, "\n[[launch.slots]]\ndrone = 1\neast = 1.0\nnorth = 0\nname = 'a'\n"),
     "launch.slots[1].name", "unknown key"),
    (with_drones(2, "\n[[launch.slots]]\neast = 1.0\nnorth = 0\n"), "launch.slots[1].drone", "missing (required)"),
]


@pytest.mark.parametrize("text,field,problem", ERRORS, ids=[f"{e[1]}:{e[2][:30]}" for e in ERRORS])
def test_errors_name_file_field_and_problem(write_mission, text, field, problem) -> None:
    path = write_mission(text)
    with pytest.raises(MissionError) as err:
        load_mission(path)
    message = str(err.value)
    assert message.startswith(f"{path}: {field}: "), message
    assert problem in message, message
    assert "\n" not in message


def test_exactly_min_separation_apart_is_fine(write_mission) -> None:
    m = load_mission(write_mission(text_with_slots((1, 0, 0), (2, 3, 4.0))))
    assert closest(list(slots(m).values())) == 5.0


def test_generated_grid_must_stay_within_10_km(write_mission) -> None:
    count = 255  # 16 x 16 cells 1000 m apart: the corners are 10.6 km from home
    text = with_drones(count, "[launch]\nspacing_m = 1000\n")
    with pytest.raises(MissionError, match=r"launch\.spacing_m: drone 1's slot is 10\.6 km from home"):
        load_mission(write_mission(text))
    assert len(load_mission(write_mission(text.replace("spacing_m = 1000", "spacing_m = 900"))).launch) == 255


# --------------------------------------------------------------------------- the airspace check


def test_a_ceiling_too_low_to_give_way_under_is_refused(write_mission) -> None:
    path = write_mission(with_drones(2, mission="altitude_m = 110\nmax_altitude_m = 115\n"))
    with pytest.raises(MissionError) as err:
        load_mission(path)
    assert str(err.value).startswith(f"{path}: cannot be separated under its ceiling: ")
    assert "max_altitude_m 115" in str(err.value)


@pytest.fixture
def only_mission_subcommand(monkeypatch):
    monkeypatch.setattr(swarmot.cli, "SUBCOMMANDS", ["mission"])


def test_mission_check_refuses_a_low_ceiling_with_exit_2(write_mission, capsys, only_mission_subcommand) -> None:
    path = write_mission(with_drones(2, mission="altitude_m = 110\nmax_altitude_m = 115\n"))
    assert swarmot.cli.main(["mission", "check", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"swarmot: error: {path}: cannot be separated under its ceiling")


def test_mission_check_prints_launch_separation_and_ceiling(capsys, only_mission_subcommand) -> None:
    assert swarmot.cli.main(["mission", "check", str(MISSIONS / "default.toml")]) == 0
    out = capsys.readouterr().out
    assert ("launch     grid (spacing 10 m), 3 slot(s), closest pair 10.0 m apart, extent 10 m E-W x 10 m N-S "
            "(east -5..5, north -5..5)") in out
    assert "airspace   min separation 5 m (3-D, airborne), ceiling 120 m above home" in out


def test_mission_check_slots_says_where_to_put_each_vehicle(capsys, only_mission_subcommand) -> None:
    assert swarmot.cli.main(["mission", "check", str(MISSIONS / "default.toml"), "--slots"]) == 0
    lines = [line.strip() for line in capsys.readouterr().out.splitlines() if line.strip().startswith("slot ")]
    mission = load_mission(MISSIONS / "default.toml")
    assert len(lines) == len(mission.drones)
    for line, drone in zip(lines, mission.drones, strict=True):
        assert line.startswith(f"slot       drone {drone.id}: ")
        lat, lon = (float(v) for v in line.rsplit("= ", 1)[1].split(", "))
        east, north, _ = mission.frame.to_enu(GeoPoint(lat, lon, mission.frame.home.alt))
        assert math.dist((east, north), mission.slot(drone.id)) < 0.02  # 7 decimals: about a centimetre


def test_summary_of_given_and_turned_layouts(write_mission) -> None:
    given = summarize(load_mission(write_mission(text_with_slots((1, 0, 0), (2, 30, 40)))))
    assert any(line.startswith("launch     given slots, 2 slot(s), closest pair 50.0 m apart, "
                               "extent 30 m E-W x 40 m N-S") for line in given)
    turned = summarize(load_mission(write_mission(with_drones(1, "[launch]\nheading_deg = 45\n"))))
    assert any(line.startswith("launch     grid (spacing 10 m, turned 45 deg), 1 slot(s), extent 0 m")
               for line in turned)


# --------------------------------------------------------------------------- writing and importing


def test_written_mission_loads_back_with_the_same_slots_separation_and_ceiling(write_mission, tmp_path) -> None:
    for text in (with_drones(5, mission="min_separation_m = 6.5\nmax_altitude_m = 90\n"),
                 with_drones(3, '[launch]\nlayout = "line"\nheading_deg = 33\nspacing_m = 14.25\n'),
                 with_drones(2, EXPLICIT)):
        original = load_mission(write_mission(text))
        copy = tmp_path / "copy.toml"
        copy.write_text(mission_toml(original, base_dir=tmp_path))
        again = load_mission(copy)
        assert (again.min_separation_m, again.max_altitude_m) == (original.min_separation_m, original.max_altitude_m)
        assert again.altitude_step_m == original.altitude_step_m
        assert [s.drone for s in again.launch] == [s.drone for s in original.launch]
        for a, b in zip(again.launch, original.launch, strict=True):
            assert a.enu == b.enu  # written as east/north: bit for bit
            assert a.geo.alt == b.geo.alt and a.geo.lat == pytest.approx(b.geo.lat, abs=1e-12) \
                and a.geo.lon == pytest.approx(b.geo.lon, abs=1e-12)
        assert again.launch_layout.kind == "slots"
        # written again, the file does not change: a fixed point
        assert mission_toml(again, base_dir=tmp_path) == copy.read_text()


def test_a_generated_grid_round_trips_exactly(tmp_path) -> None:
    original = load_mission(MISSIONS / "large.toml")
    copy = tmp_path / "large.toml"
    copy.write_text(mission_toml(original, base_dir=tmp_path))
    assert load_mission(copy).launch == original.launch


def test_imported_plans_get_the_default_grid(tmp_path) -> None:
    for sample in ("survey.plan", "survey.waypoints"):
        m = load_mission(MISSIONS / "samples" / sample, drone_count=4)
        assert slots(m) == {1: (-5.0, 5.0), 2: (5.0, 5.0), 3: (-5.0, -5.0), 4: (5.0, -5.0)}
        assert (m.min_separation_m, m.max_altitude_m) == (5.0, 120.0)


def test_scenario_lists_every_drones_slot(write_mission) -> None:
    m = load_mission(write_mission(with_drones(2, EXPLICIT)))
    vehicles = tomllib.loads(world_scenario_toml(m))["vehicles"]
    assert [v["id"] for v in vehicles] == [1, 2]
    assert vehicles[0] == {"id": 1, "east": -20.0, "north": -3.5}
    assert vehicles[1]["east"] == round(m.slot(2)[0], 3) and vehicles[1]["north"] == round(m.slot(2)[1], 3)
    scenario = pytest.importorskip("sitl.scenario")
    parsed = scenario.parse_scenario(tomllib.loads(world_scenario_toml(m)))
    assert parsed.starts == {1: (-20.0, -3.5), 2: (vehicles[1]["east"], vehicles[1]["north"])}
