"""The companion's side of the geofence (pure): never command a point outside, notice a breach,
and the fence as the autopilot is given it.

Three lines of defence, from the inside out: `mission check` / `swarmot run` refuse a mission
that leaves its fence (`swarmot.mission.containment`); the core refuses every goto whose point,
or whose straight leg from where the vehicle is, lies outside (`FenceGuard.refusal`: a corrupt
report, a bug or an imported waypoint must not send a drone out); and the autopilot holds the
fence itself (`upload_command`, sent before arming), so a vehicle whose companion died still
turns back at the line. A vehicle found outside anyway (wind) leaves the swarm and returns
(`FenceGuard.breach`).
"""

from __future__ import annotations

from dataclasses import dataclass

from swarmot.companion.events import UploadFence
from swarmot.geo import LocalFrame
from swarmot.mission.fence import Geofence

COMMAND_TOLERANCE_M = 0.01  # a commanded point on the line is inside (degree round trips)
# A vehicle this far outside (our own position estimate) has breached: GPS noise is well under it
# at the autopilots' fence margins (ArduPilot FENCE_MARGIN 2 m).
BREACH_TOLERANCE_M = 1.0
# A failed fence upload is tried again only once the autopilot has dropped the broken transfer:
# PX4 after 5 s without a message (MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT), ArduPilot after 8 s
# (upload_timeout_ms); a MISSION_COUNT before that is refused "WPM: REJ. CMD: Busy" (PX4
# MavlinkMissionManager::handle_mission_count). Seen at 50 companions on one host: MAVSDK timed out
# once, the two retries 1 s apart were refused busy, and two drones stayed on the ground.
UPLOAD_RETRY_S = 9.0


@dataclass(frozen=True)
class Refusal:
    """Why a point may not be commanded: how far outside, horizontally and vertically."""

    outside_m: float
    beyond_altitude_m: float

    def describe(self) -> str:
        parts = []
        if self.outside_m > COMMAND_TOLERANCE_M:
            parts.append(f"{self.outside_m:.1f} m outside the fence")
        if self.beyond_altitude_m > COMMAND_TOLERANCE_M:
            parts.append(f"{self.beyond_altitude_m:.1f} m beyond its ceiling or floor")
        return " and ".join(parts) or "inside"


class FenceGuard:
    """Checks against one fence (the mission's), in the mission's local frame."""

    def __init__(self, fence: Geofence) -> None:
        self.fence = fence

    def refusal(self, here: tuple[float, float] | None, goal: tuple[float, float], up: float) -> Refusal | None:
        """None if a goto to `goal` at `up` m above home may be sent from `here`; else why not.
        The straight leg counts too, but only beyond where the vehicle already is: a drone pushed
        outside may always be sent back in."""
        fence = self.fence
        outside = fence.outside_m(*goal)
        if here is not None and outside <= COMMAND_TOLERANCE_M:
            outside = max(0.0, fence.leg_outside_m(here, goal) - fence.outside_m(*here))
        beyond = fence.above_m(up)
        if outside > COMMAND_TOLERANCE_M or beyond > COMMAND_TOLERANCE_M:
            return Refusal(outside, beyond)
        return None

    def breach(self, east: float, north: float, up: float) -> Refusal | None:
        """The vehicle's own position outside the fence by more than the tolerance (None: inside).
        The floor counts only for commands: a climb or a landing passes through it."""
        outside = self.fence.outside_m(east, north)
        above = max(0.0, up - self.fence.ceiling_m)
        if outside > BREACH_TOLERANCE_M or above > BREACH_TOLERANCE_M:
            return Refusal(outside, above)
        return None


def upload_command(fence: Geofence, frame: LocalFrame) -> UploadFence:
    """The fence as the autopilot stores it: polygons and circles in degrees, the ceiling."""
    polygons = []
    circles = []
    for zone in fence.zones:
        if zone.center is not None:
            c = frame.to_geo(*zone.center)
            circles.append((zone.inclusion, c.lat, c.lon, zone.radius_m))
        else:
            vertices = tuple((p.lat, p.lon) for p in (frame.to_geo(e, n) for e, n in zone.points))
            polygons.append((zone.inclusion, vertices))
    return UploadFence(tuple(polygons), tuple(circles), fence.ceiling_m)


READ_BACK_TOLERANCE_DEG = 2e-7  # MISSION_ITEM_INT stores degrees x 1e7: one unit, and rounding


def read_back_problem(sent: UploadFence, polygons: list[tuple[bool, list[tuple[float, float]]]],
                      circles: list[tuple[bool, float, float, float]]) -> str | None:
    """How the fence the autopilot returned differs from the one sent (None: it is the same)."""
    if len(polygons) != len(sent.polygons) or len(circles) != len(sent.circles):
        return (f"sent {len(sent.polygons)} polygon(s) and {len(sent.circles)} circle(s), "
                f"read back {len(polygons)} and {len(circles)}")
    for k, ((inclusion, vertices), (got_inclusion, got)) in enumerate(zip(sent.polygons, polygons, strict=True)):
        if inclusion != got_inclusion or len(vertices) != len(got):
            return f"polygon {k + 1}: sent {len(vertices)} vertices, read back {len(got)} (or another kind)"
        for n, (a, b) in enumerate(zip(vertices, got, strict=True)):
            if max(abs(a[0] - b[0]), abs(a[1] - b[1])) > READ_BACK_TOLERANCE_DEG:
                return f"polygon {k + 1} vertex {n + 1}: sent {a[0]:.7f}, {a[1]:.7f}, read back {b[0]:.7f}, {b[1]:.7f}"
    for k, (c, d) in enumerate(zip(sent.circles, circles, strict=True)):
        if c[0] != d[0] or max(abs(c[1] - d[1]), abs(c[2] - d[2])) > READ_BACK_TOLERANCE_DEG or abs(c[3] - d[3]) > 0.01:
            return f"circle {k + 1}: sent {c}, read back {d}"
    return None


__all__ = ["BREACH_TOLERANCE_M", "UPLOAD_RETRY_S", "FenceGuard", "Refusal", "read_back_problem", "upload_command"]
