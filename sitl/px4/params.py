"""PX4-named parameters (pure): the table MAVSDK reads and writes on a PX4 vehicle.

Names follow PX4 so that MAVSDK calls that read or write them (``set_takeoff_altitude``
writes MIS_TAKEOFF_ALT, ``set_return_to_launch_altitude`` writes RTL_RETURN_ALT) work
unchanged. Defaults are a stock multicopter's: the parameter's PARAM_DEFINE unless the
multicopter defaults override it (ROMFS/px4fmu_common/init.d/rc.mc_defaults: RTL_RETURN_ALT 30,
NAV_ACC_RAD 2; recorded from real SIH SITL: RTL_RETURN_ALT 30).

PX4 stores whatever a PARAM_SET sends, out of range, NaN or infinite, and echoes it
(``MavlinkParametersManager::handle_message`` in src/modules/mavlink/mavlink_parameters.cpp:
``param_set(param, &(set.param_value)); send_param(param);``, no range check). A module may
correct a value on its next parameter update: MulticopterPositionControl::parameters_update
(src/modules/mc_pos_control/MulticopterPositionControl.cpp) constrains MPC_XY_CRUISE to
MPC_XY_VEL_MAX, commits it and says "Cruise speed has been constrained by max speed" (recorded:
MPC_XY_CRUISE set to 1e6 is echoed 1e6 and reads back 12); see :func:`constrain`. The flight
code reads the values through :func:`usable`, so a NaN stored never becomes a NaN setpoint.
"""

from __future__ import annotations

import math

from sitl.config import VehicleConfig
from sitl.params import PARAM_TYPE_INT32, PARAM_TYPE_REAL32, Definitions, ParamTable

# name: (default, type, min, max)
DEFINITIONS: Definitions = {
    "MIS_TAKEOFF_ALT": (2.5, PARAM_TYPE_REAL32, 0.0, 500.0),  # m above home
    "MPC_XY_CRUISE": (5.0, PARAM_TYPE_REAL32, 0.5, 200.0),  # m/s horizontal cruise
    "MPC_XY_VEL_MAX": (12.0, PARAM_TYPE_REAL32, 0.5, 200.0),  # m/s horizontal cap
    "MPC_Z_VEL_MAX_UP": (3.0, PARAM_TYPE_REAL32, 0.1, 100.0),  # m/s climb
    "MPC_Z_VEL_MAX_DN": (1.5, PARAM_TYPE_REAL32, 0.1, 100.0),  # m/s descent
    "MPC_LAND_SPEED": (0.7, PARAM_TYPE_REAL32, 0.1, 100.0),  # m/s final descent
    "MPC_ACC_HOR": (3.0, PARAM_TYPE_REAL32, 0.1, 200.0),  # m/s^2
    "MPC_ACC_UP_MAX": (4.0, PARAM_TYPE_REAL32, 0.1, 200.0),  # m/s^2 vertical
    "RTL_RETURN_ALT": (30.0, PARAM_TYPE_REAL32, 0.0, 500.0),  # m above home (rc.mc_defaults; PARAM_DEFINE 60)
    "NAV_ACC_RAD": (2.0, PARAM_TYPE_REAL32, 0.05, 200.0),  # m acceptance radius
    "COM_DISARM_LAND": (2.0, PARAM_TYPE_REAL32, -1.0, 20.0),  # s; <0 never
    "COM_DISARM_PRFLT": (10.0, PARAM_TYPE_REAL32, -1.0, 100.0),  # s; <0 never
    "BAT_LOW_THR": (0.15, PARAM_TYPE_REAL32, 0.0, 0.5),
    "BAT_CRIT_THR": (0.07, PARAM_TYPE_REAL32, 0.0, 0.5),
    "BAT_EMERGEN_THR": (0.05, PARAM_TYPE_REAL32, 0.0, 0.5),
    # 0 warn only, 2 land at critical, 3 return at critical and land at emergency (PX4 default)
    "COM_LOW_BAT_ACT": (3, PARAM_TYPE_INT32, 0, 3),
    # s in Hold before a failsafe's RTL / Land (commander_params.c; FailsafeBase, failsafe/framework.cpp)
    "COM_FAIL_ACT_T": (5.0, PARAM_TYPE_REAL32, 0.0, 25.0),
    "MAV_SYS_ID": (1, PARAM_TYPE_INT32, 1, 250),
    "MAV_TYPE": (2, PARAM_TYPE_INT32, 0, 100),
    "SYS_AUTOSTART": (4001, PARAM_TYPE_INT32, 0, 9_999_999),
}

# src/modules/navigator/geofence_params.c at PX4 main of 2026-03-02 (02e73e3b6f): all five
# parameters it defines, with their stock defaults, types and documented ranges. Px4Vehicle
# enforces them with the uploaded fence (sitl/px4/vehicle.py, sitl/fence_check.py).
GEOFENCE_DEFINITIONS: Definitions = {
    # 0 none, 1 warning, 2 Hold, 3 Return, 4 terminate, 5 Land
    "GF_ACTION": (2, PARAM_TYPE_INT32, 0, 5),
    "GF_SOURCE": (0, PARAM_TYPE_INT32, 0, 1),  # 0 global position, 1 GPS
    "GF_MAX_HOR_DIST": (0.0, PARAM_TYPE_REAL32, 0.0, 10000.0),  # m from home; 0 disabled
    "GF_MAX_VER_DIST": (0.0, PARAM_TYPE_REAL32, 0.0, 10000.0),  # m above home; 0 disabled
    "GF_PREDICT": (0, PARAM_TYPE_INT32, 0, 1),  # boolean, experimental
}
DEFINITIONS.update(GEOFENCE_DEFINITIONS)

# PX4's battery simulator (battery_simulator_params.yaml): full-to-empty seconds and floor.
SIH_BATTERY_DEFINITIONS: Definitions = {
    "SIM_BAT_DRAIN": (60.0, PARAM_TYPE_REAL32, 1.0, 86400.0),
    "SIM_BAT_MIN_PCT": (50.0, PARAM_TYPE_REAL32, 0.0, 100.0),
}


def definitions_for(config: VehicleConfig) -> Definitions:
    if config.battery_model == "px4-sih":
        return {**DEFINITIONS, **SIH_BATTERY_DEFINITIONS}
    return DEFINITIONS


OPTION_PARAMS = {
    "cruise_speed": "MPC_XY_CRUISE", "climb_rate": "MPC_Z_VEL_MAX_UP", "descent_rate": "MPC_Z_VEL_MAX_DN",
    "land_speed": "MPC_LAND_SPEED", "accel": "MPC_ACC_HOR", "takeoff_alt": "MIS_TAKEOFF_ALT",
    "rtl_return_alt": "RTL_RETURN_ALT", "disarm_after_land_s": "COM_DISARM_LAND",
}


def from_config(config: VehicleConfig) -> dict[str, float]:
    """The parameter values a config asks for (its own extra_params last, so they win)."""
    values = config.to_params(OPTION_PARAMS)
    if config.cruise_speed is not None:
        values["MPC_XY_VEL_MAX"] = max(12.0, config.cruise_speed)
    if config.accel is not None:
        values["MPC_ACC_UP_MAX"] = max(config.accel, 1.0)
    return {**values, **config.extra_params}


def new_table(config: VehicleConfig | None = None) -> ParamTable:
    config = config or VehicleConfig()
    return ParamTable(definitions_for(config), from_config(config), store_any=True)


# Parameters for which 0 is a meaningful value (the others must be > 0 to be flown).
_ZERO_ALLOWED = {"RTL_RETURN_ALT", "MIS_TAKEOFF_ALT"}


def usable(name: str, value: float) -> float:
    """``value`` as the simulator flies it: the stock default when it is not finite or not
    positive (PX4 would hand a NaN or negative speed to its controllers), capped at the
    documented maximum."""
    default, _, _, maximum = DEFINITIONS[name]
    if not math.isfinite(value) or value < 0 or (value == 0 and name not in _ZERO_ALLOWED):
        return float(default)
    return min(value, maximum)


def constrain(table: ParamTable) -> list[str]:
    """What PX4's modules correct on their next parameter update; the STATUSTEXTs they send
    (MAV_SEVERITY_CRITICAL). MulticopterPositionControl::parameters_update:
    ``if (MPC_XY_CRUISE > MPC_XY_VEL_MAX) MPC_XY_CRUISE = MPC_XY_VEL_MAX`` (NaN compares false
    and stays)."""
    if table["MPC_XY_CRUISE"] > table["MPC_XY_VEL_MAX"]:
        table.set("MPC_XY_CRUISE", table["MPC_XY_VEL_MAX"])
        return ["Cruise speed has been constrained by max speed"]
    return []
