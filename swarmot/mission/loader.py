"""Mission files: TOML in, a validated `Mission` out, or one `MissionError` naming file and field.

Every problem is reported as `<file>: <field>: <what is wrong>` (for example
`missions/x.toml: waypoints[3].lat: expected a number between -90 and 90, got 123.0`), never as
a traceback or KeyError. `waypoints[3]` is the third `[[waypoints]]` table, which is also
waypoint id 3 in swarm packets. Unknown keys are errors, so a typo cannot silently fall back
to a default. `load_mission` also accepts a QGroundControl `.plan` or a `QGC WPL 110`
`.waypoints` file directly and fills in defaults for everything else.

Schema (defaults in brackets; `missions/README.md` has the same table):

    [mission]  name (required, str) · id [1] int 0..65535 (mission id in swarm packets)
               altitude_m [20.0] above home, 0 < x <= 500 · altitude_step_m [0.0] 0..50
               (the least spacing of cruise layers) · cruise_speed_m_s [5.0] 0 < x <= 30
               acceptance_radius_m [2.0] 0 < x <= 50 · dwell_s [2.0] 0..600
               strategy ["ot"] "ot" | "greedy" · min_separation_m [5.0] 1..100 (3-D, airborne)
               max_altitude_m [120.0] 0 < x <= 500, above altitude_m (the ceiling above home)
    [home]     lat (within ±89), lon (required, degrees) · alt [0.0] metres AMSL
    [drones]   count = N (ids 1..N) or ids = [..] (unique, 1..255; exactly one of the two)
               start_percent [100.0] · dropout_percent [25.0] · reserve_percent [unset]
               [[drones.overrides]] id (required) + any of the three battery keys
    [[waypoints]]  lat+lon or east+north (metres from home), name ["WP<id>"], importance [1.0] 0..1000
    [launch]   layout ["grid"] | "line" · spacing_m [2 x min_separation_m] >= min_separation_m
               · heading_deg [0.0] (the layout turned clockwise about home), or instead
               [[launch.slots]] drone (required) + lat+lon or east+north: one per drone
    [world]    [world.sensor] name ["CHEM"] <= 10 ASCII chars · rate_hz [2.0] 0 < x <= 50
               · model ["binary"] | "concentration"
               [[world.sources]] lat+lon or east+north · radius_m (required) > 0 · strength [1.0] > 0
    [fence]    [[fence.polygons]] points = [[lat, lon], ..] or points_m = [[east, north], ..] (3+
               vertices, simple) · inclusion [true]; [[fence.circles]] lat+lon or east+north · radius_m
               (required) · inclusion [true]; at least one inclusion zone, <= 64 autopilot items;
               allowed: inside every inclusion (as PX4 and ArduPilot judge it), outside every exclusion.
               No zones: derived, the hull of waypoints and slots + margin_m [20.0] 5..1000.
               floor_m [unset] 0 <= x < altitude_m. The ceiling is max_altitude_m.
    [swarm]    address ["127.255.255.255"] (IPv4) · port [14900] · key_file [unset] (relative to the
               mission file; hex, >= 16 bytes) · heartbeat_s [1.0] · silence_timeout_s [5.0]
    [signatures]  [unset: HMAC only] per-drone Ed25519 signatures: [signatures.public_keys] "ID" =
               "64 hex digits", exactly one distinct key per drone (`swarmot mission keys` makes them) ·
               operator [unset: operator commands refused] the operator's key, no drone's

Decisions: a mission needs at least one waypoint and no more drones than waypoints, because
every drone's first hop is fixed (drone k flies to waypoint k, paper §V-A). Waypoints and
sources must lie within 10 km of home: beyond that the flat local frame is no longer accurate.
Two waypoints closer than acceptance_radius_m are rejected (they are one place to a drone).
Every drone gets its own launch slot (its vehicle's home), at least min_separation_m from every
other, so no two drones ever stand or take off on one spot; generated layouts are centred on
home. A mission whose drones cannot be kept apart under its ceiling
(`swarmot.mission.airspace.airspace_problems`) is refused as a whole.
"""

from __future__ import annotations

import dataclasses
import difflib
import ipaddress
import math
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, NoReturn

from swarmot import files
from swarmot.files import FileRefused
from swarmot.geo import GeoPoint, LocalFrame
from swarmot.hexkey import MIN_KEY_BYTES, key_from_hex
from swarmot.mission.airspace import airspace_problems
from swarmot.mission.fence import (
    DEFAULT_FENCE_MARGIN_M,
    MAX_FENCE_ITEMS,
    MAX_FENCE_MARGIN_M,
    MIN_FENCE_MARGIN_M,
    FenceZone,
    Geofence,
    zone_problems,
)
from swarmot.mission.files import MAX_IMPORT_BYTES, MAX_MISSION_BYTES, read_text_and_digest, shown
from swarmot.mission.importers import IMPORT_SUFFIXES, parse_plan_text
from swarmot.mission.model import (
    DEFAULT_ACCEPTANCE_RADIUS_M,
    DEFAULT_ALTITUDE_M,
    DEFAULT_CRUISE_SPEED_M_S,
    DEFAULT_DROPOUT_PERCENT,
    DEFAULT_DWELL_S,
    DEFAULT_MAX_ALTITUDE_M,
    DEFAULT_MIN_SEPARATION_M,
    DEFAULT_START_PERCENT,
    DEFAULT_STRATEGY,
    LAUNCH_LAYOUTS,
    SENSOR_MODELS,
    STRATEGIES,
    ChemicalSource,
    Drone,
    LaunchLayout,
    LaunchSlot,
    Mission,
    MissionError,
    Sensor,
    SignatureSettings,
    SwarmSettings,
    Waypoint,
    World,
    layout_positions,
)
from swarmot.mission.writer import plan_document
from swarmot.swarm.keys import MAX_KEY_FILE_BYTES
from swarmot.swarm.node import DEFAULT_HEARTBEAT_S, DEFAULT_SILENCE_TIMEOUT_S

MAX_DISTANCE_FROM_HOME_M = 10_000.0
MAX_DRONE_ID = 255
# At most this many waypoints (checked before any is parsed, so a file of 10^6 is refused at
# once): every drone's allocation is dense in the waypoints, and MAX_MISSION_BYTES is sized for it.
MAX_WAYPOINTS = 2500
MAX_SOURCES = 1000  # the simulated chemical sources of [world]
# Importance is relative (the planner weighs it against distance, `allocation/utilities.py`);
# a bound keeps every utility and every sum of them far from float overflow.
MAX_IMPORTANCE = 1000.0
# Within 1 degree of a pole the flat local frame (east = longitude * r cos lat) degenerates.
MAX_HOME_LATITUDE = 89.0
# Generated launch slots further apart than this are a typo (the grid must also fit in 10 km).
MAX_LAUNCH_SPACING_M = 1000.0
# Slots are compared after rounding (generated slots are rounded to a micrometre).
_SLOT_TOLERANCE_M = 1e-6
_REQUIRED = object()


def _describe(value: Any) -> str:
    """How a wrong value is shown in a message, e.g. `string 'abc'`, `boolean True`, `12.5`."""
    if isinstance(value, bool):
        return f"boolean {value!r}"
    if isinstance(value, str):
        return f"string {shown(value)}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"array {shown(value)}"
    if isinstance(value, (int, float)):
        return shown(value)
    return f"{type(value).__name__} {shown(value)}"


def _number_range(lo: float | None, hi: float | None, lo_open: bool) -> str:
    def fmt(x: float) -> str:
        return f"{x:g}"

    if lo is not None and hi is not None:
        if lo_open:
            return f"a number greater than {fmt(lo)} and at most {fmt(hi)}"
        return f"a number between {fmt(lo)} and {fmt(hi)}"
    if lo is not None:
        return f"a number greater than {fmt(lo)}" if lo_open else f"a number of at least {fmt(lo)}"
    if hi is not None:
        return f"a number of at most {fmt(hi)}"
    return "a number"


class _Table:
    """One TOML table being validated: reads typed fields and remembers which keys it used."""

    def __init__(self, data: Any, path: str, source: str) -> None:
        self.source = source
        self.path = path
        if not isinstance(data, dict):
            self.fail(None, f"expected a table, got {_describe(data)}")
        self.data: dict[str, Any] = data
        self.used: set[str] = set()

    def field(self, key: str | None) -> str:
        if key is None:
            return self.path or "(top level)"
        if not key.replace("_", "").replace("-", "").replace("[", "").replace("]", "").isalnum():
            key = shown(key)  # a quoted TOML key may hold anything, newlines included
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str | None, problem: str) -> NoReturn:
        raise MissionError(f"{self.source}: {self.field(key)}: {problem}")

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = _REQUIRED) -> Any:
        self.used.add(key)
        if key in self.data:
            return self.data[key]
        if default is _REQUIRED:
            self.fail(key, "missing (required)")
        return default

    def number(
        self,
        key: str,
        default: Any = _REQUIRED,
        *,
        lo: float | None = None,
        hi: float | None = None,
        lo_open: bool = False,
    ) -> float:
        value = self.raw(key, default)
        if value is None and default is None:
            return None  # type: ignore[return-value]
        expected = _number_range(lo, hi, lo_open)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f"expected {expected}, got {_describe(value)}")
        try:
            value = float(value)
        except OverflowError:  # an integer of hundreds of digits
            self.fail(key, f"expected {expected}, got {_describe(value)}")
        if not math.isfinite(value):
            self.fail(key, f"expected a finite number, got {value!r}")
        too_low = lo is not None and (value <= lo if lo_open else value < lo)
        too_high = hi is not None and value > hi
        if too_low or too_high:
            self.fail(key, f"expected {expected}, got {value!r}")
        return value

    def integer(self, key: str, default: Any = _REQUIRED, *, lo: int, hi: int) -> int:
        value = self.raw(key, default)
        return self.check_integer(key, value, lo, hi)

    def check_integer(self, key: str, value: Any, lo: int, hi: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, f"expected an integer between {lo} and {hi}, got {_describe(value)}")
        if not lo <= value <= hi:
            self.fail(key, f"expected an integer between {lo} and {hi}, got {shown(value)}")
        return value

    def string(self, key: str, default: Any = _REQUIRED, *, choices: tuple[str, ...] = ()) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            self.fail(key, f"expected a string, got {_describe(value)}")
        if choices and value not in choices:
            options = " or ".join(repr(c) for c in choices)
            self.fail(key, f"expected {options}, got {value!r}")
        return value

    def boolean(self, key: str, default: Any = _REQUIRED) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            self.fail(key, f"expected true or false, got {_describe(value)}")
        return value

    def table(self, key: str, *, required: bool = False) -> _Table:
        value = self.raw(key, _REQUIRED if required else {})
        return _Table(value, self.field(key), self.source)

    def tables(self, key: str, limit: int) -> list[_Table]:
        """The array of tables at `key`, refused if longer than `limit` before any is looked at."""
        value = self.raw(key, [])
        if isinstance(value, list) and len(value) > limit:
            self.fail(key, f"{len(value):,} entries; at most {limit:,} are allowed")
        if not isinstance(value, list) or not all(isinstance(item, dict) for item in value):
            self.fail(key, f"expected an array of tables ([[{self.field(key)}]]), got {_describe(value)}")
        return [_Table(item, f"{self.field(key)}[{n}]", self.source) for n, item in enumerate(value, 1)]

    def finish(self) -> None:
        """Reject keys nobody asked for: they are typos or options that do not exist."""
        for key in self.data:
            if key not in self.used:
                known = sorted(self.used)
                close = difflib.get_close_matches(key, known, n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                self.fail(key, f"unknown key ({hint}known keys: {', '.join(known)})")


def _position(t: _Table, frame: LocalFrame, up: float) -> tuple[GeoPoint, tuple[float, float, float]]:
    """A point given as lat/lon or east/north, returned in both forms."""
    geodetic = t.has("lat") or t.has("lon")
    local = t.has("east") or t.has("north")
    t.used.update({"lat", "lon", "east", "north"})
    if geodetic and local:
        t.fail(None, "give either lat/lon or east/north, not both")
    if not geodetic and not local:
        t.fail(None, "missing position: give lat and lon, or east and north (metres from home)")
    if geodetic:
        lat = t.number("lat", lo=-90.0, hi=90.0)
        lon = t.number("lon", lo=-180.0, hi=180.0)
        east, north, _ = frame.to_enu(GeoPoint(lat, lon, frame.home.alt))
        _check_near_home(t, "lat", east, north)
        return GeoPoint(lat, lon, frame.home.alt + up), (east, north, up)
    east = t.number("east")
    north = t.number("north")
    _check_near_home(t, "east", east, north)
    return _local_point(frame, east, north, up)


def _local_point(frame: LocalFrame, east: float, north: float,
                 up: float) -> tuple[GeoPoint, tuple[float, float, float]]:
    """A point given in metres from home, in both forms (one computation for all such points,
    so a slot written as east/north loads back bit for bit)."""
    point = frame.to_geo(east, north)
    return GeoPoint(point.lat, point.lon, frame.home.alt + up), (east, north, up)


def _check_near_home(t: _Table, which: str, east: float, north: float, what: str = "point") -> None:
    distance = math.hypot(east, north)
    if distance > MAX_DISTANCE_FROM_HOME_M:
        t.fail(
            which,
            f"{what} is {distance / 1000:.1f} km from home; it must be within "
            f"{MAX_DISTANCE_FROM_HOME_M / 1000:g} km (the local frame is flat)",
        )


def _parse_drones(t: _Table) -> tuple[Drone, ...]:
    if t.has("count") and t.has("ids"):
        t.fail(None, "give either count or ids, not both")
    if t.has("count"):
        count = t.integer("count", lo=1, hi=MAX_DRONE_ID)
        ids = list(range(1, count + 1))
    elif t.has("ids"):
        raw_ids = t.raw("ids")
        if not isinstance(raw_ids, list) or not raw_ids:
            t.fail("ids", f"expected a non-empty array of drone ids, got {_describe(raw_ids)}")
        if len(raw_ids) > MAX_DRONE_ID:
            t.fail("ids", f"{len(raw_ids):,} drone ids; at most {MAX_DRONE_ID} are allowed")
        ids = []
        for n, value in enumerate(raw_ids):
            drone_id = t.check_integer(f"ids[{n}]", value, 1, MAX_DRONE_ID)
            if drone_id in ids:
                t.fail("ids", f"drone id {drone_id} appears more than once")
            ids.append(drone_id)
    else:
        t.fail(None, "missing drones: give count = N (ids 1..N) or ids = [1, 2, ...]")
    defaults = _battery(t, {})
    overrides: dict[int, dict[str, float | None]] = {}
    for o in t.tables("overrides", MAX_DRONE_ID):
        drone_id = _one_per_drone(o, "id", ids, overrides, lambda _: "an override")
        overrides[drone_id] = _battery(o, defaults)
        o.finish()
    t.finish()
    return tuple(Drone(id=i, **overrides.get(i, defaults)) for i in ids)  # type: ignore[arg-type]


def _one_per_drone(t: _Table, key: str, ids: list[int], taken: Mapping[int, Any],
                   what: Callable[[int], str]) -> int:
    """The drone id in `t[key]`: one of the mission's, and not one that already has
    `what(drone_id)` (an override, a slot) in `taken`."""
    drone_id = t.integer(key, lo=1, hi=MAX_DRONE_ID)
    if drone_id not in ids:
        t.fail(key, f"no drone with id {drone_id} in this mission (drones are {ids})")
    if drone_id in taken:
        t.fail(key, f"drone {drone_id} already has {what(drone_id)}")
    return drone_id


def _battery(t: _Table, base: dict[str, float | None]) -> dict[str, float | None]:
    start = t.number("start_percent", base.get("start_percent", DEFAULT_START_PERCENT), lo=0.0, hi=100.0, lo_open=True)
    dropout = t.number("dropout_percent", base.get("dropout_percent", DEFAULT_DROPOUT_PERCENT), lo=0.0, hi=100.0)
    reserve = t.number("reserve_percent", base.get("reserve_percent"), lo=0.0, hi=100.0)
    if start <= dropout:
        key = "start_percent" if t.has("start_percent") else "dropout_percent"
        t.fail(key, f"start_percent ({start:g}) must be above dropout_percent ({dropout:g}), "
                    "or the drone drops out before it takes off")
    return {"start_percent": start, "dropout_percent": dropout, "reserve_percent": reserve}


def _parse_waypoints(top: _Table, frame: LocalFrame, altitude_m: float,
                     acceptance_radius_m: float) -> tuple[Waypoint, ...]:
    tables = top.tables("waypoints", MAX_WAYPOINTS)
    if not tables:
        top.fail("waypoints", "no waypoints (add at least one [[waypoints]] table)")
    waypoints: list[Waypoint] = []
    names: dict[str, int] = {}
    for number, t in enumerate(tables, 1):
        geo, enu = _position(t, frame, altitude_m)
        name = t.string("name", f"WP{number}")
        if not name.strip():
            t.fail("name", "expected a non-empty name")
        if name in names:
            t.fail("name", f"{name!r} is already the name of waypoints[{names[name]}]")
        names[name] = number
        importance = t.number("importance", 1.0, lo=0.0, hi=MAX_IMPORTANCE)
        t.finish()
        waypoints.append(Waypoint(id=number, name=name, geo=geo, enu=enu, importance=importance))
    _reject_overlapping(top, waypoints, acceptance_radius_m)
    return tuple(waypoints)


def _reject_overlapping(top: _Table, waypoints: list[Waypoint], radius: float) -> None:
    """Two waypoints within the acceptance radius are one place: arriving at one would also
    'arrive' at the other. A grid of radius-sized cells keeps this linear whatever the layout
    (a sweep along east was quadratic for waypoints on one north-south line: 98 s for 10^6):
    a cell holds at most a few waypoints more than a radius apart, and a close pair shares a
    cell or touches one."""
    cells: dict[tuple[int, int], list[Waypoint]] = {}
    for b in waypoints:  # in id order: the first pair found names the lowest second id
        ce, cn = math.floor(b.east / radius), math.floor(b.north / radius)
        for de in (-1, 0, 1):
            for dn in (-1, 0, 1):
                for a in cells.get((ce + de, cn + dn), ()):
                    distance = math.hypot(a.east - b.east, a.north - b.north)
                    if distance <= radius:
                        top.fail(f"waypoints[{b.id}]",
                                 f"is {distance:.2f} m from waypoints[{a.id}] ({a.name!r}), within "
                                 f"acceptance_radius_m ({radius:g}); merge them or move one")
        cells.setdefault((ce, cn), []).append(b)


def _parse_launch(t: _Table, frame: LocalFrame, drones: tuple[Drone, ...],
                  min_separation_m: float) -> tuple[tuple[LaunchSlot, ...], LaunchLayout]:
    """Every drone's launch slot, in drone order: given one by one, or a layout around home."""
    ids = [d.id for d in drones]
    if t.has("slots"):
        for key in ("layout", "spacing_m", "heading_deg"):
            if t.has(key):
                t.fail(key, "give either [[launch.slots]] or a generated layout (layout, spacing_m, "
                            "heading_deg), not both")
        given: dict[int, tuple[str, LaunchSlot]] = {}
        for s in t.tables("slots", MAX_DRONE_ID):
            drone_id = _one_per_drone(s, "drone", ids, given, lambda d: f"a slot ({given[d][0]})")
            geo, enu = _position(s, frame, 0.0)
            s.finish()
            given[drone_id] = (s.path, LaunchSlot(drone=drone_id, geo=geo, enu=enu))
        t.finish()
        missing = [i for i in ids if i not in given]
        if missing:
            t.fail("slots", f"no slot for drone(s) {', '.join(map(str, missing))}: give every drone "
                            "exactly one [[launch.slots]] entry")
        _reject_close_slots(t, [(where, slot) for where, slot in given.values()], min_separation_m)
        return tuple(given[i][1] for i in ids), LaunchLayout(kind="slots")
    kind = t.string("layout", "grid", choices=LAUNCH_LAYOUTS)
    default_spacing = 2.0 * min_separation_m
    spacing = t.number("spacing_m", default_spacing, lo=0.0, hi=MAX_LAUNCH_SPACING_M, lo_open=True)
    if spacing < min_separation_m:
        t.fail("spacing_m", f"{spacing:g} m is less than min_separation_m ({min_separation_m:g} m): "
                            "neighbouring drones would stand too close")
    heading = t.number("heading_deg", 0.0, lo=-360.0, hi=360.0)
    t.finish()
    slots = []
    for drone_id, (east, north) in layout_positions(ids, kind, spacing, heading).items():
        _check_near_home(t, "spacing_m", east, north, what=f"drone {drone_id}'s slot")
        geo, enu = _local_point(frame, east, north, 0.0)
        slots.append(LaunchSlot(drone=drone_id, geo=geo, enu=enu))
    by_drone = {slot.drone: slot for slot in slots}
    return tuple(by_drone[i] for i in ids), LaunchLayout(kind=kind, spacing_m=spacing, heading_deg=heading)


def _reject_close_slots(t: _Table, slots: list[tuple[str, LaunchSlot]], min_separation_m: float) -> None:
    """Two drones standing closer than min_separation_m would start (and end) the flight
    inside each other's separation; the later slot in the file is named, with the earlier."""
    for i, (where_a, a) in enumerate(slots):
        for where_b, b in slots[i + 1:]:
            distance = math.hypot(a.east - b.east, a.north - b.north)
            if distance < min_separation_m - _SLOT_TOLERANCE_M:
                shown_m = math.floor(distance * 100) / 100  # down: 4.999 m must not read "5.00"
                t.fail(where_b.removeprefix(t.path + "."),
                       f"drone {b.drone}'s slot is {shown_m:.2f} m from drone {a.drone}'s ({where_a}), "
                       f"closer than min_separation_m ({min_separation_m:g}); move one")


def _parse_world(t: _Table, frame: LocalFrame) -> World:
    s = t.table("sensor")
    name = s.string("name", "CHEM")
    if not 1 <= len(name) <= 10 or not name.isascii() or not name.isprintable():
        s.fail("name", f"expected 1 to 10 printable ASCII characters (a MAVLink "
                       f"NAMED_VALUE_FLOAT name), got {name!r}")
    sensor = Sensor(
        name=name,
        rate_hz=s.number("rate_hz", 2.0, lo=0.0, hi=50.0, lo_open=True),
        model=s.string("model", "binary", choices=SENSOR_MODELS),
    )
    s.finish()
    sources = []
    for src in t.tables("sources", MAX_SOURCES):
        geo, enu = _position(src, frame, 0.0)
        sources.append(
            ChemicalSource(
                geo=geo,
                enu=enu,
                radius_m=src.number("radius_m", lo=0.0, hi=MAX_DISTANCE_FROM_HOME_M, lo_open=True),
                strength=src.number("strength", 1.0, lo=0.0, lo_open=True),
            )
        )
        src.finish()
    t.finish()
    return World(sensor=sensor, sources=tuple(sources))


def _fence_point(t: _Table, key: str, n: int, value: Any, frame: LocalFrame, geodetic: bool) -> tuple[float, float]:
    """One polygon vertex, [lat, lon] or [east, north], as (east, north) from home."""
    where = f"{key}[{n}]"
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        t.fail(where, f"expected [{'lat, lon' if geodetic else 'east, north'}] (two numbers), got {_describe(value)}")
    a, b = float(value[0]), float(value[1])
    if not (math.isfinite(a) and math.isfinite(b)):
        t.fail(where, f"expected finite numbers, got {_describe(value)}")
    if geodetic:
        if not (-90.0 <= a <= 90.0 and -180.0 <= b <= 180.0):
            t.fail(where, f"expected a latitude within ±90 and a longitude within ±180, got {_describe(value)}")
        east, north, _ = frame.to_enu(GeoPoint(a, b, frame.home.alt))
    else:
        east, north = a, b
    _check_near_home(t, where, east, north, what="fence vertex")
    return (east, north)


def _parse_fence(t: _Table, frame: LocalFrame, ceiling_m: float, altitude_m: float) -> tuple[
        Geofence | None, float, float | None]:
    """The `[fence]` table: the fence given (None: derive one), the derived fence's margin, the floor."""
    floor = t.number("floor_m", None, lo=0.0, hi=500.0)
    if floor is not None and floor >= altitude_m:
        t.fail("floor_m", f"the floor ({floor:g} m) must be below altitude_m ({altitude_m:g} m), "
                          "where the drones cruise")
    zones: list[FenceZone] = []
    for p in t.tables("polygons", MAX_FENCE_ITEMS):
        if p.has("points") == p.has("points_m"):
            p.fail(None, "give the vertices as points = [[lat, lon], ...] or points_m = [[east, north], ...] "
                         "(metres from home), one of the two")
        key = "points" if p.has("points") else "points_m"
        raw = p.raw(key)
        if not isinstance(raw, list) or len(raw) > MAX_FENCE_ITEMS:
            p.fail(key, f"expected an array of at most {MAX_FENCE_ITEMS} vertices, got {_describe(raw)}")
        vertices = tuple(_fence_point(p, key, n, v, frame, key == "points") for n, v in enumerate(raw))
        zone = FenceZone(bool(p.boolean("inclusion", True)), vertices)
        if (problem := zone_problems(zone)) is not None:
            p.fail(key, problem)
        p.finish()
        zones.append(zone)
    for c in t.tables("circles", MAX_FENCE_ITEMS):
        _, enu = _position(c, frame, 0.0)
        zone = FenceZone(bool(c.boolean("inclusion", True)), center=(enu[0], enu[1]),
                         radius_m=c.number("radius_m", lo=0.0, hi=MAX_DISTANCE_FROM_HOME_M, lo_open=True))
        c.finish()
        zones.append(zone)
    if zones and t.has("margin_m"):
        t.fail("margin_m", "applies only to a derived fence (no [[fence.polygons]] or [[fence.circles]]); "
                           "a given fence is flown as drawn")
    margin = t.number("margin_m", DEFAULT_FENCE_MARGIN_M, lo=MIN_FENCE_MARGIN_M, hi=MAX_FENCE_MARGIN_M)
    t.finish()
    if not zones:
        return None, margin, floor
    if not any(z.inclusion for z in zones):
        t.fail(None, "a fence needs at least one inclusion polygon or circle (inclusion = true): exclusion zones "
                     "alone do not say where the drones may fly")
    fence = Geofence(tuple(zones), ceiling_m, floor)
    if fence.allowed.is_empty or fence.allowed.area <= 0.0:
        t.fail(None, "the fence allows nowhere: the autopilots allow only where every inclusion zone overlaps "
                     "(PX4 and ArduPilot intersect them), outside every exclusion zone")
    items = sum(z.item_count for z in zones)
    if items > MAX_FENCE_ITEMS:
        t.fail(None, f"the fence takes {items} autopilot items (a vertex each, a circle one); PX4 stores at most "
                     f"{MAX_FENCE_ITEMS}: use fewer vertices")
    return fence, margin, floor


def _read_key(t: _Table, key_file: Path) -> bytes:
    try:
        text = files.read_bytes(key_file, MAX_KEY_FILE_BYTES, FileRefused, "mission key file").decode("ascii").strip()
    except FileRefused as exc:
        problem = str(exc).removeprefix(f"{key_file}: ")
        t.fail("key_file", f"file not found: {key_file}" if problem == "file not found"
               else f"cannot read {key_file}: {problem}")
    except UnicodeDecodeError as exc:
        t.fail("key_file", f"cannot read {key_file}: {exc}")
    try:
        key = key_from_hex(text)
    except ValueError:
        t.fail("key_file", f"{key_file} must contain one hexadecimal string (e.g. from "
                           "`python3 -c 'import secrets; print(secrets.token_hex(32))'`)")
    if len(key) < MIN_KEY_BYTES:
        t.fail("key_file", f"key in {key_file} is {len(key)} bytes; use at least {MIN_KEY_BYTES}")
    return key


def _parse_swarm(t: _Table, base_dir: Path) -> SwarmSettings:
    address = t.string("address", "127.255.255.255")
    try:
        ipaddress.ip_address(address)
    except ValueError:
        t.fail("address", f"expected an IPv4 address (e.g. '127.255.255.255' or '10.0.0.255'), got {shown(address)}")
    if ipaddress.ip_address(address).version != 4:
        t.fail("address", f"expected an IPv4 address: the swarm transport is IPv4 only (broadcast or "
                          f"multicast), got {address!r}")
    port = t.integer("port", 14900, lo=1, hi=65535)
    heartbeat_s = t.number("heartbeat_s", DEFAULT_HEARTBEAT_S, lo=0.0, hi=3600.0, lo_open=True)
    silence_timeout_s = t.number("silence_timeout_s", DEFAULT_SILENCE_TIMEOUT_S, lo=0.0, hi=3600.0, lo_open=True)
    if silence_timeout_s <= heartbeat_s:
        t.fail("silence_timeout_s", f"must be longer than heartbeat_s ({heartbeat_s:g}), "
                                    "or every peer looks silent between heartbeats")
    key_file: Path | None = None
    key: bytes | None = None
    raw_key_file = t.raw("key_file", None)
    if raw_key_file is not None:
        t.string("key_file")
        key_file = (base_dir / raw_key_file).resolve()
        key = _read_key(t, key_file)
    t.finish()
    return SwarmSettings(address=address, port=port, key_file=key_file, key=key,
                         heartbeat_s=heartbeat_s, silence_timeout_s=silence_timeout_s)


def _parse_signatures(t: _Table, drones: tuple[Drone, ...]) -> SignatureSettings:
    """Every drone exactly one well-formed public key, no key shared, no key for a stranger."""
    keys = t.table("public_keys", required=True)
    ids = {d.id for d in drones}
    table: dict[int, bytes] = {}
    owners: dict[bytes, int] = {}
    operator_key: bytes | None = None
    if t.has("operator"):
        value = t.data.get("operator")
        t.used.add("operator")
        if not isinstance(value, str) or len(value) != 64:
            t.fail("operator", f"expected the operator's Ed25519 public key as 64 hex digits, got {_describe(value)}")
        try:
            operator_key = bytes.fromhex(value)
        except ValueError:
            t.fail("operator", "expected the operator's Ed25519 public key as 64 hex digits, got other characters")
    for name, value in keys.data.items():
        keys.used.add(name)
        if not (name.isascii() and name.isdigit()) or int(name) not in ids:
            keys.fail(name, f"not a drone of this mission (drones: {', '.join(str(i) for i in sorted(ids))})")
        drone = int(name)
        if not isinstance(value, str) or len(value) != 64:
            keys.fail(name, f"expected an Ed25519 public key as 64 hex digits, got {_describe(value)}")
        try:
            raw = bytes.fromhex(value)
        except ValueError:
            keys.fail(name, "expected an Ed25519 public key as 64 hex digits, got other characters")
        if drone in table:
            keys.fail(name, f"drone {drone} has two keys")
        if raw in owners:
            keys.fail(name, f"the same key as drone {owners[raw]}: every drone needs a key of its own")
        table[drone] = raw
        owners[raw] = drone
    missing = sorted(ids - table.keys())
    if missing:
        keys.fail(None, f"no public key for drone(s) {', '.join(str(i) for i in missing)} "
                        "(`swarmot mission keys MISSION -o DIR` makes one per drone)")
    if operator_key is not None and operator_key in owners:
        t.fail("operator", f"the same key as drone {owners[operator_key]}: a drone's key must not command the swarm")
    t.finish()
    return SignatureSettings(tuple(sorted(table.items())), operator_key)


def parse_mission(data: dict[str, Any], source: str, base_dir: Path) -> Mission:
    """Validate a parsed mission document; `base_dir` anchors relative paths (the key file)."""
    top = _Table(data, "", source)
    m = top.table("mission", required=True)
    name = m.string("name")
    if not name.strip():
        m.fail("name", "expected a non-empty name")
    mission_id = m.integer("id", 1, lo=0, hi=65535)
    altitude_m = m.number("altitude_m", DEFAULT_ALTITUDE_M, lo=0.0, hi=500.0, lo_open=True)
    altitude_step = m.number("altitude_step_m", 0.0, lo=0.0, hi=50.0)
    cruise = m.number("cruise_speed_m_s", DEFAULT_CRUISE_SPEED_M_S, lo=0.0, hi=30.0, lo_open=True)
    acceptance = m.number("acceptance_radius_m", DEFAULT_ACCEPTANCE_RADIUS_M, lo=0.0, hi=50.0, lo_open=True)
    dwell = m.number("dwell_s", DEFAULT_DWELL_S, lo=0.0, hi=600.0)
    strategy = m.string("strategy", DEFAULT_STRATEGY, choices=STRATEGIES)
    min_separation = m.number("min_separation_m", DEFAULT_MIN_SEPARATION_M, lo=1.0, hi=100.0)
    max_altitude = m.number("max_altitude_m", DEFAULT_MAX_ALTITUDE_M, lo=0.0, hi=500.0, lo_open=True)
    if max_altitude <= altitude_m:
        key = "max_altitude_m" if m.has("max_altitude_m") else "altitude_m"
        m.fail(key, f"max_altitude_m ({max_altitude:g}) must be above altitude_m ({altitude_m:g}): "
                    "the ceiling is where no drone may fly")
    m.finish()

    h = top.table("home", required=True)
    home = GeoPoint(h.number("lat", lo=-90.0, hi=90.0), h.number("lon", lo=-180.0, hi=180.0),
                    h.number("alt", 0.0, lo=-500.0, hi=9000.0))
    if abs(home.lat) > MAX_HOME_LATITUDE:
        h.fail("lat", f"home is within {90 - MAX_HOME_LATITUDE:g} degree of a pole ({home.lat!r}), where "
                      "the flat local frame swarmot flies in is not valid")
    h.finish()
    frame = LocalFrame(home)

    drones = _parse_drones(top.table("drones", required=True))
    waypoints = _parse_waypoints(top, frame, altitude_m, acceptance)
    if len(drones) > len(waypoints):
        top.fail("drones", f"{len(drones)} drones but only {len(waypoints)} waypoints; every drone "
                           "needs its own first waypoint (drone k flies to waypoint k)")
    launch, launch_layout = _parse_launch(top.table("launch"), frame, drones, min_separation)
    world = _parse_world(top.table("world"), frame)
    fence, margin, floor = _parse_fence(top.table("fence"), frame, max_altitude, altitude_m)
    swarm = _parse_swarm(top.table("swarm"), base_dir)
    signatures = _parse_signatures(top.table("signatures"), drones) if top.has("signatures") else None
    top.finish()
    mission = Mission(
        name=name, id=mission_id, home=home, drones=drones, waypoints=waypoints,
        altitude_m=altitude_m, altitude_step_m=altitude_step, cruise_speed_m_s=cruise, acceptance_radius_m=acceptance,
        dwell_s=dwell, strategy=strategy, min_separation_m=min_separation, max_altitude_m=max_altitude,
        launch=launch, launch_layout=launch_layout, world=world, fence=fence, fence_margin_m=margin,
        fence_floor_m=floor, swarm=swarm, signatures=signatures, source=source,
    )
    problems = airspace_problems(mission)
    if problems:
        raise MissionError(f"{source}: {'; '.join(problems)}")
    return mission


def parse_mission_toml(text: str, source: str, base_dir: Path) -> Mission:
    """Parse TOML text; a syntax error becomes a MissionError with the line and column."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MissionError(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:
        raise MissionError(f"{source}: invalid TOML: arrays or tables nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more than 4,300 digits (int() refuses it)
        raise MissionError(f"{source}: invalid TOML: {exc}") from None
    return parse_mission(data, source, base_dir)


def load_mission(path: str | Path, *, drone_count: int | None = None) -> Mission:
    """Load a mission file; `.plan` and `.waypoints` files are imported with defaults.

    `drone_count` only applies to imported plans (a TOML mission names its own drones); by
    default they get 3 drones, or one per waypoint if the plan has fewer than 3.
    """
    path = Path(path)
    imported = path.suffix.lower() in IMPORT_SUFFIXES
    text, digest = (read_text_and_digest(path, MAX_IMPORT_BYTES, "plan file") if imported
                    else read_text_and_digest(path, MAX_MISSION_BYTES, "mission file"))
    if imported:
        plan = parse_plan_text(text, path)
        count = drone_count if drone_count is not None else min(3, len(plan.waypoints))
        document = plan_document(plan, name=path.stem, drone_count=count)
        mission = parse_mission(document, str(path), path.parent)
    else:
        mission = parse_mission_toml(text, str(path), path.parent)
    return dataclasses.replace(mission, source_sha256=digest)
