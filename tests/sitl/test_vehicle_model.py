"""The pure vehicle model: modes, arming rules, kinematics, battery (no sockets, no sleeping)."""

from __future__ import annotations

import math

import pytest

from sitl.battery import Battery, BatteryConfig
from sitl.config import VehicleConfig
from sitl.geo import GeoPoint, LocalFrame
from sitl.kinematics import approach_1d, approach_2d
from sitl.multicopter import FORCE_ARM_DISARM_MAGIC as FORCE_MAGIC
from sitl.multicopter import LandedState, Result
from sitl.px4.modes import FlightMode, decode_custom_mode, encode_custom_mode, mode_from_px4
from sitl.px4.vehicle import Px4Vehicle as Vehicle

HOME = GeoPoint(47.397742, 8.545594, 488.0)
FRAME = LocalFrame(HOME)
DT = 0.02


def fast_config(**kw) -> VehicleConfig:
    base = dict(cruise_speed=20.0, accel=10.0, climb_rate=5.0, descent_rate=5.0, land_speed=2.0,
                takeoff_alt=10.0, rtl_return_alt=15.0)
    base.update(kw)
    return VehicleConfig(**base)


def run(vehicle: Vehicle, seconds: float, until=None) -> float:
    """Step the vehicle; return the time at which `until(vehicle)` first held (or seconds)."""
    t = 0.0
    while t < seconds:
        vehicle.step(DT)
        t += DT
        if until is not None and until(vehicle):
            return t
    return t


def airborne(config: VehicleConfig | None = None) -> Vehicle:
    v = Vehicle(1, FRAME, config or fast_config())
    assert v.arm() is Result.ACCEPTED
    assert v.takeoff() is Result.ACCEPTED
    run(v, 30, until=lambda x: x.mode is FlightMode.HOLD)
    return v


def test_px4_custom_mode_encoding_matches_mavsdk():
    assert FlightMode.HOLD.custom_mode == (3 << 24) | (4 << 16)
    assert FlightMode.RTL.custom_mode == (5 << 24) | (4 << 16)
    assert FlightMode.LAND.custom_mode == (6 << 24) | (4 << 16)
    assert FlightMode.TAKEOFF.custom_mode == (2 << 24) | (4 << 16)
    assert decode_custom_mode(encode_custom_mode(4, 5)) == (4, 5)
    assert mode_from_px4(4, 3) is FlightMode.HOLD
    assert mode_from_px4(3, 0) is FlightMode.HOLD  # POSCTL with no pilot holds
    assert mode_from_px4(6, 0) is None  # offboard is not flown


def test_starts_disarmed_on_ground_at_home_with_offset():
    v = Vehicle(3, FRAME, fast_config(), start_east=12.0)
    assert not v.armed and not v.in_air and v.landed_state is LandedState.ON_GROUND
    e, n, _ = FRAME.to_enu(v.home)
    assert e == pytest.approx(12.0, abs=1e-6) and n == pytest.approx(0.0, abs=1e-6)


def test_takeoff_climbs_to_mis_takeoff_alt_and_holds():
    v = Vehicle(1, FRAME, fast_config())
    v.arm()
    assert v.takeoff() is Result.ACCEPTED
    assert v.mode is FlightMode.TAKEOFF
    t = run(v, 30, until=lambda x: x.mode is FlightMode.HOLD)
    assert v.in_air and v.relative_alt == pytest.approx(10.0, abs=0.15)
    assert t < 10.0 / 5.0 + 5.0 / 10.0 + 1.0  # climb time + accel ramp


def test_takeoff_with_explicit_amsl_altitude():
    v = Vehicle(1, FRAME, fast_config())
    v.arm()
    assert v.takeoff(HOME.alt + 20.0) is Result.ACCEPTED
    run(v, 30, until=lambda x: x.mode is FlightMode.HOLD)
    assert v.relative_alt == pytest.approx(20.0, abs=0.15)
    assert v.takeoff(HOME.alt + 10_000) is Result.DENIED


def test_takeoff_while_disarmed_is_accepted_and_climbs_once_armed():
    """PX4: Commander switches to AUTO_TAKEOFF, the Navigator keeps the setpoint, nothing moves
    until armed; then the vehicle climbs straight up where it stands."""
    v = Vehicle(1, FRAME, fast_config(), start_east=5.0)
    assert v.takeoff(HOME.alt + 15.0) is Result.ACCEPTED
    assert v.mode is FlightMode.TAKEOFF and not v.armed
    run(v, 2)
    assert not v.in_air and v.up == 0.0
    assert v.arm() is Result.ACCEPTED and v.mode is FlightMode.TAKEOFF
    run(v, 30, until=lambda x: x.mode is FlightMode.HOLD)
    assert v.relative_alt == pytest.approx(15.0, abs=0.15)
    assert (v.east, v.north) == (pytest.approx(5.0, abs=0.01), pytest.approx(0.0, abs=0.01))


def test_reposition_on_the_ground_is_accepted_but_nothing_moves():
    """PX4: Commander accepts the switch to Hold, the Navigator ignores the point unless armed
    (PR #19776): arming afterwards does not fly there."""
    v = Vehicle(1, FRAME, fast_config())
    target = FRAME.to_geo(0, 100, 10)
    assert v.goto(target.lat, target.lon, target.alt) is Result.ACCEPTED
    assert v.mode is FlightMode.HOLD and v.target is None
    v.arm()
    run(v, 2)
    assert not v.in_air and (v.east, v.north) == (0.0, 0.0)
    assert v.goto(target.lat, target.lon, target.alt) is Result.ACCEPTED  # armed but landed: holds
    run(v, 2)
    assert not v.in_air and (v.east, v.north) == (0.0, 0.0)
    assert v.return_to_launch() is Result.DENIED


def test_reposition_to_an_impossible_point_in_the_air_is_accepted_and_holds():
    v = airborne(fast_config())
    assert v.goto(95.0, 8.0, HOME.alt + 10) is Result.ACCEPTED
    assert v.mode is FlightMode.HOLD


@pytest.mark.parametrize("speed,accel", [(5.0, 3.0), (20.0, 10.0), (50.0, 20.0)])
def test_goto_reaches_point_in_time_speed_implies(speed, accel):
    v = airborne(fast_config(cruise_speed=speed, accel=accel))
    target = FRAME.to_geo(0.0, 100.0, v.up)
    assert v.goto(target.lat, target.lon, target.alt) is Result.ACCEPTED
    t = run(v, 200, until=lambda x: math.hypot(x.east, x.north - 100.0) < 0.05 and x.horizontal_speed < 0.01)
    ideal = 100.0 / speed + speed / accel  # cruise time plus accelerate/brake ramps
    assert t <= ideal * 1.05 + 0.2
    assert t >= 100.0 / speed  # never faster than cruise
    assert v.mode is FlightMode.HOLD


def test_goto_speed_and_yaw_params():
    v = airborne()
    target = FRAME.to_geo(100.0, 0.0, v.up)
    v.goto(target.lat, target.lon, target.alt, speed=5.0)
    run(v, 10)
    assert v.horizontal_speed == pytest.approx(5.0, abs=0.01)
    assert math.degrees(v.yaw_rad) == pytest.approx(90.0, abs=1.0)  # heading east


def test_hold_stops_without_snapping_back():
    v = airborne()
    target = FRAME.to_geo(0.0, 500.0, v.up)
    v.goto(target.lat, target.lon, target.alt)
    run(v, 5)
    north_at_hold = v.north
    assert v.hold() is Result.ACCEPTED
    run(v, 10)
    assert v.horizontal_speed < 0.01
    assert v.north >= north_at_hold  # brakes forward, does not reverse to where Hold was pressed


def test_arming_rules():
    v = Vehicle(1, FRAME, fast_config())
    assert v.disarm() is Result.ACCEPTED  # already disarmed
    assert v.arm() is Result.ACCEPTED
    assert v.arm() is Result.ACCEPTED  # idempotent
    v.takeoff()
    run(v, 1)
    assert v.in_air
    assert v.disarm() is Result.TEMPORARILY_REJECTED  # not in flight (Commander::disarm: not landed)
    assert v.statustexts[-1] == (2, "Disarming denied: not landed")
    assert v.disarm(force=True) is Result.ACCEPTED  # the 21196 kill: motors stop
    assert v.arm() is Result.DENIED  # falling: cannot re-arm in the air
    run(v, 10, until=lambda x: not x.in_air)
    assert not v.in_air and v.up == 0.0
    assert v.arm() is Result.ACCEPTED  # back on the ground


def test_arm_denied_with_critical_battery():
    v = Vehicle(1, FRAME, fast_config(battery_start_pct=5.0))
    assert v.arm() is Result.DENIED
    v.battery.set_percent(50)
    assert v.arm() is Result.ACCEPTED


def test_preflight_auto_disarm():
    v = Vehicle(1, FRAME, fast_config())
    v.arm()
    run(v, v.params["COM_DISARM_PRFLT"] + 0.5)
    assert not v.armed


def test_land_then_auto_disarm():
    v = airborne()
    assert v.land() is Result.ACCEPTED
    assert v.mode is FlightMode.LAND
    run(v, 1)
    assert v.landed_state is LandedState.LANDING
    t_down = run(v, 30, until=lambda x: not x.in_air)
    assert v.armed and v.landed_state is LandedState.ON_GROUND
    t_disarm = run(v, 10, until=lambda x: not x.armed)
    assert t_disarm == pytest.approx(v.params["COM_DISARM_LAND"], abs=0.1)
    assert t_down > 0


def test_land_on_the_ground_cancels_takeoff_and_disarms():
    v = Vehicle(1, FRAME, fast_config())
    v.arm()
    v.takeoff()
    assert v.land() is Result.ACCEPTED
    run(v, v.params["COM_DISARM_LAND"] + 0.2)
    assert not v.in_air and not v.armed


def test_rtl_climbs_returns_home_and_lands():
    v = airborne()
    target = FRAME.to_geo(80.0, 60.0, v.up)
    v.goto(target.lat, target.lon, target.alt)
    run(v, 30, until=lambda x: x.horizontal_speed < 0.01 and x.east > 79)
    assert v.return_to_launch() is Result.ACCEPTED
    max_up = 0.0
    t = 0.0
    while v.in_air and t < 60:
        v.step(DT)
        t += DT
        max_up = max(max_up, v.up)
    assert max_up == pytest.approx(15.0, abs=0.2)  # RTL_RETURN_ALT
    assert math.hypot(v.east, v.north) < 0.5
    run(v, 5, until=lambda x: not x.armed)
    assert not v.armed


def test_set_mode_dispatch():
    v = airborne()
    assert v.set_mode(FlightMode.RTL) is Result.ACCEPTED and v.mode is FlightMode.RTL
    assert v.set_mode(FlightMode.HOLD) is Result.ACCEPTED and v.mode is FlightMode.HOLD
    assert v.set_mode(FlightMode.LAND) is Result.ACCEPTED and v.mode is FlightMode.LAND


def test_parameter_changes_take_effect():
    v = airborne()
    assert v.params.set("MPC_XY_CRUISE", 7.0)
    assert v.params.set("MPC_XY_CRUISE", -3.0)  # PX4 stores it; the flight code flies its default
    assert v.params.set("MPC_XY_CRUISE", 7.0)
    assert not v.params.set("NO_SUCH_PARAM", 1.0)
    target = FRAME.to_geo(0.0, 300.0, v.up)
    v.goto(target.lat, target.lon, target.alt)
    run(v, 10)
    assert v.horizontal_speed == pytest.approx(7.0, abs=0.01)


def test_kinematics_respect_limits_and_converge():
    pos, vel = (0.0, 0.0), (0.0, 0.0)
    max_speed = 0.0
    for _ in range(2000):
        prev = vel
        pos, vel = approach_2d(pos, vel, (30.0, 40.0), 8.0, 2.0, 0.05)
        assert math.hypot(vel[0] - prev[0], vel[1] - prev[1]) <= 2 * 2.0 * 0.05 + 1e-9
        max_speed = max(max_speed, math.hypot(*vel))
    assert pos == (30.0, 40.0) and vel == (0.0, 0.0)
    assert max_speed <= 8.0 + 1e-9
    z, vz = 0.0, 0.0
    for _ in range(1000):
        z, vz = approach_1d(z, vz, 10.0, 3.0, 1.0, 4.0, 0.05)
        assert vz <= 3.0 + 1e-9
    assert z == 10.0


def test_large_dt_is_stable():
    v = airborne()
    target = FRAME.to_geo(0.0, 50.0, v.up)
    v.goto(target.lat, target.lon, target.alt)
    for _ in range(200):
        v.step(0.5)  # a very late tick
    assert math.hypot(v.east, v.north - 50.0) < 0.5


def test_battery_drain_grows_with_speed_and_hover():
    b = Battery.with_percent(100.0, BatteryConfig())
    assert b.draw_a(False, False, 0, 0) < b.draw_a(True, False, 0, 0) < b.draw_a(True, True, 0, 0)
    assert b.draw_a(True, True, 15.0, 0) > b.draw_a(True, True, 5.0, 0)
    assert b.draw_a(True, True, 0, 2.0) > b.draw_a(True, True, 0, 0)
    full_v = b.voltage_v
    b.step(600.0, True, True, 10.0, 0.0)  # 10 minutes of cruising
    assert b.percent == pytest.approx(40.0)  # 18 A for 600 s = 3000 mAh of 5000
    assert b.voltage_v < full_v
    assert b.consumed_mah == pytest.approx(b.current_a * 600.0 / 3.6)


def test_drain_multiplier_and_start_charge():
    v = airborne(fast_config(battery_start_pct=60.0))
    assert v.battery.percent < 60.0
    slow = v.battery.percent
    run(v, 1.0)
    used_normal = slow - v.battery.percent
    v.battery.drain_multiplier = 50.0
    before = v.battery.percent
    run(v, 1.0)
    assert before - v.battery.percent == pytest.approx(50.0 * used_normal, rel=0.05)


def test_empty_battery_forces_land():
    v = airborne()
    v.battery.set_percent(0.0)
    v.step(DT)
    assert v.mode is FlightMode.LAND


def test_battery_failsafe_like_px4_default():
    v = airborne()
    target = FRAME.to_geo(0.0, 100.0, v.up)
    v.goto(target.lat, target.lon, target.alt)
    run(v, 2)
    v.battery.set_percent(6.5)  # below BAT_CRIT_THR (7 %)
    v.step(DT)
    assert v.mode is FlightMode.RTL
    v.goto(target.lat, target.lon, target.alt)  # the companion may override once
    v.step(DT)
    assert v.mode is FlightMode.HOLD
    v.battery.set_percent(4.0)  # below BAT_EMERGEN_THR (5 %)
    v.step(DT)
    assert v.mode is FlightMode.LAND
    w = airborne()
    w.params.set("COM_LOW_BAT_ACT", 0)  # warn only
    w.battery.set_percent(3.0)
    run(w, 0.5)
    assert w.mode is FlightMode.HOLD


def test_kill_and_battery_swap():
    v = airborne()
    assert not v.swap_battery()  # flying
    v.kill()
    run(v, 10, until=lambda x: not x.in_air)
    assert v.killed and not v.armed and not v.in_air
    assert v.arm() is Result.DENIED
    w = Vehicle(2, FRAME, fast_config(battery_start_pct=20.0))
    assert w.swap_battery() and w.battery.percent == 100.0
    w.arm()
    assert not w.swap_battery()  # armed


def test_force_magic_constant():
    assert FORCE_MAGIC == 21196.0
