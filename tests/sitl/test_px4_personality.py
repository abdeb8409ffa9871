"""PX4-specific behaviour in simulated time: the COMMAND_INT frame rule, unused params and the SIH battery."""

from __future__ import annotations

import math

import pytest

from sitl.commands import CommandRequest
from sitl.config import VehicleConfig
from sitl.geo import GeoPoint, LocalFrame
from sitl.multicopter import Result
from sitl.px4 import commands as px4_commands
from sitl.px4.personality import PX4
from sitl.px4.vehicle import Px4Vehicle

FRAME = LocalFrame(GeoPoint(47.0, 8.0, 400.0))


def airborne(**config) -> Px4Vehicle:
    v = Px4Vehicle(1, FRAME, VehicleConfig(takeoff_alt=10.0, **config))
    assert v.arm() is Result.ACCEPTED and v.takeoff() is Result.ACCEPTED
    while v.mode.name == "TAKEOFF":
        v.step(0.05)
    return v


def reposition(v: Px4Vehicle, frame: int, alt: float, is_int: bool = True) -> Result:
    p = FRAME.to_geo(0.0, 30.0)
    req = CommandRequest(192, -1.0, 1.0, 0.0, math.nan, p.lat, p.lon, alt, frame=frame, is_int=is_int)
    schedule = PX4.new_schedule(v, 0.0, {})
    return px4_commands.handle_command(v, schedule, req, 0.0).result


@pytest.mark.parametrize("frame", [0, 1, 3, 6, 10, 11])
def test_command_int_outside_global_int_is_refused_with_unsupported_mav_frame(frame):
    v = airborne(px4_command_int_frames="global-int")
    assert reposition(v, frame, 420.0) is Result.COMMAND_UNSUPPORTED_MAV_FRAME
    assert list(v.statustexts) == []  # PX4_ERR: a console line, no STATUSTEXT (mavlink_receiver.cpp)
    assert list(v.console_lines) == ["ERROR [mavlink] frame invalid for command 192"]
    assert v.target[1] == pytest.approx(0.0)  # nothing happened


def test_every_command_int_is_checked_not_only_positions():
    v = airborne(px4_command_int_frames="global-int")
    req = CommandRequest(511, 33, 100_000, frame=0, is_int=True)  # SET_MESSAGE_INTERVAL as COMMAND_INT
    outcome = px4_commands.handle_command(v, PX4.new_schedule(v, 0.0, {}), req, 0.0)
    assert outcome.result is Result.COMMAND_UNSUPPORTED_MAV_FRAME


@pytest.mark.parametrize("frames", ["global-int", "any"])
def test_global_int_and_command_long_are_accepted(frames):
    v = airborne(px4_command_int_frames=frames)
    assert reposition(v, 5, 420.0) is Result.ACCEPTED and v.target[1] == pytest.approx(30.0)
    assert reposition(v, 0, 420.0, is_int=False) is Result.ACCEPTED  # COMMAND_LONG has no frame field
    assert not v.statustexts


def test_frame_any_is_the_default_as_px4_releases_and_main_since_the_revert():
    assert VehicleConfig().px4_command_int_frames == "any"  # PR #26626 reverted #26408's check
    v = airborne()
    assert reposition(v, 0, 420.0) is Result.ACCEPTED and not v.console_lines  # MAVSDK's goto_location frame


def test_frame_any_models_px4_that_ignores_the_frame_except_relative_altitude():
    v = airborne(px4_command_int_frames="any")
    assert reposition(v, 0, 420.0) is Result.ACCEPTED and v.target[2] == pytest.approx(20.0)
    assert reposition(v, 6, 15.0) is Result.ACCEPTED and v.target[2] == pytest.approx(15.0)


def test_sih_battery_drains_linearly_armed_floors_at_min_pct_and_resets_disarmed():
    v = Px4Vehicle(1, FRAME, VehicleConfig(battery_model="px4-sih", takeoff_alt=10.0))
    assert {"SIM_BAT_DRAIN", "SIM_BAT_MIN_PCT"} <= set(v.params.names())
    assert v.params["SIM_BAT_DRAIN"] == 60.0 and v.params["SIM_BAT_MIN_PCT"] == 50.0
    v.battery.set_percent(80.0)
    v.step(0.1)
    assert v.battery.percent == 100.0  # disarmed: full again (BatterySimulator::Run)
    v.arm()
    v.takeoff()
    for _ in range(200):
        v.step(0.05)
    assert v.battery.percent == pytest.approx(100.0 - 10.0 * 100.0 / 60.0, abs=0.2)  # 10 s of 60
    for _ in range(800):
        v.step(0.05)
    assert v.battery.percent == pytest.approx(50.0)  # SIM_BAT_MIN_PCT
    assert not v.battery.measures_current and v.battery.consumed_mah == -1
    v.params.set("SIM_BAT_MIN_PCT", 5.0)
    v.params.set("SIM_BAT_DRAIN", 10.0)
    for _ in range(40):
        v.step(0.05)
    assert v.battery.percent == pytest.approx(30.0, abs=1.0)  # parameters apply at once
    v.land()
    while v.armed:
        v.step(0.05)
    v.step(0.05)
    assert v.battery.percent == 100.0


def test_sih_battery_is_a_px4_option_only():
    with pytest.raises(ValueError, match="px4-sih"):
        VehicleConfig(autopilot="ardupilot", battery_model="px4-sih").validate()
