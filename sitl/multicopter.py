"""The simulated multicopter's body (pure: no sockets, no MAVLink, time passed in as dt).

What is the same whatever autopilot flies it: a point mass in the fleet's local ENU frame
(metres from the fleet home) with speed- and acceleration-limited motion
(:mod:`sitl.kinematics`), a battery, faults (a kill, a forced disarm in the air: it falls; a
gust the position controller cannot hold, :meth:`Multicopter.set_wind`), and an outbox of
STATUSTEXTs the MAVLink adapter sends. Each personality subclasses it with
its flight stack: modes, arming rules, where to fly next (:meth:`Multicopter._fly`) and what
happens by itself (:meth:`Multicopter._after_step`): :class:`sitl.px4.vehicle.Px4Vehicle`,
:class:`sitl.ardupilot.vehicle.ArduCopter`.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass

from sitl.battery import Battery, Px4SihBattery
from sitl.fence import Fence, RallyPoint
from sitl.geo import GeoPoint, LocalFrame
from sitl.kinematics import approach_1d, approach_2d
from sitl.params import ParamTable

GRAVITY = 9.81
MAX_WIND_M_S = 30.0  # the wind fault's bound on its horizontal speed
MAX_WIND_S = 120.0
FORCE_ARM_DISARM_MAGIC = 21196.0  # COMPONENT_ARM_DISARM param2: both PX4 and ArduPilot force with it


class Result(enum.IntEnum):
    """Outcome of a request; values equal MAV_RESULT so the adapter passes them through."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    COMMAND_INT_ONLY = 8
    COMMAND_UNSUPPORTED_MAV_FRAME = 9


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE values."""

    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class Severity(enum.IntEnum):
    """MAV_SEVERITY values used in STATUSTEXT."""

    CRITICAL = 2
    WARNING = 4
    NOTICE = 5
    INFO = 6


@dataclass(frozen=True)
class Limits:
    """How fast the flight controller may move the vehicle right now (m/s, m/s^2)."""

    cruise: float
    up: float
    down: float
    accel_h: float
    accel_v: float


class Multicopter:
    """Body, battery and faults; subclasses add the autopilot. Positions are ENU metres."""

    mode: enum.Enum  # each personality's own mode enum; truth records use mode.name

    def __init__(self, system_id: int, frame: LocalFrame, params: ParamTable, battery: Battery | Px4SihBattery,
                 start_east: float = 0.0, start_north: float = 0.0) -> None:
        self.system_id = system_id
        self.frame = frame
        self.params = params
        self.battery = battery
        self.home_enu = (start_east, start_north, 0.0)
        self.east, self.north, self.up = start_east, start_north, 0.0
        self.v_east = self.v_north = self.v_up = 0.0
        self.yaw_rad = 0.0  # heading, 0 = north, clockwise positive (NED convention)
        self.armed = False
        self.in_air = False
        self.landed_state = LandedState.ON_GROUND
        self.killed = False
        self.time_s = 0.0
        self._target: tuple[float, float, float] | None = None  # ENU
        self._yaw_target: float | None = None
        self._falling = False
        self.statustexts: deque[tuple[int, str]] = deque(maxlen=64)
        self.console_lines: deque[str] = deque(maxlen=64)  # what the autopilot's console prints
        self.pending_broadcasts: set[int] = set()  # message ids the adapter sends to every link now
        # What the mission protocol accepted as MAV_MISSION_TYPE_FENCE / _RALLY (sitl.fence); each
        # personality enforces the fence its own way (sitl.fence_check).
        self.fence = Fence()
        self.rally_points: tuple[RallyPoint, ...] = ()
        self.wind_east = self.wind_north = 0.0  # m/s of displacement the controller cannot hold
        self.wind_left_s = 0.0

    # ----- derived state -------------------------------------------------------------------

    # What the estimator reports; a personality with a boot timeline (ArduCopter) overrides these.
    @property
    def gps_fix_type(self) -> int:
        return 3  # GPS_FIX_TYPE_3D_FIX

    @property
    def reports_position(self) -> bool:
        return True

    @property
    def home_set(self) -> bool:
        return True

    @property
    def home(self) -> GeoPoint:
        return self.frame.to_geo(*self.home_enu)

    @property
    def position(self) -> GeoPoint:
        return self.frame.to_geo(self.east, self.north, self.up)

    @property
    def relative_alt(self) -> float:
        """Height above this vehicle's home, as both autopilots report in relative_alt."""
        return self.up - self.home_enu[2]

    @property
    def horizontal_speed(self) -> float:
        return math.hypot(self.v_east, self.v_north)

    @property
    def target(self) -> tuple[float, float, float] | None:
        return self._target

    @property
    def falling(self) -> bool:
        return self._falling

    @property
    def fence_breached(self) -> bool:
        """Whether the autopilot itself currently considers its geofence breached."""
        return False

    def store_fence(self, fence: Fence) -> None:
        """A completed fence upload: what the autopilot will check (PX4 drops some items, below)."""
        self.fence = fence

    def say(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (the adapter sends it to every link)."""
        self.statustexts.append((int(severity), text))

    def console(self, level: str, module: str, text: str) -> None:
        """Queue a console line, PX4's `PX4_ERR` style ("ERROR [mavlink] ..."): printed by the
        simulator process on stderr, never sent over MAVLink."""
        self.console_lines.append(f"{level} [{module}] {text}")

    # ----- faults and maintenance (control API) --------------------------------------------

    def kill(self) -> None:
        """The vehicle dies: motors stop, it falls, it never talks again (see the endpoint)."""
        self.killed = True
        self.armed = False
        self._target = None
        if self.in_air:
            self._falling = True

    def set_wind(self, east: float, north: float, seconds: float) -> None:
        """A gust the position controller cannot hold: while airborne the vehicle is displaced at
        (east, north) m/s on top of what it commands, for ``seconds``. Raises ValueError on
        values out of bounds (finite, speed <= 30 m/s, 0 < seconds <= 120)."""
        for name, value in (("east", east), ("north", north), ("seconds", seconds)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"'{name}' must be a finite number")
        if math.hypot(east, north) > MAX_WIND_M_S:
            raise ValueError(f"wind speed must be at most {MAX_WIND_M_S:g} m/s")
        if not 0.0 < seconds <= MAX_WIND_S:
            raise ValueError(f"'seconds' must be in (0, {MAX_WIND_S:g}]")
        self.wind_east, self.wind_north, self.wind_left_s = float(east), float(north), float(seconds)

    def swap_battery(self) -> bool:
        """Recharge to 100 %, allowed only landed and disarmed."""
        if self.in_air or self.armed:
            return False
        self.battery.recharge()
        return True

    # ----- the step --------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        """Advance the vehicle by ``dt`` seconds."""
        if dt <= 0:
            return
        dt = min(dt, 1.0)  # a stalled host loses time rather than teleporting the vehicle
        self.time_s += dt
        if self._falling:
            self._fall(dt)
        elif self.armed:
            self._fly(dt)
        self._blow(dt)
        self.battery.step(dt, self.armed, self.in_air, self.horizontal_speed, self.v_up)
        self._after_step(dt)

    def _blow(self, dt: float) -> None:
        """The wind fault: displace an airborne, powered vehicle; the gust ends after its time."""
        if self.wind_left_s <= 0:
            return
        blown = min(dt, self.wind_left_s)
        self.wind_left_s -= blown
        if self.in_air and self.armed and not self._falling:
            self.east += self.wind_east * blown
            self.north += self.wind_north * blown

    def _fly(self, dt: float) -> None:
        raise NotImplementedError

    def _after_step(self, dt: float) -> None:
        raise NotImplementedError

    def _landed_after_fall(self) -> None:
        """Hook: the body hit the ground after falling."""

    # ----- physics shared by every flight stack ----------------------------------------------

    def _move(self, target: tuple[float, float, float], limits: Limits, dt: float, lift_off: bool) -> None:
        """One step toward ``target``; ``lift_off`` lets a climb leave the ground."""
        if lift_off and not self.in_air and target[2] > self.up:
            self.in_air = True
        (self.east, self.north), (self.v_east, self.v_north) = approach_2d(
            (self.east, self.north), (self.v_east, self.v_north), target[:2], limits.cruise, limits.accel_h, dt
        )
        self.up, self.v_up = approach_1d(self.up, self.v_up, target[2], limits.up, limits.down, limits.accel_v, dt)
        if self.horizontal_speed > 0.3:
            self.yaw_rad = math.atan2(self.v_east, self.v_north)
        elif self._yaw_target is not None:
            self.yaw_rad = self._yaw_target

    def _stopping_point(self, accel: float) -> tuple[float, float, float]:
        """Where the vehicle comes to rest if it brakes now (a hold does not snap back)."""
        speed = self.horizontal_speed
        if speed < 1e-6:
            return (self.east, self.north, self.up)
        brake = speed / (2.0 * accel)
        return (self.east + self.v_east * brake, self.north + self.v_north * brake, self.up)

    @property
    def on_ground_level(self) -> bool:
        return self.up <= self.home_enu[2] + 0.01

    def _fall(self, dt: float) -> None:
        self.v_east *= max(0.0, 1.0 - 2.0 * dt)
        self.v_north *= max(0.0, 1.0 - 2.0 * dt)
        self.v_up -= GRAVITY * dt
        self.east += self.v_east * dt
        self.north += self.v_north * dt
        self.up += self.v_up * dt
        if self.up <= self.home_enu[2]:
            self.up = self.home_enu[2]
            self.v_east = self.v_north = self.v_up = 0.0
            self._falling = False
            self.in_air = False
            self.landed_state = LandedState.ON_GROUND
            self._landed_after_fall()

    def _touch_down(self) -> None:
        self.up = self.home_enu[2]
        self.v_east = self.v_north = self.v_up = 0.0
        self.in_air = False
        self._target = None
        self.landed_state = LandedState.ON_GROUND
