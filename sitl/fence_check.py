"""Is a point inside the stored geofence, as PX4 and as ArduPilot judge it (pure, typed).

The fence itself (polygons, circles, return point) is :class:`sitl.fence.Fence`, as the mission
protocol stored it. Each autopilot reads it its own way:

PX4 (main 2026-03-02, src/modules/navigator/geofence.cpp):

- ``Geofence::isInsidePolygonOrCircle``: an empty fence (no polygon and no circle) accepts every
  point; otherwise *every* polygon and circle must pass (``checksPass &= ...``): inside each
  inclusion (several inclusions are their intersection) and outside each exclusion;
- ``Geofence::insidePolygon``: W. R. Franklin's PNPOLY on degrees, toggling when
  ``(lon_i >= lon) != (lon_j >= lon) && lat <= lat on the edge``; ``Geofence::insideCircle``:
  ``dx² + dy² < r²`` in a local projection (strict);
- ``isCloserThanMaxDistToHome``: GF_MAX_HOR_DIST > 0 → horizontal distance from home < it;
  ``isBelowMaxAltitude``: GF_MAX_VER_DIST > 0 → altitude above home < it. The three results are
  ``geofence_max_dist_triggered``, ``geofence_max_alt_triggered``, ``geofence_custom_fence_triggered``
  (``Navigator::geofence_breach_check``). GF_PREDICT (default 0) is not modelled: the current
  position is the test point, as with GF_PREDICT 0.

ArduPilot (master 2025-10, libraries/AC_Fence): :class:`ArduPilotFence` is ``AC_Fence``'s state
machine (``check``, ``check_fence_alt_max`` / ``_alt_min`` / ``_circle`` / ``_polygon``,
``check_destination_within_fence``, ``pre_arm_check``), :func:`ardupilot_polygon_breached` is
``AC_PolyFence_loader::breached`` (every inclusion polygon and circle must contain the point unless
FENCE_OPTIONS bit 1 INCLUSION_UNION; no exclusion may; also the signed distance to the nearest
edge). ``AP_Math/polygon.cpp Polygon_outside`` is the crossing test.

Positions are the vehicle frame's ENU metres (:class:`sitl.geo.LocalFrame`) plus lat/lon where
the autopilot tests degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.fence import Circle, Fence, LatLon, Polygon
from sitl.geo import GeoPoint, LocalFrame

# ArduPilot AC_Fence.h fence types (FENCE_TYPE bits)
ALT_MAX = 1
CIRCLE = 2
POLYGON = 4
ALT_MIN = 8
FENCE_NAMES = ("Max Alt", "Circle", "Polygon", "Min Alt")  # AC_Fence::get_fence_names
ALT_MAX_BACKUP_M = 20.0  # AC_Fence.cpp AC_FENCE_ALT_MAX_BACKUP_DISTANCE
ALT_MIN_BACKUP_M = 20.0  # AC_FENCE_ALT_MIN_BACKUP_DISTANCE
CIRCLE_BACKUP_M = 20.0  # AC_FENCE_CIRCLE_RADIUS_BACKUP_DISTANCE (Copter; Plane 100)
MANUAL_RECOVERY_S = 10.0  # AC_FENCE_MANUAL_RECOVERY_TIME_MIN 10000 ms
GIVE_UP_DISTANCE_M = 100.0  # AC_Fence.h AC_FENCE_GIVE_UP_DISTANCE: further out, Copter just lands
OPTION_INCLUSION_UNION = 1 << 1  # AC_Fence::OPTIONS::INCLUSION_UNION
FLT_EPSILON = 1.1920929e-07


# ----- shared geometry ---------------------------------------------------------------------------

def _enu_2d(frame: LocalFrame, p: LatLon) -> tuple[float, float]:
    east, north, _ = frame.to_enu(GeoPoint(p.lat, p.lon, frame.home.alt))
    return east, north


def _segment_distance(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / length2))
    return math.hypot(p[0] - (ax + t * dx), p[1] - (ay + t * dy))


def edge_distance(frame: LocalFrame, polygon: Polygon, east: float, north: float) -> float:
    """Metres from (east, north) to the nearest edge of ``polygon`` (ArduPilot's
    ``Polygon_closest_distance_point``, here in the vehicle frame)."""
    pts = [_enu_2d(frame, v) for v in polygon.vertices]
    if not pts:
        return math.inf
    if len(pts) == 1:
        return math.hypot(east - pts[0][0], north - pts[0][1])
    return min(_segment_distance((east, north), pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts)))


def circle_distance(frame: LocalFrame, circle: Circle, east: float, north: float) -> float:
    """Metres from (east, north) to the circle's centre."""
    ce, cn = _enu_2d(frame, circle.center)
    return math.hypot(east - ce, north - cn)


def px4_inside_polygon(polygon: Polygon, lat: float, lon: float) -> bool:
    """``Geofence::insidePolygon`` (PNPOLY on degrees, exactly PX4's comparisons)."""
    v = polygon.vertices
    inside = False
    j = len(v) - 1
    for i in range(len(v)):
        vi, vj = v[i], v[j]
        if (vi.lon >= lon) != (vj.lon >= lon) and (
                lat <= (vj.lat - vi.lat) * (lon - vi.lon) / (vj.lon - vi.lon) + vi.lat):
            inside = not inside
        j = i
    return inside


def ardupilot_polygon_outside(polygon: Polygon, lat: float, lon: float) -> bool:
    """``Polygon_outside`` (AP_Math/polygon.cpp) on (lat, lon): a closing vertex equal to the
    first is dropped; an edge counts when ``(y_i > y) != (y_j > y)`` and the point lies on the
    crossing side (the sign-split cross-product test, same result as its 64-bit one)."""
    v = list(polygon.vertices)
    if len(v) > 1 and v[0] == v[-1]:
        v.pop()
    outside = True
    n = len(v)
    for i in range(n):
        a, b = v[i], v[(i + 1) % n]
        if (a.lon > lon) == (b.lon > lon):
            continue
        dx1, dx2 = lat - a.lat, b.lat - a.lat
        dy1, dy2 = lon - a.lon, b.lon - a.lon
        if (dy2 < 0 and dx1 * dy2 > dx2 * dy1) or (dy2 >= 0 and dx1 * dy2 < dx2 * dy1):
            outside = not outside
    return outside


# ----- PX4 ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Px4GeofenceResult:
    """PX4's geofence_result flags (``Navigator::geofence_breach_check``) and how far outside."""

    max_dist_triggered: bool = False
    max_alt_triggered: bool = False
    custom_fence_triggered: bool = False
    distance_outside_m: float = 0.0

    @property
    def breached(self) -> bool:
        return self.max_dist_triggered or self.max_alt_triggered or self.custom_fence_triggered


def px4_inside_polygons_and_circles(fence: Fence, frame: LocalFrame, lat: float, lon: float) -> bool:
    """``Geofence::isInsidePolygonOrCircle``: empty → True; else every item passes."""
    if not fence.polygons and not fence.circles:
        return True
    ok = True
    for polygon in fence.polygons:
        inside = px4_inside_polygon(polygon, lat, lon) if len(polygon.vertices) >= 3 else False
        ok &= inside if polygon.inclusion else not inside
    east, north, _ = frame.to_enu(GeoPoint(lat, lon, frame.home.alt))
    for circle in fence.circles:
        inside = circle_distance(frame, circle, east, north) ** 2 < circle.radius_m ** 2
        ok &= inside if circle.inclusion else not inside
    return ok


def px4_check(fence: Fence, frame: LocalFrame, lat: float, lon: float, alt_amsl: float, home: GeoPoint,
              max_hor_dist: float, max_ver_dist: float) -> Px4GeofenceResult:
    """``Geofence::checkPointAgainstAllGeofences`` split into the three flags PX4 publishes."""
    east, north, _ = frame.to_enu(GeoPoint(lat, lon, alt_amsl))
    he, hn, _ = frame.to_enu(home)
    dist_home = math.hypot(east - he, north - hn)
    max_dist = max_hor_dist > FLT_EPSILON and not dist_home < max_hor_dist
    max_alt = max_ver_dist > FLT_EPSILON and not alt_amsl - home.alt < max_ver_dist
    custom = not px4_inside_polygons_and_circles(fence, frame, lat, lon)
    outside = 0.0
    if max_dist:
        outside = max(outside, dist_home - max_hor_dist)
    if max_alt:
        outside = max(outside, alt_amsl - home.alt - max_ver_dist)
    if custom:
        outside = max(outside, distance_outside_items(fence, frame, east, north))
    return Px4GeofenceResult(max_dist, max_alt, custom, outside)


def distance_outside_items(fence: Fence, frame: LocalFrame, east: float, north: float) -> float:
    """Metres the point is outside the polygons and circles (0 inside): the largest violation of
    any one item (out of an inclusion, into an exclusion). Neither autopilot publishes this for
    PX4; it is the evidence's "how far past the line"."""
    worst = 0.0
    lat_lon = frame.to_geo(east, north)
    for polygon in fence.polygons:
        if len(polygon.vertices) < 3:
            continue
        inside = px4_inside_polygon(polygon, lat_lon.lat, lat_lon.lon)
        if inside != polygon.inclusion:
            worst = max(worst, edge_distance(frame, polygon, east, north))
    for circle in fence.circles:
        d = circle_distance(frame, circle, east, north)
        worst = max(worst, d - circle.radius_m if circle.inclusion else circle.radius_m - d)
    return worst


# ----- ArduPilot ---------------------------------------------------------------------------------

def ardupilot_polygon_breached(fence: Fence, frame: LocalFrame, lat: float, lon: float,
                               options: int = 0) -> tuple[bool, float]:
    """``AC_PolyFence_loader::breached``: (breached, distance outside the fence in metres, negative
    inside). No polygon and no circle loaded: never breached (``total_fence_count() == 0``)."""
    if not fence.polygons and not fence.circles:
        return False, 0.0
    east, north, _ = frame.to_enu(GeoPoint(lat, lon, frame.home.alt))
    inclusions = [p for p in fence.polygons if p.inclusion]
    exclusions = [p for p in fence.polygons if not p.inclusion]
    num_inclusion = len(inclusions) + sum(1 for c in fence.circles if c.inclusion)
    outside_count = 0
    distance = -math.inf
    for polygon in inclusions:
        d = edge_distance(frame, polygon, east, north)
        if ardupilot_polygon_outside(polygon, lat, lon):
            outside_count += 1
            distance = min(distance, d) if distance > 0 else d
        else:
            distance = max(distance, -d)
    for polygon in exclusions:
        d = edge_distance(frame, polygon, east, north)
        if not ardupilot_polygon_outside(polygon, lat, lon):
            return True, d
        distance = max(distance, -d)
    for circle in fence.circles:
        if circle.inclusion:
            continue
        d = circle_distance(frame, circle, east, north)
        distance = max(distance, circle.radius_m - d)
        if d < circle.radius_m:
            return True, distance
    for circle in fence.circles:
        if not circle.inclusion:
            continue
        d = circle_distance(frame, circle, east, north)
        distance = max(distance, d - circle.radius_m)
        if d > circle.radius_m:
            outside_count += 1
    if options & OPTION_INCLUSION_UNION:
        if num_inclusion > 0 and num_inclusion == outside_count:
            return True, distance
    elif outside_count > 0:
        return True, distance
    return False, 0.0 if distance == -math.inf else distance


def fence_names(fences: int) -> str:
    """``AC_Fence::get_fence_names``: "Polygon fence", "Max Alt and Polygon fences", ..."""
    names = [FENCE_NAMES[i] for i in range(4) if fences & (1 << i)]
    if not names:
        return ""
    text = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    return text + (" fences" if len(names) > 1 else " fence")


@dataclass
class ArduPilotFenceParams:
    """The FENCE_* values ``AC_Fence`` reads (ArduCopter 4.7 names and units)."""

    enable: int = 0
    fence_type: int = ALT_MAX | CIRCLE | POLYGON
    action: int = 1
    alt_max: float = 100.0
    alt_min: float = -10.0
    radius: float = 300.0
    margin: float = 2.0
    options: int = 0


@dataclass
class ArduPilotFence:
    """``AC_Fence``'s state: enabled and breached fences, backup fences, breach count and time,
    manual recovery. Fed the vehicle's height above home, horizontal distance from home and
    location by the vehicle at 25 Hz (``Copter::fence_checks_async``)."""

    enabled_fences: int = 0
    breached: int = 0
    breach_count: int = 0
    breach_time_s: float = 0.0
    alt_max_backup: float = 0.0
    alt_min_backup: float = 0.0
    circle_backup: float = 0.0
    manual_recovery_start_s: float | None = None
    breach_distance: dict[int, float] | None = None
    _last_enable: int | None = None

    def update(self, p: ArduPilotFenceParams) -> None:
        """``AC_Fence::update``: a change of FENCE_ENABLE enables every configured fence but the
        floor (``_enabled_fences = _configured_fences & ~AC_FENCE_TYPE_ALT_MIN``), or none."""
        if p.enable != self._last_enable:
            self._last_enable = p.enable
            self.enabled_fences = (p.fence_type & ~ALT_MIN) if p.enable else 0
            if not p.enable:
                self.breached = 0

    @staticmethod
    def present(p: ArduPilotFenceParams, fence: Fence) -> int:
        """``AC_Fence::present``: the polygon fence exists only with a polygon or circle loaded."""
        mask = CIRCLE | ALT_MIN | ALT_MAX
        if fence.polygons or fence.circles:
            mask |= POLYGON
        return p.fence_type & mask

    def active(self, p: ArduPilotFenceParams, fence: Fence) -> int:
        """``get_enabled_fences``."""
        return self.enabled_fences & self.present(p, fence)

    def check(self, p: ArduPilotFenceParams, fence: Fence, frame: LocalFrame, now_s: float, alt_above_home: float,
              home_distance: float, lat: float, lon: float, landing_or_landed: bool) -> tuple[int, list[str]]:
        """``AC_Fence::check``: (new breaches, NOTICE texts). ``landing_or_landed`` auto-disables
        the floor (``get_auto_disable_fences`` is ALT_MIN unless FENCE_AUTOENABLE 1)."""
        texts: list[str] = []
        configured = p.fence_type
        disabled = ALT_MIN if landing_or_landed else 0
        self.breached &= configured
        self.breached &= ~(disabled & self.enabled_fences)
        if (not self.enabled_fences and not (configured & ALT_MIN)) or not configured:
            return 0, texts
        self.enabled_fences &= ~(configured & disabled)
        active = self.active(p, fence)
        distances: dict[int, float] = {}
        new = 0
        if active & ALT_MAX and not disabled & ALT_MAX:
            distances[ALT_MAX] = alt_above_home - p.alt_max
            if alt_above_home >= p.alt_max:
                if not self.breached & ALT_MAX or (self.alt_max_backup != 0 and alt_above_home >= self.alt_max_backup):
                    self._record(ALT_MAX, now_s)
                    self.alt_max_backup = alt_above_home + ALT_MAX_BACKUP_M
                    new |= ALT_MAX
            elif self.breached & ALT_MAX:
                self.breached &= ~ALT_MAX
                self.alt_max_backup = 0.0
        if active & ALT_MIN and not disabled & ALT_MIN:
            distances[ALT_MIN] = p.alt_min - alt_above_home
            if alt_above_home <= p.alt_min:
                if not self.breached & ALT_MIN or (self.alt_min_backup != 0 and alt_above_home <= self.alt_min_backup):
                    self._record(ALT_MIN, now_s)
                    self.alt_min_backup = alt_above_home - ALT_MIN_BACKUP_M
                    new |= ALT_MIN
            elif self.breached & ALT_MIN:
                self.breached &= ~ALT_MIN
                self.alt_min_backup = 0.0
        # auto_enable_fence_floor: FENCE_ENABLE 1 and above FENCE_ALT_MIN + FENCE_MARGIN
        if (configured & ALT_MIN and not disabled & ALT_MIN and not self.enabled_fences & ALT_MIN
                and p.enable and alt_above_home >= p.alt_min + p.margin):
            self.enabled_fences |= ALT_MIN
            texts.append("Min Alt fence enabled (auto enable)")
        if active & CIRCLE:
            distances[CIRCLE] = home_distance - p.radius
            if home_distance >= p.radius:
                if not self.breached & CIRCLE or (self.circle_backup != 0 and home_distance >= self.circle_backup):
                    self._record(CIRCLE, now_s)
                    self.circle_backup = home_distance + CIRCLE_BACKUP_M
                    new |= CIRCLE
            elif self.breached & CIRCLE:
                self.breached &= ~CIRCLE
                self.circle_backup = 0.0
        if active & POLYGON:
            was = self.breached & POLYGON
            inside_breach, distance = ardupilot_polygon_breached(fence, frame, lat, lon, p.options)
            distances[POLYGON] = distance
            if inside_breach:
                if not was:
                    self._record(POLYGON, now_s)
                    new |= POLYGON
            elif was:
                self.breached &= ~POLYGON
        else:
            self.breached &= ~POLYGON
        self.breach_distance = distances
        if self.manual_recovery_start_s is not None:
            if now_s - self.manual_recovery_start_s < MANUAL_RECOVERY_S:
                return 0, texts
            self.manual_recovery_start_s = None
        return new, texts

    def _record(self, fence_type: int, now_s: float) -> None:
        """``AC_Fence::record_breach``."""
        if not self.breached:
            self.breach_time_s = now_s
        self.breach_count = min(self.breach_count + 1, 65500)
        self.breached |= fence_type

    def breach_distance_of(self, fences: int) -> float:
        """``AC_Fence::get_breach_distance``: the largest distance outside among ``fences``."""
        values = [d for t, d in (self.breach_distance or {}).items() if t & fences]
        return max(values) if values else -math.inf

    def manual_recovery_start(self, now_s: float) -> str | None:
        """``AC_Fence::manual_recovery_start``: a mode change while breached pauses new breaches
        for 10 s; the text it sends, if any."""
        if not self.breached:
            return None
        self.manual_recovery_start_s = now_s
        return "Manual recovery started"

    def destination_ok(self, p: ArduPilotFenceParams, fence: Fence, frame: LocalFrame, alt_above_home: float,
                       home_distance: float, lat: float, lon: float) -> bool:
        """``AC_Fence::check_destination_within_fence`` (no margin: the fences themselves)."""
        active = self.active(p, fence)
        if active & ALT_MAX and alt_above_home > p.alt_max:
            return False
        if active & ALT_MIN and alt_above_home < p.alt_min:
            return False
        if active & CIRCLE and home_distance > p.radius:
            return False
        return not (active & POLYGON and ardupilot_polygon_breached(fence, frame, lat, lon, p.options)[0])

    def pre_arm_failure(self, p: ArduPilotFenceParams, fence: Fence, position_ok: bool) -> str | None:
        """``AC_Fence::pre_arm_check`` (the reason after "PreArm: " / "Arm: ")."""
        if p.enable and not self.present(p, fence):
            return "Fences enabled, but none selected"
        if not self.enabled_fences or not p.fence_type:
            return None
        if p.fence_type & (CIRCLE | POLYGON) and not position_ok:
            return "Fence requires position"
        if p.fence_type & POLYGON and any(c.inclusion and c.radius_m < p.margin for c in fence.circles):
            return "Polygon fence margin is greater than inclusion circle radius"
        if p.radius < 0:
            return "Invalid Circle FENCE_RADIUS value"
        if p.radius < p.margin:
            return "Circle FENCE_MARGIN is greater than FENCE_RADIUS"
        if p.alt_max < 0:
            return "Invalid FENCE_ALT_MAX value"
        if p.alt_min < -100:
            return "Invalid FENCE_ALT_MIN value"
        if self.breached:
            return f"Vehicle breaching {fence_names(self.breached)}"
        if p.margin < 0:
            return "Invalid FENCE_MARGIN value"
        if p.alt_max < p.alt_min:
            return "FENCE_ALT_MAX < FENCE_ALT_MIN"
        if p.alt_max - p.alt_min <= 2.0 * p.margin:
            return "FENCE_MARGIN too big"
        return None
