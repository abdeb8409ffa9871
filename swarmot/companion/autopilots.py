"""What each autopilot needs over MAVLink, where MAVSDK 4.1's standard calls leave gaps (pure).

The vehicle shell (`vehicle.py`) uses MAVSDK's standard calls wherever they work on both PX4
and ArduPilot and sends the MAVLink below through MAVSDK's MavlinkDirect plugin where they do
not. Everything here is data and small functions, so the choices are testable without MAVSDK.

What MAVSDK 4.1 does per autopilot (observed in our simulator's tlogs, and in MAVSDK's
cpp/src/mavsdk/plugins/action/action_impl.cpp and telemetry/telemetry_impl.cpp):

- `goto_location` sends DO_REPOSITION as COMMAND_INT in frame 0 (MAV_FRAME_GLOBAL). PX4 main
  from PR #26408 ("mavlink: COMMAND_INT - reject invalid frame") until its revert (#26626,
  2026-03) accepted COMMAND_INT only in MAV_FRAME_GLOBAL_INT and answered
  MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME ("frame invalid for command 192"). We send it
  ourselves in MAV_FRAME_GLOBAL_INT, which PX4 (every version) and ArduPilot
  (GCS_MAVLINK_Copter::handle_command_int_do_reposition) accept.
- PX4 main since PR #27541 denies a command that sets a param it does not use (not NaN or 0;
  `mavlink_command_params.hpp`). DO_REPOSITION and SET_MESSAGE_INTERVAL are outside its table
  (SET_MESSAGE_INTERVAL's param3/4/7 must be 0 or NaN since PR #23643); what MAVSDK's `arm`,
  `takeoff`, `return_to_launch`, `land` and `set_rate_*` send passes (tests/sitl/test_px4_command_params.py).
- DO_REPOSITION param1 is the ground speed on PX4 (navigator_main.cpp: `rep->current.
  cruising_speed = cmd.param1`); ArduCopter ignores it ("Speed parameter (param1) currently
  not implemented") and takes MAV_CMD_DO_CHANGE_SPEED in GUIDED instead (MAVSDK's
  `set_current_speed`), which lasts until the next mode change.
- `arm` on ArduPilot first switches Mission/RTL/Land to "Hold", which MAVSDK 4.1 maps to BRAKE,
  and ArduCopter refuses to arm in BRAKE ("Arm: BRAKE mode not armable"): a drone back from
  RTL could never arm again. We put ArduCopter in GUIDED (DO_SET_MODE, custom mode 4) first.
- `set_return_to_launch_altitude` writes PX4's RTL_RETURN_ALT and, on ArduPilot, RTL_ALT_M
  (metres, ArduCopter 4.7); older ArduCopter has RTL_ALT in centimetres instead. MAVSDK 4.1
  retries RTL_ALT_M for ~3 s and then writes RTL_ALT itself (a real ArduCopter 4.7.0-dev built
  before the SI rename: RTL_ALT read back 2000 for 20 m), so `legacy_return_altitude` is the
  fallback for a MAVSDK that does not; a "4.7" version string does not promise the new names.
- `set_rate_*` are SET_MESSAGE_INTERVAL: position -> GLOBAL_POSITION_INT (velocity comes in the
  same message), battery -> BATTERY_STATUS, in-air -> EXTENDED_SYS_STATE, health -> SYS_STATUS
  (and, for ArduPilot, EKF_STATUS_REPORT). ArduCopter streams nothing on a link until asked
  (its per-link stream rates default to 0), and before SET_MESSAGE_INTERVAL existed only
  REQUEST_DATA_STREAM worked: if the data still does not come we ask for the stream groups.
"""

from __future__ import annotations

import math
from typing import Any

PX4 = "px4"
ARDUPILOT = "ardupilot"
GENERIC = "generic"

# MAVLink numbers (common.xml)
MAV_CMD_DO_REPOSITION = 192
MAV_CMD_DO_SET_MODE = 176
MAV_FRAME_GLOBAL_INT = 5
MAV_DO_REPOSITION_FLAGS_CHANGE_MODE = 1
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_COMP_ID_AUTOPILOT1 = 1
ARDUCOPTER_GUIDED = 4  # ArduCopter/mode.h Mode::Number::GUIDED

MAV_RESULT_NAMES = {
    0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED",
    5: "IN_PROGRESS", 6: "CANCELLED", 7: "COMMAND_LONG_ONLY", 8: "COMMAND_INT_ONLY",
    9: "COMMAND_UNSUPPORTED_MAV_FRAME",
}

# MAV_SEVERITY: 0 EMERGENCY .. 4 WARNING .. 7 DEBUG (MAVSDK's StatusTextType counts the other way)
SEVERITY_WARNING = 4

# What the core uses, at modest rates (each companion's MAVSDK pays per message received).
# Home is not streamed: MAVSDK asks for HOME_POSITION until it has it and autopilots send it
# when it changes.
TELEMETRY_RATES_HZ: tuple[tuple[str, float], ...] = (
    ("position", 5.0),  # GLOBAL_POSITION_INT: position and velocity
    ("in_air", 2.0),  # EXTENDED_SYS_STATE
    ("health", 1.0),  # SYS_STATUS: position / home / armable health bits
    ("battery", 1.0),  # BATTERY_STATUS
)

# PX4's onboard link (SITL's UDP 14540 + i, a companion's serial link) streams hundreds of
# messages a second the core never reads (mavlink_main.cpp, MAVLINK_MODE_ONBOARD: ATTITUDE at
# 100 Hz, ATTITUDE_QUATERNION and HIGHRES_IMU at 50, LOCAL_POSITION_NED and ODOMETRY at 30, ...);
# MAVSDK parses each of them. SET_MESSAGE_INTERVAL -1 stops them on this link only.
MAV_CMD_SET_MESSAGE_INTERVAL = 511
PX4_UNUSED_STREAMS: tuple[int, ...] = (
    30,  # ATTITUDE
    31,  # ATTITUDE_QUATERNION
    105,  # HIGHRES_IMU
    32,  # LOCAL_POSITION_NED
    331,  # ODOMETRY
    141,  # ALTITUDE
    83,  # ATTITUDE_TARGET
    85,  # POSITION_TARGET_LOCAL_NED
    87,  # POSITION_TARGET_GLOBAL_INT
    132,  # DISTANCE_SENSOR
)


# PX4 SITL's battery simulator drains linearly to SIM_BAT_MIN_PCT (default 50 %) and stays there
# (PX4 src/modules/simulation/battery_simulator, battery_simulator_params.yaml); a real vehicle
# has no such parameter. Projecting the take-off drain past that floor drops every drone out
# at its first decision although the reading can never go lower.
BATTERY_FLOOR_PARAMS = {PX4: "SIM_BAT_MIN_PCT"}


def unused_streams(autopilot: str) -> tuple[int, ...]:
    """Messages to switch off on this link (only PX4 streams much unasked)."""
    return PX4_UNUSED_STREAMS if autopilot == PX4 else ()


def stop_stream_fields(target_system: int, message_id: int) -> dict[str, Any]:
    return {"target_system": target_system, "target_component": MAV_COMP_ID_AUTOPILOT1,
            "command": MAV_CMD_SET_MESSAGE_INTERVAL, "confirmation": 0, "param1": float(message_id),
            "param2": -1.0, "param3": 0.0, "param4": 0.0, "param5": 0.0, "param6": 0.0, "param7": 0.0}


# ArduPilot stream groups (MAV_DATA_STREAM) carrying what the core reads, and their rates, for
# autopilots that do not honour SET_MESSAGE_INTERVAL (GCS_MAVLink_Parameters.cpp).
MAV_DATA_STREAM_EXTENDED_STATUS = 2  # SYS_STATUS, GPS_RAW_INT, ...
MAV_DATA_STREAM_POSITION = 6  # GLOBAL_POSITION_INT, LOCAL_POSITION_NED
MAV_DATA_STREAM_EXTRA3 = 12  # BATTERY_STATUS, ...
DATA_STREAMS_FOR: dict[str, tuple[int, int]] = {
    "position": (MAV_DATA_STREAM_POSITION, 5),
    "health": (MAV_DATA_STREAM_EXTENDED_STATUS, 1),
    "battery": (MAV_DATA_STREAM_EXTRA3, 1),
}

# What the vehicle's own tlog keeps (enough for tracks, Table I and a post-mortem).
TLOG_MESSAGES = ("HEARTBEAT", "GLOBAL_POSITION_INT", "EXTENDED_SYS_STATE", "SYS_STATUS", "BATTERY_STATUS",
                 "HOME_POSITION", "STATUSTEXT", "COMMAND_ACK")


def autopilot_name(mavsdk_autopilot: int | str) -> str:
    """MAVSDK's Autopilot enum (from the HEARTBEAT's autopilot field) as our name."""
    text = getattr(mavsdk_autopilot, "name", str(mavsdk_autopilot)).lower()
    if text in ("px4", "1"):
        return PX4
    if text in ("ardupilot", "2"):
        return ARDUPILOT
    return GENERIC


def title(autopilot: str) -> str:
    return {PX4: "PX4", ARDUPILOT: "ArduPilot"}.get(autopilot, "the autopilot")


def severity_from_mavsdk(status_text_type: int) -> int:
    """MAVSDK StatusTextType (DEBUG 0 .. EMERGENCY 7) -> MAV_SEVERITY (EMERGENCY 0 .. DEBUG 7)."""
    return 7 - max(0, min(7, int(status_text_type)))


def missing_data_streams(autopilot: str, seen: set[str]) -> list[tuple[int, int]]:
    """REQUEST_DATA_STREAM (stream id, rate Hz) to send because `seen` lacks what we asked for.

    Only ArduPilot has stream groups; a PX4 that sends nothing has another problem, which the
    preflight report names ("no position", ...).
    """
    if autopilot != ARDUPILOT:
        return []
    return [DATA_STREAMS_FOR[name] for name, _ in TELEMETRY_RATES_HZ
            if name in DATA_STREAMS_FOR and name not in seen]


def request_data_stream_fields(target_system: int, stream_id: int, rate_hz: int) -> dict[str, Any]:
    return {"target_system": target_system, "target_component": MAV_COMP_ID_AUTOPILOT1,
            "req_stream_id": stream_id, "req_message_rate": rate_hz, "start_stop": 1}


def reposition_fields(autopilot: str, target_system: int, lat: float, lon: float, alt_amsl: float,
                      speed_m_s: float | None) -> dict[str, Any]:
    """DO_REPOSITION as COMMAND_INT in MAV_FRAME_GLOBAL_INT (altitude AMSL), switching the
    vehicle into its guided mode if needed (PX4 Hold, ArduCopter GUIDED). JSON null is NaN
    in MavlinkDirect ("unchanged" yaw)."""
    speed = speed_m_s if autopilot != ARDUPILOT and speed_m_s is not None and speed_m_s > 0 else -1.0
    return {"target_system": target_system, "target_component": MAV_COMP_ID_AUTOPILOT1,
            "frame": MAV_FRAME_GLOBAL_INT, "command": MAV_CMD_DO_REPOSITION, "current": 0, "autocontinue": 0,
            "param1": float(speed), "param2": float(MAV_DO_REPOSITION_FLAGS_CHANGE_MODE), "param3": 0.0,
            "param4": None, "x": int(round(lat * 1e7)), "y": int(round(lon * 1e7)), "z": float(alt_amsl)}


def needs_change_speed(autopilot: str, speed_m_s: float | None) -> bool:
    """ArduCopter: the speed goes in DO_CHANGE_SPEED after the reposition (see module doc)."""
    return autopilot == ARDUPILOT and speed_m_s is not None and speed_m_s > 0


def guided_mode_fields(autopilot: str, target_system: int) -> dict[str, Any] | None:
    """DO_SET_MODE into the mode to arm in, or None if MAVSDK's `arm` can be used as is."""
    if autopilot != ARDUPILOT:
        return None
    return {"target_system": target_system, "target_component": MAV_COMP_ID_AUTOPILOT1,
            "command": MAV_CMD_DO_SET_MODE, "confirmation": 0,
            "param1": float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), "param2": float(ARDUCOPTER_GUIDED),
            "param3": 0.0, "param4": 0.0, "param5": 0.0, "param6": 0.0, "param7": 0.0}


def legacy_return_altitude(autopilot: str, altitude_m: float) -> tuple[str, int] | None:
    """The integer parameter to try when MAVSDK's return-altitude call fails: ArduCopter
    before 4.7 has RTL_ALT in centimetres (ArduCopter/Parameters.cpp)."""
    if autopilot != ARDUPILOT or not math.isfinite(altitude_m):
        return None
    return "RTL_ALT", int(round(altitude_m * 100))


def ack_refused(result: int) -> bool:
    """A COMMAND_ACK result that means the autopilot said no (not: still busy)."""
    return result not in (0, 5)


def describe_ack(result: int) -> str:
    return f"MAV_RESULT_{MAV_RESULT_NAMES.get(result, str(result))}"


# MAVSDK ActionResult names that mean "the autopilot answered no" (the others: no answer).
_REFUSALS = {"COMMAND_DENIED", "COMMAND_DENIED_LANDED_STATE_UNKNOWN", "COMMAND_DENIED_NOT_LANDED", "FAILED",
             "UNSUPPORTED", "PARAMETER_ERROR", "INVALID_ARGUMENT", "UNKNOWN"}


def action_refused(result_name: str) -> bool:
    """MAVSDK reports an ACK result it has no name for (e.g. UNSUPPORTED_MAV_FRAME) as UNKNOWN."""
    return result_name.upper() in _REFUSALS


# The fence's breach action and ceiling, per autopilot, as (name, value, is_integer), set in this
# order after the fence items and read back. PX4: GF_ACTION 3 = Return (geofence_params.c;
# stock 2 = Hold), GF_MAX_VER_DIST = the ceiling above home. ArduCopter: FENCE_TYPE 5 = max
# altitude (1) + polygons and circles (4), not the stock circle around home (2, FENCE_RADIUS,
# which would cut a large survey); FENCE_ACTION 1 = RTL or land (AC_Fence.h); FENCE_ALT_MAX the
# ceiling (its range starts at 10 m); FENCE_ENABLE 1 last, so the checks start on a complete fence.
ARDUPILOT_FENCE_TYPE = 1 | 4
PX4_GF_ACTION_RETURN = 3
ARDUPILOT_FENCE_ACTION_RTL = 1


def fence_params(autopilot: str, ceiling_m: float) -> list[tuple[str, float, bool]]:
    """The parameters that make the autopilot hold the uploaded fence and return on a breach
    (empty: an autopilot we know no fence parameters of; the fence items are still uploaded)."""
    if autopilot == PX4:
        return [("GF_ACTION", PX4_GF_ACTION_RETURN, True), ("GF_MAX_VER_DIST", ceiling_m, False)]
    if autopilot == ARDUPILOT:
        return [("FENCE_TYPE", ARDUPILOT_FENCE_TYPE, True), ("FENCE_ACTION", ARDUPILOT_FENCE_ACTION_RTL, True),
                ("FENCE_ALT_MAX", ceiling_m, False), ("FENCE_ENABLE", 1, True)]
    return []

