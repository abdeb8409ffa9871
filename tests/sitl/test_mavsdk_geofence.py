"""MAVSDK's own geofence plugin against both personalities: `upload_geofence` of a 4-vertex
inclusion polygon and a circle is accepted, and `download_geofence` gives them back."""

from __future__ import annotations

import asyncio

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
