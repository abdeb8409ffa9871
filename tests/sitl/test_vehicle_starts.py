"""Vehicle start points: the scenario's `[[vehicles]]`, `FleetConfig.starts`, where a Fleet puts them.

A vehicle starts, and has its home, where the scenario says; vehicles it does not list fall back
to `k * spacing` east of the fleet home, and listed ids the fleet does not host are ignored.
"""

from __future__ import annotations

import asyncio

import pytest

from sitl.cli import build_run_parser, config_from_args
from sitl.config import VehicleConfig
from sitl.fleet import Fleet, FleetConfig
from sitl.geo import GeoPoint, LocalFrame
from sitl.personality import personality
from sitl.scenario import Scenario, ScenarioError, VehicleStart, load_scenario, parse_scenario

from .sitl_support import free_port_block

HOME = GeoPoint(46.0, 7.0, 500.0)
FRAME = LocalFrame(HOME)


def test_vehicles_parse_into_starts():
    s = parse_scenario({"vehicles": [{"id": 2, "east": -5, "north": 5.5}, {"id": 1, "east": 5.0, "north": 0}]})
    assert s.vehicles == (VehicleStart(2, -5.0, 5.5), VehicleStart(1, 5.0, 0.0))
    assert s.starts == {2: (-5.0, 5.5), 1: (5.0, 0.0)}
    assert Scenario().starts == {} and parse_scenario({}).vehicles == ()


@pytest.mark.parametrize(
    "vehicles,message",
    [
        ({"id": 1}, "'vehicles' must be an array of tables"),
        ([3], "vehicles[0]: must be a table"),
        ([{"east": 1, "north": 2}], "vehicles[0]: missing 'id'"),
        ([{"id": True, "east": 1, "north": 2}], "'id' must be a system id 1..255, got True"),
        ([{"id": 0, "east": 1, "north": 2}], "'id' must be a system id 1..255, got 0"),
        ([{"id": 256, "east": 1, "north": 2}], "got 256"),
        ([{"id": 1.0, "east": 1, "north": 2}], "got 1.0"),
        ([{"id": 1, "east": 1}], "vehicles[0]: missing 'north'"),
        ([{"id": 1, "east": "x", "north": 2}], "'east' must be a finite number"),
        ([{"id": 1, "east": float("nan"), "north": 2}], "'east' must be a finite number"),
        ([{"id": 1, "east": 1, "north": 2, "lat": 46.0}], "vehicles[0]: unknown key(s) lat"),
        ([{"id": 1, "east": 1, "north": 2}, {"id": 1, "east": 9, "north": 2}],
         "vehicles[1]: vehicle 1 is listed twice"),
        ([{"id": 1, "east": 8000, "north": 8000}], "vehicles[0]: start is 11.3 km from the fleet home"),
    ],
)
def test_vehicle_errors_name_the_entry_and_field(vehicles, message):
    with pytest.raises(ScenarioError) as err:
        parse_scenario({"vehicles": vehicles}, FRAME, where="w.toml")
    assert str(err.value).startswith("w.toml: vehicles[") or str(err.value).startswith("w.toml: 'vehicles'")
    assert message in str(err.value)


def test_scenario_file_errors_name_the_file(tmp_path):
    path = tmp_path / "world.toml"
    path.write_text("[[vehicles]]\nid = 1\neast = 1.0\n")
    with pytest.raises(ScenarioError, match=rf"^{path}: vehicles\[0\]: missing 'north'"):
        load_scenario(path, FRAME)


def test_cli_takes_starts_from_the_scenario(tmp_path):
    path = tmp_path / "world.toml"
    path.write_text('[sensor]\nname = "CHEM"\n[[vehicles]]\nid = 2\neast = -5.0\nnorth = 5.0\n'
                    "[[vehicles]]\nid = 9\neast = 1.0\nnorth = 1.0\n")
    args = build_run_parser().parse_args(["--vehicles", "3", "--spacing", "4", "--scenario", str(path)])
    cfg = config_from_args(args)
    assert cfg.starts == {2: (-5.0, 5.0), 9: (1.0, 1.0)} and cfg.spacing == 4.0
    assert config_from_args(build_run_parser().parse_args([])).starts == {}


def test_bad_starts_are_refused():
    with pytest.raises(ValueError, match="start of vehicle 1 must be"):
        Fleet(FleetConfig(starts={1: (float("inf"), 0.0)}))


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_personalities_place_a_vehicle_east_and_north(autopilot):
    config = VehicleConfig(autopilot=autopilot)
    vehicle = personality(autopilot).new_vehicle(3, FRAME, config, 12.0, -7.0)
    assert (vehicle.east, vehicle.north, vehicle.up) == (12.0, -7.0, 0.0)
    assert vehicle.home_enu == (12.0, -7.0, 0.0)
    assert personality(autopilot).new_vehicle(3, FRAME, config, 2.0).north == 0.0  # north defaults to 0


def test_fleet_starts_vehicles_where_the_scenario_says(tmp_path):
    """Vehicle 2 and 3 are listed (3 twice as far as spacing would put it), 1 is not and falls
    back to 0 x spacing; vehicle 7 is not hosted and changes nothing."""
    base = free_port_block(4)
    starts = {2: (-5.0, 5.0), 3: (25.0, -12.5), 7: (100.0, 100.0)}

    async def scenario():
        cfg = FleetConfig(vehicles=3, base_port=base, spacing=10.0, home=HOME, starts=starts, truth_dir=tmp_path)
        async with Fleet(cfg) as fleet:
            assert fleet.vehicle_ids == [1, 2, 3]
            placed = {i: (fleet.vehicle(i).east, fleet.vehicle(i).north) for i in fleet.vehicle_ids}
            homes = {i: fleet.vehicle(i).home for i in fleet.vehicle_ids}
        return placed, homes

    placed, homes = asyncio.run(asyncio.wait_for(scenario(), 10))
    assert placed == {1: (0.0, 0.0), 2: (-5.0, 5.0), 3: (25.0, -12.5)}
    for vid, (east, north) in placed.items():  # the vehicle's home (HOME_POSITION) is its start
        e, n, u = FRAME.to_enu(homes[vid])
        assert (e, n, u) == pytest.approx((east, north, 0.0), abs=1e-6)
