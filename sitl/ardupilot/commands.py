"""MAVLink command semantics for the simulated ArduCopter (pure: no pymavlink, no sockets).

Sources: libraries/GCS_MAVLink/GCS_Common.cpp (``handle_command_long``: every COMMAND_LONG is
converted to COMMAND_INT and acked with the result; ``handle_command_int_packet``;
``location_from_command_t``; ``_set_mode_common``; ``handle_command_component_arm_disarm``;
``handle_command_request_message``) and ArduCopter/GCS_MAVLink_Copter.cpp
(``handle_command_int_packet``, ``handle_command_int_do_reposition``,
``handle_MAV_CMD_NAV_TAKEOFF``, ``handle_MAV_CMD_DO_CHANGE_SPEED``,
``handle_message_set_position_target_global_int``). ArduPilot answers a refusal mostly with
FAILED where PX4 says DENIED; commands it does not know are UNSUPPORTED.

- COMPONENT_ARM_DISARM: p1 1 arms (p2 2989 or 21196 skips all but the mandatory checks), 0
  disarms (21196 forces it in the air); FAILED when refused, UNSUPPORTED for other p1.
- NAV_TAKEOFF: COMMAND_LONG is taken as MAV_FRAME_GLOBAL_RELATIVE_ALT; a COMMAND_INT in any
  other frame is DENIED; param7 is metres above home; FAILED unless armed, landed and in a
  mode with a user take-off (GUIDED, LOITER).
- DO_REPOSITION: COMMAND_INT only (as COMMAND_LONG it carries a location without a frame:
  UNSUPPORTED); frames GLOBAL / GLOBAL_INT (AMSL), GLOBAL_RELATIVE_ALT(_INT) (above home),
  GLOBAL_TERRAIN_ALT(_INT) (above ground: flat here, so above home); any other frame is DENIED
  (SITL also says "Unknown mavlink coordinate frame N"); outside GUIDED it is DENIED unless
  param2 has MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, which switches to GUIDED first; param1
  (speed) and param4 (yaw) are ignored.
- DO_SET_MODE: p1 must have MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (else DENIED), p2 is the copter
  mode number. NAV_RETURN_TO_LAUNCH / NAV_LAND / NAV_LOITER_UNLIM switch to RTL / LAND / LOITER.
- DO_CHANGE_SPEED: p1 speed type (0/1 horizontal, 2 climb, 3 descent), p2 > 0 m/s.
- DO_SET_HOME, GET_HOME_POSITION (FAILED before home is set), REQUEST_MESSAGE (FAILED for an
  unknown id; HOME_POSITION is only sent once home is set), SET_MESSAGE_INTERVAL
  (:mod:`sitl.ardupilot.streams`), REQUEST_AUTOPILOT_CAPABILITIES (p1 must be 1).
"""

from __future__ import annotations

import math

from sitl import streams
from sitl.ardupilot import streams as ap_streams
from sitl.ardupilot.modes import CopterMode
from sitl.ardupilot.vehicle import ArduCopter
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
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_INT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    RELATIVE_FRAMES,
    CommandOutcome,
    CommandRequest,
    finite,
)
from sitl.multicopter import FORCE_ARM_DISARM_MAGIC, Result, Severity

MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_DO_REPOSITION_FLAGS_CHANGE_MODE = 1
LOCATION_ALT_MAX_M = 83000.0  # Location's int32 centimetre altitude limit
ABSOLUTE_FRAMES = (MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT)
TERRAIN_FRAMES = (MAV_FRAME_GLOBAL_TERRAIN_ALT, MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
REQUESTABLE = {
    streams.HEARTBEAT, streams.SYS_STATUS, streams.GPS_RAW_INT, streams.ATTITUDE, streams.LOCAL_POSITION_NED,
    streams.GLOBAL_POSITION_INT, streams.VFR_HUD, streams.BATTERY_STATUS, streams.AUTOPILOT_VERSION,
    streams.HOME_POSITION, streams.EXTENDED_SYS_STATE, streams.NAMED_VALUE_FLOAT, streams.EKF_STATUS_REPORT,
}


def handle_command(vehicle: ArduCopter, schedule: streams.StreamSchedule, cmd: CommandRequest,
                   now: float) -> CommandOutcome:
    """Apply one command; never raises on bad input."""
    try:
        return _dispatch(vehicle, schedule, cmd, now)
    except (ValueError, OverflowError, TypeError):
        return CommandOutcome(Result.FAILED)


def altitude_up(v: ArduCopter, frame: int, z: float) -> float | None:
    """``z`` in ``frame`` as metres up in the fleet frame, or None for a frame ArduPilot rejects
    (``mavlink_coordinate_frame_to_location_alt_frame``)."""
    if frame in ABSOLUTE_FRAMES:
        return z - v.frame.home.alt
    if frame in RELATIVE_FRAMES or frame in TERRAIN_FRAMES:
        return v.home_enu[2] + z  # the ground is flat at home height
    v.say(Severity.INFO, f"Unknown mavlink coordinate frame {frame}")
    return None


def _dispatch(v: ArduCopter, schedule: streams.StreamSchedule, c: CommandRequest, now: float) -> CommandOutcome:
    cmd = c.command
    if cmd == MAV_CMD_COMPONENT_ARM_DISARM:
        if c.p1 == 1.0:
            return CommandOutcome(v.arm(c.p2 if finite(c.p2) else 0.0))
        if c.p1 == 0.0:
            return CommandOutcome(v.disarm(force=c.p2 == FORCE_ARM_DISARM_MAGIC))
        return CommandOutcome(Result.UNSUPPORTED)
    if cmd == MAV_CMD_NAV_TAKEOFF:
        if c.is_int and c.frame != MAV_FRAME_GLOBAL_RELATIVE_ALT:
            return CommandOutcome(Result.DENIED)
        return CommandOutcome(v.takeoff(c.alt))
    if cmd == MAV_CMD_DO_REPOSITION:
        return CommandOutcome(_reposition(v, c))
    if cmd == MAV_CMD_DO_SET_MODE:
        if not finite(c.p1, c.p2) or not int(c.p1) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return CommandOutcome(Result.DENIED)
        return CommandOutcome(v.set_mode(int(c.p2)))
    if cmd == MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return CommandOutcome(v.set_mode(CopterMode.RTL))
    if cmd == MAV_CMD_NAV_LAND:
        return CommandOutcome(v.set_mode(CopterMode.LAND))
    if cmd == MAV_CMD_NAV_LOITER_UNLIM:
        return CommandOutcome(v.set_mode(CopterMode.LOITER))
    if cmd == MAV_CMD_DO_CHANGE_SPEED:
        return CommandOutcome(v.change_speed(c.p1, c.p2))
    if cmd == MAV_CMD_DO_SET_HOME:
        return CommandOutcome(_set_home(v, c))
    if cmd == MAV_CMD_GET_HOME_POSITION:
        if not v.home_set:
            return CommandOutcome(Result.FAILED)
        return CommandOutcome(Result.ACCEPTED, [streams.HOME_POSITION])
    if cmd == MAV_CMD_REQUEST_MESSAGE:
        if not finite(c.p1) or int(c.p1) not in REQUESTABLE:
            return CommandOutcome(Result.FAILED)  # mavlink_id_to_ap_message_id gives MSG_LAST
        return CommandOutcome(Result.ACCEPTED, [int(c.p1)])
    if cmd == MAV_CMD_SET_MESSAGE_INTERVAL:
        if not finite(c.p1, c.p2):
            return CommandOutcome(Result.DENIED)
        result, text = ap_streams.message_interval_result(schedule, c.p1, c.p2, c.p3 if finite(c.p3) else 1.0, now)
        if text:
            v.say(Severity.INFO, text)
        return CommandOutcome(result)
    if cmd == MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        if c.p1 != 1.0:
            return CommandOutcome(Result.FAILED)
        return CommandOutcome(Result.ACCEPTED, [streams.AUTOPILOT_VERSION])
    return CommandOutcome(Result.UNSUPPORTED)


def _reposition(v: ArduCopter, c: CommandRequest) -> Result:
    if not c.is_int:
        return Result.UNSUPPORTED  # try_command_long_as_command_int: a location needs a frame
    change_mode = finite(c.p2) and int(c.p2) & MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    if v.mode is not CopterMode.GUIDED and not change_mode:
        return Result.DENIED
    if not (finite(c.lat, c.lon) and -90 <= c.lat <= 90 and -180 <= c.lon <= 180):
        return Result.DENIED  # check_latlng
    if not finite(c.alt) or abs(c.alt) > LOCATION_ALT_MAX_M:
        return Result.DENIED
    up = altitude_up(v, c.frame, c.alt)
    if up is None:
        return Result.DENIED
    return v.reposition(c.lat, c.lon, up, bool(change_mode))


def _set_home(v: ArduCopter, c: CommandRequest) -> Result:
    """DO_SET_HOME: p1 1 (or lat = lon = 0) uses the current position, else the given point."""
    if c.p1 == 1.0 or (c.lat == 0.0 and c.lon == 0.0):
        return v.set_home(True)
    if c.p1 != 0.0:
        return Result.FAILED
    frame = c.frame if c.is_int else MAV_FRAME_GLOBAL  # mav_frame_for_command_long
    if not finite(c.lat, c.lon, c.alt) or altitude_up(v, frame, c.alt) is None:
        return Result.DENIED
    if not (-90 <= c.lat <= 90 and -180 <= c.lon <= 180):
        return Result.DENIED
    return v.set_home(False, c.lat, c.lon)


def set_position_target_global_int(v: ArduCopter, lat: float, lon: float, alt: float, frame: int,
                                   type_mask: int) -> bool:
    """SET_POSITION_TARGET_GLOBAL_INT: GUIDED only, no ACK. Position-only targets fly there;
    velocity or acceleration targets are not simulated and are ignored (False)."""
    POS_IGNORE, VEL_IGNORE, ACC_IGNORE = 0b111, 0b111000, 0b111000000
    if v.mode is not CopterMode.GUIDED or type_mask & POS_IGNORE:
        return False
    if (type_mask & VEL_IGNORE) != VEL_IGNORE or (type_mask & ACC_IGNORE) != ACC_IGNORE:
        return False
    up = altitude_up(v, frame, alt) if math.isfinite(alt) else None
    if up is None or not (math.isfinite(lat) and math.isfinite(lon) and -90 <= lat <= 90 and -180 <= lon <= 180):
        v.guided_stop()  # "input is not valid so stop": mode_guided.init(true)
        return False
    return v.position_target(lat, lon, up)
