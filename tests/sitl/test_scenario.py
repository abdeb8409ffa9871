"""Sensor scenarios: the TOML format, its validation messages, and both sensor models."""

from __future__ import annotations

import math

import pytest

from sitl.geo import GeoPoint, LocalFrame
from sitl.scenario import Scenario, ScenarioError, SensorSpec, Source, load_scenario, parse_scenario

FRAME = LocalFrame(GeoPoint(47.0, 8.0, 400.0))

EXAMPLE = """
[sensor]
name = "CHEM"        # <= 10 chars
rate_hz = 2.0
model = "binary"     # or "concentration"
[[sources]]
east = 10.0          # metres from home (or lat = ..., lon = ...)
north = 20.0
radius_m = 15.0
strength = 1.0
"""


def test_example_file_loads(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(EXAMPLE)
    s = load_scenario(path, FRAME)
    assert s.sensor == SensorSpec("CHEM", 2.0, "binary")
    assert s.sources == (Source(10.0, 20.0, 15.0, 1.0),)


def test_binary_model():
    s = Scenario(SensorSpec(model="binary"), (Source(10, 20, 15), Source(-100, 0, 5)))
    assert s.sample(10, 20) == 1.0
    assert s.sample(10, 34.9) == 1.0
    assert s.sample(10, 35.1) == 0.0
    assert s.sample(-103, 0) == 1.0
    assert Scenario().sample(0, 0) == 0.0


def test_concentration_model_is_gaussian_sum():
    s = Scenario(SensorSpec(model="concentration"), (Source(0, 0, 10, 2.0), Source(100, 0, 10, 1.0)))
    assert s.sample(0, 0) == pytest.approx(2.0 + math.exp(-100**2 / 200), rel=1e-9)
    assert s.sample(10, 0) == pytest.approx(2.0 * math.exp(-0.5) + math.exp(-90**2 / 200))
    assert s.sample(0, 0) > s.sample(5, 0) > s.sample(20, 0) > 0


def test_lat_lon_sources_use_fleet_frame():
    p = FRAME.to_geo(30.0, -40.0)
    s = parse_scenario({"sources": [{"lat": p.lat, "lon": p.lon, "radius_m": 5.0}]}, FRAME)
    assert s.sources[0].east == pytest.approx(30.0, abs=1e-6)
    assert s.sources[0].north == pytest.approx(-40.0, abs=1e-6)


def test_defaults_when_sections_missing():
    s = parse_scenario({})
    assert s.sensor == SensorSpec() and s.sources == ()


@pytest.mark.parametrize(
    "data,message",
    [
        ({"sensor": {"name": "WAY_TOO_LONG_NAME"}}, "name must be 1-10"),
        ({"sensor": {"rate_hz": 0}}, "rate_hz must be in"),
        ({"sensor": {"rate_hz": "fast"}}, "'rate_hz' must be a finite number"),
        ({"sensor": {"model": "plume"}}, "model must be one of"),
        ({"sensor": {"colour": "red"}}, "unknown key(s) colour"),
        ({"sources": [{"east": 1, "north": 2}]}, "sources[0]: missing 'radius_m'"),
        ({"sources": [{"east": 1, "north": 2, "radius_m": -1}]}, "radius_m must be > 0"),
        ({"sources": [{"east": 1, "lat": 2, "radius_m": 1}]}, "either east and north, or lat and lon"),
        ({"sources": [{"radius_m": 1}]}, "either east and north, or lat and lon"),
        ({"sources": [{"lat": 95, "lon": 0, "radius_m": 1}]}, "out of range"),
        ({"sources": {"east": 1}}, "array of tables"),
        ({"extra": 1}, "unknown key(s) extra"),
    ],
)
def test_validation_errors_are_clear(data, message):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(data, FRAME)
    assert message in str(err.value)


def test_bad_files(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[sensor\nname=")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)
