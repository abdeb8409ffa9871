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
does not enforce ranges; an integer is first constrained to its type's range (set_float:
``constrain_float(v, INT16_MIN, INT16_MAX)``, recorded from real SITL: LAND_SPEED set to 1e6
reads 32767) and NaN or infinity is ignored. The vehicle clamps what would break the physics
(a speed of 0). Integer parameters travel as a C cast to float (no
MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE).

``--ardupilot-params 4.7-dev-2025-05`` gives the names of a 4.7.0-dev build from before the SI
renames (recorded from real SITL, ArduPilot master 90700977c5 of 2025-05-02: RTL_ALT INT32 1500,
WPNAV_SPEED REAL32 1000, LAND_SPEED INT16 50, WPNAV_SPEED_UP REAL32 250, no RTL_ALT_M, WP_SPD or
LAND_SPD_MS): :data:`LEGACY`, in centimetres, with the types and defaults of ArduCopter/
Parameters.{h,cpp}, ArduCopter/config.h and libraries/AC_WPNav/AC_WPNav.cpp of that time (read
in a copy of ArduPilot master of 2025-10 that still has them). The flight code reads SI values
through :class:`SiView` either way, so both namings fly alike; MAVSDK's
``set_return_to_launch_altitude`` (RTL_ALT_M) then gets no answer, as on that build, and the
companion's fallback writes RTL_ALT in cm (swarmot/companion/autopilots.py).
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
    "BATT_CAPACITY": (3300, PARAM_TYPE_INT32, 0, 1_000_000),  # mAh (the pack's, see from_config)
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


# 4.7 SI name -> (pre-rename name, MAV_PARAM_TYPE, default, documented min, max in the old unit,
# old unit in SI units)
LEGACY: dict[str, tuple[str, int, float, float, float, float]] = {
    "RTL_ALT_M": ("RTL_ALT", PARAM_TYPE_INT32, 1500, 30, 300000, 0.01),  # AP_Int32 rtl_altitude, cm
    "RTL_ALT_FINAL_M": ("RTL_ALT_FINAL", PARAM_TYPE_INT16, 0, 0, 1000, 0.01),  # AP_Int16, cm
    "RTL_CLIMB_MIN_M": ("RTL_CLIMB_MIN", PARAM_TYPE_INT16, 0, 0, 3000, 0.01),  # AP_Int16, cm
    "RTL_SPEED_MS": ("RTL_SPEED", PARAM_TYPE_INT16, 0, 0, 2000, 0.01),  # AP_Int16 rtl_speed_cms, cm/s
    "LAND_SPD_MS": ("LAND_SPEED", PARAM_TYPE_INT16, 50, 30, 200, 0.01),  # AP_Int16 land_speed, cm/s
    "LAND_SPD_HIGH_MS": ("LAND_SPEED_HIGH", PARAM_TYPE_INT16, 0, 0, 500, 0.01),  # AP_Int16, cm/s
    "LAND_ALT_LOW_M": ("LAND_ALT_LOW", PARAM_TYPE_INT16, 1000, 100, 10000, 0.01),  # ParametersG2 AP_Int16, cm
    "WP_SPD": ("WPNAV_SPEED", PARAM_TYPE_REAL32, 1000.0, 10, 2000, 0.01),  # AC_WPNav AP_Float, cm/s
    "WP_SPD_UP": ("WPNAV_SPEED_UP", PARAM_TYPE_REAL32, 250.0, 10, 1000, 0.01),
    "WP_SPD_DN": ("WPNAV_SPEED_DN", PARAM_TYPE_REAL32, 150.0, 10, 500, 0.01),
    "WP_ACC": ("WPNAV_ACCEL", PARAM_TYPE_REAL32, 250.0, 50, 500, 0.01),  # cm/s^2
    "WP_ACC_Z": ("WPNAV_ACCEL_Z", PARAM_TYPE_REAL32, 100.0, 50, 500, 0.01),
    "WP_RADIUS_M": ("WPNAV_RADIUS", PARAM_TYPE_REAL32, 200.0, 5, 1000, 0.01),  # cm
}
LEGACY_NAMING = "4.7-dev-2025-05"


def definitions_for(config: VehicleConfig) -> Definitions:
    """The build's parameters, in the same order either way."""
    if config.ardupilot_params != LEGACY_NAMING:
        return DEFINITIONS
    out: Definitions = {}
    for name, definition in DEFINITIONS.items():
        if name in LEGACY:
            old, ptype, default, low, high, _ = LEGACY[name]
            out[old] = (default, ptype, low, high)
        else:
            out[name] = definition
    return out


class SiView:
    """Read a parameter by its 4.7 SI name whatever the build calls it (metres, m/s)."""

    def __init__(self, table: ParamTable) -> None:
        self.table = table

    def __getitem__(self, name: str) -> float:
        if name in self.table or name not in LEGACY:
            return self.table[name]
        old, *_, scale = LEGACY[name]
        return self.table[old] * scale


def name_in(table: ParamTable, si_name: str) -> str:
    """The name ``si_name`` has in this table (the pre-rename one on an old build)."""
    return si_name if si_name in table or si_name not in LEGACY else LEGACY[si_name][0]


OPTION_PARAMS = {
    "cruise_speed": "WP_SPD", "climb_rate": "WP_SPD_UP", "descent_rate": "WP_SPD_DN",
    "land_speed": "LAND_SPD_MS", "accel": "WP_ACC", "rtl_return_alt": "RTL_ALT_M",
}  # takeoff_alt travels with each NAV_TAKEOFF; touchdown disarms at once (no COM_DISARM_LAND)


STOCK_CAPACITY_MAH = 3300.0  # AP_BattMonitor_Params.cpp AP_BATT_MONITOR_BATTERY_CAPACITY (SITL's + frame keeps it)


def from_config(config: VehicleConfig) -> dict[str, float]:
    """The parameter values a config asks for, in the build's names and units (its own
    extra_params last, so they win)."""
    values = config.to_params(OPTION_PARAMS)
    if config.accel is not None:
        values["WP_ACC_Z"] = max(config.accel, 1.0)
    if config.ardupilot_params == LEGACY_NAMING:
        values = {LEGACY[k][0] if k in LEGACY else k: v / LEGACY[k][5] if k in LEGACY else v
                  for k, v in values.items()}
    values["BATT_CAPACITY"] = config.battery_for(STOCK_CAPACITY_MAH).capacity_mah
    return {**values, **config.extra_params}


def new_table(config: VehicleConfig | None = None) -> ParamTable:
    config = config or VehicleConfig(autopilot="ardupilot")
    return ParamTable(definitions_for(config), from_config(config), enforce_range=False)


def positive(value: float, fallback: float) -> float:
    """What the flight code does with a non-positive speed or acceleration: its default."""
    return value if math.isfinite(value) and value > 0 else fallback
