"""MAVLink command semantics for the simulated PX4 (pure: no pymavlink, no sockets).

Unknown commands are UNSUPPORTED, malformed or out-of-range ones DENIED, as PX4 answers them.

Unused params (``px4_unused_params``, default "deny"): PX4 main since PR #27541 (2026-06,
issue #27483; in the v1.18 betas) answers MAV_RESULT_DENIED to a COMMAND_LONG or COMMAND_INT
that sets a param its table (``mavlink_command_params.hpp``) says the command does not use;
NaN and 0 count as unset. "accept" models PX4 before it. The table and the check are
:mod:`sitl.px4.command_params`. SET_MESSAGE_INTERVAL's own check (PR #23643: param3, param4
and param7 NaN or 0, else MAV_RESULT_FAILED) is in every PX4 since 2024 and always applies.

COMMAND_INT frames (``px4_command_int_frames``, default "any"): PX4 releases, and main since
PR #26626 (2026-03-03), ignore the frame and read x/y as lat/lon x 1e7 and z as AMSL; that is
"any". PX4 main from PR #26408 ("mavlink: COMMAND_INT - reject invalid frame", merged
2026-02) until that revert rejected every COMMAND_INT whose frame was not MAV_FRAME_GLOBAL_INT
with MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME; that is what refused MAVSDK 4.1's
goto_location (frame 0, MAV_FRAME_GLOBAL) and QGC 5.0.8's goto (PR #26577). "global-int"
refuses like #26408, a stricter test for a companion (which sends MAV_FRAME_GLOBAL_INT), so
that one that works there works on every PX4.
"""

from __future__ import annotations

import math

from sitl import streams
from sitl.commands import (
    MAV_CMD_COMPONENT_ARM_DISARM,
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_DO_REPOSITION,
    MAV_CMD_DO_SET_HOME,
    MAV_CMD_DO_SET_MODE,
    MAV_CMD_GET_HOME_POSITION,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    MAV_CMD_REQUEST_MESSAGE,
    MAV_CMD_SET_MESSAGE_INTERVAL,
    MAV_FRAME_GLOBAL_INT,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    RELATIVE_FRAMES,
    CommandOutcome,
    CommandRequest,
)
from sitl.commands import finite as _finite
from sitl.geo import GeoPoint
from sitl.multicopter import FORCE_ARM_DISARM_MAGIC, Result
from sitl.px4.command_params import first_unused_param_set, message_interval_unused_param_set
from sitl.px4.modes import mode_from_px4
from sitl.px4.streams import INTERVALS as PX4_INTERVALS
from sitl.px4.vehicle import Px4Vehicle

MAV_DO_REPOSITION_FLAGS_CHANGE_MODE = 1

# Messages the endpoint can produce on request (REQUEST_MESSAGE).
REQUESTABLE = set(PX4_INTERVALS) | {streams.NAMED_VALUE_FLOAT}

# MavlinkReceiver::set_message_interval's PX4_ERR lines, by the param it refused.
_MESSAGE_INTERVAL_REFUSALS = {
    3: "SET_MESSAGE_INTERVAL requested param3 not supported.",
    4: "SET_MESSAGE_INTERVAL requested param4 not supported.",
    7: "SET_MESSAGE_INTERVAL response target not supported.",
}


def handle_command(vehicle: Px4Vehicle, schedule: streams.StreamSchedule, cmd: CommandRequest,
                   now: float) -> CommandOutcome:
    """Apply one command to the vehicle (and its streams); never raises on bad input."""
    try:
        return _dispatch(vehicle, schedule, cmd, now)
    except (ValueError, OverflowError, TypeError):
        return CommandOutcome(Result.DENIED)


def _dispatch(v: Px4Vehicle, schedule: streams.StreamSchedule, c: CommandRequest, now: float) -> CommandOutcome:
    cmd = c.command
    if c.is_int and c.frame != MAV_FRAME_GLOBAL_INT and v.config.px4_command_int_frames == "global-int":
        # PR #26408: a blanket check in handle_message_command_int, before any command runs
        # (mavlink_receiver.cpp: `PX4_ERR("frame invalid for command %" PRIu16, ...)`, checked
        # in a PX4 build of 2026-03: a console line, no STATUSTEXT, so the GCS hears nothing).
        v.console("ERROR", "mavlink", f"frame invalid for command {cmd}")
        return CommandOutcome(Result.COMMAND_UNSUPPORTED_MAV_FRAME)
    if v.config.px4_unused_params == "deny" and first_unused_param_set(c) > 0:
        # PR #27541: handle_message_command_both acks DENIED before any handler runs, and
        # says nothing (the 0.0-instead-of-NaN note is PX4_DEBUG only).
        return CommandOutcome(Result.DENIED)
    if cmd == MAV_CMD_COMPONENT_ARM_DISARM:
        if c.p1 == 1.0:
            return CommandOutcome(v.arm())
        if c.p1 == 0.0:
            return CommandOutcome(v.disarm(force=c.p2 == FORCE_ARM_DISARM_MAGIC))
        return CommandOutcome(Result.DENIED)
    if cmd == MAV_CMD_NAV_TAKEOFF:
        return CommandOutcome(v.takeoff(c.alt if _finite(c.alt) else None))
    if cmd == MAV_CMD_DO_REPOSITION:
        # Commander.cpp VEHICLE_CMD_DO_REPOSITION (since bec0d83cf4, 2023): only a mode switch
        # request is accepted: param2 must be MAV_DO_REPOSITION_FLAGS_CHANGE_MODE (1) and nothing
        # else, "avoids erroneous (unexpected) position setpoints"; otherwise UNSUPPORTED. (The
        # Navigator would still apply the point to an armed vehicle already in Hold; not modelled.)
        flags = int(c.p2) if _finite(c.p2) and 0 <= c.p2 < 2**32 else -1
        if flags != MAV_DO_REPOSITION_FLAGS_CHANGE_MODE:
            return CommandOutcome(Result.UNSUPPORTED)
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
        unused = message_interval_unused_param_set(c)
        if unused:
            # PR #23643: set_message_interval() returns PX4_ERROR -> VEHICLE_CMD_RESULT_FAILED.
            v.console("ERROR", "mavlink", _MESSAGE_INTERVAL_REFUSALS[unused])
            return CommandOutcome(Result.FAILED)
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


def _set_home(v: Px4Vehicle, c: CommandRequest) -> Result:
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
