"""The PX4 flight stack on the simulated body (pure: no sockets, no MAVLink, dt passed in).

Rules follow PX4 where the companion depends on them:

- arm only on the ground (a vehicle falling after a forced disarm cannot re-arm);
- disarm refused in the air unless forced (PX4's 21196 magic number) with
  MAV_RESULT_TEMPORARILY_REJECTED and "Disarming denied: not landed" (CRITICAL):
  ``Commander::disarm`` returns TRANSITION_DENIED when not landed, which the
  COMPONENT_ARM_DISARM handler acks TEMPORARILY_REJECTED (src/modules/commander/Commander.cpp);
- NAV_TAKEOFF while disarmed on the ground is ACCEPTED: Commander only switches the user's mode
  intention to AUTO_TAKEOFF and the Navigator stores the take-off setpoint (navigator_main.cpp,
  VEHICLE_CMD_NAV_TAKEOFF: the altitude, and lat/lon of where the vehicle stands when NaN), but
  "Do not execute any state machine while we are disarmed": nothing moves. Arming in that mode
  then climbs straight up to it (Takeoff::set_takeoff_position reads the stored setpoint; PX4's
  own ``commander takeoff`` is NAV_TAKEOFF followed by arming);
- DO_REPOSITION while disarmed is ACCEPTED too (Commander switches to AUTO_LOITER = Hold) but
  the Navigator drops the setpoint ("only update the reposition setpoint if armed", PR #19776):
  the vehicle stays where it is, also after arming. Armed on the ground it is accepted and the
  vehicle holds (a take-off towards it is not modelled); RTL needs the vehicle airborne;
- Hold after take-off; Hold brakes to a stop (no snap back); a reposition flies in Hold;
- RTL climbs to RTL_RETURN_ALT (if lower), returns, lands (RtlDirect, src/modules/navigator/
  rtl_direct.cpp: CLIMBING, MOVE_TO_LOITER, LAND with RTL_LAND_DELAY 0). A return that starts
  within RTL_MIN_DIST (10 m) of home flies MOVE_TO_LOITER with home's yaw, and
  MissionBlock::is_mission_item_reached_or_completed waits until the heading is within
  MIS_YAW_ERR (12 deg; the vehicle turns at MPC_YAWRAUTO_MAX, 60 deg/s) before LAND. The landed
  state is LANDING only in LAND (EXTENDED_SYS_STATE.hpp: LANDING when the current setpoint is
  SETPOINT_TYPE_LAND), IN_AIR before (recorded from real SITL: IN_AIR 2 s into a return that
  started over home);
- after landing the vehicle disarms itself after COM_DISARM_LAND seconds, and an armed vehicle
  that never takes off disarms after COM_DISARM_PRFLT seconds;
- battery failsafe as PX4's COM_LOW_BAT_ACT (default 3): RTL once the charge falls below
  BAT_CRIT_THR, LAND below BAT_EMERGEN_THR, each once per crossing so the companion can still
  override; an empty battery always forces LAND;
- geofence (``_geofence_check``, ``_geofence_failsafe``): the Navigator tests the current position
  every 0.2 s whenever GF_ACTION != 0, armed or not (``Navigator::geofence_breach_check``,
  GEOFENCE_CHECK_INTERVAL_US; geometry in :func:`sitl.fence_check.px4_check`); a new violation is
  reported CRITICAL "Geofence: approaching or outside geofence" / "Geofence: exceeding maximum
  distance to Home" / "Geofence: exceeding maximum altitude above Home" (HealthAndArmingChecks/
  checks/geofenceCheck.cpp, legacy mavlink_log on a changed report). Armed, Commander's failsafe
  (commander/failsafe/failsafe.cpp ``Failsafe::fromGfActParam``, framework.cpp) carries out
  GF_ACTION: 1 warning only (events, no STATUSTEXT); 2 Hold at once ("Failsafe activated"; the
  Navigator repositions to the current position and latches the breach while it loiters); 3
  Return and 5 Land after COM_FAIL_ACT_T (5 s) in Hold ("Failsafe activated: entering Hold for 5
  seconds", then "Failsafe activated"); 4 flight termination (motors off, it falls; never
  cleared). A mode change by the user (any accepted mode-changing command, a DO_REPOSITION too)
  takes over during the delay and after (UserTakeoverAllowed Always / AlwaysModeSwitchOnly), and
  the failsafe does not act again until the breach has cleared and recurs; disarming clears it;
- DO_REPOSITION to a point outside the geofence (GF_ACTION 2..5): still ACCEPTED (Commander acks
  and switches to Hold) but the Navigator drops the point with "Reposition is outside geofence"
  (CRITICAL) (navigator_main.cpp ``geofence_allows_position``): a vehicle already in Hold keeps
  flying to its previous setpoint, any other mode stops where it is;
- arming while the geofence is violated (GF_ACTION != 0) is refused: TEMPORARILY_REJECTED with
  "Arming denied: Resolve system health failures first" (``Commander::arm``: canArm fails on
  GeofenceChecks' armingCheckFailure; the ARM_DISARM handler acks TRANSITION_DENIED so).
  The "Failsafe activated...", "Reposition is outside geofence" and "Arming denied: ..." texts end
  with a tab, as PX4 sends them (EVENT_TAB); the "Geofence: ..." ones do not.
"""

from __future__ import annotations

import math

from sitl.battery import Battery, BatteryConfig, Px4SihBattery
from sitl.config import VehicleConfig
from sitl.fence import Fence
from sitl.fence_check import Px4GeofenceResult, px4_check, px4_inside_polygons_and_circles
from sitl.geo import GeoPoint, LocalFrame
from sitl.multicopter import LandedState, Limits, Multicopter, Result, Severity
from sitl.px4 import params as px4_params
from sitl.px4.modes import FlightMode

FLT_EPSILON = 1.1920929e-07
RTL_MIN_DIST_M = 10.0  # RTL_MIN_DIST (navigator/rtl_params.c)
YAWRAUTO_MAX_DEG_S = 60.0  # MPC_YAWRAUTO_MAX (mc_pos_control/multicopter_autonomous_params.c)
MIS_YAW_ERR_DEG = 12.0  # MIS_YAW_ERR (navigator/mission_params.c)
GEOFENCE_CHECK_INTERVAL_S = 0.2  # GeofenceBreachAvoidance/geofence_breach_avoidance.h GEOFENCE_CHECK_INTERVAL_US
# PX4 ends a mavlink_log text that also goes out as an event with a tab ("Failsafe activated\t",
# failsafe/framework.cpp); the STATUSTEXT stream sends the text as it is (mavlink/streams/STATUSTEXT.hpp),
# so the tab is on the wire (QGroundControl drops such texts when it speaks events). The geofenceCheck.cpp
# texts have none.
EVENT_TAB = "\t"
GF_ACTION_NONE, GF_ACTION_WARN, GF_ACTION_HOLD, GF_ACTION_RTL, GF_ACTION_TERMINATE, GF_ACTION_LAND = range(6)
GF_TEXTS = (  # geofenceCheck.cpp, in its order
    ("max_dist_triggered", "Geofence: exceeding maximum distance to Home"),
    ("max_alt_triggered", "Geofence: exceeding maximum altitude above Home"),
    ("custom_fence_triggered", "Geofence: approaching or outside geofence"),
)


class Px4Vehicle(Multicopter):
    """One PX4 multicopter."""

    mode: FlightMode

    def __init__(self, system_id: int, frame: LocalFrame, config: VehicleConfig | None = None,
                 start_east: float = 0.0, start_north: float = 0.0) -> None:
        config = config or VehicleConfig()
        params = px4_params.new_table(config)
        params.set("MAV_SYS_ID", system_id)
        battery: Battery | Px4SihBattery
        pack = config.battery_for(BatteryConfig.capacity_mah)
        if config.battery_model == "px4-sih":
            battery = Px4SihBattery(params, pack, config.battery_start_pct)
        else:
            battery = Battery.with_percent(config.battery_start_pct, pack)
        battery.drain_multiplier = config.drain_multiplier
        super().__init__(system_id, frame, params, battery, start_east, start_north)
        self.config = config
        self.mode = FlightMode.HOLD
        self._goto_speed: float | None = None
        self._rtl_phase = ""
        self._on_ground_armed_s = 0.0
        self._failsafe_level = 0  # 0 none, 1 critical handled, 2 emergency handled
        self._takeoff_up: float | None = None  # a take-off accepted while disarmed: its target height
        self._rtl_close = False  # the return leg started within RTL_MIN_DIST of home
        self._home_yaw = 0.0  # the heading at arming: home's yaw, RTL's final heading
        self.geofence_result = Px4GeofenceResult()  # the Navigator's last geofence_result
        self._gf_next_check_s = 0.0
        self._gf_hold_latched = False  # _time_loitering_after_gf_breach: flags only set while it loiters
        self._gf_state_failure = False  # the failsafe has seen the breach (FailsafeBase ActionOptions)
        self._gf_action = GF_ACTION_NONE  # the action the failsafe is carrying out or holding for
        self._gf_delay_left_s = 0.0  # COM_FAIL_ACT_T Hold before the action
        self._gf_takeover = False  # the user changed mode during the failsafe
        self._failsafe_switching = False  # a mode change by a failsafe, not by the user

    @property
    def fence_breached(self) -> bool:
        return self.geofence_result.breached

    def store_fence(self, fence: Fence) -> None:
        """``Geofence::_updateFence``: each polygon or circle that does not pass for home
        (``checkHomeRequirementsForGeofence``) or, flying with GF_ACTION != 0, for the current
        position (``checkCurrentPositionRequirementsForGeofence``) is discarded with a CRITICAL
        text; the mission protocol still stores (and reads back) every item."""
        flying = int(self.params["GF_ACTION"]) != GF_ACTION_NONE and self.in_air
        home, here = self.home, self.position

        def usable(single: Fence) -> bool:
            if not px4_inside_polygons_and_circles(single, self.frame, home.lat, home.lon):
                self.say(Severity.CRITICAL, "Geofence invalid, doesn't contain Home position\t")
                return False
            if flying and not px4_inside_polygons_and_circles(single, self.frame, here.lat, here.lon):
                self.say(Severity.CRITICAL, "Geofence invalid, doesn't contain current vehicle position\t")
                return False
            return True

        self.fence = Fence(tuple(p for p in fence.polygons if usable(Fence(polygons=(p,)))),
                           tuple(c for c in fence.circles if usable(Fence(circles=(c,)))), fence.return_point)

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
        if int(self.params["GF_ACTION"]) != GF_ACTION_NONE and self._geofence_test().breached:
            self.say(Severity.CRITICAL, "Arming denied: Resolve system health failures first" + EVENT_TAB)
            return Result.TEMPORARILY_REJECTED
        self.armed = True
        self._target = None
        self._on_ground_armed_s = 0.0
        if self.mode is FlightMode.TAKEOFF and self._takeoff_up is not None:
            self._target = (self.east, self.north, self._takeoff_up)  # Takeoff::on_activation: climb now
        else:
            self.mode = FlightMode.HOLD
        self._takeoff_up = None
        return Result.ACCEPTED

    def disarm(self, force: bool = False) -> Result:
        if not self.armed:
            return Result.ACCEPTED
        if self.in_air and not force:
            self.say(Severity.CRITICAL, "Disarming denied: not landed")
            return Result.TEMPORARILY_REJECTED
        self.armed = False
        self._target = None
        if self.in_air:
            self._falling = True  # forced disarm in flight: the motors stop
        return Result.ACCEPTED

    def takeoff(self, altitude_amsl: float | None = None) -> Result:
        """Climb to ``altitude_amsl``, or MIS_TAKEOFF_ALT above home when None (NaN param7);
        disarmed on the ground: accepted, climbs once armed (module docstring)."""
        if self.killed or self._falling or (not self.armed and self.in_air):
            return Result.DENIED
        if altitude_amsl is None:
            rel = self.params["MIS_TAKEOFF_ALT"]
        else:
            if not math.isfinite(altitude_amsl):
                return Result.DENIED
            rel = altitude_amsl - self.home.alt
        if not 0.5 <= rel <= 500.0:
            return Result.DENIED
        self._user_mode_change()
        self.mode = FlightMode.TAKEOFF
        self._goto_speed = None
        if not self.armed:
            self._takeoff_up = self.home_enu[2] + rel  # stored by the Navigator, flown after arming
            return Result.ACCEPTED
        self._target = (self.east, self.north, self.home_enu[2] + rel)
        return Result.ACCEPTED

    def goto(self, lat: float, lon: float, alt_amsl: float, speed: float | None = None,
             yaw_rad: float | None = None) -> Result:
        """PX4 DO_REPOSITION: fly to a point in Hold mode. Disarmed or on the ground: Hold, no
        move (module docstring). An impossible point (latitude beyond 90, ...) is accepted too,
        as PX4 acks it (the ack is Commander's mode switch); the simulator then just holds."""
        if self.killed or self._falling:
            return Result.DENIED
        self._takeoff_up = None
        if not self.armed or not self.in_air:
            self.mode = FlightMode.HOLD
            self._target = None
            return Result.ACCEPTED
        if not (math.isfinite(lat) and math.isfinite(lon) and -90 <= lat <= 90 and -180 <= lon <= 180):
            return self.hold()
        if not math.isfinite(alt_amsl):
            alt_amsl = self.position.alt  # NaN altitude: keep the current one
        east, north, up = self.frame.to_enu(GeoPoint(lat, lon, alt_amsl))
        if math.hypot(east - self.east, north - self.north) > 100_000 or not -10 <= up - self.home_enu[2] <= 2000:
            return self.hold()
        if not self.geofence_allows(lat, lon, alt_amsl):
            self.say(Severity.CRITICAL, "Reposition is outside geofence" + EVENT_TAB)
            if self.mode is FlightMode.HOLD:
                self._user_mode_change()  # Commander's switch to Hold; the Loiter setpoint stays
                return Result.ACCEPTED
            return self.hold()
        self._user_mode_change()
        self._gf_hold_latched = False  # navigator_main.cpp: reset in every accepted reposition
        self.mode = FlightMode.HOLD
        self._target = (east, north, max(up, self.home_enu[2] + 0.5))
        self._goto_speed = speed if speed is not None and speed > 0 else None
        self._yaw_target = yaw_rad if yaw_rad is not None and math.isfinite(yaw_rad) else None
        return Result.ACCEPTED

    def hold(self) -> Result:
        """Switch to Hold: stop where we are (on the ground: just the mode)."""
        if self.killed:
            return Result.DENIED
        self._user_mode_change()
        self.mode = FlightMode.HOLD
        self._takeoff_up = None
        self._target = self._stopping_point(self._param("MPC_ACC_HOR")) if self.in_air else None
        return Result.ACCEPTED

    def land(self) -> Result:
        if self.killed:
            return Result.DENIED
        if not self.armed:
            # Disarmed on the ground PX4 accepts LAND: Commander switches its navigation state
            # (Commander::handle_command, VEHICLE_CMD_NAV_LAND) and nothing moves. Recorded from
            # real PX4 SIH (main 02e73e3b6f): ACCEPTED before arming and after landing. The
            # simulator keeps its mode: a later arm starts from it, as after any set-mode.
            return Result.ACCEPTED
        if not self.in_air:
            # Already down (or a take-off not yet started): cancel it; PX4 then disarms shortly.
            self.mode = FlightMode.LAND
            self._target = None
            return Result.ACCEPTED
        self._user_mode_change()
        self.mode = FlightMode.LAND
        self._target = (self.east, self.north, self.home_enu[2])
        return Result.ACCEPTED

    def return_to_launch(self) -> Result:
        if self.killed or self._falling:
            return Result.DENIED
        if not self.armed and not self.in_air:
            # As LAND above: ACCEPTED on the ground disarmed (main_state_transition to AUTO_RTL
            # needs a home and a position, not arming); recorded from real PX4 SIH.
            return Result.ACCEPTED
        if not self.armed or not self.in_air:
            return Result.DENIED
        self._user_mode_change()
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
        """DO_CHANGE_SPEED (Navigator::run, src/modules/navigator/navigator_main.cpp): param2 >
        FLT_EPSILON sets the navigator's cruising speed, a runtime value (MPC_XY_CRUISE is not
        written), infinity too (the position controller caps it at MPC_XY_VEL_MAX); anything else
        (0, -1, negative, NaN) resets it to the default. Always ACCEPTED (recorded from real SITL:
        NaN, inf and -5 ACCEPTED)."""
        self._goto_speed = speed if speed > FLT_EPSILON else None  # NaN > x is False: a reset
        return Result.ACCEPTED

    # ----- flight ----------------------------------------------------------------------------

    def _param(self, name: str) -> float:
        """A flight parameter as the flight code may use it: PX4 stores whatever a PARAM_SET
        sends (NaN, inf, negative); the simulator flies a value that is not finite and positive
        at the parameter's stock default rather than at NaN."""
        return px4_params.usable(name, self.params[name])

    def _limits(self) -> Limits:
        cruise_param = self._param("MPC_XY_CRUISE")
        vel_max = self._param("MPC_XY_VEL_MAX")
        cruise = min(self._goto_speed or cruise_param, max(vel_max, cruise_param))
        descent = self._param("MPC_Z_VEL_MAX_DN")
        if self.mode is FlightMode.LAND or (self.mode is FlightMode.RTL and self._rtl_phase == "land"):
            descent = self._param("MPC_LAND_SPEED") if self.relative_alt < 3.0 else descent
        return Limits(cruise, self._param("MPC_Z_VEL_MAX_UP"), descent, self._param("MPC_ACC_HOR"),
                      self._param("MPC_ACC_UP_MAX"))

    def _fly(self, dt: float) -> None:
        if self.mode is FlightMode.RTL:
            self._advance_rtl(dt)
        target = self._target
        if target is None:
            return
        lift_off = self.mode is FlightMode.TAKEOFF or (self.mode is not FlightMode.LAND and self.up < target[2])
        self._move(target, self._limits(), dt, lift_off)
        if self.mode is FlightMode.TAKEOFF and abs(self.up - target[2]) < 0.1:
            self.mode = FlightMode.HOLD  # PX4 loiters after take-off
            self._target = (self.east, self.north, target[2])
        if self.in_air and self.on_ground_level and self.mode in (FlightMode.LAND, FlightMode.RTL):
            self._touch_down()
            self._on_ground_armed_s = 0.0

    def _advance_rtl(self, dt: float = 0.0) -> None:
        home_e, home_n, home_u = self.home_enu
        return_up = max(self.up, home_u + self._param("RTL_RETURN_ALT"))
        distance = math.hypot(self.east - home_e, self.north - home_n)
        at_home = distance < 0.5
        if self._rtl_phase == "climb":
            self._target = (self.east, self.north, return_up)
            if at_home or abs(self.up - return_up) < 0.2:
                self._rtl_phase = "return"
                self._rtl_close = distance < RTL_MIN_DIST_M
        if self._rtl_phase == "return":
            self._target = (home_e, home_n, self._target[2] if self._target else return_up)
            if at_home and self.horizontal_speed < 0.5:
                self._rtl_phase = "align" if self._rtl_close else "land"
                self._yaw_target = None
        if self._rtl_phase == "align" and self._turn_to(self._home_yaw, dt):
            self._rtl_phase = "land"
        if self._rtl_phase == "land":
            self._target = (home_e, home_n, home_u)

    def _turn_to(self, yaw: float, dt: float) -> bool:
        """Yaw toward ``yaw`` at MPC_YAWRAUTO_MAX; True once within MIS_YAW_ERR of it."""
        error = (yaw - self.yaw_rad + math.pi) % (2 * math.pi) - math.pi
        step = math.radians(YAWRAUTO_MAX_DEG_S) * dt
        self.yaw_rad = (self.yaw_rad + max(-step, min(step, error))) % (2 * math.pi)
        return abs(error) <= step or abs(error) < math.radians(MIS_YAW_ERR_DEG)

    def _landed_after_fall(self) -> None:
        self.mode = FlightMode.HOLD

    def _battery_failsafe(self) -> None:
        fraction = self.battery.fraction
        if fraction >= self.params["BAT_CRIT_THR"]:
            self._failsafe_level = 0
        if not (self.armed and self.in_air):
            return
        if self.battery.empty and self.mode is not FlightMode.LAND:
            self._failsafe_switch(self.land)
            return
        action = int(self.params["COM_LOW_BAT_ACT"])
        if action == 0:
            return
        if fraction < self.params["BAT_EMERGEN_THR"] and action == 3 and self._failsafe_level < 2:
            self._failsafe_level = 2
            if self.mode is not FlightMode.LAND:
                self._failsafe_switch(self.land)
        elif fraction < self.params["BAT_CRIT_THR"] and self._failsafe_level < 1:
            self._failsafe_level = 1
            if action == 3 and self.mode not in (FlightMode.RTL, FlightMode.LAND):
                self._failsafe_switch(self.return_to_launch)
            elif action == 2 and self.mode is not FlightMode.LAND:
                self._failsafe_switch(self.land)

    # ----- geofence ------------------------------------------------------------------------------

    def _geofence_test(self, lat: float | None = None, lon: float | None = None,
                       alt_amsl: float | None = None) -> Px4GeofenceResult:
        """The three geofence flags for a point (default: where the vehicle is)."""
        here = self.position
        return px4_check(self.fence, self.frame, here.lat if lat is None else lat, here.lon if lon is None else lon,
                         here.alt if alt_amsl is None else alt_amsl, self.home,
                         self.params["GF_MAX_HOR_DIST"], self.params["GF_MAX_VER_DIST"])

    def geofence_allows(self, lat: float, lon: float, alt_amsl: float) -> bool:
        """``Navigator::geofence_allows_position``: GF_ACTION none or warning allows everything."""
        if int(self.params["GF_ACTION"]) in (GF_ACTION_NONE, GF_ACTION_WARN):
            return True
        if not (math.isfinite(lat) and math.isfinite(lon) and math.isfinite(alt_amsl)):
            return True
        return not self._geofence_test(lat, lon, alt_amsl).breached

    def _geofence_check(self) -> None:
        """``Navigator::geofence_breach_check`` every 0.2 s while GF_ACTION != 0 (module docstring)."""
        action = int(self.params["GF_ACTION"])
        if action == GF_ACTION_NONE:
            self.geofence_result = Px4GeofenceResult()
            return
        if self.time_s < self._gf_next_check_s:
            return
        self._gf_next_check_s = self.time_s + GEOFENCE_CHECK_INTERVAL_S
        if self.mode is not FlightMode.HOLD:
            self._gf_hold_latched = False
        previous = self.geofence_result
        result = self._geofence_test()
        if self._gf_hold_latched:
            result = Px4GeofenceResult(result.max_dist_triggered or previous.max_dist_triggered,
                                       result.max_alt_triggered or previous.max_alt_triggered,
                                       result.custom_fence_triggered or previous.custom_fence_triggered,
                                       result.distance_outside_m)
        self.geofence_result = result
        for flag, text in GF_TEXTS:
            if getattr(result, flag) and not getattr(previous, flag):
                self.say(Severity.CRITICAL, text)
        if result.breached and action == GF_ACTION_HOLD and self.armed and not previous.breached:
            self._gf_hold_latched = True  # the Navigator's reposition to the current position

    def _geofence_failsafe(self, dt: float) -> None:
        """Commander's failsafe for ``geofence_breached`` (module docstring)."""
        if not self.armed:
            self._gf_state_failure = self._gf_takeover = False  # arming or disarming clears the actions
            self._gf_action = GF_ACTION_NONE
            self._gf_delay_left_s = 0.0
            return
        action = int(self.params["GF_ACTION"])
        breached = self.geofence_result.breached and action != GF_ACTION_NONE
        if breached and not self._gf_state_failure:
            self._gf_state_failure = True
            self._gf_takeover = False
            self._gf_action = action
            self._start_geofence_action(action)
            return
        if not breached:
            self._gf_state_failure = False
            if self._gf_takeover:  # cleared and the user has the vehicle: the action is removed
                self._gf_action = GF_ACTION_NONE
                self._gf_takeover = False
        # The delay runs on once the breach clears: the action stays until a mode change or
        # disarm (ClearCondition::OnModeChangeOrDisarm), so the return still comes.
        if self._gf_delay_left_s > 0 and not self._gf_takeover:
            self._gf_delay_left_s -= dt
            if self._gf_delay_left_s <= 0:
                self._gf_delay_left_s = 0.0
                self._run_geofence_action(self._gf_action)

    def _start_geofence_action(self, action: int) -> None:
        if not self.in_air and action != GF_ACTION_TERMINATE:
            return  # on the ground the modes do nothing (Hold / Return / Land need flight here)
        delay = self._param_or_zero("COM_FAIL_ACT_T")
        if action in (GF_ACTION_RTL, GF_ACTION_LAND) and delay > 0.1:
            self._gf_delay_left_s = delay
            self.say(Severity.CRITICAL, f"Failsafe activated: entering Hold for {int(delay + 0.5)} seconds{EVENT_TAB}")
            if self.mode is not FlightMode.HOLD:
                self._failsafe_switch(self.hold)
            return
        self._run_geofence_action(action)

    def _run_geofence_action(self, action: int) -> None:
        if action == GF_ACTION_WARN:
            return  # "Failsafe warning:" is an event only
        self.say(Severity.CRITICAL, "Failsafe activated" + EVENT_TAB)
        if action == GF_ACTION_HOLD:
            self._failsafe_switch(self.hold)
        elif action == GF_ACTION_RTL:
            self._failsafe_switch(self.return_to_launch)
        elif action == GF_ACTION_LAND:
            self._failsafe_switch(self.land)
        elif action == GF_ACTION_TERMINATE:
            self.disarm(force=True)  # flight termination: the motors stop, it falls

    def _param_or_zero(self, name: str) -> float:
        value = self.params[name]
        return value if math.isfinite(value) else 0.0

    def _failsafe_switch(self, switch) -> Result:
        """A mode change made by a failsafe: not a user takeover."""
        self._failsafe_switching = True
        try:
            return switch()
        finally:
            self._failsafe_switching = False

    def _user_mode_change(self) -> None:
        """A mode change asked for by the user: takes over a geofence failsafe (FailsafeBase::
        getSelectedAction, user_intended_mode_updated)."""
        if not self._failsafe_switching and self._gf_action != GF_ACTION_NONE and self._gf_action != GF_ACTION_WARN:
            self._gf_takeover = True
            self._gf_delay_left_s = 0.0

    def _after_step(self, dt: float) -> None:
        for text in px4_params.constrain(self.params):
            self.say(Severity.CRITICAL, text)
        if not self.armed:
            self._home_yaw = self.yaw_rad  # home (and its yaw) is set at arming
        self._battery_failsafe()
        self._geofence_check()
        self._geofence_failsafe(dt)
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
