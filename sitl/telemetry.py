"""Vehicle state -> pymavlink message objects (the outgoing half of the MAVLink adapter).

Field choices follow what PX4 sends and what MAVSDK reads: health from SYS_STATUS sensor
bits (PREARM_CHECK healthy = armable), position from GLOBAL_POSITION_INT, in-air from
EXTENDED_SYS_STATE, battery from SYS_STATUS and BATTERY_STATUS, home from HOME_POSITION.
"""

from __future__ import annotations

import math
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from sitl import streams
from sitl.scenario import Scenario
from sitl.vehicle import Vehicle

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
UINT16_MAX = 65535


def _clamp(value: float, low: int, high: int) -> int:
    """Fit a value into a MAVLink integer field (a huge drain multiplier must not overflow)."""
    if value != value:  # NaN
        return low
    return int(max(low, min(high, value)))


class TelemetryContext:
    """What a message builder needs besides the vehicle."""

    def __init__(self, mav: mavlink.MAVLink, vehicle: Vehicle, boot_time: float, scenario: Scenario) -> None:
        self.mav = mav
        self.vehicle = vehicle
        self.boot_time = boot_time
        self.scenario = scenario
        self.now = boot_time
        self.wall_time = 0.0

    @property
    def time_boot_ms(self) -> int:
        return int((self.now - self.boot_time) * 1000) & 0xFFFFFFFF


def _heartbeat(c: TelemetryContext):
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


def _sys_status(c: TelemetryContext):
    v = c.vehicle
    health = SENSORS
    if v.battery.fraction < v.params["BAT_CRIT_THR"]:
        health &= ~(mavlink.MAV_SYS_STATUS_PREARM_CHECK | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY)
    b = v.battery
    return c.mav.sys_status_encode(
        SENSORS, SENSORS, health, 200,
        _clamp(b.voltage_v * 1000, 0, 65534), _clamp(b.current_a * b.drain_multiplier * 100, 0, 32767),
        _clamp(round(b.percent), 0, 100),
        0, 0, 0, 0, 0, 0,
    )


def _global_position_int(c: TelemetryContext):
    v = c.vehicle
    p = v.position
    hdg = int(math.degrees(v.yaw_rad) % 360.0 * 100) % 36000
    return c.mav.global_position_int_encode(
        c.time_boot_ms, int(round(p.lat * 1e7)), int(round(p.lon * 1e7)), int(round(p.alt * 1000)),
        int(round(v.relative_alt * 1000)),
        int(round(v.v_north * 100)), int(round(v.v_east * 100)), int(round(-v.v_up * 100)), hdg,
    )


def _gps_raw_int(c: TelemetryContext):
    v = c.vehicle
    p = v.position
    cog = int(math.degrees(math.atan2(v.v_east, v.v_north)) % 360.0 * 100) % 36000
    return c.mav.gps_raw_int_encode(
        int(c.wall_time * 1e6), mavlink.GPS_FIX_TYPE_3D_FIX, int(round(p.lat * 1e7)), int(round(p.lon * 1e7)),
        int(round(p.alt * 1000)), 70, 90, int(v.horizontal_speed * 100), cog, 14,
    )


def _attitude(c: TelemetryContext):
    v = c.vehicle
    yaw = math.atan2(math.sin(v.yaw_rad), math.cos(v.yaw_rad))
    return c.mav.attitude_encode(c.time_boot_ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.0)


def _local_position_ned(c: TelemetryContext):
    v = c.vehicle
    return c.mav.local_position_ned_encode(
        c.time_boot_ms, v.north - v.home_enu[1], v.east - v.home_enu[0], -(v.up - v.home_enu[2]),
        v.v_north, v.v_east, -v.v_up,
    )


def _vfr_hud(c: TelemetryContext):
    v = c.vehicle
    hdg = int(math.degrees(v.yaw_rad) % 360.0)
    throttle = 50 if v.in_air else 0
    return c.mav.vfr_hud_encode(v.horizontal_speed, v.horizontal_speed, hdg, throttle, v.position.alt, v.v_up)


def _battery_status(c: TelemetryContext):
    b = c.vehicle.battery
    cell_mv = _clamp(b.voltage_v / 4 * 1000, 0, 65534)
    voltages = [cell_mv] * 4 + [UINT16_MAX] * 6
    return c.mav.battery_status_encode(
        0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 32767, voltages,
        _clamp(b.current_a * b.drain_multiplier * 100, 0, 32767), _clamp(b.consumed_mah, 0, 2**31 - 1), -1,
        _clamp(round(b.percent), 0, 100),
    )


def _home_position(c: TelemetryContext):
    v = c.vehicle
    h = v.home
    return c.mav.home_position_encode(
        int(round(h.lat * 1e7)), int(round(h.lon * 1e7)), int(round(h.alt * 1000)),
        0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, int(c.wall_time * 1e6),
    )


def _extended_sys_state(c: TelemetryContext):
    return c.mav.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED, int(c.vehicle.landed_state))


def _autopilot_version(c: TelemetryContext):
    sysid = c.vehicle.system_id
    return c.mav.autopilot_version_encode(
        CAPABILITIES, PX4_FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x0011, 0x5357_0000 + sysid,
    )


def _named_value_float(c: TelemetryContext):
    v = c.vehicle
    value = c.scenario.sample(v.east, v.north)
    return c.mav.named_value_float_encode(c.time_boot_ms, c.scenario.sensor.name.encode("ascii"), value)


BUILDERS: dict[int, Callable[[TelemetryContext], mavlink.MAVLink_message]] = {
    streams.HEARTBEAT: _heartbeat,
    streams.SYS_STATUS: _sys_status,
    streams.GPS_RAW_INT: _gps_raw_int,
    streams.ATTITUDE: _attitude,
    streams.LOCAL_POSITION_NED: _local_position_ned,
    streams.GLOBAL_POSITION_INT: _global_position_int,
    streams.VFR_HUD: _vfr_hud,
    streams.BATTERY_STATUS: _battery_status,
    streams.AUTOPILOT_VERSION: _autopilot_version,
    streams.HOME_POSITION: _home_position,
    streams.EXTENDED_SYS_STATE: _extended_sys_state,
    streams.NAMED_VALUE_FLOAT: _named_value_float,
}


def build(message_id: int, context: TelemetryContext) -> mavlink.MAVLink_message | None:
    builder = BUILDERS.get(message_id)
    return builder(context) if builder else None
