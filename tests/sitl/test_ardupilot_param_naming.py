"""ArduCopter parameter naming by build (--ardupilot-params) and the stock battery capacity,
as the real-SITL fixture arducopter-4.7.0-dev (90700977c5, 2025-05-02) recorded them."""

from __future__ import annotations

import math

import pytest

from sitl.ardupilot import params as ap_params
from sitl.ardupilot.modes import CopterMode
from sitl.ardupilot.vehicle import ArduCopter
from sitl.cli import build_run_parser, config_from_args
from sitl.config import VehicleConfig
from sitl.geo import GeoPoint, LocalFrame
from sitl.multicopter import Result
from sitl.params import PARAM_TYPE_INT16, PARAM_TYPE_INT32, PARAM_TYPE_REAL32

FRAME = LocalFrame(GeoPoint(41.3905, -73.957, 55.0))
LEGACY = "4.7-dev-2025-05"


def legacy_config(**kw) -> VehicleConfig:
    return VehicleConfig(autopilot="ardupilot", ardupilot_params=LEGACY, gps_fix_s=0.0, ekf_ready_s=0.0, **kw)


def test_legacy_names_types_and_defaults():
    table = ap_params.new_table(legacy_config())
    for name, ptype, default in (("RTL_ALT", PARAM_TYPE_INT32, 1500), ("WPNAV_SPEED", PARAM_TYPE_REAL32, 1000),
                                 ("LAND_SPEED", PARAM_TYPE_INT16, 50), ("WPNAV_SPEED_UP", PARAM_TYPE_REAL32, 250)):
        p = table.get(name)
        assert p is not None and p.param_type == ptype and p.value == default, name
    for gone in ("RTL_ALT_M", "WP_SPD", "LAND_SPD_MS", "WP_SPD_UP"):
        assert gone not in table
    assert "RTL_LOIT_TIME" in table and "MAV_SYSID" in table  # not renamed
    assert len(table) == len(ap_params.new_table())  # one for one
    four_seven = ap_params.new_table()
    assert "RTL_ALT_M" in four_seven and "RTL_ALT" not in four_seven


def test_integer_param_set_is_constrained_to_its_type():
    table = ap_params.new_table(legacy_config())
    assert table.set("LAND_SPEED", 1e6) and table["LAND_SPEED"] == 32767  # AP_Param::set_float
    assert not table.set("LAND_SPEED", math.nan) and table["LAND_SPEED"] == 32767
    assert table.set("LAND_SPEED", 49.995) and table["LAND_SPEED"] == 50  # + 0.01 before the cast
    assert table.set("RTL_ALT", -3e10) and table["RTL_ALT"] == -(2**31)


def test_options_map_to_the_legacy_units():
    table = ap_params.new_table(legacy_config(rtl_return_alt=25.0, cruise_speed=12.0, land_speed=0.7))
    assert table["RTL_ALT"] == 2500 and table["WPNAV_SPEED"] == pytest.approx(1200.0)
    assert table["LAND_SPEED"] == 70


def test_the_vehicle_flies_the_same_by_either_name():
    def rtl_peak(config: VehicleConfig, name: str, value: float) -> float:
        v = ArduCopter(1, FRAME, config)
        assert v.params.set(name, value) and v.params.set("RTL_CONE_SLOPE", 0.0)  # no cone over home
        v.step(1.0)
        assert v.set_mode(CopterMode.GUIDED) is Result.ACCEPTED and v.arm() is Result.ACCEPTED
        assert v.takeoff(5.0) is Result.ACCEPTED
        for _ in range(200):
            v.step(0.05)
        v.set_mode(CopterMode.RTL)
        peak = 0.0
        for _ in range(400):
            v.step(0.05)
            peak = max(peak, v.relative_alt)
        return peak

    legacy = rtl_peak(legacy_config(), "RTL_ALT", 2000)
    new = rtl_peak(VehicleConfig(autopilot="ardupilot", gps_fix_s=0.0, ekf_ready_s=0.0), "RTL_ALT_M", 20.0)
    assert legacy == pytest.approx(20.0, abs=0.1) and new == pytest.approx(legacy, abs=1e-6)
    assert ap_params.SiView(ap_params.new_table(legacy_config()))["WP_SPD"] == pytest.approx(10.0)


def test_stock_battery_capacity_unless_given():
    assert ap_params.new_table()["BATT_CAPACITY"] == 3300  # AP_BATT_MONITOR_BATTERY_CAPACITY
    v = ArduCopter(1, FRAME, VehicleConfig(autopilot="ardupilot"))
    assert v.battery.config.capacity_mah == 3300
    given = VehicleConfig(autopilot="ardupilot", capacity_mah=5000.0)
    assert ap_params.new_table(given)["BATT_CAPACITY"] == 5000
    assert ArduCopter(1, FRAME, given).battery.config.capacity_mah == 5000


def test_cli_option():
    args = build_run_parser().parse_args(["--autopilot", "ardupilot", "--ardupilot-params", LEGACY,
                                          "--rtl-alt", "30", "--param", "LAND_SPEED=60"])
    cfg = config_from_args(args)
    assert cfg.vehicle.ardupilot_params == LEGACY and cfg.vehicle.capacity_mah is None
    table = ap_params.new_table(cfg.vehicle)
    assert table["RTL_ALT"] == 3000 and table["LAND_SPEED"] == 60
    px4 = config_from_args(build_run_parser().parse_args(["--capacity-mah", "4000"]))
    assert px4.vehicle.battery_for(5000.0).capacity_mah == 4000
    with pytest.raises(ValueError):
        config_from_args(build_run_parser().parse_args(["--autopilot", "ardupilot", "--param", "RTL_ALT=2000"]))
