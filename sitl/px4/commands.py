"""MAVLink command semantics for the simulated PX4 (pure: no pymavlink, no sockets).

Unknown commands are UNSUPPORTED. Bad values get what PX4 answers, which is seldom a refusal:
the MAVLink receiver and Commander cast float params to integers as C does (sitl/px4/c_casts.py)
and the navigator passes most values on unchecked; see the functions at the end of this module,
each with its source and what the real-SITL fixture (px4-sih-main-2026-03-02) recorded.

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
from sitl.multicopter import FORCE_ARM_DISARM_MAGIC, Result, Severity
from sitl.px4.c_casts import c_narrow, c_roundf, int8_lroundf, int_plus_half, uint8, uint16_roundf
from sitl.px4.command_params import first_unused_param_set, message_interval_unused_param_set
from sitl.px4.modes import MainMode, mode_from_px4
from sitl.px4.streams import INTERVALS as PX4_INTERVALS
from sitl.px4.streams import PX4_STREAM_IDS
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
        return _arm_disarm(v, c)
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
        lat, lon = _reposition_lat_lon(v, c)
        alt = c.alt
        if _finite(alt) and c.frame in RELATIVE_FRAMES:
            alt += v.home.alt
        speed = c.p1 if _finite(c.p1) and c.p1 > 0 else None
        yaw = c.p4 if _finite(c.p4) else None
        return CommandOutcome(v.goto(lat, lon, alt if _finite(alt) else math.nan, speed, yaw))
    if cmd == MAV_CMD_DO_SET_MODE:
        return _set_mode(v, c)
    if cmd == MAV_CMD_NAV_LAND:
        return CommandOutcome(v.land())
    if cmd == MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return CommandOutcome(v.return_to_launch())
    if cmd == MAV_CMD_DO_CHANGE_SPEED:
        return CommandOutcome(v.set_speed(c.p2))
    if cmd == MAV_CMD_DO_SET_HOME:
        return CommandOutcome(_set_home(v, c), [streams.HOME_POSITION])
    if cmd == MAV_CMD_REQUEST_MESSAGE:
        return _request_message(c)
    if cmd == MAV_CMD_SET_MESSAGE_INTERVAL:
        return _set_message_interval(v, schedule, c, now)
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


# ----- one function per command whose params PX4 converts or passes on unchecked ---------------


def _arm_disarm(v: Px4Vehicle, c: CommandRequest) -> CommandOutcome:
    """Commander::handle_command, VEHICLE_CMD_COMPONENT_ARM_DISARM (src/modules/commander/
    Commander.cpp): the action is ``static_cast<int8_t>(lroundf(param1))``, so NaN is 0, a disarm
    (recorded from real SITL: ACCEPTED while disarmed), and 1.4 arms. Any other action gets
    ``mavlink_log_critical("Unsupported ARM_DISARM param: %.3f")`` and no COMMAND_ACK at all:
    cmd_result stays VEHICLE_CMD_RESULT_UNSUPPORTED, which Commander does not send (recorded from
    real SITL: no answer to param1 2). Forced when ``lroundf(param2) == 21196``."""
    action = int8_lroundf(c.p1)
    forced = _finite(c.p2) and c_roundf(c.p2) == FORCE_ARM_DISARM_MAGIC
    if action == 1:
        return CommandOutcome(v.arm())
    if action == 0:
        return CommandOutcome(v.disarm(force=forced))
    v.say(Severity.CRITICAL, f"Unsupported ARM_DISARM param: {c.p1:.3f}")
    return CommandOutcome(Result.UNSUPPORTED, ack=False)


def _set_mode(v: Px4Vehicle, c: CommandRequest) -> CommandOutcome:
    """DO_SET_MODE is acked ACCEPTED by the MAVLink receiver itself (MavlinkReceiver::
    handle_message_command_both publishes it and keeps send_ack = true), before Commander has
    looked at it: recorded from real SITL as ACCEPTED for NaN params and for custom main mode 99.
    Commander::handle_command then decodes ``(uint8_t)param1/2/3`` (NaN -> 0: no custom-mode flag,
    "Unsupported base mode") and switches if it can; its second COMMAND_ACK
    (TEMPORARILY_REJECTED when it cannot) is not sent here, a client acts on the first."""
    base = uint8(c.p1)
    if not base & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        v.say(Severity.CRITICAL, "Unsupported base mode")  # the base-mode-only modes are not flown here
        return CommandOutcome(Result.ACCEPTED)
    main, sub = uint8(c.p2), uint8(c.p3)
    mode = mode_from_px4(main, sub)
    if mode is not None:
        v.set_mode(mode)
    elif main not in MainMode.__members__.values():
        v.say(Severity.CRITICAL, "Unsupported main mode")
    return CommandOutcome(Result.ACCEPTED)


def _request_message(c: CommandRequest) -> CommandOutcome:
    """MavlinkReceiver::handle_message_command_both, MAV_CMD_REQUEST_MESSAGE: the id is
    ``(uint16_t)roundf(param1)`` (NaN -> 0, HEARTBEAT: recorded from real SITL as ACCEPTED);
    handle_request_message_command answers ACCEPTED when the stream sent the message and DENIED
    otherwise, for an id PX4 has no stream for (recorded: 9999 DENIED) and here for a PX4 stream
    the simulator does not produce."""
    message_id = uint16_roundf(c.p1)
    if message_id in REQUESTABLE:
        return CommandOutcome(Result.ACCEPTED, [message_id])
    return CommandOutcome(Result.DENIED)


def _set_message_interval(v: Px4Vehicle, schedule: streams.StreamSchedule, c: CommandRequest,
                          now: float) -> CommandOutcome:
    """MavlinkReceiver::set_message_interval (src/modules/mavlink/mavlink_receiver.cpp), whose
    PX4_ERROR is acked FAILED: the id is ``(int)(param1 + 0.5f)``; HEARTBEAT (0) is refused; then
    the unused-param check (PR #23643); then ``get_stream_name`` must know the id (PX4_STREAM_IDS,
    recorded: 9999 FAILED), and any id it knows is ACCEPTED (``Mavlink::configure_stream`` creates
    or deletes the stream: recorded, HIGHRES_IMU and ATTITUDE_QUATERNION -1 ACCEPTED). An interval
    below -1e-5 us stops the stream, above 1e-5 sets it, anything else (0, NaN) restores its
    default. NaN as the id is INT32_MIN, which passes the HEARTBEAT and non-zero checks and as
    get_stream_name's uint16_t is 0: PX4 sets HEARTBEAT's rate (recorded: ACCEPTED), and so does
    the simulator. A stream PX4 has but the simulator does not produce is accepted and ignored."""
    message_id = int_plus_half(c.p1)
    if message_id == streams.HEARTBEAT:
        return CommandOutcome(Result.FAILED)
    unused = message_interval_unused_param_set(c)
    if unused:
        v.console("ERROR", "mavlink", _MESSAGE_INTERVAL_REFUSALS[unused])
        return CommandOutcome(Result.FAILED)
    stream_id = c_narrow(message_id, 16, signed=False)
    if stream_id not in PX4_STREAM_IDS:
        v.console("WARN", "mavlink", f"stream {stream_id} not found")
        return CommandOutcome(Result.FAILED)
    if schedule.streamable(stream_id):
        interval_us = c.p2
        if interval_us < -0.00001:
            schedule.put(stream_id, None, now)
        elif interval_us > 0.00001:
            schedule.put(stream_id, interval_us / 1e6, now)
        else:
            schedule.restore(stream_id, now)
    return CommandOutcome(Result.ACCEPTED)


def _reposition_lat_lon(v: Px4Vehicle, c: CommandRequest) -> tuple[float, float]:
    """Where DO_REPOSITION goes horizontally (Navigator::run, VEHICLE_CMD_DO_REPOSITION in
    src/modules/navigator/navigator_main.cpp): param5/6 when both are finite, else the current
    setpoint (an altitude-only change; the vehicle's position when there is none). Commander
    acks the mode switch whatever the values (recorded from real SITL: COMMAND_LONG with lat/lon
    NaN ACCEPTED). PX4 does not range-check them: a latitude of 95 deg reaches the navigator as
    it is (recorded: ACCEPTED) and would send the vehicle off along its map projection; the
    simulator keeps it where it is instead (accepted, not flown). Altitude NaN or infinite: the
    current altitude (``PX4_ISFINITE(cmd.param7) ? ... : get_global_position()->alt``), in goto."""
    if _finite(c.lat, c.lon):
        if -90 <= c.lat <= 90 and -180 <= c.lon <= 180:
            return c.lat, c.lon
    elif v.target is not None:
        here = v.frame.to_geo(*v.target)
        return here.lat, here.lon
    here = v.position
    return here.lat, here.lon
