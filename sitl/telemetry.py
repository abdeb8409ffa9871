"""Vehicle state -> pymavlink message objects (the outgoing half of the MAVLink adapter).

The builders every personality shares; each personality adds its own HEARTBEAT, SYS_STATUS,
HOME_POSITION and AUTOPILOT_VERSION (:mod:`sitl.px4.telemetry`, :mod:`sitl.ardupilot.telemetry`).
What MAVSDK reads: health from SYS_STATUS sensor bits (PREARM_CHECK healthy = armable, GPS
healthy = global position ok), position from GLOBAL_POSITION_INT, in-air from
EXTENDED_SYS_STATE, battery from SYS_STATUS and BATTERY_STATUS, home from HOME_POSITION.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Generic, TypeVar

from pymavlink.dialects.v20 import common as mavlink

from sitl import streams
from sitl.multicopter import Multicopter
from sitl.scenario import Scenario

# The vehicle a context carries: a personality's builders read its own vehicle class's state
# (covariant: a builder of any Multicopter also builds from an ArduCopter's context).
VehicleT_co = TypeVar("VehicleT_co", bound=Multicopter, covariant=True)

UINT16_MAX = 65535


def clamp(value: float, low: int, high: int) -> int:
    """Fit a value into a MAVLink integer field (a huge drain multiplier must not overflow)."""
    if value != value:  # NaN
        return low
    return int(max(low, min(high, value)))


class TelemetryContext(Generic[VehicleT_co]):
    """What a message builder needs besides the vehicle."""

    def __init__(self, mav: mavlink.MAVLink, vehicle: VehicleT_co, boot_time: float, scenario: Scenario,
                 builders: dict[int, Builder[VehicleT_co]]) -> None:
        self.mav = mav
        self.vehicle = vehicle
        self.builders = builders
        self.boot_time = boot_time
        self.scenario = scenario
        self.now = boot_time
        self.wall_time = 0.0

    @property
    def time_boot_ms(self) -> int:
        return int((self.now - self.boot_time) * 1000) & 0xFFFFFFFF


# A message builder: None when the message is not sent now (ArduPilot's HOME_POSITION before home).
Builder = Callable[[TelemetryContext[VehicleT_co]], "mavlink.MAVLink_message | None"]


def battery_current_ca(c: TelemetryContext[Multicopter]) -> int:
    """Battery current in cA for SYS_STATUS / BATTERY_STATUS; -1 when the pack has no sensor."""
    b = c.vehicle.battery
    if not b.measures_current:
        return -1
    return clamp(b.current_a * b.drain_multiplier * 100, 0, 32767)


def sys_status(c: TelemetryContext[Multicopter], sensors: int, health: int):
    """SYS_STATUS with the battery fields every personality fills the same way."""
    b = c.vehicle.battery
    return c.mav.sys_status_encode(
        sensors, sensors, health, 200,
        clamp(b.voltage_v * 1000, 0, 65534), battery_current_ca(c), clamp(round(b.percent), 0, 100),
        0, 0, 0, 0, 0, 0,
    )


def home_position(c: TelemetryContext[Multicopter], q: list[float]):
    h = c.vehicle.home
    return c.mav.home_position_encode(
        int(round(h.lat * 1e7)), int(round(h.lon * 1e7)), int(round(h.alt * 1000)),
        0.0, 0.0, 0.0, q, 0.0, 0.0, 0.0, int(c.wall_time * 1e6),
    )


def autopilot_version(c: TelemetryContext[Multicopter], capabilities: int, sw_version: int, vendor: int, product: int):
    uid = (product << 16) + c.vehicle.system_id
    return c.mav.autopilot_version_encode(capabilities, sw_version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                          vendor, product, uid)


def _global_position_int(c: TelemetryContext[Multicopter]):
    v = c.vehicle
    if not v.reports_position:  # no fix yet: ArduPilot sends its zero-initialised location
        return c.mav.global_position_int_encode(c.time_boot_ms, 0, 0, 0, 0, 0, 0, 0, 65535)
    p = v.position
    hdg = int(math.degrees(v.yaw_rad) % 360.0 * 100) % 36000
    return c.mav.global_position_int_encode(
        c.time_boot_ms, int(round(p.lat * 1e7)), int(round(p.lon * 1e7)), int(round(p.alt * 1000)),
        int(round(v.relative_alt * 1000)),
        int(round(v.v_north * 100)), int(round(v.v_east * 100)), int(round(-v.v_up * 100)), hdg,
    )


def _gps_raw_int(c: TelemetryContext[Multicopter]):
    v = c.vehicle
    if v.gps_fix_type < mavlink.GPS_FIX_TYPE_3D_FIX:
        return c.mav.gps_raw_int_encode(int(c.wall_time * 1e6), v.gps_fix_type, 0, 0, 0, 9999, 9999, 0, 0, 0)
    p = v.position
    cog = int(math.degrees(math.atan2(v.v_east, v.v_north)) % 360.0 * 100) % 36000
    return c.mav.gps_raw_int_encode(
        int(c.wall_time * 1e6), v.gps_fix_type, int(round(p.lat * 1e7)), int(round(p.lon * 1e7)),
        int(round(p.alt * 1000)), 70, 90, int(v.horizontal_speed * 100), cog, 14,
    )


def _attitude(c: TelemetryContext[Multicopter]):
    v = c.vehicle
    yaw = math.atan2(math.sin(v.yaw_rad), math.cos(v.yaw_rad))
    return c.mav.attitude_encode(c.time_boot_ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.0)


def _local_position_ned(c: TelemetryContext[Multicopter]):
    v = c.vehicle
    return c.mav.local_position_ned_encode(
        c.time_boot_ms, v.north - v.home_enu[1], v.east - v.home_enu[0], -(v.up - v.home_enu[2]),
        v.v_north, v.v_east, -v.v_up,
    )


def _vfr_hud(c: TelemetryContext[Multicopter]):
    v = c.vehicle
    hdg = int(math.degrees(v.yaw_rad) % 360.0)
    throttle = 50 if v.in_air else 0
    return c.mav.vfr_hud_encode(v.horizontal_speed, v.horizontal_speed, hdg, throttle, v.position.alt, v.v_up)


def _battery_status(c: TelemetryContext[Multicopter]):
    b = c.vehicle.battery
    cell_mv = clamp(b.voltage_v / 4 * 1000, 0, 65534)
    voltages = [cell_mv] * 4 + [UINT16_MAX] * 6
    consumed = clamp(b.consumed_mah, 0, 2**31 - 1) if b.measures_current else -1
    return c.mav.battery_status_encode(
        0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 32767, voltages,
        battery_current_ca(c), consumed, -1, clamp(round(b.percent), 0, 100),
    )


def _extended_sys_state(c: TelemetryContext[Multicopter]):
    return c.mav.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED, int(c.vehicle.landed_state))


def _named_value_float(c: TelemetryContext[Multicopter]):
    v = c.vehicle
    value = c.scenario.sample(v.east, v.north)
    return c.mav.named_value_float_encode(c.time_boot_ms, c.scenario.sensor.name.encode("ascii"), value)


def statustext(c: TelemetryContext[Multicopter], severity: int, text: str):
    return c.mav.statustext_encode(severity, text.encode("ascii", errors="replace")[:50])


BUILDERS: dict[int, Builder[Multicopter]] = {
    streams.GPS_RAW_INT: _gps_raw_int,
    streams.ATTITUDE: _attitude,
    streams.LOCAL_POSITION_NED: _local_position_ned,
    streams.GLOBAL_POSITION_INT: _global_position_int,
    streams.VFR_HUD: _vfr_hud,
    streams.BATTERY_STATUS: _battery_status,
    streams.EXTENDED_SYS_STATE: _extended_sys_state,
    streams.NAMED_VALUE_FLOAT: _named_value_float,
}


def build(message_id: int, context: TelemetryContext[Multicopter]) -> mavlink.MAVLink_message | None:
    builder = context.builders.get(message_id)
    return builder(context) if builder else None
