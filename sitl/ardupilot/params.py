"""ArduCopter 4.7 parameter names, types and units (pure).

4.7 moved Copter to SI units and new names: RTL_ALT (cm) -> RTL_ALT_M (m), RTL_SPEED ->
RTL_SPEED_MS, LAND_SPEED -> LAND_SPD_MS, LAND_ALT_LOW -> LAND_ALT_LOW_M, ... (ArduPilot PR
#31970), WPNAV_SPEED (cm/s) -> WP_SPD (m/s), WPNAV_ACCEL -> WP_ACC, ... (PR #32147),
SYSID_THISMAV -> MAV_SYSID and the per-link stream rates SRn_* -> MAVn_* (libraries/GCS_MAVLink/
GCS.cpp ``GCS::var_info``: group "MAV", link n = 1..; GCS_MAVLink_Parameters.cpp for the
stream names and Copter's defaults of 0). MAVSDK 4.1 follows 4.7: its
``set_return_to_launch_altitude`` writes RTL_ALT_M. Defaults are the firmware's (ArduCopter/
config.h, AC_WPNav.cpp, AP_BattMonitor_Params.cpp).

PARAM_SET stores any finite value (``AP_Param::set_float`` has no range check), so the table
does not enforce ranges; the vehicle clamps what would break the physics (a speed of 0).
Integer parameters travel as a C cast to float (no MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE).
"""

from __future__ import annotations

import math

from sitl.config import VehicleConfig
from sitl.params import PARAM_TYPE_INT8, PARAM_TYPE_INT16, PARAM_TYPE_INT32, PARAM_TYPE_REAL32, Definitions, ParamTable

STREAM_PARAMS = ("RAW_SENS", "EXT_STAT", "RC_CHAN", "RAW_CTRL", "POSITION", "EXTRA1", "EXTRA2", "EXTRA3", "PARAMS",
                 "ADSB")
LINK_PREFIX = "MAV1_"  # the simulator serves one link per vehicle: SITL's SERIAL0, MAVLink channel 0

# name: (default, type, documented min, documented max)
DEFINITIONS: Definitions = {
    "MAV_SYSID": (1, PARAM_TYPE_INT16, 1, 255),
    "MAV_GCS_SYSID": (255, PARAM_TYPE_INT16, 1, 255),
    **{LINK_PREFIX + s: (0, PARAM_TYPE_INT16, 0, 50) for s in STREAM_PARAMS},  # Hz; Copter default 0
    "RTL_ALT_M": (15.0, PARAM_TYPE_REAL32, 0.3, 3000.0),  # m above home, floor RTL_ALT_MIN 0.3
    "RTL_ALT_FINAL_M": (0.0, PARAM_TYPE_REAL32, 0.0, 10.0),  # 0: land
    "RTL_CLIMB_MIN_M": (0.0, PARAM_TYPE_REAL32, 0.0, 30.0),
    "RTL_SPEED_MS": (0.0, PARAM_TYPE_REAL32, 0.0, 20.0),  # 0: WP_SPD
    "RTL_CONE_SLOPE": (3.0, PARAM_TYPE_REAL32, 0.5, 10.0),
    "RTL_LOIT_TIME": (5000, PARAM_TYPE_INT32, 0, 60000),  # ms above home before descending
    "LAND_SPD_MS": (0.5, PARAM_TYPE_REAL32, 0.3, 2.0),  # final stage
    "LAND_SPD_HIGH_MS": (0.0, PARAM_TYPE_REAL32, 0.0, 5.0),  # 0: WP_SPD_DN
    "LAND_ALT_LOW_M": (10.0, PARAM_TYPE_REAL32, 1.0, 100.0),
    "WP_SPD": (10.0, PARAM_TYPE_REAL32, 0.1, 20.0),
    "WP_SPD_UP": (2.5, PARAM_TYPE_REAL32, 0.1, 10.0),
    "WP_SPD_DN": (1.5, PARAM_TYPE_REAL32, 0.1, 5.0),
    "WP_ACC": (2.5, PARAM_TYPE_REAL32, 0.5, 5.0),
    "WP_ACC_Z": (1.0, PARAM_TYPE_REAL32, 0.5, 5.0),
    "WP_RADIUS_M": (2.0, PARAM_TYPE_REAL32, 0.05, 10.0),
    "DISARM_DELAY": (10, PARAM_TYPE_INT8, 0, 127),  # s on the ground before auto-disarm; 0 never
    "BATT_CAPACITY": (5000, PARAM_TYPE_INT32, 0, 1_000_000),  # mAh
    "BATT_LOW_VOLT": (10.5, PARAM_TYPE_REAL32, 0.0, 100.0),
    "BATT_CRT_VOLT": (0.0, PARAM_TYPE_REAL32, 0.0, 100.0),
    "BATT_LOW_MAH": (0.0, PARAM_TYPE_REAL32, 0.0, 1_000_000.0),  # remaining mAh
    "BATT_CRT_MAH": (0.0, PARAM_TYPE_REAL32, 0.0, 1_000_000.0),
    "BATT_LOW_TIMER": (10, PARAM_TYPE_INT8, 0, 120),  # s below a voltage before it counts
    # 0 none, 1 Land, 2 RTL, 3 SmartRTL or RTL, 4 SmartRTL or Land, 5 Terminate, 6 DO_LAND_START or RTL, 7 Brake or Land
    "BATT_FS_LOW_ACT": (0, PARAM_TYPE_INT8, 0, 7),
    "BATT_FS_CRT_ACT": (0, PARAM_TYPE_INT8, 0, 7),
}

# libraries/AC_Fence/AC_Fence.cpp ``AC_Fence::var_info`` at 4.7-dev (90700977c5), as a Copter
# build shows them (group "FENCE_", ArduCopter/Parameters.cpp). RET_RALLY and RET_ALT are
# AP_GROUPINFO_FRAME(..., AP_PARAM_FRAME_PLANE): hidden on a Copter (AP_Param::check_frame_type),
# so they do not exist here. FENCE_TOTAL still exists (the legacy FENCE_POINT protocol's count).
FENCE_DEFINITIONS: Definitions = {
    "FENCE_ENABLE": (0, PARAM_TYPE_INT8, 0, 1),
    # bitmask 1 max altitude, 2 circle around home, 4 inclusion/exclusion polygons and circles, 8 min altitude;
    # AC_FENCE_TYPE_DEFAULT for Copter: ALT_MAX | CIRCLE | POLYGON
    "FENCE_TYPE": (7, PARAM_TYPE_INT8, 0, 15),
    # 0 report only, 1 RTL or Land (Action::RTL_AND_LAND, default), 2 always Land, 3 SmartRTL or RTL or Land,
    # 4 Brake or Land, 5 SmartRTL or Land (AP_Enum<Action>: an int8)
    "FENCE_ACTION": (1, PARAM_TYPE_INT8, 0, 5),
    "FENCE_ALT_MAX": (100.0, PARAM_TYPE_REAL32, 10.0, 1000.0),  # m
    "FENCE_RADIUS": (300.0, PARAM_TYPE_REAL32, 30.0, 10000.0),  # m, circle around home
    "FENCE_MARGIN": (2.0, PARAM_TYPE_REAL32, 1.0, 10.0),  # m
    "FENCE_TOTAL": (0, PARAM_TYPE_INT8, 1, 20),
    "FENCE_ALT_MIN": (-10.0, PARAM_TYPE_REAL32, -100.0, 100.0),  # m
    "FENCE_AUTOENABLE": (0, PARAM_TYPE_INT8, 0, 3),  # AutoEnable::ALWAYS_DISABLED
    "FENCE_OPTIONS": (0, PARAM_TYPE_INT16, 0, 7),  # bitmask; AC_FENCE_OPTIONS_DEFAULT 0 outside Plane
    "FENCE_NTF_FREQ": (1.0, PARAM_TYPE_REAL32, 0.0, 10.0),  # Hz
}

# libraries/AP_Rally/AP_Rally.cpp (Copter defaults); RALLY_TOTAL follows the rally upload.
RALLY_DEFINITIONS: Definitions = {
    "RALLY_TOTAL": (0, PARAM_TYPE_INT8, 0, 255),
    "RALLY_LIMIT_KM": (0.3, PARAM_TYPE_REAL32, 0.0, 10000.0),
    "RALLY_INCL_HOME": (1, PARAM_TYPE_INT8, 0, 1),
}
DEFINITIONS.update(FENCE_DEFINITIONS)
DEFINITIONS.update(RALLY_DEFINITIONS)


OPTION_PARAMS = {
    "cruise_speed": "WP_SPD", "climb_rate": "WP_SPD_UP", "descent_rate": "WP_SPD_DN",
    "land_speed": "LAND_SPD_MS", "accel": "WP_ACC", "rtl_return_alt": "RTL_ALT_M",
}  # takeoff_alt travels with each NAV_TAKEOFF; touchdown disarms at once (no COM_DISARM_LAND)


def from_config(config: VehicleConfig) -> dict[str, float]:
    """The parameter values a config asks for (its own extra_params last, so they win)."""
    values = config.to_params(OPTION_PARAMS)
    if config.accel is not None:
        values["WP_ACC_Z"] = max(config.accel, 1.0)
    values["BATT_CAPACITY"] = config.battery.capacity_mah
    return {**values, **config.extra_params}


def new_table(config: VehicleConfig | None = None) -> ParamTable:
    config = config or VehicleConfig(autopilot="ardupilot")
    return ParamTable(DEFINITIONS, from_config(config), enforce_range=False)


def positive(value: float, fallback: float) -> float:
    """What the flight code does with a non-positive speed or acceleration: its default."""
    return value if math.isfinite(value) and value > 0 else fallback
