"""A typed parameter table (pure): names, MAVLink types, defaults, and each autopilot's set rules.

Each personality hands in its own definitions (PX4 names in :mod:`sitl.px4.params`, ArduCopter
4.7 names in :mod:`sitl.ardupilot.params`). The vehicle reads its limits from here on every
step, so a PARAM_SET changes behaviour at once. The autopilots differ in what a PARAM_SET
may store: PX4 stores whatever it is sent, NaN and infinities included (``store_any``:
MavlinkParametersManager::handle_message PARAM_SET calls ``param_set`` with the raw value and
echoes it, no range check; recorded from real SITL: MPC_XY_CRUISE NaN, inf and 1e6 echoed as
sent), ArduPilot stores any finite value (``AP_Param::set_float`` has no range check; the
documented ranges are advice) and casts it to the parameter's integer width. ``enforce_range``
(refuse a value outside the documented range) is what the command line checks ``--param`` by.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

PARAM_TYPE_INT8 = 2  # MAV_PARAM_TYPE_INT8
PARAM_TYPE_INT16 = 4  # MAV_PARAM_TYPE_INT16
PARAM_TYPE_INT32 = 6  # MAV_PARAM_TYPE_INT32
PARAM_TYPE_REAL32 = 9  # MAV_PARAM_TYPE_REAL32
INTEGER_RANGES = {
    PARAM_TYPE_INT8: (-(2**7), 2**7 - 1),
    PARAM_TYPE_INT16: (-(2**15), 2**15 - 1),
    PARAM_TYPE_INT32: (-(2**31), 2**31 - 1),
}

# name -> (default, MAV_PARAM_TYPE, documented minimum, documented maximum)
Definitions = dict[str, tuple[float, int, float, float]]


@dataclass
class Param:
    name: str
    value: float
    param_type: int
    minimum: float
    maximum: float

    @property
    def is_integer(self) -> bool:
        return self.param_type in INTEGER_RANGES


class ParamTable:
    """Ordered, typed parameters; :meth:`set` applies the autopilot's own acceptance rule."""

    def __init__(self, definitions: Definitions, overrides: dict[str, float] | None = None,
                 enforce_range: bool = True, store_any: bool = False) -> None:
        self.enforce_range = enforce_range and not store_any
        self.store_any = store_any
        self._params: dict[str, Param] = {
            name: Param(name, float(d[0]), d[1], d[2], d[3]) for name, d in definitions.items()
        }
        self._names = list(self._params)
        self._index = {name: i for i, name in enumerate(self._names)}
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
        return list(self._names)

    def get(self, name: str) -> Param | None:
        return self._params.get(name)

    def index_of(self, name: str) -> int:
        return self._index[name]

    def by_index(self, index: int) -> Param | None:
        return self._params[self._names[index]] if 0 <= index < len(self._names) else None

    def in_range(self, name: str, value: float) -> bool:
        """Whether ``value`` is within the parameter's documented range."""
        p = self._params.get(name)
        return p is not None and p.minimum <= value <= p.maximum

    def set(self, name: str, value: float) -> bool:
        """Set a parameter; False (and no change) if unknown, or non-finite or out of range where
        the autopilot refuses it."""
        param = self._params.get(name)
        if param is None or isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        if not math.isfinite(value):
            if not (self.store_any and not param.is_integer):
                return False
            param.value = float(value)
            return True
        if self.enforce_range and not param.minimum <= value <= param.maximum:
            return False
        if param.is_integer:
            low, high = INTEGER_RANGES[param.param_type]
            # PX4 rounds an integer it accepted; ArduPilot's float -> intN cast truncates toward zero.
            if self.enforce_range or self.store_any:
                value = float(max(low, min(high, round(value))))
            else:  # AP_Param::set_float: + 0.01 (away from zero), constrain, then the C cast
                value = float(max(low, min(high, math.trunc(value + math.copysign(0.01, value)))))
        param.value = float(value)
        return True
