"""Which params of a command PX4 main reads, and the check that denies the others (pure).

PX4 PR #27541 ("fix(mavlink): reject unsupported params in commands and missions", merged
2026-06, after issue #27483) added ``src/modules/mavlink/mavlink_command_params.h`` (since
renamed ``mavlink_command_params.hpp``): a table of MAV_CMD -> bitmask of the params 1-7
PX4 uses, one mask for mission items and one for COMMAND_LONG/COMMAND_INT. The receiver
(``MavlinkReceiver::handle_message_command_both`` in ``mavlink_receiver.cpp``, shared by
COMMAND_LONG and COMMAND_INT) calls ``check_params_for_vehicle(cmd, for_mission=false, ...)``
on the command's params *after* the COMMAND_INT conversion and answers MAV_RESULT_DENIED if
any param outside the mask is set; it does this before the command reaches its handler.

What counts as "not set" (``param_is_unset``): NaN **or** +/-0.0. Issue #27483 asked for NaN
only (INT32_MAX for COMMAND_INT x/y), but the merged code also lets 0.0 pass, "the
conventional GCS default" (it only logs it, at debug level). For COMMAND_INT, PX4 first turns
x/y into params 5/6: both INT32_MAX -> NaN, otherwise x/1e7 (x/1e4 in local frames) for
commands with a location and (double)x for the rest, so x = y = 0 passes and INT32_MAX in
one of x/y alone does not. A command that is not in the table is not checked at all (DO_REPOSITION,
SET_MESSAGE_INTERVAL, REQUEST_MESSAGE, GET_HOME_POSITION, ...).

A per-vehicle override table widens masks: NAV_TAKEOFF param1 (minimum pitch) is accepted on
multicopters too, because QGroundControl sends param1 = -1 there (PR #27853, a hotfix in
v1.18.0-beta2). The simulated vehicle is a multicopter.

Transcribed from PX4/PX4-Autopilot ``src/modules/mavlink/mavlink_command_params.hpp`` at
commit 0b193bb4e6264086ef66281fc9b2bd73bb85f66b (the ``command`` column; the simulator has no
mission upload); the receiver call was read in a fork of PX4 main that has both #27541 and
#27853 (Aleksw3/PX4-Autopilot f6b4226396d6).

SET_MESSAGE_INTERVAL is outside the table; PX4 has checked its unused params since PR #23643
(2024-09) in ``MavlinkReceiver::set_message_interval``: param3, param4 and param7 (response
target) must be NaN or round to 0 (``PX4_ISFINITE(p) && (int)(p + 0.5f) != 0`` is an error),
and an error is answered MAV_RESULT_FAILED (not DENIED). Params 5 and 6 are not looked at.
"""

from __future__ import annotations

import math

from sitl.commands import MAV_CMD_NAV_TAKEOFF, CommandRequest

# MAV_CMD -> params PX4 reads in COMMAND_LONG/INT; bit 0 = param1 ... bit 6 = param7 (x, y, z).
COMMAND_PARAMS: dict[int, int] = {
    16: 0x7B,  # NAV_WAYPOINT: p1 hold, p2 acceptance radius, p4 yaw; p5-7 lat/lon/alt
    17: 0x7C,  # NAV_LOITER_UNLIM: p3 radius, p4 yaw; p5-7
    19: 0x7F,  # NAV_LOITER_TIME: p1-p4; p5-7
    20: 0x00,  # NAV_RETURN_TO_LAUNCH: no params
    21: 0x7B,  # NAV_LAND: p1 abort alt, p2 precision land, p4 yaw; p5-7
    22: 0x78,  # NAV_TAKEOFF: p4 yaw; p5-7 (p1 by the vehicle override below)
    31: 0x7B,  # NAV_LOITER_TO_ALT: p1 heading, p2 radius, p4 xtrack; p5-7
    80: 0x77,  # NAV_ROI: p1 mode, p2 wp index, p3 roi index; p5-7
    84: 0x7B,  # NAV_VTOL_TAKEOFF: p1 loiter height, p2 transition dir, p4 yaw; p5-7
    85: 0x7F,  # NAV_VTOL_LAND: p1-p4; p5-7
    93: 0x0F,  # NAV_DELAY: p1-p4
    112: 0x01,  # CONDITION_DELAY: p1
    114: 0x01,  # CONDITION_DISTANCE: p1
    176: 0x07,  # DO_SET_MODE: p1 base mode, p2 custom mode, p3 sub mode
    177: 0x03,  # DO_JUMP: p1 index, p2 count
    178: 0x07,  # DO_CHANGE_SPEED: p1 type, p2 speed, p3 throttle
    179: 0x7F,  # DO_SET_HOME: p1 use current, p2-p4 roll/pitch/yaw; p5-7
    189: 0x70,  # DO_LAND_START: p5-7
    195: 0x71,  # DO_SET_ROI_LOCATION: p1 gimbal; p5-7
    196: 0x71,  # DO_SET_ROI_WPNEXT_OFFSET: p1 gimbal; p5-7 offsets
    197: 0x01,  # DO_SET_ROI_NONE: p1 gimbal
    200: 0x0F,  # DO_CONTROL_VIDEO: p1-p4
    201: 0x07,  # DO_SET_ROI: p1 mode, p2 wp index, p3 roi index
    203: 0x7F,  # DO_DIGICAM_CONTROL: p1-p7
    206: 0x0F,  # DO_SET_CAM_TRIGG_DIST: p1-p4
    211: 0x03,  # DO_GRIPPER: p1 id, p2 action
    212: 0x03,  # DO_AUTOTUNE_ENABLE: p1 enable, p2 axis
    214: 0x07,  # DO_SET_CAM_TRIGG_INTERVAL: p1-p3
    224: 0x03,  # DO_SET_MISSION_CURRENT: p1 seq, p2 reset jump counters
    260: 0x3F,  # OBLIQUE_SURVEY: p1-p6
    400: 0x03,  # COMPONENT_ARM_DISARM: p1 arm, p2 force
    420: 0x0F,  # INJECT_FAILURE: p1-p4
    530: 0x03,  # SET_CAMERA_MODE: p1 camera, p2 mode
    531: 0x07,  # SET_CAMERA_ZOOM: p1-p3
    532: 0x07,  # SET_CAMERA_FOCUS: p1-p3
    534: 0x07,  # SET_CAMERA_SOURCE: p1-p3
    611: 0x70,  # DO_SET_GLOBAL_ORIGIN: p5-7
    2000: 0x0F,  # IMAGE_START_CAPTURE: p1-p4
    2001: 0x01,  # IMAGE_STOP_CAPTURE: p1
    2003: 0x0F,  # DO_TRIGGER_CONTROL: p1-p4
    2500: 0x07,  # VIDEO_START_CAPTURE: p1-p3
    2501: 0x03,  # VIDEO_STOP_CAPTURE: p1-p2
    3000: 0x03,  # DO_VTOL_TRANSITION: p1 state, p2 immediate
    4501: 0x00,  # CONDITION_GATE: none as a command
    5000: 0x00,  # NAV_FENCE_RETURN_POINT: none as a command
    5001: 0x01,  # NAV_FENCE_POLYGON_VERTEX_INCLUSION: p1 vertex count
    5002: 0x01,  # NAV_FENCE_POLYGON_VERTEX_EXCLUSION: p1 vertex count
    5003: 0x01,  # NAV_FENCE_CIRCLE_INCLUSION: p1 radius
    5004: 0x01,  # NAV_FENCE_CIRCLE_EXCLUSION: p1 radius
    5100: 0x00,  # NAV_RALLY_POINT: none as a command
    42600: 0x0F,  # DO_WINCH: p1-p4
}

# VehicleParamOverrides for a multicopter (VEHICLE_MC): NAV_TAKEOFF p1 (PR #27853).
MULTICOPTER_OVERRIDES: dict[int, int] = {MAV_CMD_NAV_TAKEOFF: 0x01}

INT32_MAX = 2**31 - 1


def used_params(command: int) -> int | None:
    """The mask of params PX4 reads for ``command`` on a multicopter, or None if PX4 does not
    check that command."""
    mask = COMMAND_PARAMS.get(command)
    if mask is None:
        return None
    return mask | MULTICOPTER_OVERRIDES.get(command, 0)


def is_unset(value: float) -> bool:
    """``param_is_unset``: NaN or +/-0.0."""
    return math.isnan(value) or value == 0.0


def params_as_px4_reads_them(req: CommandRequest) -> tuple[float, ...]:
    """Params 1-7 as PX4's ``vehicle_command`` holds them.

    The endpoint already made COMMAND_INT x/y degrees and each INT32_MAX a NaN; PX4 makes
    them NaN only when *both* are INT32_MAX, so one NaN alone stands for a set INT32_MAX."""
    p5, p6 = req.lat, req.lon
    if req.is_int and math.isnan(p5) != math.isnan(p6):
        p5, p6 = (float(INT32_MAX) if math.isnan(v) else v for v in (p5, p6))
    return req.p1, req.p2, req.p3, req.p4, p5, p6, req.alt


def first_unused_param_set(req: CommandRequest) -> int:
    """``check_params_for_vehicle`` for a multicopter: 0 if every param the command does not
    use is NaN or 0, else the 1-based index of the first one that is set; -1 if PX4 does not
    check the command."""
    mask = used_params(req.command)
    if mask is None:
        return -1
    for i, value in enumerate(params_as_px4_reads_them(req)):
        if not (mask >> i) & 1 and not is_unset(value):
            return i + 1
    return 0


def _rounds_to_nonzero(value: float) -> bool:
    """``PX4_ISFINITE(p) && (int)(p + 0.5f) != 0`` (C truncates toward zero, as int() does)."""
    return math.isfinite(value) and int(value + 0.5) != 0


def message_interval_unused_param_set(req: CommandRequest) -> int:
    """SET_MESSAGE_INTERVAL (PR #23643): the first of param3, param4, param7 that PX4 refuses,
    or 0."""
    for index, value in ((3, req.p3), (4, req.p4), (7, req.alt)):
        if _rounds_to_nonzero(value):
            return index
    return 0
