"""The mission's geofence: where its drones may fly, as one region of the mission's local frame (pure).

A fence is inclusion zones (polygons or circles: a drone must be inside every one of them),
exclusion zones (it must be inside none), the ceiling (`max_altitude_m` above home) and an
optional floor. That is the model both autopilots hold on board: PX4
`Geofence::isInsidePolygonOrCircle` ANDs `checkPointAgainstPolygonCircle` over every polygon and
circle (src/modules/navigator/geofence.cpp), ArduPilot `AC_PolyFence_loader::breached` requires
every inclusion unless FENCE_OPTIONS asks for their union (which we do not set). So the region
the companion checks against is the region it uploads.

A mission without a `[fence]` gets one *derived* from its own geometry: the convex hull of its
waypoints and launch slots, pushed out by `margin_m` (`derive_fence`). A derived fence is always
said to be derived (`mission check`, `swarmot run` and the companion print it), never silently
absent.

Geometry is shapely's (a well-kept GEOS binding): allowed region = intersection(inclusions)
minus union(exclusions); `outside_m` is the distance from a point to that region (0 inside). It is
imported where it is used, so that loading a mission file costs no GEOS start-up.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # shapely (and numpy under it) load on first use: `swarmot mission --help` stays instant
    import numpy as np
    from shapely.geometry.base import BaseGeometry

DEFAULT_FENCE_MARGIN_M = 20.0  # around a derived fence: braking, wind drift, a hover's wander
MIN_FENCE_MARGIN_M = 5.0
MAX_FENCE_MARGIN_M = 1000.0
# PX4 stores at most 64 fence items (DM_KEY_FENCE_POINTS_MAX, dataman.h): one per polygon vertex,
# one per circle. ArduPilot's storage holds more; the smaller bound is the mission's.
MAX_FENCE_ITEMS = 64
MAX_DERIVED_VERTICES = 24  # a derived polygon stays well inside MAX_FENCE_ITEMS
CIRCLE_QUAD_SEGMENTS = 16  # a circle as shapely approximates it (inscribed 64-gon: 0.1 % short)
PATH_STEP_M = 1.0  # a straight leg is checked every metre


@dataclass(frozen=True)
class FenceZone:
    """One polygon (`points`, (east, north) metres from home, in order) or one circle
    (`center` and `radius_m`), allowing (`inclusion`) or forbidding the area inside it."""

    inclusion: bool
    points: tuple[tuple[float, float], ...] = ()
    center: tuple[float, float] | None = None
    radius_m: float = 0.0

    @property
    def is_circle(self) -> bool:
        return self.center is not None

    @property
    def item_count(self) -> int:
        """Mission items it takes on the autopilot (MAV_CMD_NAV_FENCE_*: a vertex each, or one)."""
        return 1 if self.is_circle else len(self.points)

    def shape(self) -> BaseGeometry:
        from shapely.geometry import Point, Polygon

        if self.center is not None:
            return Point(self.center).buffer(self.radius_m, quad_segs=CIRCLE_QUAD_SEGMENTS)
        return Polygon(self.points)

    def describe(self) -> str:
        kind = "inclusion" if self.inclusion else "exclusion"
        if self.center is not None:
            return f"{kind} circle r {self.radius_m:g} m at {self.center[0]:.0f} m E, {self.center[1]:.0f} m N"
        return f"{kind} polygon of {len(self.points)} vertices"


@dataclass(frozen=True)
class Geofence:
    """Where the drones may be: horizontal zones, and altitudes above home `floor_m`..`ceiling_m`.

    `derived` fences were made by `derive_fence` (with `margin_m`); given ones came from the
    mission file or a QGC plan's `geoFence`."""

    zones: tuple[FenceZone, ...]
    ceiling_m: float
    floor_m: float | None = None
    derived: bool = False
    margin_m: float = DEFAULT_FENCE_MARGIN_M

    @property
    def inclusions(self) -> tuple[FenceZone, ...]:
        return tuple(z for z in self.zones if z.inclusion)

    @property
    def exclusions(self) -> tuple[FenceZone, ...]:
        return tuple(z for z in self.zones if not z.inclusion)

    @property
    def item_count(self) -> int:
        return sum(z.item_count for z in self.zones)

    @cached_property
    def allowed(self) -> BaseGeometry:
        """The horizontal region a drone may be in (prepared for fast repeated queries)."""
        import shapely

        inside = shapely.intersection_all([z.shape() for z in self.inclusions])
        if self.exclusions:
            inside = inside.difference(shapely.union_all([z.shape() for z in self.exclusions]))
        shapely.prepare(inside)
        return inside

    @cached_property
    def convex(self) -> bool:
        """Is the allowed region convex (then every straight leg between two inside points stays inside)?"""
        region = self.allowed
        hull = region.convex_hull
        return bool(hull.area <= 0.0 or region.area / hull.area > 1.0 - 1e-9)

    def outside_m(self, east: float, north: float) -> float:
        """How far (metres, horizontally) the point is outside the allowed region; 0 inside."""
        import shapely
        from shapely.geometry import Point

        return float(shapely.distance(self.allowed, Point(east, north)))

    def outside_many_m(self, east: Sequence[float] | np.ndarray, north: Sequence[float] | np.ndarray) -> np.ndarray:
        """`outside_m` of many points at once (the audit's tracks)."""
        import numpy as np
        import shapely

        points = shapely.points(np.asarray(east, dtype=float), np.asarray(north, dtype=float))
        return np.asarray(shapely.distance(self.allowed, points), dtype=float)

    def above_m(self, up: float) -> float:
        """How far (metres) an altitude above home is above the ceiling or below the floor; 0 between."""
        if up > self.ceiling_m:
            return up - self.ceiling_m
        if self.floor_m is not None and up < self.floor_m:
            return self.floor_m - up
        return 0.0

    def leg_outside_m(self, start: tuple[float, float], end: tuple[float, float]) -> float:
        """The farthest a straight leg from `start` to `end` goes outside (0: it stays inside)."""
        length = math.dist(start, end)
        if self.convex:  # the distance to a convex set is convex along a line: the ends bound it
            return max(self.outside_m(*start), self.outside_m(*end))
        import numpy as np

        steps = max(1, math.ceil(length / PATH_STEP_M))
        s = np.linspace(0.0, 1.0, steps + 1)
        east = start[0] + (end[0] - start[0]) * s
        north = start[1] + (end[1] - start[1]) * s
        return float(self.outside_many_m(east, north).max())

    def describe(self) -> list[str]:
        """Lines for summaries: what the fence is, its ceiling and floor, and how it was made."""
        allowed = self.allowed
        minx, miny, maxx, maxy = allowed.bounds
        how = (f"derived: hull of the waypoints and launch slots + {self.margin_m:g} m margin"
               if self.derived else "given")
        floor = f", floor {self.floor_m:g} m" if self.floor_m is not None else ""
        zones = "; ".join(z.describe() for z in self.zones)
        return [f"{how}; {zones}; {self.item_count} autopilot item(s)",
                f"allowed area {allowed.area / 1e4:.2f} ha, east {minx:.0f}..{maxx:.0f} m, "
                f"north {miny:.0f}..{maxy:.0f} m; ceiling {self.ceiling_m:g} m above home{floor}"]


def derive_fence(points: Iterable[tuple[float, float]], ceiling_m: float, margin_m: float = DEFAULT_FENCE_MARGIN_M,
                 floor_m: float | None = None) -> Geofence:
    """The convex hull of `points` pushed out by `margin_m` (every point within `margin_m` of the
    hull is inside), with at most `MAX_DERIVED_VERTICES` vertices."""
    import shapely
    from shapely.geometry import Polygon

    cloud = shapely.MultiPoint([tuple(p) for p in points])
    hull: BaseGeometry = cloud.convex_hull
    tolerance = 0.0
    while isinstance(hull, Polygon) and len(hull.exterior.coords) - 1 > MAX_DERIVED_VERTICES // 2:
        tolerance = max(1.0, 2.0 * tolerance)  # simplifying cuts corners by at most this: margin grows by it
        hull = cloud.convex_hull.simplify(tolerance)
    reach = margin_m + tolerance + 0.02  # + the vertices' rounding to centimetres, outward
    if isinstance(hull, Polygon):
        ring = _offset_convex_ring([(x, y) for x, y in hull.exterior.coords[:-1]], reach)
    else:  # one point or a line: round caps, as an octagon drawn around the circle
        grown = hull.buffer(reach / math.cos(math.pi / 8), quad_segs=2)
        ring = [(x, y) for x, y in grown.exterior.coords[:-1]]
    if shapely.LinearRing(ring).is_ccw:  # clockwise seen from above, as QGC draws and stores them
        ring.reverse()
    vertices = tuple((round(e, 2) + 0.0, round(n, 2) + 0.0) for e, n in ring)
    return Geofence((FenceZone(True, vertices),), ceiling_m, floor_m, derived=True, margin_m=margin_m)


MITRE_LIMIT = 2.0  # a corner sharper than 120 degrees is cut square, so a sliver of a mission stays near its hull


def _offset_convex_ring(ring: Sequence[tuple[float, float]], reach: float) -> list[tuple[float, float]]:
    """The convex polygon `ring` pushed out by `reach`: each edge moved out along its normal, each
    corner mitred, or, where the mitre would reach further than `MITRE_LIMIT` times `reach`, cut by
    the line tangent to the circle of `reach` round the corner (two vertices).

    Written out because GEOS's mitre buffer bevels a corner past its limit with the chord between
    the two moved edges, which passes nearer the corner than `reach`: at a near-collinear hull
    (a sliver) the margin shrank to a fraction of itself.
    """
    if not _is_ccw(ring):
        ring = list(reversed(ring))
    count = len(ring)
    out: list[tuple[float, float]] = []
    for i in range(count):
        (xa, ya), (xv, yv), (xb, yb) = ring[i - 1], ring[i], ring[(i + 1) % count]
        t1, t2 = _unit(xv - xa, yv - ya), _unit(xb - xv, yb - yv)
        n1, n2 = (t1[1], -t1[0]), (t2[1], -t2[0])  # outward normals of a counter-clockwise ring
        cos_turn = n1[0] * n2[0] + n1[1] * n2[1]
        if (1.0 + cos_turn) * MITRE_LIMIT**2 >= 2.0:  # mitre length reach·√(2 / (1 + cos)) within the limit
            k = reach / (1.0 + cos_turn)
            out.append((xv + k * (n1[0] + n2[0]), yv + k * (n1[1] + n2[1])))
            continue
        half = math.acos(max(-1.0, min(1.0, cos_turn))) / 2.0
        run = reach * math.tan(half / 2.0)  # along each moved edge, from its foot to the tangent line
        out.append((xv + reach * n1[0] + run * t1[0], yv + reach * n1[1] + run * t1[1]))
        out.append((xv + reach * n2[0] - run * t2[0], yv + reach * n2[1] - run * t2[1]))
    return out


def _unit(dx: float, dy: float) -> tuple[float, float]:
    length = math.hypot(dx, dy)
    return dx / length, dy / length


def _is_ccw(ring: Sequence[tuple[float, float]]) -> bool:
    area2 = sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(ring, [*ring[1:], ring[0]], strict=True))
    return area2 > 0.0


def zone_problems(zone: FenceZone) -> str | None:
    """Why a zone cannot be a fence (None: it can): too few or repeated vertices, edges that cross."""
    import shapely
    from shapely.geometry import Polygon

    if zone.center is not None:
        return None if zone.radius_m > 0 else "a circle needs a radius greater than 0"
    if len(zone.points) < 3:
        return f"a polygon needs at least 3 vertices, got {len(zone.points)}"
    polygon = Polygon(zone.points)
    if not polygon.is_valid:
        reason = shapely.is_valid_reason(polygon)
        return f"the polygon is not simple ({reason}): its edges cross or touch"
    if polygon.area <= 0.0:
        return "the polygon has no area (its vertices lie on one line)"
    return None


__all__ = [
    "DEFAULT_FENCE_MARGIN_M", "MAX_FENCE_ITEMS", "FenceZone", "Geofence", "derive_fence", "zone_problems",
]
