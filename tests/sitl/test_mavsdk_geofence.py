"""MAVSDK's own geofence plugin against both personalities: `upload_geofence` of a 4-vertex
inclusion polygon and a circle is accepted, and `download_geofence` gives them back."""

from __future__ import annotations

import asyncio
import math

import pytest

from .sitl_support import FAST, quiet_mavsdk

pytestmark = pytest.mark.realtime

AP_QUICK = [*FAST, "--gps-fix-s", "1", "--ekf-ready-s", "3"]
SQUARE = [(47.0, 8.0), (47.0, 8.001), (47.001, 8.001), (47.001, 8.0)]


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_mavsdk_geofence_upload_is_accepted(sim_factory, autopilot):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins import geofence as g

    quiet_mavsdk()
    args = [*(AP_QUICK if autopilot == "ardupilot" else FAST), "--home", "47.0,8.0,400"]
    sim = sim_factory(args, autopilot=autopilot)
    address = (f"tcpout://127.0.0.1:{sim.tcp_port(1)}" if autopilot == "ardupilot"
               else f"udpin://127.0.0.1:{sim.port(1)}")

    async def scenario():
        async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as mavsdk:
            await mavsdk.add_any_connection(address)
            system = await mavsdk.first_autopilot(timeout_s=10)
            assert system is not None
            fence = g.GeofenceAsync(system)
            polygon = g.Polygon([g.Point(la, lo) for la, lo in SQUARE], g.FenceType.INCLUSION)
            circle = g.Circle(g.Point(47.0005, 8.0005), 80.0, g.FenceType.INCLUSION)
            await asyncio.wait_for(fence.upload_geofence(g.GeofenceData([polygon], [circle])), 20)
            back = await asyncio.wait_for(fence.download_geofence(), 20)
            await asyncio.wait_for(fence.clear_geofence(), 20)
            return back

    back = asyncio.run(scenario())
    assert len(back.polygons) == 1 and len(back.polygons[0].points) == 4
    assert back.polygons[0].points[2].latitude_deg == pytest.approx(47.001, abs=1e-6)
    assert len(back.circles) == 1 and back.circles[0].radius == pytest.approx(80.0)


# A 80 m square around home (47.0, 8.0): 40 m is 0.000360 deg of latitude and 0.000527 of longitude.
HALF_LAT, HALF_LON = 40.0 / 111_180.0, 40.0 / 75_950.0
FENCE_SQUARE = [(47.0 - HALF_LAT, 8.0 - HALF_LON), (47.0 - HALF_LAT, 8.0 + HALF_LON),
                (47.0 + HALF_LAT, 8.0 + HALF_LON), (47.0 + HALF_LAT, 8.0 - HALF_LON)]
STOCK_SPEEDS = ["--climb-rate", "5", "--descent-rate", "5", "--land-speed", "3", "--takeoff-alt", "10",
                "--rtl-alt", "15", "--disarm-after-land", "0.5", "--home", "47.0,8.0,400"]


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_mavsdk_geofence_is_enforced_goto_refused_wind_out_returns(sim_factory, autopilot):
    """Real MAVSDK: upload a polygon, read it back, set the fence params, arm, take off; a goto
    beyond the fence is refused as the autopilot does (PX4: acked, "Reposition is outside
    geofence", the vehicle stays; ArduCopter: FAILED), then a gust pushes the vehicle out and the
    autopilot returns it (PX4 GF_ACTION 3 after COM_FAIL_ACT_T in Hold; ArduCopter FENCE_ACTION 1)."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins import geofence as g
    from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

    from sitl.control import send_command
    from sitl.geo import GeoPoint, LocalFrame

    from .mavsdk_flight import wait_for

    quiet_mavsdk()
    ardupilot = autopilot == "ardupilot"
    args = [*STOCK_SPEEDS, *(["--gps-fix-s", "1", "--ekf-ready-s", "3", "--param", "RTL_LOIT_TIME=0"]
                             if ardupilot else [])]
    sim = sim_factory(args, autopilot=autopilot)
    address = f"tcpout://127.0.0.1:{sim.tcp_port(1)}" if ardupilot else f"udpin://127.0.0.1:{sim.port(1)}"
    frame = LocalFrame(GeoPoint(47.0, 8.0, 400.0))
    out: dict = {"texts": [], "max_east": 0.0}

    def east_north(p) -> tuple[float, float]:
        e, n, _ = frame.to_enu(GeoPoint(p.latitude_deg, p.longitude_deg, 400.0))
        return e, n

    async def scenario():
        async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as mavsdk:
            await mavsdk.add_any_connection(address)
            system = await mavsdk.first_autopilot(timeout_s=10)
            assert system is not None
            tel, act, param = TelemetryAsync(system), ActionAsync(system), ParamAsync(system)

            async def texts():
                async for s in tel.subscribe_status_text():
                    out["texts"].append(s.text)

            collector = asyncio.ensure_future(texts())
            if ardupilot:
                for set_rate, hz in ((tel.set_rate_health, 2.0), (tel.set_rate_position, 10.0),
                                     (tel.set_rate_battery, 1.0)):
                    await set_rate(hz)
            fence = g.GeofenceAsync(system)
            polygon = g.Polygon([g.Point(la, lo) for la, lo in FENCE_SQUARE], g.FenceType.INCLUSION)
            await asyncio.wait_for(fence.upload_geofence(g.GeofenceData([polygon], [])), 20)
            back = await asyncio.wait_for(fence.download_geofence(), 20)
            out["downloaded"] = [(p.latitude_deg, p.longitude_deg) for p in back.polygons[0].points]
            if ardupilot:
                for name, value in (("FENCE_ENABLE", 1), ("FENCE_ACTION", 1), ("FENCE_TYPE", 5)):
                    await param.set_param_int(name, value)
            else:
                await param.set_param_int("GF_ACTION", 3)
            await wait_for(tel.subscribe_health(),
                           lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable, 15)
            await act.set_takeoff_altitude(10.0)
            await act.arm()
            await act.takeoff()
            await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > 9.0, 20)
            await asyncio.sleep(1.0)
            target = frame.to_geo(100.0, 0.0, 10.0)
            try:
                await act.goto_location(target.lat, target.lon, target.alt, float("nan"))
                out["goto"] = "accepted"
            except ActionError as exc:
                out["goto"] = str(exc)
            await asyncio.sleep(3.0)
            out["after_goto"] = east_north(await wait_for(tel.subscribe_position(), lambda p: True, 5))
            # the gust: stronger than the position controller (PX4 5 m/s, ArduCopter 10 m/s)
            assert send_command(sim.control_port, 1, "wind", east=20.0, north=0.0, seconds=20.0)["ok"]

            for _ in range(400):  # blow until the autopilot itself sees the breach (ground truth says so)
                await asyncio.sleep(0.05)
                state = send_command(sim.control_port, 1, "status")["state"]
                out["max_east"] = max(out["max_east"], state["east"])
                if state["fence_breach"]:
                    break
            assert send_command(sim.control_port, 1, "wind", east=0.0, north=0.0, seconds=0.1)["ok"]  # calm
            out["truth"] = state
            out["mode"] = await wait_for(tel.subscribe_flight_mode(),
                                         lambda m: m == FlightMode.RETURN_TO_LAUNCH, 15)

            def home_bound(p) -> bool:
                e, n = east_north(p)
                out["max_east"] = max(out["max_east"], e)
                return math.hypot(e, n) < 5.0

            await wait_for(tel.subscribe_position(), home_bound, 40)
            collector.cancel()

    asyncio.run(scenario())
    assert len(out["downloaded"]) == 4
    assert out["downloaded"][2][0] == pytest.approx(FENCE_SQUARE[2][0], abs=1e-6)
    if ardupilot:
        assert out["goto"].startswith("FAILED")  # handle_command_int_do_reposition: set_destination refused
        assert "Polygon fence breached" in out["texts"]
    else:
        assert out["goto"] == "accepted"  # Commander acks; the Navigator drops the point
        assert "Reposition is outside geofence\t" in out["texts"]  # PX4 sends the tab (EVENT_TAB)
        assert "Geofence: approaching or outside geofence" in out["texts"]
        assert "Failsafe activated: entering Hold for 5 seconds\t" in out["texts"]
    assert abs(out["after_goto"][0]) < 3.0  # the refused goto did not fly
    assert out["truth"]["fence_breach"] is True
    assert out["mode"] == FlightMode.RETURN_TO_LAUNCH
    assert out["max_east"] < 40.0 + 6.0  # no further than a few metres past the line
