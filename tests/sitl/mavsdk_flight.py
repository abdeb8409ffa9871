"""A full MAVSDK 4 flight against one simulated vehicle; importable, and runnable as a worker.

``python tests/sitl/mavsdk_flight.py PORT SYSID NORTH_M`` flies one vehicle (used by the
five-vehicle test: one MAVSDK instance per process, as on real drones) and prints a JSON
summary line.
"""

from __future__ import annotations

import asyncio
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

METRES_PER_DEG_LAT = 111_132.0
MAV_CMD_DO_REPOSITION = 192
MAV_FRAME_GLOBAL_INT = 5


async def reposition_global_int(system, target_sysid: int, lat: float, lon: float, alt_amsl: float) -> int:
    """DO_REPOSITION as COMMAND_INT in MAV_FRAME_GLOBAL_INT, through MAVSDK 4's MavlinkDirect.

    MAVSDK 4.1's goto_location sends frame 0 (MAV_FRAME_GLOBAL), which PX4 main refused between
    PR #26408 and its revert #26626 (the simulator's ``--px4-command-int-frames global-int``);
    frame 5 is what every PX4 and ArduPilot accepts. Returns the COMMAND_ACK's
    MAV_RESULT (MavlinkDirect resends until an ack arrives). param1 -1: default speed; param2 1:
    MAV_DO_REPOSITION_FLAGS_CHANGE_MODE (ArduPilot switches to GUIDED); param4 NaN (JSON null,
    which MavlinkDirect turns into NaN; a NaN literal is INVALID_FIELD): keep the yaw.
    """
    from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
    from mavsdk.plugins.mavlink_direct import MavlinkMessage

    fields = {
        "target_system": target_sysid, "target_component": 1, "frame": MAV_FRAME_GLOBAL_INT,
        "command": MAV_CMD_DO_REPOSITION, "current": 0, "autocontinue": 0,
        "param1": -1.0, "param2": 1.0, "param3": 0.0, "param4": None,  # JSON null: MAVSDK sends NaN
        "x": int(round(lat * 1e7)), "y": int(round(lon * 1e7)), "z": float(alt_amsl),
    }
    command = MavlinkMessage(message_name="COMMAND_INT", target_system_id=target_sysid, target_component_id=1,
                             fields_json=json.dumps(fields))
    ack = await MavlinkDirectAsync(system).send_command(command)
    return int(json.loads(ack.fields_json)["result"])


async def wait_for(agen, predicate, timeout: float):
    """First item of an async generator satisfying predicate, within timeout seconds."""

    async def scan():
        async for item in agen:
            if predicate(item):
                return item

    try:
        return await asyncio.wait_for(scan(), timeout)
    finally:
        await agen.aclose()


async def fly(port: int, sysid: int, north_m: float = 100.0, speed: float = 40.0, accel: float = 40.0,
              takeoff_alt: float = 10.0, sensor_name: str | None = None) -> dict:
    """Connect, check health, arm, take off, goto north_m, read battery, RTL, land, disarm."""
    from mavsdk import log_subscribe

    log_subscribe(lambda *a: True)
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    out: dict = {"sysid": sysid}
    t0 = time.monotonic()
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as mavsdk:
        await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await mavsdk.first_autopilot(timeout_s=10)
        assert system is not None, "no autopilot discovered"
        out["system_id"] = await system.get_system_id()
        tel, act = TelemetryAsync(system), ActionAsync(system)
        await wait_for(tel.subscribe_health(),
                       lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable, 10)
        home = await wait_for(tel.subscribe_home(), lambda h: math.isfinite(h.latitude_deg), 10)
        out["home"] = [home.latitude_deg, home.longitude_deg, home.absolute_altitude_m]
        await act.set_takeoff_altitude(takeoff_alt)
        out["takeoff_alt_param"] = await act.get_takeoff_altitude()
        battery_start = await wait_for(tel.subscribe_battery(), lambda b: math.isfinite(b.remaining_percent), 10)
        out["battery_start"] = battery_start.remaining_percent
        await act.arm()
        await wait_for(tel.subscribe_armed(), lambda a: a, 5)
        await act.takeoff()
        pos = await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > takeoff_alt - 0.3, 15)
        await wait_for(tel.subscribe_in_air(), lambda a: a, 5)
        out["takeoff_rel_alt"] = pos.relative_altitude_m
        target_lat = home.latitude_deg + north_m / METRES_PER_DEG_LAT
        out["goto_result"] = await reposition_global_int(system, sysid, target_lat, home.longitude_deg,
                                                         pos.absolute_altitude_m)
        t_goto = time.monotonic()

        def near(p):
            return (abs(p.latitude_deg - target_lat) * METRES_PER_DEG_LAT < 1.0
                    and abs(p.longitude_deg - home.longitude_deg) < 1e-5)

        await wait_for(tel.subscribe_position(), near, north_m / speed + speed / accel + 5)
        out["goto_s"] = time.monotonic() - t_goto
        out["goto_bound_s"] = north_m / speed + speed / accel
        out["flight_mode_at_goal"] = (await tel.flight_mode()).name
        if sensor_name:
            from sitl.mavsdk_sensor import sensor_readings

            gen = sensor_readings(system, sensor_name)
            reading = await asyncio.wait_for(gen.__anext__(), 5)
            await gen.aclose()
            out["sensor"] = reading.value
        battery = await wait_for(tel.subscribe_battery(),
                                 lambda b: b.remaining_percent < battery_start.remaining_percent, 10)
        out["battery_after"] = battery.remaining_percent
        out["voltage"] = battery.voltage_v
        await act.return_to_launch()
        await wait_for(tel.subscribe_flight_mode(), lambda m: m.name == "RETURN_TO_LAUNCH", 5)
        await wait_for(tel.subscribe_in_air(), lambda a: not a, 40)
        landed_at = await tel.position()
        out["landed_offset_m"] = math.hypot(
            (landed_at.latitude_deg - home.latitude_deg) * METRES_PER_DEG_LAT,
            (landed_at.longitude_deg - home.longitude_deg) * METRES_PER_DEG_LAT
            * math.cos(math.radians(home.latitude_deg)),
        )
        await wait_for(tel.subscribe_armed(), lambda a: not a, 10)
        out["disarmed"] = True
    out["total_s"] = time.monotonic() - t0
    return out


if __name__ == "__main__":
    port, sysid, north = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
    result = asyncio.run(asyncio.wait_for(fly(port, sysid, north), 90))
    print(json.dumps(result), flush=True)
