"""Read waypoints out of other planners' mission files (pure parsers; `import_plan_file` is
the only function that touches the disk).

Two formats:

* QGroundControl `.plan` (JSON; https://docs.qgroundcontrol.com, "Plan File Format"):
  `fileType` must be "Plan" and `version` 1 (the only plan file version QGC has written);
  `mission.plannedHomePosition` is [lat, lon, AMSL alt];
  `mission.items` holds `SimpleItem`s (`command`, `frame`, `params` = MISSION_ITEM
  param1..4, x=lat, y=lon, z=alt) and `ComplexItem`s. A survey or corridor scan is read through
  the SimpleItems QGC stores in its `TransectStyleComplexItem.Items` (only SimpleItems: QGC
  never nests complex items); a complex item without them (e.g. a structure scan) must be
  converted to waypoints in QGC first.
* `QGC WPL 110` text (Mission Planner / ArduPilot; https://mavlink.io/en/file_formats/):
  a header line, then one tab-separated item per line: index, current, frame, command,
  param1..4, x=lat, y=lon, z=alt, autocontinue. Item 0 is home (AMSL altitude).

Only MAV_CMD_NAV_WAYPOINT (16) becomes a swarmot waypoint: swarmot takes off, allocates and
lands by itself, so takeoff, RTL, land, speed changes, camera triggers and the like are
skipped and counted in `ImportedPlan.skipped`. A waypoint below home (negative altitude
relative to home, after the frame's conversion) is an error: swarmot flies every waypoint at one
altitude above home, so such a waypoint means a wrong frame, home or altitude in the plan.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarmot.geo import GeoPoint
from swarmot.mission.files import MAX_IMPORT_BYTES, UTF8_BOM, read_text, shown
from swarmot.mission.model import MissionError

NAV_WAYPOINT = 16
WPL_HEADERS = ("QGC WPL 110", "QGC WPL 120")
PLAN_SUFFIXES = (".plan",)
WPL_SUFFIXES = (".waypoints", ".txt")
IMPORT_SUFFIXES = PLAN_SUFFIXES + WPL_SUFFIXES
PLAN_FILE_VERSION = 1
GEOFENCE_VERSION = 2  # GeoFenceController::_jsonCurrentVersion
MISSION_VERSION = 2  # the plan's "mission" object, as MissionController saves it
RALLY_VERSION = 2  # RallyPointController::_jsonCurrentVersion
# Items read from one plan (top-level items, the items inside complex items and WPL lines all
# count): checked as they are read, so a plan of 10^6 items is refused at once; the mission
# made from it is then held to the loader's MAX_WAYPOINTS.
MAX_PLAN_ITEMS = 20_000

# MAV_FRAME values whose altitude is relative to home, or absolute (AMSL).
RELATIVE_FRAMES = {3: "GLOBAL_RELATIVE_ALT", 6: "GLOBAL_RELATIVE_ALT_INT",
                   10: "GLOBAL_TERRAIN_ALT", 11: "GLOBAL_TERRAIN_ALT_INT"}
ABSOLUTE_FRAMES = {0: "GLOBAL", 5: "GLOBAL_INT"}

COMMAND_NAMES = {
    16: "WAYPOINT", 17: "LOITER_UNLIM", 18: "LOITER_TURNS", 19: "LOITER_TIME",
    20: "RETURN_TO_LAUNCH", 21: "LAND", 22: "TAKEOFF", 82: "SPLINE_WAYPOINT",
    84: "VTOL_TAKEOFF", 85: "VTOL_LAND", 93: "DELAY", 112: "CONDITION_DELAY",
    177: "DO_JUMP", 178: "DO_CHANGE_SPEED", 183: "DO_SET_SERVO", 195: "DO_SET_ROI_LOCATION",
    201: "DO_SET_ROI", 203: "DO_DIGICAM_CONTROL", 205: "DO_MOUNT_CONTROL",
    206: "DO_SET_CAM_TRIGG_DIST", 530: "SET_CAMERA_MODE", 2000: "IMAGE_START_CAPTURE",
    2001: "IMAGE_STOP_CAPTURE", 2500: "VIDEO_START_CAPTURE", 2501: "VIDEO_STOP_CAPTURE",
}


def command_name(command: int) -> str:
    """`MAV_CMD` name for messages, e.g. 22 -> 'TAKEOFF (22)'."""
    return f"{COMMAND_NAMES.get(command, 'MAV_CMD')} ({command})"


@dataclass(frozen=True)
class ImportedWaypoint:
    """A waypoint as another planner stored it; `alt_m` is relative to home."""

    lat: float
    lon: float
    alt_m: float
    name: str = ""


@dataclass(frozen=True)
class ImportedZone:
    """A fence polygon (`points`, (lat, lon) in order) or circle (`center`, `radius_m`) of a plan."""

    inclusion: bool
    points: tuple[tuple[float, float], ...] = ()
    center: tuple[float, float] | None = None
    radius_m: float = 0.0


@dataclass(frozen=True)
class ImportedPlan:
    """What an importer found: home, the NAV_WAYPOINTs in order, what it skipped, the fence."""

    source: str
    format: str
    home: GeoPoint
    waypoints: tuple[ImportedWaypoint, ...]
    skipped: Counter[str] = field(default_factory=Counter)
    fence: tuple[ImportedZone, ...] = ()

    def describe_skipped(self) -> str:
        """e.g. 'TAKEOFF (22) x1, RETURN_TO_LAUNCH (20) x1', or 'nothing'."""
        if not self.skipped:
            return "nothing"
        return ", ".join(f"{name} x{count}" for name, count in sorted(self.skipped.items()))


def _fail(source: str, where: str, problem: str) -> MissionError:
    return MissionError(f"{source}: {where}: {problem}")


def _finite(value: Any) -> bool:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer of hundreds of digits: no float holds it
        return False


def _check_lat_lon(source: str, where: str, lat: float, lon: float) -> None:
    if not -90.0 <= lat <= 90.0:
        raise _fail(source, where, f"latitude must be between -90 and 90, got {lat!r}")
    if not -180.0 <= lon <= 180.0:
        raise _fail(source, where, f"longitude must be between -180 and 180, got {lon!r}")
    if lat == 0.0 and lon == 0.0:
        raise _fail(source, where, "position is 0, 0 (unset); give it a real position in the planner")


def _relative_alt(source: str, where: str, frame_field: str, frame: Any, alt: float, home: GeoPoint) -> float:
    """The altitude above home of the waypoint at `where` (its frame field: `frame_field`)."""
    known = isinstance(frame, int) and not isinstance(frame, bool)
    if known and frame in RELATIVE_FRAMES:
        relative = alt
    elif known and frame in ABSOLUTE_FRAMES:
        relative = alt - home.alt
    else:
        raise _fail(source, frame_field, f"unsupported coordinate frame {shown(frame)} for a waypoint "
                                   "(expected 0/5 AMSL, 3/6 relative or 10/11 terrain)")
    if relative < 0:
        frame_name = RELATIVE_FRAMES.get(frame) or ABSOLUTE_FRAMES[frame]
        raise _fail(source, where, f"waypoint is {-relative:g} m below home (altitude {alt:g} m, frame {frame} "
                    f"{frame_name}, home {home.alt:g} m AMSL); fix the altitude, frame or home in the planner")
    return relative


# --------------------------------------------------------------------------- QGroundControl


def parse_qgc_plan(text: str, source: str, home: GeoPoint | None = None) -> ImportedPlan:
    """Parse a QGroundControl `.plan` document; `home` overrides plannedHomePosition."""
    try:
        doc = json.loads(text.removeprefix(UTF8_BOM))
    except json.JSONDecodeError as exc:
        raise _fail(source, f"line {exc.lineno}", f"invalid JSON: {exc.msg}") from None
    except RecursionError:
        raise _fail(source, "(top level)", "invalid plan: JSON nested too deeply") from None
    except ValueError as exc:  # an integer of more than 4,300 digits
        raise _fail(source, "(top level)", f"invalid JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        got = doc.get("fileType") if isinstance(doc, dict) else type(doc).__name__
        raise _fail(source, "fileType", f"expected \"Plan\" (a QGroundControl plan), got {shown(got)}")
    version = doc.get("version")
    if version != PLAN_FILE_VERSION or isinstance(version, bool):
        got = "missing" if version is None else f"got {shown(version)}"
        raise _fail(source, "version", f"expected plan file version {PLAN_FILE_VERSION} (QGroundControl's), {got}")
    mission = doc.get("mission")
    if not isinstance(mission, dict):
        raise _fail(source, "mission", "missing or not an object")
    _check_version(source, "mission.version", mission.get("version"), MISSION_VERSION, "mission")
    rally = doc.get("rallyPoints")
    if rally is not None:
        if not isinstance(rally, dict):
            raise _fail(source, "rallyPoints", f"expected an object, got {shown(rally)}")
        _check_version(source, "rallyPoints.version", rally.get("version"), RALLY_VERSION, "rally point")
    if home is None:
        home = _plan_home(source, mission.get("plannedHomePosition"))
    items = mission.get("items")
    if not isinstance(items, list):
        raise _fail(source, "mission.items", "missing or not a list")
    waypoints: list[ImportedWaypoint] = []
    skipped: Counter[str] = Counter()
    if len(items) > MAX_PLAN_ITEMS:
        raise _fail(source, "mission.items", f"{len(items):,} items; at most {MAX_PLAN_ITEMS:,} are read")
    for n, item in enumerate(items):
        _plan_item(source, f"mission.items[{n}]", item, home, waypoints, skipped)
        if len(waypoints) + skipped.total() > MAX_PLAN_ITEMS:
            raise _fail(source, f"mission.items[{n}]", f"more than {MAX_PLAN_ITEMS:,} items with those inside "
                                                       "complex items; at most that many are read")
    if not waypoints:
        raise _fail(source, "mission.items", "no NAV_WAYPOINT (16) items to survey "
                                             f"(skipped: {_counted(skipped)})")
    fence = _plan_fence(source, doc.get("geoFence"))
    return ImportedPlan(source, "QGroundControl plan", home, tuple(waypoints), skipped, fence)


def _check_version(source: str, where: str, version: Any, expected: int, what: str) -> None:
    """A format version this importer knows: a newer planner may have changed what the fields mean."""
    if version != expected or isinstance(version, bool):
        got = "missing" if version is None else f"got {shown(version)}"
        raise _fail(source, where, f"expected {what} format version {expected} (QGroundControl's), {got}")


def _plan_fence(source: str, value: Any) -> tuple[ImportedZone, ...]:
    """A plan's `geoFence` (QGC GeoFenceController::save, version 2): `polygons` of
    {"inclusion", "polygon": [[lat, lon], ...]} (QGCFencePolygon) and `circles` of
    {"inclusion", "circle": {"center": [lat, lon], "radius"}} (QGCFenceCircle). A plan without
    one, or with an empty one, has no fence: the mission then derives its own."""
    if value is None:
        return ()
    if not isinstance(value, dict):
        raise _fail(source, "geoFence", f"expected an object, got {shown(value)}")
    if value.get("version") != GEOFENCE_VERSION or isinstance(value.get("version"), bool):
        raise _fail(source, "geoFence.version", f"expected {GEOFENCE_VERSION} (QGroundControl's geofence "
                                                f"format), got {shown(value.get('version'))}")
    zones: list[ImportedZone] = []
    for key in ("polygons", "circles"):
        entries = value.get(key, [])
        if not isinstance(entries, list):
            raise _fail(source, f"geoFence.{key}", f"expected a list, got {shown(entries)}")
        if len(entries) > MAX_PLAN_ITEMS:
            raise _fail(source, f"geoFence.{key}", f"{len(entries):,} entries; at most {MAX_PLAN_ITEMS:,} are read")
        for n, entry in enumerate(entries):
            where = f"geoFence.{key}[{n}]"
            if not isinstance(entry, dict):
                raise _fail(source, where, f"expected an object, got {shown(entry)}")
            inclusion = entry.get("inclusion", True)
            if not isinstance(inclusion, bool):
                raise _fail(source, f"{where}.inclusion", f"expected true or false, got {shown(inclusion)}")
            if key == "polygons":
                vertices = entry.get("polygon")
                if not isinstance(vertices, list) or not 3 <= len(vertices) <= MAX_PLAN_ITEMS:
                    raise _fail(source, f"{where}.polygon",
                                f"expected 3 or more [lat, lon] vertices, got {shown(vertices)}")
                points = tuple(_fence_coordinate(source, f"{where}.polygon[{k}]", v) for k, v in enumerate(vertices))
                zones.append(ImportedZone(inclusion, points))
            else:
                circle = entry.get("circle")
                if not isinstance(circle, dict):
                    raise _fail(source, f"{where}.circle", f"expected {{center, radius}}, got {shown(circle)}")
                center = _fence_coordinate(source, f"{where}.circle.center", circle.get("center"))
                radius: Any = circle.get("radius")
                if not _finite(radius) or radius <= 0:
                    raise _fail(source, f"{where}.circle.radius",
                                f"expected a radius in metres > 0, got {shown(radius)}")
                zones.append(ImportedZone(inclusion, center=center, radius_m=float(radius)))
    return tuple(zones)


def _fence_coordinate(source: str, where: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) not in (2, 3) or not all(_finite(v) for v in value):
        raise _fail(source, where, f"expected [lat, lon], got {shown(value)}")
    lat, lon = float(value[0]), float(value[1])
    _check_lat_lon(source, where, lat, lon)
    return (lat, lon)


def _counted(skipped: Counter[str]) -> str:
    return ", ".join(f"{k} x{v}" for k, v in sorted(skipped.items())) or "nothing"


def _plan_home(source: str, value: Any) -> GeoPoint:
    where = "mission.plannedHomePosition"
    if value is None:
        raise _fail(source, where, "missing; set a planned home in QGroundControl or pass --home LAT,LON[,ALT]")
    if not isinstance(value, list) or len(value) < 2 or not all(_finite(v) for v in value[:3]):
        raise _fail(source, where, f"expected [lat, lon, alt] numbers, got {shown(value)}")
    lat, lon = float(value[0]), float(value[1])
    _check_lat_lon(source, where, lat, lon)
    return GeoPoint(lat, lon, float(value[2]) if len(value) > 2 else 0.0)


def _plan_item(source: str, where: str, item: Any, home: GeoPoint,
               waypoints: list[ImportedWaypoint], skipped: Counter[str], *, inner: bool = False) -> None:
    if not isinstance(item, dict):
        raise _fail(source, where, f"expected a mission item object, got {shown(item)}")
    kind = item.get("type")
    if kind == "SimpleItem":
        command = item.get("command")
        if not isinstance(command, int) or isinstance(command, bool) or not 0 <= command <= 65535:
            raise _fail(source, f"{where}.command", f"expected an integer MAV_CMD, got {shown(command)}")
        if command != NAV_WAYPOINT:
            skipped[command_name(command)] += 1
            return
        params = item.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise _fail(source, f"{where}.params", f"expected 7 values, got {shown(params)}")
        lat, lon, alt = params[4:7]
        for name, value in (("params[4] (latitude)", lat), ("params[5] (longitude)", lon),
                            ("params[6] (altitude)", alt)):
            if not _finite(value):
                raise _fail(source, f"{where}.{name}", f"expected a number, got {shown(value)}")
        _check_lat_lon(source, where, float(lat), float(lon))
        rel = _relative_alt(source, where, f"{where}.frame", item.get("frame"), float(alt), home)
        waypoints.append(ImportedWaypoint(float(lat), float(lon), rel))
    elif kind == "ComplexItem" and inner:
        raise _fail(source, f"{where}.type", "a complex item inside a complex item's Items; QGroundControl "
                                             "stores only SimpleItems there")
    elif kind == "ComplexItem":
        complex_type = shown(item.get("complexItemType", "?"))
        transect = item.get("TransectStyleComplexItem")
        items = transect.get("Items") if isinstance(transect, dict) else None
        if not isinstance(items, list) or not items:
            raise _fail(source, where, f"complex item {complex_type} has no generated "
                                       "TransectStyleComplexItem.Items; convert it to waypoints in "
                                       "QGroundControl first (Plan view: select the item, "
                                       "'Convert to simple waypoints')")
        for n, sub in enumerate(items):
            _plan_item(source, f"{where}.TransectStyleComplexItem.Items[{n}]", sub, home, waypoints, skipped,
                       inner=True)
    else:
        raise _fail(source, f"{where}.type", f"expected \"SimpleItem\" or \"ComplexItem\", got {shown(kind)}")


# --------------------------------------------------------------------------- QGC WPL 110


_WPL_FIELDS = ("index", "current", "frame", "command", "param1", "param2", "param3", "param4",
               "x/latitude", "y/longitude", "z/altitude", "autocontinue")


def parse_wpl(text: str, source: str, home: GeoPoint | None = None) -> ImportedPlan:
    """Parse a `QGC WPL 110` file; item 0 is home unless `home` overrides it."""
    lines = text.removeprefix(UTF8_BOM).splitlines()
    if len(lines) > MAX_PLAN_ITEMS + 1:
        raise _fail(source, f"line {MAX_PLAN_ITEMS + 2}", f"{len(lines) - 1:,} lines of items; at most "
                                                          f"{MAX_PLAN_ITEMS:,} are read")
    header = lines[0].strip() if lines else ""
    if header not in WPL_HEADERS:
        raise _fail(source, "line 1", f"expected header 'QGC WPL 110', got {header[:40]!r}")
    waypoints: list[ImportedWaypoint] = []
    skipped: Counter[str] = Counter()
    file_home: GeoPoint | None = None
    rows: list[tuple[str, list[float]]] = []
    for line_no, line in enumerate(lines[1:], 2):
        if not line.strip():
            continue
        where = f"line {line_no}"
        cells = line.split("\t") if "\t" in line else line.split()
        cells = [c.strip() for c in cells]
        if len(cells) != len(_WPL_FIELDS):
            raise _fail(source, where, f"expected {len(_WPL_FIELDS)} tab-separated fields "
                                       f"(index, current, frame, command, param1-4, lat, lon, alt, "
                                       f"autocontinue), got {len(cells)}")
        values = []
        for name, cell in zip(_WPL_FIELDS, cells, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise _fail(source, f"{where} ({name})", f"expected a number, got {shown(cell)}") from None
            if not math.isfinite(value):
                raise _fail(source, f"{where} ({name})", f"expected a finite number, got {shown(cell)}")
            values.append(value)
        for name in ("index", "frame", "command"):
            value = values[_WPL_FIELDS.index(name)]
            if value != int(value):
                raise _fail(source, f"{where} ({name})", f"expected an integer, got {value!r}")
        rows.append((where, values))
    if not rows:
        raise _fail(source, "line 2", "no items: expected the home item (index 0) and waypoints")
    first_where, first = rows[0]
    if int(first[0]) == 0:
        rows = rows[1:]
        if home is None:
            _check_lat_lon(source, f"{first_where} (home)", first[8], first[9])
            file_home = GeoPoint(first[8], first[9], first[10])
    if home is None:
        if file_home is None:
            raise _fail(source, first_where, "no home item (index 0); pass --home LAT,LON[,ALT]")
        home = file_home
    for where, v in rows:
        command = int(v[3])
        if command != NAV_WAYPOINT:
            skipped[command_name(command)] += 1
            continue
        _check_lat_lon(source, where, v[8], v[9])
        rel = _relative_alt(source, where, f"{where} (frame)", int(v[2]), v[10], home)
        waypoints.append(ImportedWaypoint(v[8], v[9], rel))
    if not waypoints:
        raise _fail(source, "items", f"no NAV_WAYPOINT (16) items to survey (skipped: {_counted(skipped)})")
    return ImportedPlan(source, "QGC WPL 110", home, tuple(waypoints), skipped)


def import_plan_file(path: str | Path, home: GeoPoint | None = None) -> ImportedPlan:
    """Read and parse a `.plan` or WPL (`.waypoints`, `.txt`) file by its suffix."""
    path = Path(path)
    _check_suffix(path)
    return parse_plan_text(read_text(path, MAX_IMPORT_BYTES, "plan file"), path, home)


def parse_plan_text(text: str, path: Path, home: GeoPoint | None = None) -> ImportedPlan:
    """Parse the text of the `.plan` or WPL file `path` by its suffix."""
    suffix = _check_suffix(path)
    parse = parse_qgc_plan if suffix in PLAN_SUFFIXES else parse_wpl
    return parse(text, str(path), home)


def _check_suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in IMPORT_SUFFIXES:
        raise MissionError(f"{path}: unknown file type {shown(suffix)} (expected .plan, .waypoints or .txt)")
    return suffix
