"""Survey missions made up from a seed: the bundled large missions and the scale tests (pure).

`survey_document` returns the mission as a TOML-ready dict (`missions/generate.py` writes the
bundled files from it); `survey_mission` parses the same dict into a validated `Mission`, for
tests and benchmarks that need a swarm of any size without a file.
"""

from __future__ import annotations

import math
import random
from pathlib import Path
from typing import Any

from swarmot.geo import GeoPoint
from swarmot.mission.loader import parse_mission
from swarmot.mission.model import DEFAULT_MAX_ALTITUDE_M, DEFAULT_MIN_SEPARATION_M, Mission, layout_positions
from swarmot.swarm.node import DEFAULT_HEARTBEAT_S, DEFAULT_SILENCE_TIMEOUT_S

HOME = GeoPoint(41.3905, -73.957, 55.0)  # the field of the bundled default mission
FIELD_SOUTH_M = 20.0  # a survey field starts this far north of home
SURVEY_FENCE_MARGIN_M = 25.0


def spread_points(rng: random.Random, count: int, width: float, depth: float,
                  min_spacing: float) -> list[tuple[float, float]]:
    """`count` points in a width x depth field north of home, at least `min_spacing` apart."""
    points: list[tuple[float, float]] = []
    while len(points) < count:
        p = (round(rng.uniform(-width / 2, width / 2), 1), round(rng.uniform(FIELD_SOUTH_M, FIELD_SOUTH_M + depth), 1))
        if all(math.dist(p, q) >= min_spacing for q in points):
            points.append(p)
    return points


def survey_document(*, name: str, mission_id: int, drones: int, waypoints: int, seed: int,
                    width_m: float, depth_m: float, sources: int = 5, port: int = 14902,
                    cruise_m_s: float = 8.0, min_spacing_m: float = 15.0,
                    key_file: str | None = "default.key") -> dict[str, Any]:
    """`drones` x `waypoints` over a width x depth field north of home, concentration sensor;
    the drones take off from the default launch grid around home."""
    rng = random.Random(seed)
    points = spread_points(rng, waypoints, width_m, depth_m, min_spacing_m)
    plumes = [{"east": round(rng.uniform(-width_m * 0.45, width_m * 0.45), 1),
               "north": round(rng.uniform(40, depth_m), 1),
               "radius_m": 25.0, "strength": round(rng.uniform(0.5, 2.0), 2)} for _ in range(sources)]
    swarm: dict[str, Any] = {"address": "127.255.255.255", "port": port}
    if key_file is not None:
        swarm["key_file"] = key_file
    swarm.update(heartbeat_s=DEFAULT_HEARTBEAT_S, silence_timeout_s=DEFAULT_SILENCE_TIMEOUT_S)
    spacing = 2.0 * DEFAULT_MIN_SEPARATION_M
    return {
        "mission": {"name": name, "id": mission_id, "altitude_m": 25.0, "cruise_speed_m_s": cruise_m_s,
                    "acceptance_radius_m": 2.0, "dwell_s": 2.0, "strategy": "ot",
                    "min_separation_m": DEFAULT_MIN_SEPARATION_M, "max_altitude_m": DEFAULT_MAX_ALTITUDE_M},
        "home": {"lat": HOME.lat, "lon": HOME.lon, "alt": HOME.alt},
        "drones": {"count": drones, "start_percent": 100.0, "dropout_percent": 25.0,
                   "reserve_percent": 10.0},
        "launch": {"layout": "grid", "spacing_m": spacing},
        "waypoints": [{"name": f"WP{n}", "east": e, "north": nn} for n, (e, nn) in enumerate(points, 1)],
        "world": {"sensor": {"name": "CHEM", "rate_hz": 2.0, "model": "concentration"},
                  "sources": plumes},
        "fence": {"polygons": [{"points_m": survey_fence(width_m, depth_m, drones, spacing)}]},
        "swarm": swarm,
    }


def survey_fence(width_m: float, depth_m: float, drones: int, spacing_m: float,
                 margin_m: float = SURVEY_FENCE_MARGIN_M) -> list[list[float]]:
    """The rectangle around the survey field and the launch grid, `margin_m` out, clockwise from
    the north-west corner: what a team would draw around the area it has permission to fly."""
    grid = layout_positions(range(1, drones + 1), "grid", spacing_m).values()
    west = min(-width_m / 2, *(e for e, _ in grid)) - margin_m
    east = max(width_m / 2, *(e for e, _ in grid)) + margin_m
    south = min(FIELD_SOUTH_M, *(n for _, n in grid)) - margin_m
    north = FIELD_SOUTH_M + depth_m + margin_m
    corners = ((west, north), (east, north), (east, south), (west, south))
    return [[round(x, 1) + 0.0, round(y, 1) + 0.0] for x, y in corners]


def survey_mission(drones: int, waypoints: int, *, seed: int = 1, spacing_m: float = 15.0) -> Mission:
    """A keyless survey of `drones` x `waypoints` on a field sized to hold them `spacing_m` apart."""
    side = max(math.sqrt(waypoints) * spacing_m * 1.8, 60.0)
    doc = survey_document(name=f"survey-{drones}x{waypoints}", mission_id=40 + drones % 100, drones=drones,
                          waypoints=waypoints, seed=seed, width_m=round(side * 4 / 3, 1), depth_m=round(side, 1),
                          min_spacing_m=spacing_m, key_file=None)
    return parse_mission(doc, f"<survey {drones}x{waypoints}>", Path("."))
