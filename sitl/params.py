"""The simulator's small PX4-named parameter table (pure, no I/O).

Names follow PX4 so that MAVSDK calls that read or write them (``set_takeoff_altitude`` writes
MIS_TAKEOFF_ALT, ``get_return_to_launch_altitude`` reads RTL_RETURN_ALT) work unchanged. The
vehicle reads its limits from here on every step, so a PARAM_SET changes behaviour at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

PARAM_TYPE_INT32 = 6  # MAV_PARAM_TYPE_INT32
PARAM_TYPE_REAL32 = 9  # MAV_PARAM_TYPE_REAL32


@dataclass
class Param:
    name: str
    value: float
    param_type: int
    minimum: float
    maximum: float


# name: (default, type, min, max, meaning)
_DEFAULTS: dict[str, tuple[float, int, float, float]] = {
    "MIS_TAKEOFF_ALT": (2.5, PARAM_TYPE_REAL32, 0.0, 500.0),  # m above home
    "MPC_XY_CRUISE": (5.0, PARAM_TYPE_REAL32, 0.5, 200.0),  # m/s horizontal cruise
    "MPC_XY_VEL_MAX": (12.0, PARAM_TYPE_REAL32, 0.5, 200.0),  # m/s horizontal cap
    "MPC_Z_VEL_MAX_UP": (3.0, PARAM_TYPE_REAL32, 0.1, 100.0),  # m/s climb
    "MPC_Z_VEL_MAX_DN": (1.5, PARAM_TYPE_REAL32, 0.1, 100.0),  # m/s descent
    "MPC_LAND_SPEED": (0.7, PARAM_TYPE_REAL32, 0.1, 100.0),  # m/s final descent
    "MPC_ACC_HOR": (3.0, PARAM_TYPE_REAL32, 0.1, 200.0),  # m/s^2
    "MPC_ACC_UP_MAX": (4.0, PARAM_TYPE_REAL32, 0.1, 200.0),  # m/s^2 vertical
    "RTL_RETURN_ALT": (60.0, PARAM_TYPE_REAL32, 0.0, 500.0),  # m above home
    "NAV_ACC_RAD": (2.0, PARAM_TYPE_REAL32, 0.05, 200.0),  # m acceptance radius
    "COM_DISARM_LAND": (2.0, PARAM_TYPE_REAL32, -1.0, 20.0),  # s; <0 never
    "COM_DISARM_PRFLT": (10.0, PARAM_TYPE_REAL32, -1.0, 100.0),  # s; <0 never
    "BAT_LOW_THR": (0.15, PARAM_TYPE_REAL32, 0.0, 0.5),
    "BAT_CRIT_THR": (0.07, PARAM_TYPE_REAL32, 0.0, 0.5),
    "BAT_EMERGEN_THR": (0.05, PARAM_TYPE_REAL32, 0.0, 0.5),
    # 0 warn only, 2 land at critical, 3 return at critical and land at emergency (PX4 default)
    "COM_LOW_BAT_ACT": (3, PARAM_TYPE_INT32, 0, 3),
    "MAV_SYS_ID": (1, PARAM_TYPE_INT32, 1, 250),
    "MAV_TYPE": (2, PARAM_TYPE_INT32, 0, 100),
    "SYS_AUTOSTART": (4001, PARAM_TYPE_INT32, 0, 9_999_999),
}


class ParamTable:
    """Ordered, typed parameters with range checks (PARAM_SET outside the range is refused)."""

    def __init__(self, overrides: dict[str, float] | None = None) -> None:
        self._params: dict[str, Param] = {
            name: Param(name, float(d[0]), d[1], d[2], d[3]) for name, d in _DEFAULTS.items()
        }
        for name, value in (overrides or {}).items():
            if not self.set(name, value):
                raise ValueError(f"parameter {name}={value!r} is unknown or out of range")

    def __getitem__(self, name: str) -> float:
        return self._params[name].value

    def __contains__(self, name: object) -> bool:
        return name in self._params

    def __len__(self) -> int:
        return len(self._params)

    def names(self) -> list[str]:
        return list(self._params)

    def get(self, name: str) -> Param | None:
        return self._params.get(name)

    def index_of(self, name: str) -> int:
        return list(self._params).index(name)

    def by_index(self, index: int) -> Param | None:
        names = list(self._params)
        return self._params[names[index]] if 0 <= index < len(names) else None

    def set(self, name: str, value: float) -> bool:
        """Set a parameter; False (and no change) if unknown, non-finite or out of range."""
        param = self._params.get(name)
        if param is None or not isinstance(value, (int, float)) or not math.isfinite(value):
            return False
        if not param.minimum <= value <= param.maximum:
            return False
        param.value = float(round(value)) if param.param_type == PARAM_TYPE_INT32 else float(value)
        return True
