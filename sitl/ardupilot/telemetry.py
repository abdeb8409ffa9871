"""ArduCopter's own messages (thin: pymavlink message construction).

HEARTBEAT (ArduCopter/GCS_MAVLink_Copter.cpp ``base_mode``, ``vehicle_system_status``;
GCS_Copter::frame_type): MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_ARDUPILOTMEGA, base_mode
STABILIZE_ENABLED | MANUAL_INPUT_ENABLED | CUSTOM_MODE_ENABLED, plus GUIDED_ENABLED while the
horizontal position controller runs and SAFETY_ARMED when armed; custom_mode is the copter
mode number; system_status CRITICAL in a failsafe, STANDBY on the ground, else ACTIVE.

SYS_STATUS (libraries/GCS_MAVLink/GCS.cpp ``update_sensor_status_flags``): GPS present from
boot and healthy with a 3D fix; AHRS healthy once EKF3 is aligned; PREARM_CHECK healthy when
armed or when the pre-arm checks pass for the current mode; BATTERY unhealthy in a battery
failsafe. HOME_POSITION (GCS_Common.cpp ``send_home_position``): nothing until home is set,
then q = NaN. AUTOPILOT_VERSION: ArduCopter 4.7.0 with GCS_MAVLINK_Copter::capabilities
(PARAM_FLOAT, no PARAM_ENCODE_BYTEWISE: parameters are C-cast to float). EKF_STATUS_REPORT
(ardupilotmega dialect, AP_NavEKF3_Outputs.cpp ``send_status_report``): uninitialised, then
attitude and vertical estimates, then the horizontal ones once the EKF uses GPS.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl import fence_check, streams, telemetry
from sitl.ardupilot.modes import CopterMode
from sitl.ardupilot.vehicle import ArduCopter
from sitl.telemetry import Builder, TelemetryContext

ARDUCOPTER_SW_VERSION = (4 << 24) | (7 << 16) | (0 << 8) | 255  # 4.7.0, FIRMWARE_VERSION_TYPE_OFFICIAL
CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMPASS_CALIBRATION
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | mavlink.MAV_PROTOCOL_CAPABILITY_FTP
)
SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mavlink.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
    | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    | mavlink.MAV_SYS_STATUS_AHRS
    | mavlink.MAV_SYS_STATUS_PREARM_CHECK
)
POSITION_CONTROLLED = (CopterMode.GUIDED, CopterMode.LOITER, CopterMode.RTL, CopterMode.LAND, CopterMode.BRAKE,
                       CopterMode.AUTO)
NAN4 = [math.nan] * 4


def _heartbeat(c: TelemetryContext[ArduCopter]):
    v = c.vehicle
    base = (mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
            | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
    if v.armed:
        base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if v.mode in POSITION_CONTROLLED:
            base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
    if v.in_failsafe:
        state = mavlink.MAV_STATE_CRITICAL
    elif not v.in_air:
        state = mavlink.MAV_STATE_STANDBY
    else:
        state = mavlink.MAV_STATE_ACTIVE
    return c.mav.heartbeat_encode(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, v.mode.custom_mode, state
    )


def _sys_status(c: TelemetryContext[ArduCopter]):
    v = c.vehicle
    health = SENSORS
    if not v.gps_fixed:
        health &= ~mavlink.MAV_SYS_STATUS_SENSOR_GPS
    if not v.ahrs_ready:
        health &= ~mavlink.MAV_SYS_STATUS_AHRS
    if not v.prearm_ok:
        health &= ~mavlink.MAV_SYS_STATUS_PREARM_CHECK
    if v.in_failsafe:
        health &= ~mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    return telemetry.sys_status(c, SENSORS, health)


def _home_position(c: TelemetryContext[ArduCopter]):
    return telemetry.home_position(c, NAN4) if c.vehicle.home_set else None


EKF_AHRS_ONLY = mavlink.EKF_ATTITUDE | mavlink.EKF_VELOCITY_VERT | mavlink.EKF_POS_VERT_ABS | mavlink.EKF_CONST_POS_MODE
EKF_NAVIGATING = (mavlink.EKF_ATTITUDE | mavlink.EKF_VELOCITY_HORIZ | mavlink.EKF_VELOCITY_VERT
                  | mavlink.EKF_POS_HORIZ_REL | mavlink.EKF_POS_HORIZ_ABS | mavlink.EKF_POS_VERT_ABS
                  | mavlink.EKF_PRED_POS_HORIZ_REL | mavlink.EKF_PRED_POS_HORIZ_ABS)


def _ekf_status_report(c: TelemetryContext[ArduCopter]):
    v = c.vehicle
    if not v.ahrs_ready:
        flags = mavlink.EKF_UNINITIALIZED
    else:
        flags = EKF_NAVIGATING if v.position_ok else EKF_AHRS_ONLY
    return c.mav.ekf_status_report_encode(flags, 0.02, 0.02, 0.01, 0.03, 0.0, 0.0)


def _fence_status(c: TelemetryContext[ArduCopter]):
    """GCS_MAVLINK::send_fence_status (GCS_Fence.cpp): nothing while no fence is enabled; the
    breach type is BOUNDARY over MAXALT over MINALT; breach_time is ms since boot."""
    state = c.vehicle.fence_state
    if not state.enabled_fences:
        return None
    breaches = state.breached
    kind = mavlink.FENCE_BREACH_NONE
    if breaches & fence_check.ALT_MIN:
        kind = mavlink.FENCE_BREACH_MINALT
    if breaches & fence_check.ALT_MAX:
        kind = mavlink.FENCE_BREACH_MAXALT
    if breaches & (fence_check.CIRCLE | fence_check.POLYGON):
        kind = mavlink.FENCE_BREACH_BOUNDARY
    return c.mav.fence_status_encode(int(breaches != 0), state.breach_count, kind,
                                     int(state.breach_time_s * 1000) & 0xFFFFFFFF, mavlink.FENCE_MITIGATE_NONE)


def _autopilot_version(c: TelemetryContext[ArduCopter]):
    return telemetry.autopilot_version(c, CAPABILITIES, ARDUCOPTER_SW_VERSION, 0x1209, 0x5740)


BUILDERS: dict[int, Builder[ArduCopter]] = {
    **telemetry.BUILDERS,
    streams.HEARTBEAT: _heartbeat,
    streams.SYS_STATUS: _sys_status,
    streams.HOME_POSITION: _home_position,
    streams.AUTOPILOT_VERSION: _autopilot_version,
    streams.EKF_STATUS_REPORT: _ekf_status_report,
    streams.FENCE_STATUS: _fence_status,
}
