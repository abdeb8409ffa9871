"""Scenarios: point chemical sources, the two sensor models, where vehicles start (pure).

File format (TOML, agreed with the mission-file side)::

    [sensor]
    name = "CHEM"        # NAMED_VALUE_FLOAT name, <= 10 ASCII characters
    rate_hz = 2.0
    model = "binary"     # or "concentration"
    [[sources]]
    east = 10.0          # metres from the fleet home (or lat = ..., lon = ...)
    north = 20.0
    radius_m = 15.0
    strength = 1.0
    [[vehicles]]         # optional: vehicle (system id) 2 starts, and has its home, here
    id = 2
    east = 10.0          # metres from the fleet home
    north = -10.0

Vehicles not listed start as ``--spacing`` places them; listed ids the fleet does not host are
ignored (one scenario serves many single-vehicle simulators, as in the drills).

Models, both evaluated at the vehicle's true position, horizontally (the paper's simulation is
two-dimensional):

- ``binary``: 1.0 if within ``radius_m`` of any source, else 0.0 (the paper's sensor);
- ``concentration``: sum over sources of ``strength * exp(-d^2 / (2 radius_m^2))``, a
  Gaussian puff per source, so readings rise smoothly toward a source.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from sitl import files
from sitl.geo import GeoPoint, LocalFrame

MODELS = ("binary", "concentration")
MAX_NAME_LEN = 10  # NAMED_VALUE_FLOAT.name is char[10]
MAX_START_DISTANCE_M = 10_000.0  # the flat local frame's reach (as --spacing's bound)


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the file and the field."""


# A scenario lists sources and vehicle starts: a few kilobytes. 1 MiB keeps tomllib (pure
# Python, about 1.4 s a MiB at its slowest) well inside a second and /dev/zero out.
MAX_SCENARIO_BYTES = files.MIB


@dataclass(frozen=True)
class Source:
    east: float
    north: float
    radius_m: float
    strength: float = 1.0


@dataclass(frozen=True)
class SensorSpec:
    name: str = "CHEM"
    rate_hz: float = 2.0
    model: str = "binary"


@dataclass(frozen=True)
class VehicleStart:
    """Where vehicle (system id) ``id`` stands at boot: its home, metres from the fleet home."""

    id: int
    east: float
    north: float


@dataclass(frozen=True)
class Scenario:
    sensor: SensorSpec = field(default_factory=SensorSpec)
    sources: tuple[Source, ...] = ()
    vehicles: tuple[VehicleStart, ...] = ()

    @property
    def starts(self) -> dict[int, tuple[float, float]]:
        """``FleetConfig.starts``: system id -> (east, north) for every listed vehicle."""
        return {v.id: (v.east, v.north) for v in self.vehicles}

    def sample(self, east: float, north: float) -> float:
        """The sensor reading at a true position (metres from the fleet home)."""
        if self.sensor.model == "binary":
            for s in self.sources:
                if math.hypot(east - s.east, north - s.north) <= s.radius_m:
                    return 1.0
            return 0.0
        total = 0.0
        for s in self.sources:
            d2 = (east - s.east) ** 2 + (north - s.north) ** 2
            total += s.strength * math.exp(-d2 / (2.0 * s.radius_m**2))
        return total


def _number(table: dict, key: str, where: str, default: float | None = None) -> float:
    if key not in table:
        if default is None:
            raise ScenarioError(f"{where}: missing '{key}'")
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: '{key}' must be a finite number, got {value!r}")
    try:
        number = float(value)  # an integer of hundreds of digits does not fit a float
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise ScenarioError(f"{where}: '{key}' must be a finite number, got {_shown(value)}")
    return number


def _shown(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def _check_keys(table: dict, allowed: set[str], where: str) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ScenarioError(f"{where}: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(sorted(allowed))})")


def parse_scenario(data: dict, frame: LocalFrame | None = None, where: str = "scenario") -> Scenario:
    """Validate a parsed TOML document. ``frame`` is needed only for lat/lon sources."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}: top level must be a table")
    _check_keys(data, {"sensor", "sources", "vehicles"}, where)
    sensor_table = data.get("sensor", {})
    if not isinstance(sensor_table, dict):
        raise ScenarioError(f"{where}: [sensor] must be a table")
    _check_keys(sensor_table, {"name", "rate_hz", "model"}, f"{where}: [sensor]")
    name = sensor_table.get("name", "CHEM")
    if not isinstance(name, str) or not name or len(name) > MAX_NAME_LEN or not name.isascii():
        raise ScenarioError(f"{where}: [sensor] name must be 1-{MAX_NAME_LEN} ASCII characters, got {name!r}")
    rate = _number(sensor_table, "rate_hz", f"{where}: [sensor]", 2.0)
    if not 0.0 < rate <= 50.0:
        raise ScenarioError(f"{where}: [sensor] rate_hz must be in (0, 50], got {rate}")
    model = sensor_table.get("model", "binary")
    if model not in MODELS:
        raise ScenarioError(f"{where}: [sensor] model must be one of {', '.join(MODELS)}, got {model!r}")
    raw_sources = data.get("sources", [])
    if not isinstance(raw_sources, list):
        raise ScenarioError(f"{where}: 'sources' must be an array of tables ([[sources]])")
    sources = []
    for k, src in enumerate(raw_sources):
        w = f"{where}: sources[{k}]"
        if not isinstance(src, dict):
            raise ScenarioError(f"{w}: must be a table")
        _check_keys(src, {"east", "north", "lat", "lon", "radius_m", "strength"}, w)
        has_enu = "east" in src or "north" in src
        has_geo = "lat" in src or "lon" in src
        if has_enu == has_geo:
            raise ScenarioError(f"{w}: give either east and north, or lat and lon")
        if has_enu:
            east, north = _number(src, "east", w), _number(src, "north", w)
        else:
            lat, lon = _number(src, "lat", w), _number(src, "lon", w)
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                raise ScenarioError(f"{w}: lat/lon out of range")
            if frame is None:
                raise ScenarioError(f"{w}: lat/lon sources need the fleet home")
            east, north, _ = frame.to_enu(GeoPoint(lat, lon, frame.home.alt))
        radius = _number(src, "radius_m", w)
        if radius <= 0:
            raise ScenarioError(f"{w}: radius_m must be > 0, got {radius}")
        strength = _number(src, "strength", w, 1.0)
        if strength < 0:
            raise ScenarioError(f"{w}: strength must be >= 0, got {strength}")
        sources.append(Source(east, north, radius, strength))
    return Scenario(SensorSpec(name, rate, model), tuple(sources), _parse_vehicles(data.get("vehicles", []), where))


def _parse_vehicles(raw: object, where: str) -> tuple[VehicleStart, ...]:
    """``[[vehicles]]``: unique system ids 1..255, each with east and north within 10 km."""
    if not isinstance(raw, list):
        raise ScenarioError(f"{where}: 'vehicles' must be an array of tables ([[vehicles]])")
    starts: dict[int, VehicleStart] = {}
    for k, entry in enumerate(raw):
        w = f"{where}: vehicles[{k}]"
        if not isinstance(entry, dict):
            raise ScenarioError(f"{w}: must be a table")
        _check_keys(entry, {"id", "east", "north"}, w)
        if "id" not in entry:
            raise ScenarioError(f"{w}: missing 'id'")
        vid = entry["id"]
        if isinstance(vid, bool) or not isinstance(vid, int) or not 1 <= vid <= 255:
            raise ScenarioError(f"{w}: 'id' must be a system id 1..255, got {_shown(vid)}")
        if vid in starts:
            raise ScenarioError(f"{w}: vehicle {vid} is listed twice")
        east, north = _number(entry, "east", w), _number(entry, "north", w)
        if math.hypot(east, north) > MAX_START_DISTANCE_M:
            raise ScenarioError(f"{w}: start is {math.hypot(east, north) / 1000:.1f} km from the fleet home; "
                                f"it must be within {MAX_START_DISTANCE_M / 1000:g} km")
        starts[vid] = VehicleStart(vid, east, north)
    return tuple(starts.values())


def load_scenario(path: str | Path, frame: LocalFrame | None = None) -> Scenario:
    """Read and validate a scenario TOML file (ScenarioError with a clear message if bad)."""
    path = Path(path)
    try:
        text = files.read_bytes(path, MAX_SCENARIO_BYTES, "scenario file").decode("utf-8")
    except files.FileRefused as exc:
        raise ScenarioError(f"cannot read scenario {exc}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}); "
                            "a scenario is a TOML file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    return parse_scenario(data, frame, where=str(path))
