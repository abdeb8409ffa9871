"""PX4 rules taken from the real-SITL fixture (px4-sih-main-2026-03-02): NaN and out-of-range
params, stream ids, the parameter store, the RTL's landed state. Pure, in simulated time."""

from __future__ import annotations

import math

import pytest

from sitl import streams
from sitl.commands import CommandRequest
from sitl.config import VehicleConfig
from sitl.geo import GeoPoint, LocalFrame
from sitl.multicopter import LandedState, Result, Severity
from sitl.px4 import c_casts
from sitl.px4 import commands as px4_commands
from sitl.px4 import params as px4_params
from sitl.px4.modes import FlightMode
from sitl.px4.personality import PX4
from sitl.px4.vehicle import Px4Vehicle

FRAME = LocalFrame(GeoPoint(47.0, 8.0, 400.0))
NAN, INF = math.nan, math.inf


def vehicle(**config) -> Px4Vehicle:
    return Px4Vehicle(1, FRAME, VehicleConfig(px4_unused_params="accept", **config))


def airborne(**config) -> Px4Vehicle:
    v = vehicle(takeoff_alt=10.0, **config)
    assert v.arm() is Result.ACCEPTED and v.takeoff() is Result.ACCEPTED
    while v.mode is FlightMode.TAKEOFF:
        v.step(0.05)
    return v


def send(v: Px4Vehicle, command: int, *params: float, schedule=None, **kw):
    p = list(params) + [NAN] * (7 - len(params))
    req = CommandRequest(command, p[0], p[1], p[2], p[3], p[4], p[5], p[6], **kw)
    return px4_commands.handle_command(v, schedule or PX4.new_schedule(v, 0.0, {}), req, 0.0)


def test_c_casts_as_x86_gcc():
    assert c_casts.uint8(NAN) == 0 and c_casts.uint8(99.7) == 99 and c_casts.uint8(257.0) == 1
    assert c_casts.uint16_roundf(NAN) == 0 and c_casts.uint16_roundf(-1.0) == 65535
    assert c_casts.uint16_roundf(241.5) == 242  # roundf: halves away from zero
    assert c_casts.int8_lroundf(NAN) == 0 and c_casts.int8_lroundf(INF) == 0
    assert c_casts.int8_lroundf(1.4) == 1 and c_casts.int8_lroundf(2.0) == 2 and c_casts.int8_lroundf(255.0) == -1
    assert c_casts.int_plus_half(NAN) == c_casts.INT32_MIN and c_casts.int_plus_half(104.6) == 105


@pytest.mark.parametrize("message_id, result", [(105, Result.ACCEPTED), (31, Result.ACCEPTED), (30, Result.ACCEPTED),
                                                (9999, Result.FAILED), (0, Result.FAILED)])
def test_set_message_interval_knows_every_px4_stream(message_id, result):
    assert send(vehicle(), 511, message_id, -1.0, 0, 0, 0, 0, 0).result is result


def test_set_message_interval_nan():
    v = vehicle()
    schedule = PX4.new_schedule(v, 0.0, {})
    schedule.put(streams.GLOBAL_POSITION_INT, 0.5, 0.0)
    assert send(v, 511, streams.GLOBAL_POSITION_INT, NAN, 0, 0, 0, 0, 0, schedule=schedule).result is Result.ACCEPTED
    assert schedule.intervals[streams.GLOBAL_POSITION_INT] == schedule.defaults[streams.GLOBAL_POSITION_INT]
    # a NaN id is INT32_MIN, which as a uint16_t is HEARTBEAT's id: its rate changes
    assert send(v, 511, NAN, 200_000, 0, 0, 0, 0, 0, schedule=schedule).result is Result.ACCEPTED
    assert schedule.intervals[streams.HEARTBEAT] == pytest.approx(0.2)


def test_request_message_ids():
    v = vehicle()
    assert send(v, 512, NAN).send_now == [streams.HEARTBEAT]
    assert send(v, 512, 9999).result is Result.DENIED
    assert send(v, 512, 147.4).send_now == [streams.BATTERY_STATUS]


def test_arm_disarm_action_is_int8_lroundf():
    v = vehicle()
    out = send(v, 400, 2.0, 0.0)
    assert out.ack is False and not v.armed
    assert (Severity.CRITICAL, "Unsupported ARM_DISARM param: 2.000") in v.statustexts
    assert send(v, 400, NAN, 0.0).result is Result.ACCEPTED and not v.armed  # NaN -> 0: disarm
    assert send(v, 400, 1.2, 0.0).result is Result.ACCEPTED and v.armed


def test_set_mode_is_acked_by_the_receiver_whatever_it_says():
    v = airborne()
    assert send(v, 176, NAN, NAN, 0.0).result is Result.ACCEPTED and v.mode is FlightMode.HOLD
    assert send(v, 176, 1.0, 99.0, 0.0).result is Result.ACCEPTED and v.mode is FlightMode.HOLD
    assert (Severity.CRITICAL, "Unsupported main mode") in v.statustexts
    assert send(v, 176, 1.0, 4.0, 5.0).result is Result.ACCEPTED and v.mode is FlightMode.RTL


def test_change_speed_is_a_runtime_cruise_speed():
    v = airborne()
    for speed in (NAN, INF, -5.0, 3.0):
        assert send(v, 178, 1.0, speed, -1.0).result is Result.ACCEPTED
    assert v.params["MPC_XY_CRUISE"] == 5.0  # the parameter is not written
    target = FRAME.to_geo(0.0, 200.0, v.up)
    assert send(v, 192, -1.0, 1.0, 0.0, NAN, target.lat, target.lon, target.alt).result is Result.ACCEPTED
    for _ in range(300):
        v.step(0.05)
    assert v.horizontal_speed == pytest.approx(5.0, abs=0.01)  # a reposition without speed resets it
    assert send(v, 178, 1.0, INF, -1.0).result is Result.ACCEPTED
    for _ in range(100):
        v.step(0.05)
    assert v.horizontal_speed == pytest.approx(12.0, abs=0.01)  # infinity, capped at MPC_XY_VEL_MAX


@pytest.mark.parametrize("lat, lon, alt", [(95.0, 8.0, 420.0), (47.0, 8.0, NAN), (47.0, 8.0, INF), (NAN, NAN, 420.0)])
def test_reposition_with_invalid_values_is_accepted_and_never_flies_to_them(lat, lon, alt):
    v = airborne()
    before = (v.east, v.north, v.up)
    assert send(v, 192, -1.0, 1.0, 0.0, NAN, lat, lon, alt, frame=5, is_int=True).result is Result.ACCEPTED
    for _ in range(200):
        v.step(0.05)
    assert all(math.isfinite(x) for x in (v.east, v.north, v.up))
    if not math.isfinite(alt):
        assert v.up == pytest.approx(before[2], abs=0.2)  # NaN / inf altitude: the current one
    else:
        assert v.up == pytest.approx(20.0, abs=0.2)  # an altitude change only
    if lat == 95.0 or math.isnan(lat):
        assert math.hypot(v.east - before[0], v.north - before[1]) < 0.5


def test_param_store_keeps_what_it_is_sent_and_the_cruise_speed_is_constrained():
    v = vehicle()
    assert v.params.set("MPC_XY_CRUISE", NAN) and math.isnan(v.params["MPC_XY_CRUISE"])
    v.step(0.1)
    assert math.isnan(v.params["MPC_XY_CRUISE"])  # NaN > MPC_XY_VEL_MAX is false: it stays
    assert v.params.set("MPC_XY_CRUISE", 1e6) and v.params["MPC_XY_CRUISE"] == 1e6
    v.step(0.1)
    assert v.params["MPC_XY_CRUISE"] == 12.0
    assert (Severity.CRITICAL, "Cruise speed has been constrained by max speed") in v.statustexts
    assert px4_params.usable("MPC_XY_CRUISE", NAN) == 5.0 and px4_params.usable("RTL_RETURN_ALT", 0.0) == 0.0


def test_rtl_return_alt_stock_default_and_option():
    assert px4_params.new_table()["RTL_RETURN_ALT"] == 30.0
    assert px4_params.new_table(VehicleConfig(rtl_return_alt=60.0))["RTL_RETURN_ALT"] == 60.0


def test_rtl_over_home_turns_to_home_yaw_before_landing():
    v = airborne(rtl_return_alt=10.0)
    out = FRAME.to_geo(0.0, 30.0, v.up)
    v.goto(out.lat, out.lon, out.alt)
    for _ in range(400):
        v.step(0.05)
    home = FRAME.to_geo(0.0, 0.0, v.up)
    v.goto(home.lat, home.lon, home.alt)  # back over home, heading south
    for _ in range(400):
        v.step(0.05)
    assert abs(math.degrees(v.yaw_rad) - 180.0) < 5.0
    assert v.return_to_launch() is Result.ACCEPTED
    for _ in range(40):
        v.step(0.05)
    assert v.landed_state is LandedState.IN_AIR  # 2 s in: still turning to home's yaw
    for _ in range(60):
        v.step(0.05)
    assert v.landed_state is LandedState.LANDING
    assert abs(math.degrees(v.yaw_rad) % 360.0) < 12.0 or abs(math.degrees(v.yaw_rad) % 360.0) > 348.0


def test_rtl_from_far_lands_without_turning():
    v = airborne(rtl_return_alt=10.0)
    out = FRAME.to_geo(0.0, 30.0, v.up)
    v.goto(out.lat, out.lon, out.alt)
    for _ in range(400):
        v.step(0.05)
    assert v.return_to_launch() is Result.ACCEPTED
    while v.landed_state is not LandedState.LANDING:
        v.step(0.05)
    assert math.hypot(v.east, v.north) < 0.5 and abs(math.degrees(v.yaw_rad) - 180.0) < 5.0


@pytest.mark.parametrize("state", ["disarmed", "armed on the ground", "in the air"])
def test_reposition_values_never_change_the_answer(state):
    """Commander answers DO_REPOSITION by the vehicle's state, not by its values: every bad value
    gets the answer a valid reposition gets in that state (on the ground that answer is
    Commander's mode switch)."""
    v = airborne() if state == "in the air" else vehicle()
    if state == "armed on the ground":
        v.arm()
    good = FRAME.to_geo(0.0, 20.0, 20.0)
    answers = {send(v, 192, -1.0, 1.0, 0.0, NAN, lat, lon, alt, frame=5, is_int=is_int).result
               for lat, lon, alt, is_int in ((good.lat, good.lon, good.alt, True), (95.0, good.lon, good.alt, True),
                                             (good.lat, good.lon, NAN, True), (good.lat, good.lon, INF, True),
                                             (NAN, NAN, good.alt, False))}
    assert len(answers) == 1
