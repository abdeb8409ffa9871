"""The simulated multicopter (pure: no sockets, no MAVLink, time passed in as dt).

State is a point mass in the fleet's local ENU frame (metres from the fleet home), plus
PX4-like mode logic. The MAVLink endpoint is a thin adapter that turns commands into calls
on this class and this class's state into telemetry.

Rules follow PX4 where the companion depends on them:

- arm only on the ground (a vehicle falling after a forced disarm cannot re-arm);
- disarm refused in the air unless forced (PX4's 21196 magic number);
- take-off, reposition (goto) and RTL need an armed vehicle; goto and RTL need it airborne;
- after landing the vehicle disarms itself after COM_DISARM_LAND seconds, and an armed vehicle
  that never takes off disarms after COM_DISARM_PRFLT seconds;
- battery failsafe as PX4's COM_LOW_BAT_ACT (default 3): RTL once the charge falls below
  BAT_CRIT_THR, LAND below BAT_EMERGEN_THR, each once per crossing so the companion can still
  override; an empty battery always forces LAND.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from sitl.battery import Battery, BatteryConfig
from sitl.kinematics import approach_1d, approach_2d
from sitl.params import ParamTable
from sitl.px4_modes import FlightMode
from swarmot.geo import GeoPoint, LocalFrame

FORCE_MAGIC = 21196.0
GRAVITY = 9.81


class Result(enum.IntEnum):
    """Outcome of a request; values equal MAV_RESULT so the adapter passes them through."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE values."""

    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


@dataclass
class VehicleConfig:
    cruise_speed: float = 5.0
    climb_rate: float = 3.0
    descent_rate: float = 1.5
    land_speed: float = 0.7
    accel: float = 3.0
    takeoff_alt: float = 2.5
    rtl_return_alt: float = 60.0
    disarm_after_land_s: float = 2.0
    battery_start_pct: float = 100.0
    drain_multiplier: float = 1.0
    battery: BatteryConfig = field(default_factory=BatteryConfig)
    extra_params: dict[str, float] = field(default_factory=dict)  # any PX4-named override

    def to_params(self) -> dict[str, float]:
        return {**self._limits(), **self.extra_params}

    def _limits(self) -> dict[str, float]:
        return {
            "MPC_XY_CRUISE": self.cruise_speed,
            "MPC_XY_VEL_MAX": max(12.0, self.cruise_speed),
            "MPC_Z_VEL_MAX_UP": self.climb_rate,
            "MPC_Z_VEL_MAX_DN": self.descent_rate,
            "MPC_LAND_SPEED": self.land_speed,
            "MPC_ACC_HOR": self.accel,
            "MPC_ACC_UP_MAX": max(self.accel, 1.0),
            "MIS_TAKEOFF_ALT": self.takeoff_alt,
            "RTL_RETURN_ALT": self.rtl_return_alt,
            "COM_DISARM_LAND": self.disarm_after_land_s,
        }


class Vehicle:
    """One multicopter. Positions are metres east/north/up of the fleet's frame origin."""

    def __init__(
        self,
        system_id: int,
        frame: LocalFrame,
        config: VehicleConfig | None = None,
        start_east: float = 0.0,
        start_north: float = 0.0,
    ) -> None:
        self.system_id = system_id
        self.frame = frame
        self.config = config or VehicleConfig()
        self.params = ParamTable(self.config.to_params())
        self.params.set("MAV_SYS_ID", system_id)
        self.battery = Battery.with_percent(self.config.battery_start_pct, self.config.battery)
        self.battery.drain_multiplier = self.config.drain_multiplier
        self.home_enu = (start_east, start_north, 0.0)
        self.east, self.north, self.up = start_east, start_north, 0.0
        self.v_east = self.v_north = self.v_up = 0.0
        self.yaw_rad = 0.0  # heading, 0 = north, clockwise positive (NED convention)
        self.armed = False
        self.in_air = False
        self.mode = FlightMode.HOLD
        self.landed_state = LandedState.ON_GROUND
        self.killed = False
        self.time_s = 0.0
        self._target: tuple[float, float, float] | None = None  # ENU
        self._goto_speed: float | None = None
        self._yaw_target: float | None = None
        self._rtl_phase = ""
        self._on_ground_armed_s = 0.0
        self._falling = False
        self._failsafe_level = 0  # 0 none, 1 critical handled, 2 emergency handled

    # ----- derived state -------------------------------------------------------------------

    @property
    def home(self) -> GeoPoint:
        return self.frame.to_geo(*self.home_enu)

    @property
    def position(self) -> GeoPoint:
        return self.frame.to_geo(self.east, self.north, self.up)

    @property
    def relative_alt(self) -> float:
        """Height above this vehicle's home, as PX4 reports in relative_alt."""
        return self.up - self.home_enu[2]

    @property
    def horizontal_speed(self) -> float:
        return math.hypot(self.v_east, self.v_north)

    @property
    def target(self) -> tuple[float, float, float] | None:
        return self._target

    # ----- commands (each returns a Result, like a COMMAND_ACK) ----------------------------

    def arm(self) -> Result:
        if self.killed or self._falling:
            return Result.DENIED
        if self.armed:
            return Result.ACCEPTED
        if self.in_air:
            return Result.DENIED
        if self.battery.fraction < self.params["BAT_CRIT_THR"]:
            return Result.DENIED
        self.armed = True
        self.mode = FlightMode.HOLD
        self._target = None
        self._on_ground_armed_s = 0.0
        return Result.ACCEPTED

    def disarm(self, force: bool = False) -> Result:
        if not self.armed:
            return Result.ACCEPTED
        if self.in_air and not force:
            return Result.DENIED
        self.armed = False
        self._target = None
        if self.in_air:
            self._falling = True  # forced disarm in flight: the motors stop
        return Result.ACCEPTED

    def takeoff(self, altitude_amsl: float | None = None) -> Result:
        """Climb to ``altitude_amsl``, or MIS_TAKEOFF_ALT above home when None (NaN param7)."""
        if not self.armed or self.killed or self._falling:
            return Result.DENIED
        if altitude_amsl is None:
            rel = self.params["MIS_TAKEOFF_ALT"]
        else:
            if not math.isfinite(altitude_amsl):
                return Result.DENIED
            rel = altitude_amsl - self.home.alt
        if not 0.5 <= rel <= 500.0:
            return Result.DENIED
        self.mode = FlightMode.TAKEOFF
        self._target = (self.east, self.north, self.home_enu[2] + rel)
        self._goto_speed = None
        return Result.ACCEPTED

    def goto(self, lat: float, lon: float, alt_amsl: float, speed: float | None = None, yaw_rad: float | None = None) -> Result:
        """PX4 DO_REPOSITION: fly to a point in Hold mode."""
        if not self.armed or not self.in_air or self.killed or self._falling:
            return Result.DENIED
        if not (math.isfinite(lat) and math.isfinite(lon) and -90 <= lat <= 90 and -180 <= lon <= 180):
            return Result.DENIED
        if not math.isfinite(alt_amsl):
            alt_amsl = self.position.alt  # NaN altitude: keep the current one
        east, north, up = self.frame.to_enu(GeoPoint(lat, lon, alt_amsl))
        if math.hypot(east - self.east, north - self.north) > 100_000 or not -10 <= up - self.home_enu[2] <= 2000:
            return Result.DENIED
        self.mode = FlightMode.HOLD
        self._target = (east, north, max(up, self.home_enu[2] + 0.5))
        self._goto_speed = speed if speed is not None and speed > 0 else None
        self._yaw_target = yaw_rad if yaw_rad is not None and math.isfinite(yaw_rad) else None
        return Result.ACCEPTED

    def hold(self) -> Result:
        """Switch to Hold: stop where we are (on the ground: just the mode)."""
        if self.killed:
            return Result.DENIED
        self.mode = FlightMode.HOLD
        self._target = self._stopping_point() if self.in_air else None
        return Result.ACCEPTED

    def _stopping_point(self) -> tuple[float, float, float]:
        """Where the vehicle comes to rest if it brakes now (PX4 Hold does not snap back)."""
        accel = self.params["MPC_ACC_HOR"]
        speed = self.horizontal_speed
        if speed < 1e-6:
            return (self.east, self.north, self.up)
        brake = speed / (2.0 * accel)
        return (self.east + self.v_east * brake, self.north + self.v_north * brake, self.up)

    def land(self) -> Result:
        if not self.armed or self.killed:
            return Result.DENIED
        if not self.in_air:
            # Already down (or a take-off not yet started): cancel it; PX4 then disarms shortly.
            self.mode = FlightMode.LAND
            self._target = None
            return Result.ACCEPTED
        self.mode = FlightMode.LAND
        self._target = (self.east, self.north, self.home_enu[2])
        return Result.ACCEPTED

    def return_to_launch(self) -> Result:
        if not self.armed or not self.in_air or self.killed or self._falling:
            return Result.DENIED
        self.mode = FlightMode.RTL
        self._rtl_phase = "climb"
        return Result.ACCEPTED

    def set_mode(self, mode: FlightMode) -> Result:
        if mode is FlightMode.HOLD:
            return self.hold()
        if mode is FlightMode.LAND:
            return self.land()
        if mode is FlightMode.RTL:
            return self.return_to_launch()
        if mode is FlightMode.TAKEOFF:
            return self.takeoff(None)
        return Result.UNSUPPORTED

    def set_speed(self, speed: float) -> Result:
        """DO_CHANGE_SPEED: a new cruise speed (-1/0 mean 'default')."""
        if not math.isfinite(speed):
            return Result.DENIED
        if speed <= 0:
            self._goto_speed = None
            return Result.ACCEPTED
        return Result.ACCEPTED if self.params.set("MPC_XY_CRUISE", speed) else Result.DENIED

    # ----- faults and maintenance (control API) --------------------------------------------

    def kill(self) -> None:
        """The vehicle dies: motors stop, it falls, it never talks again (see the endpoint)."""
        self.killed = True
        self.armed = False
        self._target = None
        if self.in_air:
            self._falling = True

    def swap_battery(self) -> bool:
        """Recharge to 100 %, allowed only landed and disarmed."""
        if self.in_air or self.armed:
            return False
        self.battery.set_percent(100.0)
        self.battery.consumed_mah = 0.0
        return True

    # ----- physics ---------------------------------------------------------------------------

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
        self.battery.step(dt, self.armed, self.in_air, self.horizontal_speed, self.v_up)
        self._automatic_transitions(dt)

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
            self.mode = FlightMode.HOLD

    def _fly(self, dt: float) -> None:
        p = self.params
        if self.mode is FlightMode.RTL:
            self._advance_rtl()
        target = self._target
        if target is None:
            return
        cruise = self._goto_speed or p["MPC_XY_CRUISE"]
        cruise = min(cruise, max(p["MPC_XY_VEL_MAX"], p["MPC_XY_CRUISE"]))
        descent = p["MPC_Z_VEL_MAX_DN"]
        if self.mode is FlightMode.LAND or (self.mode is FlightMode.RTL and self._rtl_phase == "land"):
            descent = p["MPC_LAND_SPEED"] if self.relative_alt < 3.0 else descent
        if self.mode is FlightMode.TAKEOFF or (self.mode is not FlightMode.LAND and self.up < target[2]):
            if not self.in_air and target[2] > self.up:
                self.in_air = True
        (self.east, self.north), (self.v_east, self.v_north) = approach_2d(
            (self.east, self.north), (self.v_east, self.v_north), target[:2], cruise, p["MPC_ACC_HOR"], dt
        )
        self.up, self.v_up = approach_1d(
            self.up, self.v_up, target[2], p["MPC_Z_VEL_MAX_UP"], descent, p["MPC_ACC_UP_MAX"], dt
        )
        if self.horizontal_speed > 0.3:
            self.yaw_rad = math.atan2(self.v_east, self.v_north)
        elif self._yaw_target is not None:
            self.yaw_rad = self._yaw_target
        if self.mode is FlightMode.TAKEOFF and abs(self.up - target[2]) < 0.1:
            self.mode = FlightMode.HOLD  # PX4 loiters after take-off
            self._target = (self.east, self.north, target[2])
        if self.in_air and self.up <= self.home_enu[2] + 0.01 and self.mode in (FlightMode.LAND, FlightMode.RTL):
            self._touch_down()

    def _advance_rtl(self) -> None:
        home_e, home_n, home_u = self.home_enu
        return_up = max(self.up, home_u + self.params["RTL_RETURN_ALT"])
        at_home = math.hypot(self.east - home_e, self.north - home_n) < 0.5
        if self._rtl_phase == "climb":
            self._target = (self.east, self.north, return_up)
            if at_home or abs(self.up - return_up) < 0.2:
                self._rtl_phase = "return"
        if self._rtl_phase == "return":
            self._target = (home_e, home_n, self._target[2] if self._target else return_up)
            if at_home and self.horizontal_speed < 0.5:
                self._rtl_phase = "land"
        if self._rtl_phase == "land":
            self._target = (home_e, home_n, home_u)

    def _touch_down(self) -> None:
        self.up = self.home_enu[2]
        self.v_east = self.v_north = self.v_up = 0.0
        self.in_air = False
        self._target = None
        self._on_ground_armed_s = 0.0
        self.landed_state = LandedState.ON_GROUND

    def _battery_failsafe(self) -> None:
        fraction = self.battery.fraction
        if fraction >= self.params["BAT_CRIT_THR"]:
            self._failsafe_level = 0
        if not (self.armed and self.in_air):
            return
        if self.battery.empty and self.mode is not FlightMode.LAND:
            self.land()
            return
        action = int(self.params["COM_LOW_BAT_ACT"])
        if action == 0:
            return
        if fraction < self.params["BAT_EMERGEN_THR"] and action == 3 and self._failsafe_level < 2:
            self._failsafe_level = 2
            if self.mode is not FlightMode.LAND:
                self.land()
        elif fraction < self.params["BAT_CRIT_THR"] and self._failsafe_level < 1:
            self._failsafe_level = 1
            if action == 3 and self.mode not in (FlightMode.RTL, FlightMode.LAND):
                self.return_to_launch()
            elif action == 2 and self.mode is not FlightMode.LAND:
                self.land()

    def _automatic_transitions(self, dt: float) -> None:
        self._battery_failsafe()
        if self.armed and not self.in_air:
            self._on_ground_armed_s += dt
            landed_after_flight = self.mode in (FlightMode.LAND, FlightMode.RTL)
            limit = self.params["COM_DISARM_LAND"] if landed_after_flight else self.params["COM_DISARM_PRFLT"]
            if limit >= 0 and self._on_ground_armed_s >= limit and self.mode is not FlightMode.TAKEOFF:
                self.armed = False
                self.mode = FlightMode.HOLD
        if self._falling:
            self.landed_state = LandedState.IN_AIR
        elif not self.in_air:
            self.landed_state = LandedState.ON_GROUND
        elif self.mode is FlightMode.TAKEOFF:
            self.landed_state = LandedState.TAKEOFF
        elif self.mode is FlightMode.LAND or (self.mode is FlightMode.RTL and self._rtl_phase == "land"):
            self.landed_state = LandedState.LANDING
        else:
            self.landed_state = LandedState.IN_AIR
