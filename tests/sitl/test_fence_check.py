"""Geofence geometry and enforcement (pure, simulated time): PX4 and ArduCopter.

Each test states the autopilot rule it checks; the sources are cited in sitl/fence_check.py,
sitl/px4/vehicle.py and sitl/ardupilot/vehicle.py.
"""

from __future__ import annotations

import math

import pytest

from sitl import fence_check as fc
from sitl import streams
from sitl.ardupilot.modes import CopterMode
from sitl.ardupilot.vehicle import ArduCopter
from sitl.config import VehicleConfig
from sitl.control import handle_request
from sitl.fence import Circle, Fence, LatLon, Polygon
from sitl.geo import GeoPoint, LocalFrame
from sitl.multicopter import Result, Severity
from sitl.px4.modes import FlightMode
from sitl.px4.vehicle import Px4Vehicle
from sitl.truth import truth_record

HOME = GeoPoint(47.397742, 8.545594, 488.0)
FRAME = LocalFrame(HOME)
DT = 0.02


def ll(east: float, north: float) -> LatLon:
    g = FRAME.to_geo(east, north)
    return LatLon(g.lat, g.lon)


def square(half: float, inclusion: bool = True, east: float = 0.0, north: float = 0.0) -> Polygon:
    return Polygon(tuple(ll(east + x, north + y) for x, y in ((-half, -half), (half, -half), (half, half),
                                                              (-half, half))), inclusion)


def geo(east: float, north: float, up: float = 0.0) -> GeoPoint:
    return FRAME.to_geo(east, north, up)


def run(v, seconds: float, until=None) -> float:
    t = 0.0
    while t < seconds:
        v.step(DT)
        t += DT
        if until is not None and until(v):
            return t
    if until is not None:
        raise AssertionError(f"condition not met within {seconds} s")
    return t


def texts(v) -> list[str]:
    out = [t for _, t in v.statustexts]
    v.statustexts.clear()
    return out


# ----- geometry -------------------------------------------------------------------------------------

@pytest.mark.parametrize("point,inside", [((0, 0), True), ((49, 49), True), ((51, 0), False), ((0, -60), False)])
def test_polygon_inclusion_both_ray_casts_agree(point, inside):
    poly = square(50)
    g = geo(*point)
    assert fc.px4_inside_polygon(poly, g.lat, g.lon) is inside
    assert fc.ardupilot_polygon_outside(poly, g.lat, g.lon) is (not inside)


def test_ardupilot_drops_a_closing_vertex_equal_to_the_first():
    poly = square(50)
    closed = Polygon((*poly.vertices, poly.vertices[0]), True)
    g = geo(10, 10)
    assert not fc.ardupilot_polygon_outside(closed, g.lat, g.lon)


def test_px4_every_item_must_pass_and_an_empty_fence_accepts_all():
    fence = Fence(polygons=(square(50), square(10, inclusion=False, east=20)))
    for point, ok in (((0, 0), True), ((20, 0), False), ((80, 0), False)):
        g = geo(*point)
        assert fc.px4_inside_polygons_and_circles(fence, FRAME, g.lat, g.lon) is ok
    # two inclusions: their intersection (checksPass &= ...)
    two = Fence(polygons=(square(50), square(50, east=60)))
    assert fc.px4_inside_polygons_and_circles(two, FRAME, *_ll(geo(30, 0)))
    assert not fc.px4_inside_polygons_and_circles(two, FRAME, *_ll(geo(0, 0)))
    assert fc.px4_inside_polygons_and_circles(Fence(return_point=ll(0, 0)), FRAME, *_ll(geo(1e4, 0)))


def _ll(g: GeoPoint) -> tuple[float, float]:
    return g.lat, g.lon


def test_px4_max_distance_and_altitude_and_how_far_outside():
    g = geo(0, 120, 40)
    r = fc.px4_check(Fence(), FRAME, g.lat, g.lon, g.alt, HOME, max_hor_dist=100, max_ver_dist=30)
    assert r.max_dist_triggered and r.max_alt_triggered and not r.custom_fence_triggered
    assert r.distance_outside_m == pytest.approx(20, abs=0.1)
    g = geo(0, 70)
    r = fc.px4_check(Fence(polygons=(square(50),)), FRAME, g.lat, g.lon, g.alt, HOME, 0, 0)
    assert r.custom_fence_triggered and r.distance_outside_m == pytest.approx(20, abs=0.1)
    assert not fc.px4_check(Fence(polygons=(square(50),)), FRAME, *_ll(geo(0, 0)), HOME.alt, HOME, 0, 0).breached


def test_circles_inclusion_and_exclusion():
    fence = Fence(circles=(Circle(ll(0, 0), 100, True), Circle(ll(50, 0), 10, False)))
    assert fc.px4_inside_polygons_and_circles(fence, FRAME, *_ll(geo(0, 50)))
    assert not fc.px4_inside_polygons_and_circles(fence, FRAME, *_ll(geo(50, 5)))
    assert not fc.px4_inside_polygons_and_circles(fence, FRAME, *_ll(geo(0, 101)))
    breached, d = fc.ardupilot_polygon_breached(fence, FRAME, *_ll(geo(0, 110)))
    assert breached and d == pytest.approx(10, abs=0.1)
    breached, d = fc.ardupilot_polygon_breached(fence, FRAME, *_ll(geo(0, 90)))
    assert not breached and d < 0


def test_ardupilot_inclusion_union_option():
    fence = Fence(polygons=(square(20), square(20, east=100)))
    assert fc.ardupilot_polygon_breached(fence, FRAME, *_ll(geo(0, 0)))[0]  # intersection: outside one
    assert not fc.ardupilot_polygon_breached(fence, FRAME, *_ll(geo(0, 0)), options=fc.OPTION_INCLUSION_UNION)[0]
    assert fc.ardupilot_polygon_breached(fence, FRAME, *_ll(geo(50, 0)), options=fc.OPTION_INCLUSION_UNION)[0]
    assert fc.ardupilot_polygon_breached(Fence(), FRAME, *_ll(geo(1e4, 0))) == (False, 0.0)


def test_fence_names_as_ardupilot_joins_them():
    assert fc.fence_names(fc.POLYGON) == "Polygon fence"
    assert fc.fence_names(fc.ALT_MAX | fc.POLYGON) == "Max Alt and Polygon fences"
    assert fc.fence_names(fc.ALT_MAX | fc.CIRCLE | fc.POLYGON) == "Max Alt, Circle and Polygon fences"


# ----- wind ------------------------------------------------------------------------------------------

def px4(**params: float) -> Px4Vehicle:
    cfg = VehicleConfig(cruise_speed=5.0, takeoff_alt=10.0, rtl_return_alt=15.0, extra_params=params)
    v = Px4Vehicle(1, FRAME, cfg)
    v.fence = Fence(polygons=(square(50),))
    return v


def px4_airborne(**params: float) -> Px4Vehicle:
    v = px4(**params)
    assert v.arm() is Result.ACCEPTED and v.takeoff() is Result.ACCEPTED
    run(v, 30, until=lambda x: x.mode is FlightMode.HOLD and x.in_air)
    texts(v)
    return v


@pytest.mark.parametrize("kw,error", [
    (dict(east=math.nan, north=0, seconds=5), "'east' must be a finite number"),
    (dict(east=25, north=25, seconds=5), "wind speed must be at most 30 m/s"),
    (dict(east=1, north=0, seconds=0), "'seconds' must be in (0, 120]"),
    (dict(east=1, north=0, seconds=121), "'seconds' must be in (0, 120]"),
])
def test_wind_inputs_are_bounded(kw, error):
    with pytest.raises(ValueError, match=error.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")
                       .replace("]", r"\]")):
        px4().set_wind(**kw)


def test_wind_displaces_only_an_airborne_vehicle_and_stops_after_its_time():
    v = px4(GF_ACTION=0)
    v.set_wind(4, 0, 2)
    run(v, 1)
    assert v.east == 0  # on the ground: nothing
    v = px4_airborne(GF_ACTION=0)
    v.set_wind(10, 0, 2)
    run(v, 2)
    assert v.east > 5  # 10 m/s for 2 s against a Hold that pushes back at 5 m/s
    east = v.east
    run(v, 10)
    assert v.east < east  # the gust is over: Hold flies back to its point


def test_wind_control_action_and_truth_field():
    v = px4_airborne()

    class FakeEndpoint:
        vehicle = v
        link_up = True
        local_port = 1

    class FakeFleet:
        vehicle_ids = (1,)

        def endpoint(self, vid):
            return FakeEndpoint()

    reply = handle_request(b'{"vehicle": 1, "action": "wind", "east": 12, "north": 0, "seconds": 20}', FakeFleet())
    assert reply["ok"] and v.wind_east == 12 and v.wind_left_s == 20
    assert reply["state"]["fence_breach"] is False
    bad = handle_request(b'{"vehicle": 1, "action": "wind", "east": 40, "north": 0, "seconds": 2}', FakeFleet())
    assert not bad["ok"] and "at most 30" in bad["error"]
    missing = handle_request(b'{"vehicle": 1, "action": "wind", "east": 1, "seconds": 2}', FakeFleet())
    assert missing["error"] == "'north' must be a finite number"


# ----- PX4 enforcement ---------------------------------------------------------------------------

def test_px4_wind_out_of_the_fence_holds_then_returns_gf_action_3():
    v = px4_airborne(GF_ACTION=3)
    v.set_wind(12, 0, 30)
    t = run(v, 30, until=lambda x: x.fence_breached)
    assert 45 < v.east < 52 and truth_record(v, t)["fence_breach"] is True
    seen = texts(v)
    assert seen[0] == "Geofence: approaching or outside geofence"
    assert "Failsafe activated: entering Hold for 5 seconds\t" in seen and v.mode is FlightMode.HOLD
    run(v, 5.2, until=lambda x: x.mode is FlightMode.RTL)
    assert "Failsafe activated\t" in texts(v)
    v.wind_left_s = 0
    run(v, 120, until=lambda x: not x.armed)
    assert math.hypot(v.east, v.north) < 1 and not v.fence_breached


def test_px4_default_gf_action_is_hold_and_gf_action_0_does_nothing():
    v = px4_airborne()
    assert v.params["GF_ACTION"] == 2
    v.set_wind(12, 0, 10)
    run(v, 12, until=lambda x: x.fence_breached)
    assert texts(v) == ["Geofence: approaching or outside geofence", "Failsafe activated\t"]
    assert v.mode is FlightMode.HOLD
    v = px4_airborne(GF_ACTION=0)
    v.set_wind(12, 0, 10)
    run(v, 10)
    assert v.east > 50 and not v.fence_breached and v.mode is FlightMode.HOLD and texts(v) == []


def test_px4_reposition_outside_the_fence_is_acked_but_dropped():
    v = px4_airborne(GF_ACTION=3)
    out = geo(100, 0, 10)
    assert v.goto(out.lat, out.lon, out.alt) is Result.ACCEPTED
    assert texts(v) == ["Reposition is outside geofence\t"] and v.mode is FlightMode.HOLD
    run(v, 10)
    assert abs(v.east) < 1
    inside = geo(30, 0, 10)
    assert v.goto(inside.lat, inside.lon, inside.alt) is Result.ACCEPTED
    run(v, 15)
    assert v.east == pytest.approx(30, abs=0.5) and texts(v) == []
    # GF_ACTION 1 (warning) lets a reposition through (geofence_allows_position)
    w = px4_airborne(GF_ACTION=1)
    assert w.goto(out.lat, out.lon, out.alt) is Result.ACCEPTED
    run(w, 30)
    assert w.east > 90 and w.fence_breached and texts(w) == ["Geofence: approaching or outside geofence"]


def test_px4_user_takes_over_during_the_failsafe_delay():
    v = px4_airborne(GF_ACTION=3)
    v.set_wind(15, 0, 6)
    run(v, 10, until=lambda x: x.fence_breached)
    v.wind_left_s = 0
    inside = geo(0, 0, 10)
    assert v.goto(inside.lat, inside.lon, inside.alt) is Result.ACCEPTED
    run(v, 20)
    assert v.mode is FlightMode.HOLD and abs(v.east) < 1  # the delayed RTL never came


def test_px4_altitude_ceiling_and_arming_refused_outside():
    v = px4_airborne(GF_ACTION=5, GF_MAX_VER_DIST=20)
    top = geo(0, 0, 25)
    assert v.goto(top.lat, top.lon, top.alt) is Result.ACCEPTED
    assert texts(v) == ["Reposition is outside geofence\t"]
    v.set_mode(FlightMode.TAKEOFF)
    v._target = (0.0, 0.0, 30.0)  # fly up as if the user climbed
    run(v, 15, until=lambda x: x.fence_breached)
    assert "Geofence: exceeding maximum altitude above Home" in texts(v)
    run(v, 6, until=lambda x: x.mode is FlightMode.LAND)
    g = px4(GF_ACTION=2)
    g.east = 80.0  # on the ground outside the polygon
    run(g, 0.5)
    assert g.arm() is Result.TEMPORARILY_REJECTED
    assert texts(g)[-1] == "Arming denied: Resolve system health failures first\t"


def test_px4_exclusion_zone_and_termination():
    v = px4_airborne(GF_ACTION=4)
    v.fence = Fence(polygons=(square(50), square(10, inclusion=False, east=30)))
    v.set_wind(10, 0, 5)
    run(v, 5, until=lambda x: x.falling)
    assert 18 < v.east < 25 and texts(v) == ["Geofence: approaching or outside geofence", "Failsafe activated\t"]


# ----- ArduCopter enforcement ------------------------------------------------------------------------

def ardu(**params: float) -> ArduCopter:
    cfg = VehicleConfig(autopilot="ardupilot", gps_fix_s=1.0, ekf_ready_s=2.0, cruise_speed=5.0,
                        extra_params={"FENCE_ENABLE": 1, "FENCE_TYPE": 5, **params})
    v = ArduCopter(1, FRAME, cfg)
    v.fence = Fence(polygons=(square(50),))
    run(v, 2.5)
    texts(v)
    return v


def ardu_flying(**params: float) -> ArduCopter:
    v = ardu(**params)
    assert v.set_mode(CopterMode.GUIDED.value) is Result.ACCEPTED
    assert v.arm() is Result.ACCEPTED and v.takeoff(10) is Result.ACCEPTED
    run(v, 30, until=lambda x: x.in_air and not x._taking_off)
    texts(v)
    return v


def test_ardupilot_defaults_do_not_enforce():
    v = ArduCopter(1, FRAME, VehicleConfig(autopilot="ardupilot"))
    p = v.params
    assert (p["FENCE_ENABLE"], p["FENCE_TYPE"], p["FENCE_ACTION"], p["FENCE_ALT_MAX"], p["FENCE_RADIUS"],
            p["FENCE_MARGIN"]) == (0, 7, 1, 100, 300, 2)


def test_ardupilot_polygon_breach_rtl_manual_recovery_and_clear():
    v = ardu_flying(FENCE_ACTION=1)
    v.set_wind(12, 0, 30)
    run(v, 30, until=lambda x: x.fence_breached)
    assert 50 <= v.east < 51 and v.mode is CopterMode.RTL and v.mode_reason == "FENCE_BREACHED"
    said = v.statustexts.copy()
    assert [t for _, t in said] == ["Polygon fence breached", "Manual recovery started"]
    assert said[0][0] == Severity.NOTICE
    assert streams.FENCE_STATUS in v.pending_broadcasts
    v.wind_left_s = 0
    run(v, 30, until=lambda x: not x.fence_breached)
    assert "Fence breach cleared" in texts(v)
    run(v, 120, until=lambda x: not x.armed)
    assert math.hypot(v.east, v.north) < 1


def test_ardupilot_report_only_and_disabled():
    v = ardu_flying(FENCE_ACTION=0)
    v.set_wind(12, 0, 10)
    run(v, 10)
    assert v.fence_breached and v.mode is CopterMode.GUIDED and texts(v) == ["Polygon fence breached"]
    v = ardu_flying(FENCE_ENABLE=0)
    v.set_wind(12, 0, 10)
    run(v, 10)
    assert not v.fence_breached and v.mode is CopterMode.GUIDED and texts(v) == []


def test_ardupilot_guided_destination_outside_is_failed_before_any_mode_change():
    v = ardu_flying()
    out = geo(100, 0)
    assert v.reposition(out.lat, out.lon, 10, True) is Result.FAILED
    assert texts(v) == [] and v.mode is CopterMode.GUIDED
    v.set_mode(CopterMode.LOITER.value)
    assert v.reposition(out.lat, out.lon, 10, True) is Result.FAILED and v.mode is CopterMode.LOITER
    assert not v.position_target(out.lat, out.lon, 10)
    up = geo(0, 0)
    v.params.set("FENCE_TYPE", 7)
    v.params.set("FENCE_ENABLE", 0)
    v.step(DT)
    v.params.set("FENCE_ENABLE", 1)
    assert v.reposition(up.lat, up.lon, 120, True) is Result.FAILED  # above FENCE_ALT_MAX 100
    assert v.reposition(up.lat, up.lon, 20, True) is Result.ACCEPTED and v.mode is CopterMode.GUIDED


def test_ardupilot_pre_arm_refuses_outside_and_with_nothing_to_enforce():
    v = ardu()
    v.east = 80.0
    run(v, 1)
    assert v.fence_breached and v.arm() is Result.FAILED
    assert texts(v)[-1] == "Arm: Vehicle breaching Polygon fence"
    empty = ardu(FENCE_TYPE=4)
    empty.fence = Fence()
    assert empty.arm() is Result.FAILED and texts(empty)[-1] == "Arm: Fences enabled, but none selected"


def test_ardupilot_altitude_ceiling_with_backup_fence_and_circle():
    v = ardu_flying(FENCE_TYPE=3, FENCE_ALT_MAX=15, FENCE_ACTION=2)
    v.set_mode(CopterMode.LOITER.value)
    v._target = (0.0, 0.0, 30.0)  # the pilot climbs
    run(v, 20, until=lambda x: x.fence_breached)
    assert v.mode is CopterMode.LAND and texts(v)[0] == "Max Alt fence breached"
    assert v.fence_state.alt_max_backup == pytest.approx(v.relative_alt + 20, abs=0.2)
    c = ardu_flying(FENCE_TYPE=2, FENCE_RADIUS=40)
    c.set_wind(0, 15, 30)
    run(c, 10, until=lambda x: x.fence_breached)
    assert c.mode is CopterMode.RTL and "Circle fence breached" in texts(c)


def test_ardupilot_exclusion_zone_breach_lands_when_far_outside():
    v = ardu_flying()
    v.fence = Fence(polygons=(square(500), square(30, inclusion=False, east=60)))
    v.set_wind(12, 0, 30)
    run(v, 30, until=lambda x: x.fence_breached)
    assert v.mode is CopterMode.RTL and 29 <= v.east < 31
    far = ardu_flying(FENCE_TYPE=2, FENCE_RADIUS=30)
    far.east = 200.0  # teleported 170 m outside: more than AC_FENCE_GIVE_UP_DISTANCE
    run(far, 0.1)
    assert far.mode is CopterMode.LAND


def test_px4_the_delayed_return_comes_even_if_the_breach_clears_in_the_hold():
    v = px4_airborne(GF_ACTION=3)
    v.set_wind(15, 0, 30)
    run(v, 10, until=lambda x: x.fence_breached)
    v.wind_left_s = 0
    run(v, 3, until=lambda x: not x.fence_breached)
    assert v.mode is FlightMode.HOLD
    run(v, 5, until=lambda x: x.mode is FlightMode.RTL)


def test_ctl_wind_needs_seconds_and_a_direction(capsys):
    from sitl.cli import main

    assert main(["ctl", "--port", "9", "--vehicle", "1", "wind", "--east", "5"]) == 2
    assert "wind needs --seconds" in capsys.readouterr().err


def test_ardupilot_fence_status_only_while_a_fence_is_enabled():
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    from sitl import telemetry
    from sitl.ardupilot import telemetry as ap_telemetry
    from sitl.scenario import Scenario

    v = ardu_flying()
    ctx = telemetry.TelemetryContext(mavlink.MAVLink(None, 1, 1), v, 0.0, Scenario(), ap_telemetry.BUILDERS)
    msg = telemetry.build(streams.FENCE_STATUS, ctx)
    assert (msg.breach_status, msg.breach_count, msg.breach_type) == (0, 0, mavlink.FENCE_BREACH_NONE)
    v.set_wind(15, 0, 10)
    run(v, 10, until=lambda x: x.fence_breached)
    msg = telemetry.build(streams.FENCE_STATUS, ctx)
    assert (msg.breach_status, msg.breach_count, msg.breach_type) == (1, 1, mavlink.FENCE_BREACH_BOUNDARY)
    off = ardu(FENCE_ENABLE=0)
    ctx.vehicle = off
    assert telemetry.build(streams.FENCE_STATUS, ctx) is None


def test_ardupilot_rtl_stays_under_an_enabled_ceiling():
    v = ardu_flying(FENCE_TYPE=5, FENCE_ALT_MAX=12, RTL_ALT_M=30)
    v.set_wind(15, 0, 30)
    run(v, 10, until=lambda x: x.mode is CopterMode.RTL)
    v.wind_left_s = 0
    assert v._rtl_return_up == pytest.approx(10.0, abs=0.3)  # 12 - FENCE_MARGIN 2, not below the current 10


def test_px4_discards_fence_items_without_home_or_the_flying_vehicle_as_it_loads_them():
    """Geofence::_updateFence: seen on real PX4 SIH (main 02e73e3b6f) when a fence 400 m east of a
    hovering vehicle was uploaded: both texts, the upload read back intact, nothing enforced."""
    v = px4(GF_ACTION=3)
    v.store_fence(Fence(polygons=(square(50), square(20, east=300.0)), circles=(Circle(ll(0, 0), 30.0, True),)))
    assert texts(v) == ["Geofence invalid, doesn't contain Home position\t"]
    assert v.fence.polygons == (square(50),) and len(v.fence.circles) == 1
    v = px4_airborne(GF_ACTION=3)
    v.east, v.north = 40.0, 0.0  # inside the square, outside a new square around home
    v.store_fence(Fence(polygons=(square(50), square(30))))
    assert texts(v) == ["Geofence invalid, doesn't contain current vehicle position\t"]
    assert v.fence.polygons == (square(50),)
    v = px4_airborne(GF_ACTION=0)  # no action: the position check is off
    v.east, v.north = 40.0, 0.0
    v.store_fence(Fence(polygons=(square(30),)))
    assert texts(v) == [] and v.fence.polygons == (square(30),)
