"""Write missions back out: swarmot mission TOML, and the simulator's scenario TOML.

Missions travel as plain documents (dicts shaped like the TOML schema): an imported plan
becomes a document, the loader validates documents, and this module serialises them. So an
imported mission is checked by exactly the same code as a hand-written one.
"""

from __future__ import annotations

import os
import re
import statistics
from pathlib import Path
from typing import Any

from swarmot.mission.importers import ImportedPlan
from swarmot.mission.model import DEFAULT_MAX_ALTITUDE_M, DEFAULT_MIN_SEPARATION_M, Mission
from swarmot.swarm.node import DEFAULT_HEARTBEAT_S, DEFAULT_SILENCE_TIMEOUT_S

DEFAULT_ALTITUDE_M = 20.0
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


# --------------------------------------------------------------------------- documents


def plan_document(plan: ImportedPlan, *, name: str, drone_count: int = 3,
                  key_file: str | None = None) -> dict[str, Any]:
    """A mission document for an imported plan, with swarmot defaults for everything else.

    swarmot flies every waypoint at one altitude above home (drones are altitude-deconflicted
    by the autopilot layer, not per waypoint), so the plan's median relative altitude is used.
    """
    altitudes = [w.alt_m for w in plan.waypoints if w.alt_m > 0]
    altitude = statistics.median(altitudes) if altitudes else DEFAULT_ALTITUDE_M
    doc: dict[str, Any] = {
        "mission": {"name": name, "id": 1, "altitude_m": float(altitude), "cruise_speed_m_s": 5.0,
                    "acceptance_radius_m": 2.0, "dwell_s": 2.0, "strategy": "ot",
                    "min_separation_m": DEFAULT_MIN_SEPARATION_M, "max_altitude_m": DEFAULT_MAX_ALTITUDE_M},
        "home": {"lat": plan.home.lat, "lon": plan.home.lon, "alt": plan.home.alt},
        "drones": {"count": drone_count, "start_percent": 100.0, "dropout_percent": 25.0},
        "waypoints": [
            {"lat": w.lat, "lon": w.lon, **({"name": w.name} if w.name else {})}
            for w in plan.waypoints
        ],
        "swarm": {"address": "127.255.255.255", "port": 14900, "heartbeat_s": DEFAULT_HEARTBEAT_S,
                  "silence_timeout_s": DEFAULT_SILENCE_TIMEOUT_S},
    }
    if key_file is not None:
        doc["swarm"]["key_file"] = key_file
    polygons = [{"points": [list(p) for p in z.points], "inclusion": z.inclusion}
                for z in plan.fence if z.center is None]
    circles = [{"lat": z.center[0], "lon": z.center[1], "radius_m": z.radius_m, "inclusion": z.inclusion}
               for z in plan.fence if z.center is not None]
    if plan.fence:
        doc["fence"] = {k: v for k, v in (("polygons", polygons), ("circles", circles)) if v}
    return doc


def fence_document(mission: Mission) -> dict[str, Any]:
    """The `[fence]` table that loads back to the mission's fence (zones in metres from home, so
    they load back bit for bit), or, for a derived fence, its margin."""
    fence = mission.fence
    if fence is None:
        doc: dict[str, Any] = {"margin_m": mission.fence_margin_m}
        floor = mission.fence_floor_m
    else:
        doc = {"polygons": [{"points_m": [list(p) for p in z.points], "inclusion": z.inclusion}
                            for z in fence.zones if z.center is None],
               "circles": [{"east": z.center[0], "north": z.center[1], "radius_m": z.radius_m,
                            "inclusion": z.inclusion} for z in fence.zones if z.center is not None]}
        floor = fence.floor_m
    if floor is not None:
        doc["floor_m"] = floor
    return doc


def plan_json(mission: Mission) -> dict[str, Any]:
    """A QGroundControl plan (file version 1) of the mission: its waypoints as NAV_WAYPOINTs at
    the cruise altitude above home (frame 3), home as the planned home, the fence as `geoFence`
    (version 2, as GeoFenceController::save writes it; a derived fence is written as drawn)."""
    items = [{"type": "SimpleItem", "autoContinue": True, "command": 16, "doJumpId": n, "frame": 3,
              "params": [0, 0, 0, None, w.geo.lat, w.geo.lon, mission.altitude_m],
              "AMSLAltAboveTerrain": None, "Altitude": mission.altitude_m, "AltitudeMode": 1}
             for n, w in enumerate(mission.waypoints, 1)]
    frame = mission.frame
    polygons, circles = [], []
    for z in mission.geofence.zones:
        if z.center is None:
            polygons.append({"inclusion": z.inclusion, "version": 1,
                             "polygon": [[frame.to_geo(e, n).lat, frame.to_geo(e, n).lon] for e, n in z.points]})
        else:
            c = frame.to_geo(*z.center)
            circles.append({"inclusion": z.inclusion, "version": 1,
                            "circle": {"center": [c.lat, c.lon], "radius": z.radius_m}})
    home = mission.home
    return {
        "fileType": "Plan", "version": 1, "groundStation": "swarmot",
        "geoFence": {"version": 2, "polygons": polygons, "circles": circles},
        "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "globalPlanAltitudeMode": 1,
                    "cruiseSpeed": mission.cruise_speed_m_s, "hoverSpeed": mission.cruise_speed_m_s,
                    "plannedHomePosition": [home.lat, home.lon, home.alt], "items": items},
        "rallyPoints": {"version": 2, "points": []},
    }


def mission_document(mission: Mission, base_dir: Path | None = None) -> dict[str, Any]:
    """The document that loads back to `mission` (key file written relative to `base_dir`)."""
    drones: dict[str, Any] = {"ids": [d.id for d in mission.drones]}
    first = mission.drones[0]
    drones.update(start_percent=first.start_percent, dropout_percent=first.dropout_percent)
    if first.reserve_percent is not None:
        drones["reserve_percent"] = first.reserve_percent
    overrides = []
    for d in mission.drones[1:]:
        if (d.start_percent, d.dropout_percent, d.reserve_percent) != (
                first.start_percent, first.dropout_percent, first.reserve_percent):
            o: dict[str, Any] = {"id": d.id, "start_percent": d.start_percent,
                                 "dropout_percent": d.dropout_percent}
            if d.reserve_percent is not None:
                o["reserve_percent"] = d.reserve_percent
            overrides.append(o)
    if overrides:
        drones["overrides"] = overrides
    swarm: dict[str, Any] = {"address": mission.swarm.address, "port": mission.swarm.port,
                             "heartbeat_s": mission.swarm.heartbeat_s,
                             "silence_timeout_s": mission.swarm.silence_timeout_s}
    if mission.swarm.key_file is not None:
        key_file = mission.swarm.key_file
        if base_dir is not None:
            key_file = Path(os.path.relpath(key_file, base_dir.resolve()))
        swarm["key_file"] = key_file.as_posix()
    world = mission.world
    # Slots as east/north: a generated layout is defined in metres, so it loads back bit for bit.
    slots = [{"drone": d.id, "east": east, "north": north}
             for d in mission.drones for east, north in [mission.slot(d.id)]]
    return {
        "mission": {"name": mission.name, "id": mission.id, "altitude_m": mission.altitude_m,
                    "altitude_step_m": mission.altitude_step_m,
                    "cruise_speed_m_s": mission.cruise_speed_m_s,
                    "acceptance_radius_m": mission.acceptance_radius_m,
                    "dwell_s": mission.dwell_s, "strategy": mission.strategy,
                    "min_separation_m": mission.min_separation_m, "max_altitude_m": mission.max_altitude_m},
        "home": {"lat": mission.home.lat, "lon": mission.home.lon, "alt": mission.home.alt},
        "drones": drones,
        "waypoints": [{"name": w.name, "lat": w.geo.lat, "lon": w.geo.lon,
                       "importance": w.importance} for w in mission.waypoints],
        "launch": {"slots": slots},
        "world": {
            "sensor": {"name": world.sensor.name, "rate_hz": world.sensor.rate_hz,
                       "model": world.sensor.model},
            "sources": [{"lat": s.geo.lat, "lon": s.geo.lon, "radius_m": s.radius_m,
                         "strength": s.strength} for s in world.sources],
        },
        "fence": fence_document(mission),
        "swarm": swarm,
        **({"signatures": {**({"operator": mission.signatures.operator_key.hex()}
                                 if mission.signatures.operator_key is not None else {}),
                              "public_keys": {str(d): k.hex() for d, k in mission.signatures.public_keys}}}
           if mission.signatures is not None else {}),
    }


# --------------------------------------------------------------------------- TOML text


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _string(key)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)  # shortest text that reads back as the same float
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _string(text: str) -> str:
    """A TOML basic string: TOML forbids raw control characters, DEL included (JSON allows DEL)."""
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def toml_document(doc: dict[str, Any]) -> str:
    """Serialise a document of tables, arrays of tables and scalars (enough for our schemas)."""
    out: list[str] = []
    _emit_table(doc, [], out)
    return "\n".join(out).lstrip("\n") + "\n"


def _emit_table(table: dict[str, Any], path: list[str], out: list[str]) -> None:
    nested = {k: v for k, v in table.items() if isinstance(v, dict) or _is_table_array(v)}
    for key, value in table.items():
        if key not in nested:
            out.append(f"{_key(key)} = {_value(value)}")
    for key, value in nested.items():
        sub = [*path, key]
        dotted = ".".join(_key(k) for k in sub)
        if isinstance(value, dict):
            out.extend(["", f"[{dotted}]"])
            _emit_table(value, sub, out)
        else:
            for item in value:
                out.extend(["", f"[[{dotted}]]"])
                _emit_table(item, sub, out)


def mission_toml(mission: Mission, base_dir: Path | None = None) -> str:
    """A complete mission file (every default written out) that loads back to `mission`."""
    header = f"# swarmot mission {mission.name!r} (schema: missions/README.md)\n\n"
    return header + toml_document(_drop_empty(mission_document(mission, base_dir)))


def _drop_empty(doc: dict[str, Any]) -> dict[str, Any]:
    """Remove empty arrays of tables, which TOML cannot spell as `[[x]]`."""
    return {k: (_drop_empty(v) if isinstance(v, dict) else v)
            for k, v in doc.items() if not (isinstance(v, list) and not v)}


def world_scenario_toml(mission: Mission) -> str:
    """The simulator's scenario file: `[sensor]`, `[[sources]]` and `[[vehicles]]` (where each
    vehicle starts and has its home: its drone's launch slot) in metres from home.

    This exact layout is the contract with `sitl/`; the simulator reads nothing else.
    """
    sensor = mission.world.sensor
    lines = [
        "[sensor]",
        f"name = {_value(sensor.name)}",
        f"rate_hz = {_value(float(sensor.rate_hz))}",
        f"model = {_value(sensor.model)}",
    ]
    for source in mission.world.sources:
        lines += [
            "[[sources]]",
            f"east = {_value(round(source.east, 3) + 0.0)}",
            f"north = {_value(round(source.north, 3) + 0.0)}",
            f"radius_m = {_value(float(source.radius_m))}",
            f"strength = {_value(float(source.strength))}",
        ]
    for drone in mission.drones:
        east, north = mission.slot(drone.id)
        lines += [
            "[[vehicles]]",
            f"id = {drone.id}",
            f"east = {_value(round(east, 3) + 0.0)}",
            f"north = {_value(round(north, 3) + 0.0)}",
        ]
    return "\n".join(lines) + "\n"
