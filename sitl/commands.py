"""MAVLink command semantics for the simulated PX4 (pure: no pymavlink, no sockets).

The endpoint turns COMMAND_LONG and COMMAND_INT into one :class:`CommandRequest` (positions
already in degrees) and sends back whatever :func:`handle_command` returns. Unknown commands
are UNSUPPORTED, malformed or out-of-range ones DENIED, as PX4 answers them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sitl import streams
from sitl.px4_modes import mode_from_px4
from sitl.vehicle import FORCE_MAGIC, Result, Vehicle
from swarmot.geo import GeoPoint

MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_SET_HOME = 179
MAV_CMD_DO_REPOSITION = 192
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_GET_HOME_POSITION = 410
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_MESSAGE = 512
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
RELATIVE_FRAMES = (MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)

# Messages the endpoint can produce on request (REQUEST_MESSAGE).
REQUESTABLE = set(streams.DEFAULT_INTERVALS) | {streams.NAMED_VALUE_FLOAT}


@dataclass(frozen=True)
class CommandRequest:
    """A command with positions normalised: lat/lon in degrees (NaN if absent), alt in m."""

    command: int
    p1: float = math.nan
    p2: float = math.nan
    p3: float = math.nan
    p4: float = math.nan
    lat: float = math.nan
    lon: float = math.nan
    alt: float = math.nan
    frame: int = 0


@dataclass
class CommandOutcome:
    result: Result
    send_now: list[int] = field(default_factory=list)


def _finite(*values: float) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def handle_command(vehicle: Vehicle, schedule: streams.StreamSchedule, cmd: CommandRequest, now: float) -> CommandOutcome:
    """Apply one command to the vehicle (and its streams); never raises on bad input."""
    try:
        return _dispatch(vehicle, schedule, cmd, now)
    except (ValueError, OverflowError, TypeError):
        return CommandOutcome(Result.DENIED)


def _dispatch(v: Vehicle, schedule: streams.StreamSchedule, c: CommandRequest, now: float) -> CommandOutcome:
    cmd = c.command
    if cmd == MAV_CMD_COMPONENT_ARM_DISARM:
        if c.p1 == 1.0:
            return CommandOutcome(v.arm())
        if c.p1 == 0.0:
            return CommandOutcome(v.disarm(force=c.p2 == FORCE_MAGIC))
        return CommandOutcome(Result.DENIED)
    if cmd == MAV_CMD_NAV_TAKEOFF:
        return CommandOutcome(v.takeoff(c.alt if _finite(c.alt) else None))
    if cmd == MAV_CMD_DO_REPOSITION:
        here = v.position
        lat = c.lat if _finite(c.lat) else here.lat
        lon = c.lon if _finite(c.lon) else here.lon
        alt = c.alt
        if _finite(alt) and c.frame in RELATIVE_FRAMES:
            alt += v.home.alt
        speed = c.p1 if _finite(c.p1) and c.p1 > 0 else None
        yaw = c.p4 if _finite(c.p4) else None
        return CommandOutcome(v.goto(lat, lon, alt if _finite(alt) else math.nan, speed, yaw))
    if cmd == MAV_CMD_DO_SET_MODE:
        if not _finite(c.p1, c.p2) or not int(c.p1) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return CommandOutcome(Result.DENIED)
        mode = mode_from_px4(int(c.p2), int(c.p3) if _finite(c.p3) else 0)
        if mode is None:
            return CommandOutcome(Result.DENIED)
        return CommandOutcome(v.set_mode(mode))
    if cmd == MAV_CMD_NAV_LAND:
        return CommandOutcome(v.land())
    if cmd == MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return CommandOutcome(v.return_to_launch())
    if cmd == MAV_CMD_DO_CHANGE_SPEED:
        return CommandOutcome(v.set_speed(c.p2) if _finite(c.p2) else Result.DENIED)
    if cmd == MAV_CMD_DO_SET_HOME:
        return CommandOutcome(_set_home(v, c), [streams.HOME_POSITION])
    if cmd == MAV_CMD_REQUEST_MESSAGE:
        if not _finite(c.p1) or c.p1 < 0 or c.p1 != int(c.p1):
            return CommandOutcome(Result.DENIED)
        if int(c.p1) not in REQUESTABLE:
            return CommandOutcome(Result.UNSUPPORTED)
        return CommandOutcome(Result.ACCEPTED, [int(c.p1)])
    if cmd == MAV_CMD_SET_MESSAGE_INTERVAL:
        if not _finite(c.p1, c.p2) or c.p1 != int(c.p1):
            return CommandOutcome(Result.DENIED)
        if not schedule.streamable(int(c.p1)):
            return CommandOutcome(Result.UNSUPPORTED)
        ok = schedule.set_interval(int(c.p1), c.p2, now)
        return CommandOutcome(Result.ACCEPTED if ok else Result.DENIED)
    if cmd == MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        return CommandOutcome(Result.ACCEPTED, [streams.AUTOPILOT_VERSION])
    if cmd == MAV_CMD_GET_HOME_POSITION:
        return CommandOutcome(Result.ACCEPTED, [streams.HOME_POSITION])
    return CommandOutcome(Result.UNSUPPORTED)


def _set_home(v: Vehicle, c: CommandRequest) -> Result:
    """DO_SET_HOME: p1 = 1 uses the current position, else lat/lon/alt (AMSL)."""
    if v.in_air:
        return Result.DENIED
    if c.p1 == 1.0:
        v.home_enu = (v.east, v.north, 0.0)
        return Result.ACCEPTED
    if not _finite(c.lat, c.lon, c.alt) or not (-90 <= c.lat <= 90 and -180 <= c.lon <= 180):
        return Result.DENIED
    east, north, _ = v.frame.to_enu(GeoPoint(c.lat, c.lon, c.alt))
    if math.hypot(east - v.east, north - v.north) > 10_000:
        return Result.DENIED
    # The ground stays at the frame's altitude: home moves horizontally only.
    v.home_enu = (east, north, 0.0)
    return Result.ACCEPTED
