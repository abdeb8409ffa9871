"""The geofence and rally points a vehicle holds (pure, typed): what the geofence check enforces.

The mission protocol (:mod:`sitl.mission_protocol`) stores the items a GCS uploaded as
MAV_MISSION_TYPE_FENCE and MAV_MISSION_TYPE_RALLY; :func:`fence_from_items` and
:func:`rally_from_items` turn them into geometry, as the autopilots' own loaders do:

- polygons: consecutive MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION (5001) / _EXCLUSION (5002)
  items, param1 = the polygon's vertex count, repeated on every vertex (PX4
  ``Geofence::_updateFence`` in src/modules/navigator/geofence.cpp: ``current_seq +=
  vertex_count``; ArduPilot ``AC_PolyFence_loader::validate_fence`` insists each vertex repeats
  the count and type);
- circles: MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION (5003) / _EXCLUSION (5004), param1 = radius (m);
- the return point: MAV_CMD_NAV_FENCE_RETURN_POINT (5000);
- rally points: MAV_CMD_NAV_RALLY_POINT (5100) with an altitude in the item's frame.

Enforcement is not here: :mod:`sitl.fence_check` judges a point against it as each autopilot does,
and each personality's vehicle acts on a breach.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

MAV_CMD_NAV_FENCE_RETURN_POINT = 5000
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION = 5003
MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION = 5004
MAV_CMD_NAV_RALLY_POINT = 5100
POLYGON_COMMANDS = (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
CIRCLE_COMMANDS = (MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION)
FENCE_COMMANDS = (MAV_CMD_NAV_FENCE_RETURN_POINT, *POLYGON_COMMANDS, *CIRCLE_COMMANDS)


@dataclass(frozen=True)
class LatLon:
    lat: float  # degrees
    lon: float


@dataclass(frozen=True)
class Polygon:
    vertices: tuple[LatLon, ...]
    inclusion: bool


@dataclass(frozen=True)
class Circle:
    center: LatLon
    radius_m: float
    inclusion: bool


@dataclass(frozen=True)
class Fence:
    polygons: tuple[Polygon, ...] = ()
    circles: tuple[Circle, ...] = ()
    return_point: LatLon | None = None

    @property
    def empty(self) -> bool:
        return not self.polygons and not self.circles and self.return_point is None


@dataclass(frozen=True)
class RallyPoint:
    position: LatLon
    alt_m: float
    frame: int  # MAV_FRAME of alt_m as stored (0/5 AMSL, 3/6 above home, 10/11 above terrain)


@dataclass(frozen=True)
class FenceItem:
    """What the loaders read of a stored item: command, param1, position (degrees), altitude."""

    command: int
    param1: float
    lat: float
    lon: float
    alt: float = 0.0
    frame: int = 0


def fence_from_items(items: Iterable[FenceItem]) -> Fence:
    """Group stored fence items into polygons, circles and a return point. A polygon takes as
    many following items as its first vertex's param1 says (fewer if the list ends or the
    command changes); items of other commands are skipped, as PX4's loader skips them."""
    seq = list(items)
    polygons: list[Polygon] = []
    circles: list[Circle] = []
    ret: LatLon | None = None
    i = 0
    while i < len(seq):
        item = seq[i]
        if item.command in POLYGON_COMMANDS:
            count = max(1, int(item.param1 + 0.5)) if item.param1 == item.param1 else 1
            run = [item]
            while len(run) < count and i + len(run) < len(seq) and seq[i + len(run)].command == item.command:
                run.append(seq[i + len(run)])
            polygons.append(Polygon(tuple(LatLon(v.lat, v.lon) for v in run),
                                    item.command == MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION))
            i += len(run)
            continue
        if item.command in CIRCLE_COMMANDS:
            circles.append(Circle(LatLon(item.lat, item.lon), item.param1,
                                  item.command == MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION))
        elif item.command == MAV_CMD_NAV_FENCE_RETURN_POINT:
            ret = LatLon(item.lat, item.lon)
        i += 1
    return Fence(tuple(polygons), tuple(circles), ret)


def rally_from_items(items: Iterable[FenceItem]) -> tuple[RallyPoint, ...]:
    return tuple(RallyPoint(LatLon(i.lat, i.lon), i.alt, i.frame)
                 for i in items if i.command == MAV_CMD_NAV_RALLY_POINT)
