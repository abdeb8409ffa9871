"""The ArduCopter personality's pure core, in simulated time (no sockets, no sleeps).

Each test states the ArduPilot rule it checks; the sources are cited in sitl/ardupilot/*.py.
"""

from __future__ import annotations

import itertools
import math

import pytest

from sitl import streams
from sitl.ardupilot import commands as ap_commands
from sitl.ardupilot import streams as ap_streams
from sitl.ardupilot.modes import CopterMode
from sitl.ardupilot.vehicle import ArduCopter
from sitl.commands import CommandRequest
from sitl.config import VehicleConfig
from sitl.geo import GeoPoint, LocalFrame
from sitl.multicopter import LandedState, Result, Severity
from sitl.params import PARAM_TYPE_INT8, PARAM_TYPE_INT16, PARAM_TYPE_REAL32

HOME = GeoPoint(47.0, 8.0, 400.0)
FRAME = LocalFrame(HOME)
MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_FRAME_LOCAL_NED = 0, 5, 6, 1
DT = 0.05


def copter(gps_fix_s: float = 10.0, ekf_ready_s: float = 40.0, **params: float) -> ArduCopter:
    cfg = VehicleConfig(autopilot="ardupilot", gps_fix_s=gps_fix_s, ekf_ready_s=ekf_ready_s, extra_params=params)
    return ArduCopter(1, FRAME, cfg)


def run(v: ArduCopter, seconds: float, until=None) -> float:
    """Step the vehicle; return the simulated time taken (until ``until(v)`` if given)."""
    t = 0.0
    while t < seconds:
        v.step(DT)
        t += DT
        if until is not None and until(v):
            return t
    if until is not None:
        raise AssertionError(f"condition not met within {seconds} s")
    return t


def texts(v: ArduCopter) -> list[str]:
    out = [t for _, t in v.statustexts]
    v.statustexts.clear()
    return out


def ready(**params: float) -> ArduCopter:
    """A copter past its boot timeline (GPS fix at 1 s, EKF at 2 s), disarmed in STABILIZE."""
    v = copter(1.0, 2.0, **params)
    run(v, 2.5)
    texts(v)
    return v


def flying(alt: float = 10.0, **params: float) -> ArduCopter:
    v = ready(**params)
    assert v.set_mode(CopterMode.GUIDED) is Result.ACCEPTED
    assert v.arm() is Result.ACCEPTED
    assert v.takeoff(alt) is Result.ACCEPTED
    run(v, 60, lambda v: v.landed_state is LandedState.IN_AIR)
    texts(v)
    return v


def command(v: ArduCopter, cmd: int, *params: float, lat=math.nan, lon=math.nan, alt=math.nan, frame=0, is_int=False):
    p = list(params) + [math.nan] * (4 - len(params))
    req = CommandRequest(cmd, *p[:4], lat=lat, lon=lon, alt=alt, frame=frame, is_int=is_int)
    schedule = ap_streams.new_schedule(v.params, 0.0, {})
    return ap_commands.handle_command(v, schedule, req, 0.0)


# ----- boot timeline and pre-arm checks ------------------------------------------------------


def test_boot_timeline_gps_fix_then_ekf_then_home():
    v = copter(10.0, 40.0)
    assert (v.ahrs_ready, v.gps_fixed, v.position_ok, v.home_set) == (False, False, False, False)
    assert v.gps_fix_type == 1 and not v.reports_position
    run(v, 2.1)
    assert v.ahrs_ready and "EKF3 IMU0 tilt alignment complete" in texts(v)
    run(v, 8.0)
    assert v.gps_fixed and v.gps_fix_type == 3 and v.reports_position and not v.position_ok
    run(v, 30.0)
    assert v.position_ok and v.home_set
    assert {"EKF3 IMU0 origin set", "EKF3 IMU0 is using GPS"} <= set(texts(v))
    assert streams.HOME_POSITION in v.pending_broadcasts  # AP_AHRS::set_home sends MSG_HOME


def test_guided_arming_is_refused_with_the_arm_text_until_the_ekf_uses_gps():
    v = copter(10.0, 40.0)
    v.set_mode(CopterMode.GUIDED)  # disarmed: any mode
    run(v, 3.0)
    texts(v)
    assert v.arm() is Result.FAILED
    assert texts(v) == ["Arm: GPS 1: Bad fix"]
    assert v.statustexts == type(v.statustexts)()  # drained
    run(v, 8.0)
    assert v.arm() is Result.FAILED
    assert texts(v) == ["Arm: Need Position Estimate"]
    run(v, 30.0)
    texts(v)
    assert v.arm() is Result.ACCEPTED and v.armed
    assert texts(v) == ["Arming motors"]


def test_arm_refusal_is_critical_and_forced_arming_still_needs_a_position():
    v = copter(1.0, 40.0)
    v.set_mode(CopterMode.GUIDED)
    run(v, 3.0)
    v.statustexts.clear()
    assert v.arm(force_value=2989.0) is Result.FAILED  # forced: the GPS check is skipped, the mandatory one is not
    assert list(v.statustexts) == [(Severity.CRITICAL, "Arm: Need Position Estimate")]


def test_stabilize_arms_without_gps_once_the_ahrs_is_up():
    v = copter(10.0, 40.0)
    assert v.arm() is Result.FAILED and texts(v) == ["Arm: AHRS: EKF3 still initialising"]
    run(v, 2.1)
    texts(v)
    assert not v.gps_fixed and v.arm() is Result.ACCEPTED and texts(v) == ["Arming motors"]
    # ... but GUIDED, which MAVSDK's takeoff switches to first, needs the position it lacks
    assert v.set_mode(CopterMode.GUIDED) is Result.FAILED
    assert texts(v) == ["Mode change to GUIDED failed: requires position"]
    assert v.mode is CopterMode.STABILIZE


def test_prearm_failures_are_shown_every_30_s_while_disarmed():
    v = copter(10.0, 200.0)
    v.set_mode(CopterMode.GUIDED)
    shown = []
    for _ in range(int(100 / DT)):
        v.step(DT)
        shown += [(round(v.time_s), t) for s, t in v.statustexts if t.startswith("PreArm")]
        v.statustexts.clear()
    assert [t for _, t in shown] == ["PreArm: Need Position Estimate"] * 3
    at = [s for s, _ in shown]  # AP_Arming::update at 1 Hz, PREARM_DISPLAY_PERIOD 30 s
    assert 30 <= at[0] <= 31 and all(30 <= b - a <= 31 for a, b in itertools.pairwise(at))


def test_prearm_check_that_starts_failing_is_reported_within_4_s():
    v = ready()
    run(v, 40.0)  # first periodic display happens (nothing to show: all pass)
    texts(v)
    v.set_mode(CopterMode.GUIDED)
    v.params.set("BATT_LOW_MAH", 10_000)  # more than the pack holds: battery failsafe
    run(v, 5.0)
    assert "PreArm: Battery failsafe" in texts(v)


def test_sys_status_prearm_health_follows_the_checks_for_the_current_mode():
    v = copter(10.0, 40.0)
    run(v, 3.0)
    assert v.prearm_ok  # STABILIZE needs no GPS
    v.set_mode(CopterMode.GUIDED)
    assert not v.prearm_ok
    v.set_mode(CopterMode.LAND)  # not armable, but that is an arm check, not a pre-arm check
    assert v.prearm_ok and v.arm() is Result.FAILED and texts(v)[-1] == "Arm: LAND mode not armable"


# ----- modes ----------------------------------------------------------------------------------


def test_mode_numbers_and_refusals():
    v = ready()
    assert v.set_mode(8) is Result.FAILED and texts(v) == ["No such mode 8"]
    assert v.set_mode(2) is Result.FAILED and texts(v) == ["Mode change to ALT_HOLD failed: not simulated"]
    for mode in CopterMode:
        assert v.set_mode(mode) is Result.ACCEPTED and v.mode is mode  # disarmed: any known mode
    v.set_mode(CopterMode.GUIDED)
    v.arm()
    assert v.set_mode(CopterMode.AUTO) is Result.FAILED
    assert texts(v)[-1] == "Mode change to AUTO failed: init failed"  # no mission
    assert v.set_mode(CopterMode.LOITER) is Result.ACCEPTED
    assert streams.HEARTBEAT in v.pending_broadcasts


def test_takeoff_only_armed_landed_in_guided_or_loiter_and_upward():
    v = ready()
    assert v.takeoff(10.0) is Result.FAILED  # disarmed
    v.arm()
    assert v.takeoff(10.0) is Result.FAILED  # STABILIZE has no user takeoff
    v.set_mode(CopterMode.RTL)
    assert v.takeoff(10.0) is Result.FAILED
    v.set_mode(CopterMode.GUIDED)
    assert v.takeoff(-1.0) is Result.FAILED  # can't take off downwards
    assert v.takeoff(math.nan) is Result.FAILED
    assert v.takeoff(12.0) is Result.ACCEPTED
    run(v, 0.5)
    assert v.landed_state is LandedState.TAKEOFF and v.in_air
    assert v.takeoff(20.0) is Result.FAILED  # already flying
    t = run(v, 60, lambda v: not v._taking_off)
    assert v.relative_alt == pytest.approx(12.0, abs=0.1)
    assert t == pytest.approx(12.0 / 2.5 + 2.5, abs=1.5)  # WP_SPD_UP 2.5 m/s, WP_ACC_Z 1 m/s^2
    assert v.mode is CopterMode.GUIDED and v.landed_state is LandedState.IN_AIR
    run(v, 2.0)
    assert v.relative_alt == pytest.approx(12.0, abs=0.1)  # holds


def test_loiter_takes_a_user_takeoff_too():
    v = ready()
    v.set_mode(CopterMode.LOITER)
    v.arm()
    assert v.takeoff(5.0) is Result.ACCEPTED
    run(v, 30, lambda v: v.relative_alt > 4.9)


def test_guided_on_the_ground_disarms_after_disarm_delay():
    v = ready(DISARM_DELAY=3)
    v.set_mode(CopterMode.GUIDED)
    v.arm()
    t = run(v, 10, lambda v: not v.armed)
    assert t == pytest.approx(3.0, abs=0.1) and "Disarming motors" in texts(v)


def test_disarm_in_the_air_is_refused_unless_forced():
    v = flying()
    assert command(v, 400, 0.0, 0.0).result is Result.FAILED and v.armed
    assert command(v, 400, 0.0, 21196.0).result is Result.ACCEPTED and not v.armed and v.falling
    run(v, 10, lambda v: not v.in_air)


def test_stabilize_in_the_air_without_a_throttle_stick_falls():
    v = flying()
    assert v.set_mode(CopterMode.STABILIZE) is Result.ACCEPTED
    run(v, 5, lambda v: not v.in_air)
    assert v.armed  # then DISARM_DELAY on the ground
    run(v, 11, lambda v: not v.armed)


# ----- reposition, position targets, speed --------------------------------------------------------


def test_reposition_frames_and_mode_rules():
    v = flying(alt=10.0)
    north = FRAME.to_geo(0.0, 50.0)
    v.set_mode(CopterMode.LOITER)
    r = command(v, 192, 0, 0, 0, math.nan, lat=north.lat, lon=north.lon, alt=420.0, frame=MAV_FRAME_GLOBAL_INT,
                is_int=True)
    assert r.result is Result.DENIED  # not GUIDED and no CHANGE_MODE flag
    r = command(v, 192, 0, 1, 0, math.nan, lat=north.lat, lon=north.lon, alt=420.0, frame=MAV_FRAME_LOCAL_NED,
                is_int=True)
    assert r.result is Result.DENIED and "Unknown mavlink coordinate frame 1" in texts(v)
    r = command(v, 192, 0, 1, 0, math.nan, lat=north.lat, lon=north.lon, alt=420.0)  # COMMAND_LONG
    assert r.result is Result.UNSUPPORTED
    r = command(v, 192, 0, 1, 0, math.nan, lat=0.0, lon=0.0, alt=420.0, frame=MAV_FRAME_GLOBAL_INT, is_int=True)
    assert r.result is Result.DENIED  # Location::sanitize
    frames = [(MAV_FRAME_GLOBAL, 420.0), (MAV_FRAME_GLOBAL_INT, 420.0), (MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 20.0)]
    for frame, alt in frames:
        v.set_mode(CopterMode.LOITER)
        r = command(v, 192, 0, 1, 0, math.nan, lat=north.lat, lon=north.lon, alt=alt, frame=frame, is_int=True)
        assert r.result is Result.ACCEPTED and v.mode is CopterMode.GUIDED  # CHANGE_MODE switched it
        assert v.target[2] == pytest.approx(20.0)
    t = run(v, 60, lambda v: abs(v.north - 50.0) < 0.05 and abs(v.up - 20.0) < 0.05)
    assert t == pytest.approx(50.0 / 10.0 + 10.0 / 2.5, abs=2.5)  # WP_SPD 10 m/s, WP_ACC 2.5 m/s^2


def test_reposition_on_the_ground_is_accepted_but_waits():
    v = ready()
    v.set_mode(CopterMode.GUIDED)
    v.arm()
    p = FRAME.to_geo(30.0, 0.0)
    r = command(v, 192, 0, 0, 0, math.nan, lat=p.lat, lon=p.lon, alt=10.0, frame=MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                is_int=True)
    assert r.result is Result.ACCEPTED
    run(v, 2.0)
    assert (v.east, v.up, v.in_air) == (0.0, 0.0, False)


def test_change_speed_overrides_wp_speed_until_the_next_mode_change():
    v = flying()
    assert v.change_speed(1, 0.0) is Result.DENIED
    assert v.change_speed(4, 3.0) is Result.DENIED
    assert v.change_speed(1, 3.0) is Result.ACCEPTED
    p = FRAME.to_geo(0.0, 400.0)
    v.reposition(p.lat, p.lon, 10.0, False)
    run(v, 10.0)
    assert v.horizontal_speed == pytest.approx(3.0, abs=0.05)
    v.set_mode(CopterMode.LOITER)
    assert v.change_speed(1, 3.0) is Result.FAILED  # LOITER has no set_speed_xy
    v.set_mode(CopterMode.GUIDED)
    v.reposition(p.lat, p.lon, 10.0, False)
    run(v, 8.0)
    assert v.horizontal_speed == pytest.approx(10.0, abs=0.05)  # back to WP_SPD


def test_set_position_target_global_int_is_guided_only_and_position_only():
    v = flying()
    p = FRAME.to_geo(0.0, 40.0)
    position_only = 0b0000_1111_1111_1000
    v.set_mode(CopterMode.LOITER)
    relative = MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert not ap_commands.set_position_target_global_int(v, p.lat, p.lon, 15.0, relative, position_only)
    v.set_mode(CopterMode.GUIDED)
    assert not ap_commands.set_position_target_global_int(v, p.lat, p.lon, 15.0, relative, 0b0000_1111_1100_0111)
    assert ap_commands.set_position_target_global_int(v, p.lat, p.lon, 15.0, relative, position_only)
    run(v, 30, lambda v: abs(v.north - 40.0) < 0.05 and abs(v.up - 15.0) < 0.05)


# ----- RTL and LAND -------------------------------------------------------------------------


def test_rtl_climbs_to_rtl_alt_returns_loiters_lands_and_disarms():
    v = flying(alt=5.0, RTL_LOIT_TIME=2000)
    p = FRAME.to_geo(0.0, 80.0)
    v.reposition(p.lat, p.lon, 5.0, False)
    run(v, 40, lambda v: abs(v.north - 80.0) < 0.05)
    assert command(v, 176, 1, 6).result is Result.ACCEPTED  # DO_SET_MODE RTL
    tops, phases = [], []
    t = 0.0
    while v.armed and t < 120:
        v.step(DT)
        t += DT
        tops.append(v.relative_alt)
        phases.append(v._rtl_phase)
    assert not v.armed and not v.in_air and "Disarming motors" in texts(v)
    assert max(tops) == pytest.approx(15.0, abs=0.05)  # RTL_ALT_M default 15
    assert math.hypot(v.east, v.north) < 0.2
    assert phases.count("loiter") * DT == pytest.approx(2.0, abs=0.2)


def test_rtl_near_home_climbs_less_cone_slope():
    v = flying(alt=2.0, RTL_LOIT_TIME=0)
    p = FRAME.to_geo(0.0, 2.0)
    v.reposition(p.lat, p.lon, 2.0, False)
    run(v, 20, lambda v: abs(v.north - 2.0) < 0.02 and v.horizontal_speed < 0.01)
    v.set_mode(CopterMode.RTL)
    top = 0.0
    while v.armed:
        v.step(DT)
        top = max(top, v.relative_alt)
    assert top == pytest.approx(6.0, abs=0.1)  # min(15, max(2 m x slope 3, 2 m))


def test_rtl_alt_final_hovers_instead_of_landing():
    v = flying(alt=5.0, RTL_LOIT_TIME=0, RTL_ALT_FINAL_M=3.0)
    v.set_mode(CopterMode.RTL)
    run(v, 60, lambda v: v._rtl_phase == "final" and abs(v.relative_alt - 3.0) < 0.02)
    run(v, 3.0)
    assert v.armed and v.in_air and v.relative_alt == pytest.approx(3.0, abs=0.02)


def test_land_descends_fast_then_slow_below_land_alt_low_and_disarms_at_touchdown():
    v = flying(alt=30.0)
    assert command(v, 21).result is Result.ACCEPTED and v.mode is CopterMode.LAND
    speeds = {}
    while v.in_air:
        v.step(DT)
        speeds.setdefault(round(v.relative_alt), -v.v_up)
    assert speeds[20] == pytest.approx(1.5, abs=0.05)  # LAND_SPD_HIGH_MS 0: WP_SPD_DN
    assert speeds[5] == pytest.approx(0.5, abs=0.05)  # LAND_SPD_MS below LAND_ALT_LOW_M 10 m
    run(v, 0.2)
    assert not v.armed and v.landed_state is LandedState.ON_GROUND


# ----- battery failsafe ---------------------------------------------------------------------


def test_battery_failsafe_low_capacity_runs_the_configured_action_once():
    v = flying(BATT_LOW_MAH=2600, BATT_FS_LOW_ACT=2, RTL_LOIT_TIME=0)
    v.battery.set_percent(78.0)  # 2574 mAh left of the stock 3300
    run(v, 0.2)
    said = texts(v)
    assert any(t.startswith("Battery 1 is low ") and t.endswith(" mAh") for t in said), said
    assert v.mode is CopterMode.RTL and v.in_failsafe
    v.set_mode(CopterMode.GUIDED)  # the companion may take over: once per level
    run(v, 1.0)
    assert v.mode is CopterMode.GUIDED


def test_battery_failsafe_on_the_ground_disarms_and_blocks_arming():
    v = ready(BATT_LOW_MAH=4000, BATT_FS_LOW_ACT=1)
    v.set_mode(CopterMode.GUIDED)
    v.arm()
    v.battery.set_percent(50.0)
    run(v, 0.2)
    assert not v.armed
    texts(v)
    assert v.arm() is Result.FAILED and texts(v) == ["Arm: Battery failsafe"]
    assert v.swap_battery() and not v.in_failsafe  # the swap's power cycle clears it
    assert v.arm() is Result.ACCEPTED


def test_default_battery_failsafe_is_warning_only():
    v = flying()
    v.params.set("BATT_LOW_MAH", 4000)  # BATT_FS_LOW_ACT stays 0
    v.battery.set_percent(50.0)
    run(v, 0.2)
    assert v.mode is CopterMode.GUIDED and any(t.startswith("Battery 1 is low") for t in texts(v))


# ----- parameters and streams ---------------------------------------------------------------


def test_parameter_names_types_and_set_rules():
    v = ready()
    p = v.params
    assert p["MAV_SYSID"] == 1 and p.get("MAV_SYSID").param_type == PARAM_TYPE_INT16
    assert p.get("DISARM_DELAY").param_type == PARAM_TYPE_INT8
    assert p.get("RTL_ALT_M").param_type == PARAM_TYPE_REAL32 and p["RTL_ALT_M"] == 15.0
    assert all(p[f"MAV1_{s}"] == 0 for s in ("EXT_STAT", "POSITION", "EXTRA1", "EXTRA2", "EXTRA3"))
    assert "RTL_ALT" not in p and "WPNAV_SPEED" not in p and "SYSID_THISMAV" not in p  # 4.7 names
    assert p.set("WP_SPD", 400.0) and p["WP_SPD"] == 400.0  # no range check in AP_Param::set_float
    assert p.set("DISARM_DELAY", 7.9) and p["DISARM_DELAY"] == 7  # C cast truncates
    assert p.set("DISARM_DELAY", 1000) and p["DISARM_DELAY"] == 127  # int8
    assert not p.set("WP_SPD", math.nan) and not p.set("NO_SUCH", 1.0)


def test_a_silly_speed_parameter_does_not_break_the_physics():
    v = flying(WP_SPD=0.0, WP_ACC=-3.0)
    p = FRAME.to_geo(0.0, 30.0)
    v.reposition(p.lat, p.lon, 10.0, False)
    run(v, 30, lambda v: abs(v.north - 30.0) < 0.05)  # non-positive: the firmware's defaults


def test_streams_are_off_until_requested_then_follow_request_data_stream():
    v = ready(MAV1_EXTRA1=4)  # a MAV1_* value set before boot is the link's starting rate
    s = ap_streams.new_schedule(v.params, 0.0, {})
    assert s.due(0.0) == [streams.HEARTBEAT, streams.ATTITUDE]
    ap_streams.request_data_stream(s, v.params, 6, 5, 1, 1.0)  # POSITION at 5 Hz
    assert s.intervals[streams.GLOBAL_POSITION_INT] == pytest.approx(0.2)
    assert s.intervals[streams.LOCAL_POSITION_NED] == pytest.approx(0.2) and v.params["MAV1_POSITION"] == 5
    ap_streams.request_data_stream(s, v.params, 0, 2, 1, 1.0)  # ALL at 2 Hz
    assert all(s.intervals[m] == pytest.approx(0.5) for m in (streams.SYS_STATUS, streams.GPS_RAW_INT,
                                                                 streams.GLOBAL_POSITION_INT, streams.VFR_HUD,
                                                                 streams.BATTERY_STATUS))
    assert s.intervals[streams.EXTENDED_SYS_STATE] is None and s.intervals[streams.HOME_POSITION] is None
    ap_streams.request_data_stream(s, v.params, 2, 9, 0, 1.0)  # start_stop 0 stops
    assert s.intervals[streams.SYS_STATUS] is None
    ap_streams.request_data_stream(s, v.params, 6, 9, 2, 1.0)  # invalid start_stop: ignored
    assert s.intervals[streams.GLOBAL_POSITION_INT] == pytest.approx(0.5)


def test_set_message_interval_semantics():
    v = ready()
    s = ap_streams.new_schedule(v.params, 0.0, {})
    ok = ap_streams.message_interval_result
    assert ok(s, streams.SYS_STATUS, 100_000, 0, 0.0) == (Result.ACCEPTED, None)
    assert s.intervals[streams.SYS_STATUS] == pytest.approx(0.1)
    assert ok(s, streams.SYS_STATUS, 0, 0, 0.0)[0] is Result.ACCEPTED
    assert s.intervals[streams.SYS_STATUS] is None  # 0: back to the group's rate (MAV1_EXT_STAT 0)
    assert ok(s, streams.EXTENDED_SYS_STATE, 1_000_000, 0, 0.0)[0] is Result.ACCEPTED
    assert ok(s, streams.EXTENDED_SYS_STATE, -1, 0, 0.0)[0] is Result.ACCEPTED
    assert s.intervals[streams.EXTENDED_SYS_STATE] is None
    assert ok(s, streams.SYS_STATUS, -7, 0, 0.0)[0] is Result.DENIED
    assert ok(s, streams.SYS_STATUS, 100_000, 1, 0.0)[0] is Result.DENIED  # param3 must be 0
    assert ok(s, 9999, 100_000, 0, 0.0) == (Result.DENIED, "No ap_message for mavlink id (9999)")
    assert ok(s, streams.SYS_STATUS, 120_000_000, 0, 0.0)[0] is Result.ACCEPTED
    assert s.intervals[streams.SYS_STATUS] == pytest.approx(60.0)


def test_command_results_for_requests_and_home():
    v = copter(1.0, 40.0)
    run(v, 2.0)
    assert command(v, 512, 148).result is Result.ACCEPTED
    assert command(v, 512, 12345).result is Result.FAILED
    assert command(v, 410).result is Result.FAILED  # home not set yet
    assert command(v, 520, 0).result is Result.FAILED and command(v, 520, 1).send_now == [streams.AUTOPILOT_VERSION]
    assert command(v, 31999).result is Result.UNSUPPORTED
    assert command(v, 400, 7).result is Result.UNSUPPORTED
    assert command(v, 176, 0, 4).result is Result.DENIED  # no custom-mode flag
    assert command(v, 179, 1).result is Result.FAILED  # set home needs the EKF origin
    run(v, 40.0)
    assert command(v, 410).send_now == [streams.HOME_POSITION]
    p = FRAME.to_geo(5.0, 5.0)
    assert command(v, 179, 0, lat=p.lat, lon=p.lon, alt=400.0).result is Result.ACCEPTED
    assert v.home_enu[:2] == pytest.approx((5.0, 5.0), abs=1e-6)
    assert command(v, 22, 0, 0, 0, 0, alt=5.0, frame=MAV_FRAME_GLOBAL_INT, is_int=True).result is Result.DENIED
