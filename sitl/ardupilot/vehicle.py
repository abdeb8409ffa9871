"""The ArduCopter 4.7 flight stack on the simulated body (pure: no sockets, no MAVLink).

Each rule below is ArduCopter's, with its source (ArduPilot master, ArduCopter 4.7):

Boot. ArduCopter SITL does not run until a client connects to SERIAL0 (the simulator's
personality starts the clock on the first TCP connection, see the endpoint). EKF3 finishes its
tilt alignment in about two seconds ("EKF3 IMU0 tilt alignment complete",
AP_NavEKF3_Control.cpp), the GPS gets a 3D fix after ``gps_fix_s`` (default 10 s) and the EKF
starts using it after ``ekf_ready_s`` (default 40 s; "EKF3 IMU0 origin set", "EKF3 IMU0 is using
GPS"); only then is home set (Copter::update_home_from_EKF needs the EKF origin) and
HOME_POSITION sent to every link (AP_AHRS::set_home). Before the fix GLOBAL_POSITION_INT is
all zeros; between fix and EKF it is the GPS position (AHRS falls back to DCM).

Pre-arm checks (AP_Arming.cpp, ArduCopter/AP_Arming_Copter.cpp). While disarmed they run at
1 Hz; a failure is shown as "PreArm: <reason>" (MAV_SEVERITY_CRITICAL) every 30 s, or within
4 s of the checks starting to fail. An arming request re-runs them and reports as "Arm:
<reason>"; the ACK is MAV_RESULT_FAILED. Reasons modelled, first failing wins: "AHRS: EKF3
still initialising" (mandatory); in a mode that needs GPS (GUIDED, LOITER, RTL, BRAKE, AUTO)
"GPS 1: Bad fix" then "Need Position Estimate" (mandatory: even a forced arm needs it);
"Battery failsafe"; and on arming only, "<MODE> mode not armable" (LAND, RTL, BRAKE, AUTO).
STABILIZE needs no position: it arms as soon as the AHRS is up (RC input is present in SITL).
SYS_STATUS reports PREARM_CHECK healthy when armed or when the checks pass for the current mode.

Modes (ArduCopter/mode.cpp ``Copter::set_mode``). Disarmed, any known mode can be entered;
armed, a mode that needs GPS is refused without a position estimate ("Mode change to GUIDED
failed: requires position", WARNING) and AUTO has no mission here ("init failed"). Unknown
numbers: "No such mode N". A refusal is MAV_RESULT_FAILED.

GUIDED: NAV_TAKEOFF climbs to the requested height above home at WP_SPD_UP and then holds;
DO_REPOSITION / SET_POSITION_TARGET_GLOBAL_INT fly to a point at WP_SPD (DO_CHANGE_SPEED
overrides it until the next mode change); on the ground a target is stored but the vehicle
does not move. LOITER holds (and also takes a NAV_TAKEOFF). BRAKE stops at 7.5 m/s^2
(BRAKE_MODE_DECEL_RATE) and holds. RTL (mode_rtl.cpp) climbs to max(RTL_ALT_M, current +
RTL_CLIMB_MIN_M), capped near home by RTL_CONE_SLOPE, returns at RTL_SPEED_MS (0: WP_SPD),
loiters RTL_LOIT_TIME ms, then descends to RTL_ALT_FINAL_M or lands. LAND descends at
LAND_SPD_HIGH_MS (0: WP_SPD_DN) down to LAND_ALT_LOW_M, then LAND_SPD_MS. Landing in LAND or
RTL disarms at touchdown; otherwise an armed vehicle on the ground disarms after DISARM_DELAY s
(motors.cpp auto_disarm_check). STABILIZE in the air with no throttle stick: the motors idle and
it falls. Disarming in the air is refused (FAILED) unless forced with 21196.

Battery failsafe (AP_BattMonitor_Backend::update_failsafes, ArduCopter/events.cpp): low below
BATT_LOW_VOLT for BATT_LOW_TIMER s or remaining mAh below BATT_LOW_MAH, critical likewise with
BATT_CRT_*; "Battery 1 is low 14.20V used 3900 mAh" (WARNING); the action BATT_FS_LOW_ACT /
BATT_FS_CRT_ACT (default 0: none) runs once per level; on the ground it disarms instead.
An empty pack always forces LAND (physics, not firmware).

Geofence (AC_Fence, ArduCopter/fence.cpp; geometry and state in :class:`sitl.fence_check.ArduPilotFence`).
FENCE_ENABLE 1 enables every FENCE_TYPE fence but the floor (``AC_Fence::update``; the floor
enables itself above FENCE_ALT_MIN + FENCE_MARGIN, "Min Alt fence enabled (auto enable)"); bit 4
counts only with a polygon or circle uploaded (``AC_Fence::present``). The check runs at 25 Hz,
armed or not (``Copter::fence_checks_async``, 40 ms), so that the pre-arm check sees a breach:
"PreArm: Vehicle breaching Polygon fence" (``AC_Fence::pre_arm_check``; also "Fences enabled, but
none selected" with nothing to enforce). Armed, a new breach says "<fences> breached" (NOTICE,
``print_fence_message``; not once landed) and ``Copter::fence_check`` acts on FENCE_ACTION: 0
report only; landed: disarm; more than 100 m outside (AC_FENCE_GIVE_UP_DISTANCE): LAND; 1 RTL
(LAND if RTL is refused), 2 LAND, 3 SmartRTL → RTL → LAND, 4 BRAKE → LAND, 5 SmartRTL → LAND
(SmartRTL is not simulated: its fallback is taken), mode reason FENCE_BREACHED; already in that
mode, nothing changes. A mode change while breached (the fence's own too) starts a manual
recovery: "Manual recovery started" (INFO) and no new breach is acted on for 10 s
(``AC_Fence::manual_recovery_start``). A polygon breach is acted on once until the vehicle is
back inside ("Fence breach cleared", NOTICE); the circle and the altitude fences re-trigger 20 m
further out / up (backup fences). A GUIDED destination outside an enabled fence
(``ModeGuided::set_destination`` → ``AC_Fence::check_destination_within_fence``) is refused:
DO_REPOSITION answers MAV_RESULT_FAILED before any mode change, with no text
(``handle_command_int_do_reposition``); SET_POSITION_TARGET_GLOBAL_INT is ignored. A destination
inside is accepted even while breached. FENCE_STATUS (162) goes out at a new breach and in the
EXTENDED_STATUS stream while a fence is enabled (GCS_Fence.cpp ``send_fence_status``).
"""

from __future__ import annotations

import math

from sitl.ardupilot import params as ap_params
from sitl.ardupilot.modes import COPTER_MODE_NAMES, CopterMode
from sitl.battery import Battery
from sitl.config import VehicleConfig
from sitl.fence_check import ALT_MAX, GIVE_UP_DISTANCE_M, ArduPilotFence, ArduPilotFenceParams, fence_names
from sitl.geo import GeoPoint, LocalFrame
from sitl.multicopter import LandedState, Limits, Multicopter, Result, Severity
from sitl.streams import FENCE_STATUS, HEARTBEAT, HOME_POSITION

AHRS_INIT_S = 2.0  # EKF3 tilt alignment in SITL
PREARM_DISPLAY_PERIOD_S = 30.0  # AP_Arming.cpp PREARM_DISPLAY_PERIOD
PREARM_REPORT_SOON_S = 4.0  # report_immediately: within 4 s of the checks starting to fail
BRAKE_DECEL = 7.5  # m/s^2, ArduCopter/config.h BRAKE_MODE_DECEL_RATE 750 cm/s/s
RTL_ALT_MIN_M = 0.3  # ArduCopter/config.h RTL_ALT_MIN 30 cm
RTL_MIN_CONE_SLOPE = 0.5
FORCE_ARM_MAGICS = (2989.0, 21196.0)  # GCS.h magic_force_arm_value / magic_force_arm_disarm_value
FS_LAND_ACTIONS = (1, 4, 7)  # Land, SmartRTL-or-Land, Brake-or-Land (no SmartRTL path: land)
FS_RTL_ACTIONS = (2, 3, 6)  # RTL, SmartRTL-or-RTL, DO_LAND_START-or-RTL (no mission: RTL)
FS_TERMINATE = 5
FENCE_CHECK_INTERVAL_S = 0.04  # Copter::fence_checks_async: 25 Hz
FENCE_STATUS_MIN_INTERVAL_S = 1.0  # AC_Fence::record_breach: the breach message at most once a second
# AC_Fence::Action (FENCE_ACTION)
FENCE_REPORT_ONLY, FENCE_RTL_AND_LAND, FENCE_ALWAYS_LAND = 0, 1, 2
FENCE_SMART_RTL, FENCE_BRAKE, FENCE_SMART_RTL_OR_LAND = 3, 4, 5


class ArduCopter(Multicopter):
    """One ArduCopter 4.7 multicopter (quad X), booting in STABILIZE."""

    mode: CopterMode

    def __init__(self, system_id: int, frame: LocalFrame, config: VehicleConfig | None = None,
                 start_east: float = 0.0, start_north: float = 0.0) -> None:
        config = config or VehicleConfig(autopilot="ardupilot")
        params = ap_params.new_table(config)
        params.set("MAV_SYSID", system_id)
        battery = Battery.with_percent(config.battery_start_pct, config.battery_for(ap_params.STOCK_CAPACITY_MAH))
        battery.drain_multiplier = config.drain_multiplier
        super().__init__(system_id, frame, params, battery, start_east, start_north)
        self.si = ap_params.SiView(params)  # RTL_ALT_M, WP_SPD, ... whatever the build calls them
        self.config = config
        self.mode = CopterMode.STABILIZE
        self._taking_off = False
        self._speed_xy: float | None = None  # DO_CHANGE_SPEED overrides, reset on mode change
        self._speed_up: float | None = None
        self._speed_down: float | None = None
        self._rtl_phase = ""
        self._rtl_return_up = 0.0
        self._rtl_loiter_left_s = 0.0
        self._on_ground_armed_s = 0.0
        self._announced = {"ahrs": False, "ekf": False}
        self._next_prearm_check_s = 0.0
        self._last_prearm_display_s = 0.0
        self._prearm_was_ok = False
        self._report_soon = False
        self._batt_level = 0  # 0 none, 1 low, 2 critical (highest reached)
        self._low_volt_since: float | None = None
        self._crit_volt_since: float | None = None
        self.fence_state = ArduPilotFence()
        self._next_fence_check_s = 0.0
        self._last_breach_notify_s = -math.inf
        self.mode_reason = "UNKNOWN"  # ModeReason of the last mode change (Copter::set_mode)

    @property
    def fence_breached(self) -> bool:
        return self.fence_state.breached != 0

    def fence_params(self) -> ArduPilotFenceParams:
        p = self.params
        return ArduPilotFenceParams(int(p["FENCE_ENABLE"]), int(p["FENCE_TYPE"]), int(p["FENCE_ACTION"]),
                                    p["FENCE_ALT_MAX"], p["FENCE_ALT_MIN"], p["FENCE_RADIUS"], p["FENCE_MARGIN"],
                                    int(p["FENCE_OPTIONS"]))

    # ----- readiness -------------------------------------------------------------------------

    @property
    def ahrs_ready(self) -> bool:
        return self.time_s >= min(AHRS_INIT_S, self.config.gps_fix_s)

    @property
    def gps_fixed(self) -> bool:
        return self.time_s >= self.config.gps_fix_s

    @property
    def position_ok(self) -> bool:
        """Copter::position_ok: the EKF has an absolute position (it uses GPS)."""
        return self.time_s >= self.config.ekf_ready_s

    @property
    def home_set(self) -> bool:
        """Home is set (to where the vehicle stood) when the EKF first uses GPS."""
        return self._announced["ekf"]

    @property
    def gps_fix_type(self) -> int:
        return 3 if self.gps_fixed else 1  # GPS_FIX_TYPE_3D_FIX / GPS_FIX_TYPE_NO_FIX

    @property
    def reports_position(self) -> bool:
        """GLOBAL_POSITION_INT carries a position (DCM from GPS, then EKF), else zeros."""
        return self.gps_fixed

    def prearm_failure(self, arming: bool = False, forced: bool = False) -> str | None:
        """The first failing pre-arm (or, when ``arming``, arm) check, as ArduPilot words it."""
        if not self.ahrs_ready:
            return "AHRS: EKF3 still initialising"
        if self.mode.requires_gps:
            if not forced and not self.gps_fixed:
                return "GPS 1: Bad fix"
            if not self.position_ok:
                return "Need Position Estimate"
        if not forced and self._batt_level > 0:
            return "Battery failsafe"
        if not forced:
            fence_params = self.fence_params()
            self.fence_state.update(fence_params)
            fence_failure = self.fence_state.pre_arm_failure(fence_params, self.fence, self.position_ok)
            if fence_failure is not None:
                return fence_failure
        if arming and not forced and not self.mode.allows_arming:
            return f"{self.mode.name} mode not armable"
        return None

    @property
    def in_failsafe(self) -> bool:
        return self._batt_level > 0

    @property
    def prearm_ok(self) -> bool:
        return self.armed or self.prearm_failure() is None

    # ----- commands (each returns a Result, like a COMMAND_ACK) ----------------------------

    def arm(self, force_value: float = 0.0) -> Result:
        if self.armed:
            return Result.ACCEPTED
        if self.killed or self._falling or self.in_air:
            return Result.FAILED
        failure = self.prearm_failure(arming=True, forced=force_value in FORCE_ARM_MAGICS)
        if failure is not None:
            self.say(Severity.CRITICAL, f"Arm: {failure}")
            return Result.FAILED
        self.armed = True
        self._on_ground_armed_s = 0.0
        self._target = None
        self.say(Severity.INFO, "Arming motors")
        return Result.ACCEPTED

    def disarm(self, force: bool = False) -> Result:
        if not self.armed:
            return Result.ACCEPTED
        if self.in_air and not force:
            return Result.FAILED  # AP_Arming_Copter::disarm: not via MAVLink while flying
        self._disarm()
        if self.in_air:
            self._falling = True
        return Result.ACCEPTED

    def _disarm(self) -> None:
        self.armed = False
        self._target = None
        self._taking_off = False
        self.say(Severity.INFO, "Disarming motors")

    def set_mode(self, number: int, reason: str = "GCS_COMMAND") -> Result:
        """DO_SET_MODE / SET_MODE with a copter mode number (Copter::set_mode)."""
        name = COPTER_MODE_NAMES.get(number)
        if name is None:
            self.say(Severity.WARNING, f"No such mode {number}")
            return Result.FAILED
        try:
            mode = CopterMode(number)
        except ValueError:
            self.say(Severity.WARNING, f"Mode change to {name} failed: not simulated")
            return Result.FAILED
        if mode is self.mode:
            return Result.ACCEPTED
        if self.armed and mode.requires_gps and not self.position_ok:
            return self._mode_change_failed(mode, "requires position")
        if self.armed and mode is CopterMode.AUTO:
            return self._mode_change_failed(mode, "init failed")  # ModeAuto::init: no mission
        self._enter(mode, reason)
        return Result.ACCEPTED

    def _mode_change_failed(self, mode: CopterMode, reason: str) -> Result:
        self.say(Severity.WARNING, f"Mode change to {mode.name} failed: {reason}")
        return Result.FAILED

    def _enter(self, mode: CopterMode, reason: str = "GCS_COMMAND") -> None:
        self.mode = mode
        self.mode_reason = reason
        self.pending_broadcasts.add(HEARTBEAT)  # set_mode sends MSG_HEARTBEAT at once
        if int(self.params["FENCE_ACTION"]) != FENCE_REPORT_ONLY:
            recovery = self.fence_state.manual_recovery_start(self.time_s)  # Copter::set_mode
            if recovery is not None:
                self.say(Severity.INFO, recovery)
        self._speed_xy = self._speed_up = self._speed_down = None
        self._taking_off = False
        self._yaw_target = None
        if mode is CopterMode.GUIDED:
            self.guided_stop()
        elif mode in (CopterMode.LOITER, CopterMode.AUTO):
            self._target = self._stopping_point(self._accel_h()) if self.in_air else None
        elif mode is CopterMode.BRAKE:
            self._target = self._stopping_point(BRAKE_DECEL) if self.in_air else None
        elif mode is CopterMode.LAND:
            stop = self._stopping_point(self._accel_h())
            self._target = (stop[0], stop[1], self.home_enu[2])
        elif mode is CopterMode.RTL:
            self._start_rtl()
        elif mode is CopterMode.STABILIZE:
            self._target = None
            if self.in_air and self.armed:
                self._falling = True  # manual throttle at zero: motors at idle

    def takeoff(self, rel_alt_m: float) -> Result:
        """NAV_TAKEOFF (Mode::do_user_takeoff): armed, landed, a takeoff mode, climbing."""
        if not math.isfinite(rel_alt_m):
            return Result.FAILED  # ArduCopter would take off to NaN; the simulator refuses
        if not self.armed or self.in_air or not self.mode.has_user_takeoff:
            return Result.FAILED
        if rel_alt_m * 100.0 <= self.relative_alt * 100.0:
            return Result.FAILED  # "can't takeoff downwards"
        self._target = (self.east, self.north, self.home_enu[2] + rel_alt_m)
        self._taking_off = True
        return Result.ACCEPTED

    def reposition(self, lat: float, lon: float, alt_up: float, change_mode: bool) -> Result:
        """DO_REPOSITION (handle_command_int_do_reposition); ``alt_up`` is metres in the frame."""
        if self.mode is not CopterMode.GUIDED and not change_mode:
            return Result.DENIED
        if lat == 0.0 and lon == 0.0:
            return Result.DENIED  # Location::sanitize would replace it: "not sane"
        if not self.destination_within_fence(lat, lon, alt_up):
            return Result.FAILED  # set_destination is tried before the mode change: no text
        if self.mode is not CopterMode.GUIDED and self.set_mode(CopterMode.GUIDED) is not Result.ACCEPTED:
            return Result.FAILED
        self._set_destination(lat, lon, alt_up)
        return Result.ACCEPTED

    def position_target(self, lat: float, lon: float, alt_up: float) -> bool:
        """SET_POSITION_TARGET_GLOBAL_INT, position only: honoured in GUIDED only."""
        if self.mode is not CopterMode.GUIDED or not self.destination_within_fence(lat, lon, alt_up):
            return False
        self._set_destination(lat, lon, alt_up)
        return True

    def destination_within_fence(self, lat: float, lon: float, alt_up: float) -> bool:
        """``AC_Fence::check_destination_within_fence`` for a GUIDED destination."""
        fence_params = self.fence_params()
        self.fence_state.update(fence_params)
        east, north, _ = self.frame.to_enu(GeoPoint(lat, lon, self.frame.home.alt))
        home_distance = math.hypot(east - self.home_enu[0], north - self.home_enu[1])
        return self.fence_state.destination_ok(fence_params, self.fence, self.frame, alt_up - self.home_enu[2],
                                               home_distance, lat, lon)

    def guided_stop(self) -> None:
        """ModeGuided::init: stop and hold where the vehicle can."""
        self._target = self._stopping_point(self._accel_h()) if self.in_air else None
        self._taking_off = False

    def _set_destination(self, lat: float, lon: float, alt_up: float) -> None:
        east, north, _ = self.frame.to_enu(GeoPoint(lat, lon, self.frame.home.alt))
        self._target = (east, north, max(alt_up, self.home_enu[2]))
        self._taking_off = False

    def change_speed(self, speed_type: float, speed: float) -> Result:
        """MAV_CMD_DO_CHANGE_SPEED (GCS_MAVLINK_Copter::handle_MAV_CMD_DO_CHANGE_SPEED)."""
        if not (math.isfinite(speed) and speed > 0):
            return Result.DENIED
        if not math.isfinite(speed_type) or int(speed_type) == 4:  # SPEED_TYPE_ENUM_END
            return Result.DENIED
        if self.mode not in (CopterMode.GUIDED, CopterMode.RTL, CopterMode.AUTO):
            return Result.FAILED  # Mode::set_speed_xy_cms is false elsewhere
        kind = int(speed_type)
        if kind in (0, 1):
            self._speed_xy = speed
        elif kind == 2:
            self._speed_up = speed
        elif kind == 3:
            self._speed_down = speed
        else:
            return Result.FAILED
        return Result.ACCEPTED

    def set_home(self, use_current: bool, lat: float = math.nan, lon: float = math.nan) -> Result:
        if not self.position_ok:
            return Result.FAILED  # set_home needs the EKF origin
        if use_current:
            self.home_enu = (self.east, self.north, 0.0)
        else:
            east, north, _ = self.frame.to_enu(GeoPoint(lat, lon, self.frame.home.alt))
            self.home_enu = (east, north, 0.0)
        self.pending_broadcasts.add(HOME_POSITION)
        return Result.ACCEPTED

    def swap_battery(self) -> bool:
        """A fresh pack; a real swap power-cycles the autopilot, which clears its battery
        failsafe (the boot timeline is not replayed: the estimator state is kept)."""
        if not super().swap_battery():
            return False
        self._batt_level = 0
        self._low_volt_since = self._crit_volt_since = None
        return True

    # ----- flight ----------------------------------------------------------------------------

    def _accel_h(self) -> float:
        return ap_params.positive(self.si["WP_ACC"], 2.5)

    def _limits(self, descent: float | None = None, cruise: float | None = None) -> Limits:
        """WP_* limits; DO_CHANGE_SPEED overrides win, ``cruise`` replaces WP_SPD (RTL_SPEED_MS)."""
        p = self.si
        return Limits(
            cruise=ap_params.positive(self._speed_xy or cruise or p["WP_SPD"], 10.0),
            up=ap_params.positive(self._speed_up or p["WP_SPD_UP"], 2.5),
            down=ap_params.positive(descent or self._speed_down or p["WP_SPD_DN"], 1.5),
            accel_h=self._accel_h(),
            accel_v=ap_params.positive(p["WP_ACC_Z"], 1.0),
        )

    def _land_descent(self) -> float:
        p = self.si
        if self.relative_alt > p["LAND_ALT_LOW_M"]:
            return ap_params.positive(p["LAND_SPD_HIGH_MS"], ap_params.positive(p["WP_SPD_DN"], 1.5))
        return ap_params.positive(p["LAND_SPD_MS"], 0.5)

    @property
    def is_landing(self) -> bool:
        return self.mode is CopterMode.LAND or (self.mode is CopterMode.RTL and self._rtl_phase == "land")

    def _fly(self, dt: float) -> None:
        if self.mode is CopterMode.RTL:
            self._advance_rtl(dt)
        target = self._target
        if target is None:
            return
        if not self.in_air and not self._taking_off:
            return  # landed: make_safe_ground_handling, the target waits
        if self.is_landing:
            limits = self._limits(descent=self._land_descent())
        elif self.mode is CopterMode.RTL and self._rtl_phase == "return":
            limits = self._limits(cruise=self.si["RTL_SPEED_MS"] or None)
        elif self.mode is CopterMode.BRAKE:
            base = self._limits()
            limits = Limits(0.0, base.up, base.down, BRAKE_DECEL, base.accel_v)
        else:
            limits = self._limits()
        self._move(target, limits, dt, lift_off=self._taking_off)
        if self._taking_off and abs(self.up - target[2]) < 0.1:
            self._taking_off = False  # take-off complete: hold there
        if self.in_air and self.on_ground_level and self.is_landing:
            self._touch_down()
            self._disarm()  # ModeLand / ModeRTL::land_run: disarm when the land detector fires

    def _start_rtl(self) -> None:
        """ModeRTL::build_path / compute_return_target for a return to home; with the ceiling
        fence enabled the return altitude is at most FENCE_ALT_MAX - FENCE_MARGIN
        (``AC_Fence::get_safe_alt_max``), but never below the current altitude."""
        p = self.si
        stop = self._stopping_point(self._accel_h())
        curr = self.relative_alt
        min_alt = max(RTL_ALT_MIN_M, curr + max(0.0, p["RTL_CLIMB_MIN_M"]))
        target = max(0.0, p["RTL_ALT_M"], min_alt)
        if p["RTL_CONE_SLOPE"] >= RTL_MIN_CONE_SLOPE:
            dist = math.hypot(stop[0] - self.home_enu[0], stop[1] - self.home_enu[1])
            target = min(target, max(dist * p["RTL_CONE_SLOPE"], min_alt))
        fence_params = self.fence_params()
        if self.fence_state.active(fence_params, self.fence) & ALT_MAX:
            target = min(target, fence_params.alt_max - fence_params.margin)  # not above the ceiling's safe alt
        self._rtl_return_up = self.home_enu[2] + max(target, curr)
        self._rtl_phase = "climb" if self.in_air else "land"
        self._target = (stop[0], stop[1], self._rtl_return_up)
        self._rtl_loiter_left_s = p["RTL_LOIT_TIME"] / 1000.0

    def _advance_rtl(self, dt: float) -> None:
        home_e, home_n, home_u = self.home_enu
        if self._rtl_phase == "climb" and self._target is not None and abs(self.up - self._target[2]) < 0.2:
            self._rtl_phase = "return"
        if self._rtl_phase == "return":
            self._target = (home_e, home_n, self._rtl_return_up)
            if math.hypot(self.east - home_e, self.north - home_n) < 0.2 and self.horizontal_speed < 0.2:
                self._rtl_phase = "loiter"
        if self._rtl_phase == "loiter":
            self._rtl_loiter_left_s -= dt
            if self._rtl_loiter_left_s <= 0:
                final = self.si["RTL_ALT_FINAL_M"]
                self._rtl_phase = "final" if final > 0 else "land"
                self._target = (home_e, home_n, home_u + final if final > 0 else home_u)

    def _landed_after_fall(self) -> None:
        self._on_ground_armed_s = 0.0

    # ----- what happens by itself ------------------------------------------------------------

    def _after_step(self, dt: float) -> None:
        self._announce_readiness()
        self._battery_failsafe(dt)
        self._fence_check()
        if self.armed and not self.in_air and not self._taking_off:
            self._on_ground_armed_s += dt
            delay = self.si["DISARM_DELAY"]
            if self.mode is CopterMode.LAND:
                self._disarm()  # landed in LAND: the land detector disarms at once
            elif delay > 0 and self._on_ground_armed_s >= delay:
                self._disarm()
        else:
            self._on_ground_armed_s = 0.0
        if self.time_s >= self._next_prearm_check_s:
            self._next_prearm_check_s = self.time_s + 1.0
            self._prearm_display()
        if self._falling:
            self.landed_state = LandedState.IN_AIR
        elif not self.in_air:
            self.landed_state = LandedState.ON_GROUND
        elif self.is_landing:
            self.landed_state = LandedState.LANDING
        elif self._taking_off:
            self.landed_state = LandedState.TAKEOFF
        else:
            self.landed_state = LandedState.IN_AIR

    def _fence_check(self) -> None:
        """``Copter::fence_checks_async`` + ``Copter::fence_check`` at 25 Hz (module docstring)."""
        if self.time_s < self._next_fence_check_s or not self.home_set:
            return  # no home: AHRS has no position relative to it, nothing to check against
        self._next_fence_check_s = self.time_s + FENCE_CHECK_INTERVAL_S
        fence_params = self.fence_params()
        state = self.fence_state
        state.update(fence_params)
        before = state.breached
        here = self.position
        home_distance = math.hypot(self.east - self.home_enu[0], self.north - self.home_enu[1])
        landing_or_landed = self.is_landing or not self.in_air or not self.armed
        new, texts = state.check(fence_params, self.fence, self.frame, self.time_s, self.relative_alt, home_distance,
                                 here.lat, here.lon, landing_or_landed)
        for text in texts:
            self.say(Severity.NOTICE, text)
        if not new and before and not state.breached and self.in_air:
            self.say(Severity.NOTICE, "Fence breach cleared")
        if new and not before and self.time_s - self._last_breach_notify_s > FENCE_STATUS_MIN_INTERVAL_S:
            self._last_breach_notify_s = self.time_s
            self.pending_broadcasts.add(FENCE_STATUS)
        if not self.armed or not new:
            return
        if self.in_air:
            self.say(Severity.NOTICE, f"{fence_names(new)} breached")
        action = fence_params.action
        if action == FENCE_REPORT_ONLY:
            return
        if not self.in_air:
            self._disarm()  # AP_Arming::Method::FENCEBREACH: landed
        elif state.breach_distance_of(new) > GIVE_UP_DISTANCE_M:
            self._fence_mode(CopterMode.LAND)
        elif action == FENCE_ALWAYS_LAND or action == FENCE_SMART_RTL_OR_LAND:
            self._fence_mode(CopterMode.LAND)  # (SmartRTL first: not simulated)
        elif action == FENCE_BRAKE:
            self._fence_mode(CopterMode.BRAKE) or self._fence_mode(CopterMode.LAND)
        else:  # RTL_AND_LAND, SMART_RTL (SmartRTL not simulated) and anything else: RTL, else LAND
            self._fence_mode(CopterMode.RTL) or self._fence_mode(CopterMode.LAND)

    def _fence_mode(self, mode: CopterMode) -> bool:
        """``set_mode(mode, ModeReason::FENCE_BREACHED)``; True if the vehicle is now in it."""
        return self.set_mode(mode.value, reason="FENCE_BREACHED") is Result.ACCEPTED

    def _announce_readiness(self) -> None:
        if not self._announced["ahrs"] and self.ahrs_ready:
            self._announced["ahrs"] = True
            self.say(Severity.INFO, "EKF3 IMU0 tilt alignment complete")
        if not self._announced["ekf"] and self.position_ok:
            self._announced["ekf"] = True
            self.say(Severity.INFO, "EKF3 IMU0 origin set")
            self.say(Severity.INFO, "EKF3 IMU0 is using GPS")
            self.home_enu = (self.east, self.north, 0.0)
            self.pending_broadcasts.add(HOME_POSITION)

    def _prearm_display(self) -> None:
        """AP_Arming::update at 1 Hz: show a failing check every 30 s (4 s after it starts)."""
        if self.armed:
            return
        failure = self.prearm_failure()
        if failure is not None and self._prearm_was_ok:
            self._report_soon = True
        self._prearm_was_ok = failure is None
        since = self.time_s - self._last_prearm_display_s
        if (self._report_soon and since > PREARM_REPORT_SOON_S) or since > PREARM_DISPLAY_PERIOD_S:
            self._report_soon = False
            self._last_prearm_display_s = self.time_s
            if failure is not None:
                self.say(Severity.CRITICAL, f"PreArm: {failure}")

    def _battery_failsafe(self, dt: float) -> None:
        p, b = self.si, self.battery
        if self.armed and self.in_air and b.empty and self.mode is not CopterMode.LAND:
            self._enter(CopterMode.LAND, "BATTERY_FAILSAFE")
        remaining = b.charge_mah
        volts = b.voltage_v
        low_volt = p["BATT_LOW_VOLT"] > 0 and volts < p["BATT_LOW_VOLT"]
        crit_volt = p["BATT_CRT_VOLT"] > 0 and volts < p["BATT_CRT_VOLT"]
        self._low_volt_since = _since(self._low_volt_since, low_volt, self.time_s)
        self._crit_volt_since = _since(self._crit_volt_since, crit_volt, self.time_s)
        timer = p["BATT_LOW_TIMER"]

        def held(since: float | None) -> bool:
            return since is not None and timer > 0 and self.time_s - since > timer

        level = 0
        if held(self._crit_volt_since) or (p["BATT_CRT_MAH"] > 0 and remaining < p["BATT_CRT_MAH"]):
            level = 2
        elif held(self._low_volt_since) or (p["BATT_LOW_MAH"] > 0 and remaining < p["BATT_LOW_MAH"]):
            level = 1
        if level <= self._batt_level:
            return
        self._batt_level = level
        kind = "critical" if level == 2 else "low"
        self.say(Severity.WARNING, f"Battery 1 is {kind} {volts:.2f}V used {b.consumed_mah:.0f} mAh")
        action = int(p["BATT_FS_CRT_ACT"] if level == 2 else p["BATT_FS_LOW_ACT"])
        if not self.armed or action == 0:
            return
        if not self.in_air:
            self._disarm()  # should_disarm_on_failsafe: on the ground just disarm
        elif action in FS_LAND_ACTIONS and self.mode is not CopterMode.LAND:
            self._enter(CopterMode.LAND, "BATTERY_FAILSAFE")
        elif action in FS_RTL_ACTIONS and self.mode not in (CopterMode.RTL, CopterMode.LAND):
            self._enter(CopterMode.RTL, "BATTERY_FAILSAFE")
        elif action == FS_TERMINATE:
            self._disarm()
            self._falling = True


def _since(start: float | None, condition: bool, now: float) -> float | None:
    """Start (or keep) a timer while ``condition`` holds; clear it when it does not."""
    if not condition:
        return None
    return now if start is None else start
