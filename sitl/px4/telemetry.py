"""PX4's own messages and stream rates (thin: pymavlink message construction).

HEARTBEAT: quadrotor, MAV_AUTOPILOT_PX4, CUSTOM_MODE_ENABLED | SAFETY_ARMED when armed,
custom_mode = sub << 24 | main << 16 (:mod:`sitl.px4.modes`). SYS_STATUS: every sensor healthy
(PREARM_CHECK included) unless the battery is below BAT_CRIT_THR. HOME_POSITION and
AUTOPILOT_VERSION as PX4 v1.15 sends them (capabilities include PARAM_ENCODE_BYTEWISE).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from sitl import streams, telemetry
from sitl.px4.vehicle import Px4Vehicle
from sitl.telemetry import Builder, TelemetryContext

PX4_FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 0xFF  # v1.15.0 release
CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
)
SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    | mavlink.MAV_SYS_STATUS_AHRS
    | mavlink.MAV_SYS_STATUS_PREARM_CHECK
)

def _heartbeat(c: TelemetryContext[Px4Vehicle]):
    v = c.vehicle
    base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if v.armed:
        base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    state = mavlink.MAV_STATE_ACTIVE if v.armed else mavlink.MAV_STATE_STANDBY
    if v.battery.fraction < v.params["BAT_CRIT_THR"]:
        state = mavlink.MAV_STATE_CRITICAL
    return c.mav.heartbeat_encode(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, base, v.mode.custom_mode, state
    )


def _sys_status(c: TelemetryContext[Px4Vehicle]):
    v = c.vehicle
    health = SENSORS
    if v.battery.fraction < v.params["BAT_CRIT_THR"]:
        health &= ~(mavlink.MAV_SYS_STATUS_PREARM_CHECK | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY)
    return telemetry.sys_status(c, SENSORS, health)


def _home_position(c: TelemetryContext[Px4Vehicle]):
    return telemetry.home_position(c, [1.0, 0.0, 0.0, 0.0])


def _autopilot_version(c: TelemetryContext[Px4Vehicle]):
    return telemetry.autopilot_version(c, CAPABILITIES, PX4_FLIGHT_SW_VERSION, 0x26AC, 0x0011)


BUILDERS: dict[int, Builder[Px4Vehicle]] = {
    **telemetry.BUILDERS,
    streams.HEARTBEAT: _heartbeat,
    streams.SYS_STATUS: _sys_status,
    streams.HOME_POSITION: _home_position,
    streams.AUTOPILOT_VERSION: _autopilot_version,
}
