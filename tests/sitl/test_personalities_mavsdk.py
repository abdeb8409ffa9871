"""What stock MAVSDK 4.1 meets on each personality, over the real transports.

- ArduPilot streams nothing MAVSDK's health needs until a client asks: health stays bad until
  ``telemetry.set_rate_*``; after that MAVSDK's arm, takeoff, goto_location and
  return_to_launch fly the vehicle.
- A plain MAVSDK script flies the default PX4 personality, goto_location included (the frame
  is ignored, as PX4 releases and main since PR #26626 do), and every command stock MAVSDK
  sends passes PX4 main's unused-param check (PR #27541; the simulator's default).
- With ``--px4-command-int-frames global-int`` (PX4 main between PR #26408 and its revert) the
  simulator refuses MAVSDK 4.1's goto_location (COMMAND_INT in frame 0), which MAVSDK reports
  as UNKNOWN and then cannot shut down (see mavsdk_goto_probe.py); a DO_REPOSITION in
  MAV_FRAME_GLOBAL_INT (through MavlinkDirect) is accepted by both personalities.
"""

from __future__ import annotations

import asyncio
import json
import math
import subprocess
import sys
import time

import pytest

from .mavsdk_flight import METRES_PER_DEG_LAT, reposition_global_int, wait_for
from .sitl_support import FAST, REPO, quiet_mavsdk

pytestmark = pytest.mark.realtime

AP_QUICK = [*FAST, "--gps-fix-s", "1", "--ekf-ready-s", "3", "--param", "RTL_LOIT_TIME=0"]


def url(sim, autopilot: str) -> str:
    return f"tcpout://127.0.0.1:{sim.tcp_port(1)}" if autopilot == "ardupilot" else f"udpin://127.0.0.1:{sim.port(1)}"


async def connect(mavsdk, address: str):
    await mavsdk.add_any_connection(address)
    system = await mavsdk.first_autopilot(timeout_s=10)
    assert system is not None
    return system


async def collect(agen, seconds: float) -> list:
    items = []

    async def scan():
        async for item in agen:
            items.append(item)

    try:
        await asyncio.wait_for(scan(), seconds)
    except TimeoutError:
        pass
    return items


def test_stock_mavsdk_gets_no_health_from_ardupilot_until_it_sets_rates(sim_factory):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    quiet_mavsdk()
    sim = sim_factory(AP_QUICK, autopilot="ardupilot")

    async def scenario():
        async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as mavsdk:
            system = await connect(mavsdk, url(sim, "ardupilot"))
            tel, _ = TelemetryAsync(system), ActionAsync(system)  # Action asks for EXTENDED_SYS_STATE at 1 Hz
            out = {"autopilot_heartbeat": True}
            # HOME_POSITION: MAVSDK asks every 2 s and ArduPilot answers once home is set (EKF ready)
            home = await wait_for(tel.subscribe_home(), lambda h: math.isfinite(h.latitude_deg), 12)
            out["home_lat"] = home.latitude_deg
            out["in_air"] = (await wait_for(tel.subscribe_in_air(), lambda a: True, 5))
            out["before"] = await collect(tel.subscribe_health(), 3.0)  # HEARTBEAT-driven, 1 Hz
            out["position_before"] = (await tel.position()).latitude_deg
            t0 = time.monotonic()
            await tel.set_rate_health(2.0)  # SET_MESSAGE_INTERVAL SYS_STATUS
            await tel.set_rate_position(10.0)  # GLOBAL_POSITION_INT
            await tel.set_rate_battery(1.0)  # BATTERY_STATUS
            after = await wait_for(tel.subscribe_health(),
                                   lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable, 5)
            out["health_after_s"] = time.monotonic() - t0
            out["after"] = after
            pos = await wait_for(tel.subscribe_position(), lambda p: math.isfinite(p.latitude_deg), 3)
            out["position_after"] = pos.latitude_deg
            battery = await wait_for(tel.subscribe_battery(), lambda b: math.isfinite(b.remaining_percent), 3)
            out["battery"] = battery.remaining_percent
            return out

    out = asyncio.run(asyncio.wait_for(scenario(), 60))
    assert out["home_lat"] == pytest.approx(47.397742, abs=1e-6)
    assert out["in_air"] is False
    assert len(out["before"]) >= 2
    assert not any(h.is_global_position_ok or h.is_armable for h in out["before"])
    assert math.isnan(out["position_before"])
    assert out["health_after_s"] < 3.0
    assert out["position_after"] == pytest.approx(47.397742, abs=1e-6) and out["battery"] == pytest.approx(100.0)


def test_mavsdk_flies_the_ardupilot_personality_once_rates_are_set(sim_factory, tmp_path):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    quiet_mavsdk()
    sim = sim_factory([*AP_QUICK, "--tlog-dir", str(tmp_path)], autopilot="ardupilot")

    async def scenario():
        async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as mavsdk:
            system = await connect(mavsdk, url(sim, "ardupilot"))
            tel, act = TelemetryAsync(system), ActionAsync(system)
            rates = [(tel.set_rate_health, 2.0), (tel.set_rate_position, 10.0), (tel.set_rate_battery, 1.0)]
            for set_rate, hz in rates:
                await set_rate(hz)
            await wait_for(tel.subscribe_health(),
                           lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable, 10)
            home = await tel.home()
            out = {"mode_at_boot": (await wait_for(tel.subscribe_flight_mode(), lambda m: True, 3)).name}
            await act.arm()  # in STABILIZE
            await act.set_takeoff_altitude(10.0)  # ArduPilot: kept by MAVSDK, sent as NAV_TAKEOFF param7
            await act.takeoff()  # MAVSDK switches to GUIDED first
            mode = await wait_for(tel.subscribe_flight_mode(), lambda m: m.name == "OFFBOARD", 3)
            out["mode_after_takeoff"] = mode.name
            pos = await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > 9.7, 15)
            target_lat = home.latitude_deg + 60.0 / METRES_PER_DEG_LAT
            await act.goto_location(target_lat, home.longitude_deg, pos.absolute_altitude_m, math.nan)  # frame 0: fine

            def near(p):
                return abs(p.latitude_deg - target_lat) * METRES_PER_DEG_LAT < 1.0

            await wait_for(tel.subscribe_position(), near, 15)
            await act.set_return_to_launch_altitude(25.0)  # PARAM_SET RTL_ALT_M, ArduCopter 4.7's name
            out["rtl_alt"] = await act.get_return_to_launch_altitude()
            await act.return_to_launch()
            mode = await wait_for(tel.subscribe_flight_mode(), lambda m: m.name == "RETURN_TO_LAUNCH", 3)
            out["mode_rtl"] = mode.name
            top = await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > 24.5, 15)
            out["rtl_top"] = top.relative_altitude_m
            await wait_for(tel.subscribe_in_air(), lambda a: not a, 40)
            await wait_for(tel.subscribe_armed(), lambda a: not a, 5)
            landed = await tel.position()
            out["landed_offset_m"] = abs(landed.latitude_deg - home.latitude_deg) * METRES_PER_DEG_LAT
            return out

    out = asyncio.run(asyncio.wait_for(scenario(), 120))
    assert out["mode_at_boot"] == "STABILIZED" and out["mode_after_takeoff"] == "OFFBOARD"
    assert out["rtl_alt"] == pytest.approx(25.0) and out["mode_rtl"] == "RETURN_TO_LAUNCH"
    assert out["rtl_top"] == pytest.approx(25.0, abs=0.6)
    assert out["landed_offset_m"] < 1.0
    sim.stop()
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tmp_path / "vehicle_1.tlog"), dialect="common")
    sent = []
    while (m := log.recv_match(type=["COMMAND_INT", "COMMAND_LONG", "PARAM_SET"])) is not None:
        if m.get_srcSystem() != 1:
            sent.append(m)
    goto = [m for m in sent if m.get_type() == "COMMAND_INT" and m.command == 192]
    assert goto and goto[0].frame == 0  # what MAVSDK 4.1 sends for goto_location
    modes = [int(m.param2) for m in sent if m.get_type() == "COMMAND_LONG" and m.command == 176]
    assert modes[:1] == [4] and 6 in modes  # GUIDED before the take-off, RTL for return_to_launch
    assert any(m.get_type() == "PARAM_SET" and m.param_id == "RTL_ALT_M" for m in sent)


def test_mavsdk_arms_ardupilot_in_stabilize_before_gps_but_the_takeoff_then_fails(sim_factory):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    quiet_mavsdk()
    sim = sim_factory([*FAST, "--gps-fix-s", "5", "--ekf-ready-s", "8"], autopilot="ardupilot")

    async def scenario():
        async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as mavsdk:
            system = await connect(mavsdk, url(sim, "ardupilot"))
            tel, act = TelemetryAsync(system), ActionAsync(system)
            texts = asyncio.create_task(collect(tel.subscribe_status_text(), 6.0))
            await asyncio.sleep(2.5)  # AHRS aligned, no GPS fix yet
            await act.arm()  # STABILIZE needs no position
            try:
                await act.takeoff()  # MAVSDK asks for GUIDED first
                error = None
            except ActionError as exc:
                error = str(exc)
            armed = await wait_for(tel.subscribe_armed(), lambda a: a, 3)
            return error, armed, [t.text for t in await texts]

    error, armed, texts = asyncio.run(asyncio.wait_for(scenario(), 40))
    assert error is not None and error.startswith("FAILED")
    assert armed and "Arming motors" in texts
    assert "Mode change to GUIDED failed: requires position" in texts


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_reposition_in_global_int_is_accepted_by_both(sim_factory, autopilot):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    quiet_mavsdk()
    sim = sim_factory(AP_QUICK if autopilot == "ardupilot" else FAST, autopilot=autopilot)

    async def scenario():
        async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as mavsdk:
            system = await connect(mavsdk, url(sim, autopilot))
            tel, act = TelemetryAsync(system), ActionAsync(system)
            if autopilot == "ardupilot":
                await tel.set_rate_health(2.0)
                await tel.set_rate_position(10.0)
            await wait_for(tel.subscribe_health(),
                           lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable, 10)
            home = await tel.home()
            await act.set_takeoff_altitude(10.0)
            await act.arm()
            await act.takeoff()
            pos = await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > 9.7, 15)
            target_lat = home.latitude_deg + 50.0 / METRES_PER_DEG_LAT
            result = await reposition_global_int(system, 1, target_lat, home.longitude_deg, pos.absolute_altitude_m)
            arrived = await wait_for(tel.subscribe_position(),
                                     lambda p: abs(p.latitude_deg - target_lat) * METRES_PER_DEG_LAT < 1.0, 15)
            return result, arrived.relative_altitude_m

    result, alt = asyncio.run(asyncio.wait_for(scenario(), 60))
    assert result == 0 and alt == pytest.approx(10.0, abs=0.5)


@pytest.mark.parametrize("frames", ["global-int", "any", None])  # None: the default
def test_px4_refuses_mavsdk_goto_location_only_with_26408s_frame_check(sim_factory, frames):
    sim = sim_factory([*FAST, "--px4-command-int-frames", frames] if frames else FAST)
    worker = REPO / "tests" / "sitl" / "mavsdk_goto_probe.py"
    done = subprocess.run([sys.executable, str(worker), str(sim.port(1))], capture_output=True, text=True, timeout=90)
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    if frames == "global-int":
        assert out["error"] is not None and out["error"].startswith("UNKNOWN")  # MAVSDK 4.1 does not know MAV_RESULT 9
        assert "frame invalid" not in out["logs"]  # PX4 says it on its console only: no STATUSTEXT
        assert "Received unknown ack." in out["logs"]
        assert out["moved_m"] < 0.5
    else:
        assert out["error"] is None and out["moved_m"] > 5.0


def test_a_plain_mavsdk_script_flies_the_default_px4_and_passes_px4_mains_param_check(sim_factory, tmp_path):
    """Issue #24: stock MAVSDK's goto_location flies the default swarmot-sitl; every command
    MAVSDK sent (rates, arm, take-off, goto, speed, return, land) is ACCEPTED, and none sets a
    param PX4 main's table says the command does not use (the simulator checks that, by
    default, as PX4 main does since PR #27541; this checks the check found nothing to deny)."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    from sitl.commands import CommandRequest
    from sitl.px4.command_params import first_unused_param_set, message_interval_unused_param_set

    quiet_mavsdk()
    sim = sim_factory([*FAST, "--tlog-dir", str(tmp_path)])  # no PX4 option: the defaults

    async def scenario():
        async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as mavsdk:
            system = await connect(mavsdk, url(sim, "px4"))
            tel, act = TelemetryAsync(system), ActionAsync(system)
            for name, hz in [("position", 10.0), ("battery", 1.0), ("in_air", 2.0), ("health", 1.0)]:
                await getattr(tel, f"set_rate_{name}")(hz)  # SET_MESSAGE_INTERVAL
            await wait_for(tel.subscribe_health(), lambda h: h.is_global_position_ok and h.is_armable, 10)
            home = await wait_for(tel.subscribe_home(), lambda h: math.isfinite(h.latitude_deg), 10)
            await act.set_takeoff_altitude(10.0)
            await act.set_return_to_launch_altitude(20.0)
            await act.arm()
            await act.takeoff()
            pos = await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > 9.7, 15)
            target_lat = home.latitude_deg + 50.0 / METRES_PER_DEG_LAT
            await act.goto_location(target_lat, home.longitude_deg, pos.absolute_altitude_m, 0.0)

            def near(p):
                return abs(p.latitude_deg - target_lat) * METRES_PER_DEG_LAT < 1.0

            await wait_for(tel.subscribe_position(), near, 15)
            await act.set_current_speed(5.0)
            await act.return_to_launch()
            await asyncio.sleep(1.0)
            await act.land()
            await wait_for(tel.subscribe_armed(), lambda a: not a, 30)

    asyncio.run(asyncio.wait_for(scenario(), 90))
    sim.stop()
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tmp_path / "vehicle_1.tlog"), dialect="common")
    sent, acks = [], []
    while (m := log.recv_match(type=["COMMAND_INT", "COMMAND_LONG", "COMMAND_ACK"])) is not None:
        (acks if m.get_type() == "COMMAND_ACK" else sent).append(m)
    assert {m.command for m in sent} >= {511, 400, 22, 192, 178, 176, 21}
    goto = [m for m in sent if m.command == 192]
    assert goto and all(m.get_type() == "COMMAND_INT" and m.frame == 0 for m in goto)  # MAVSDK 4.1's frame
    assert [a.result for a in acks] == [0] * len(sent)  # every one ACCEPTED, once
    for m in sent:
        if m.get_type() == "COMMAND_LONG":
            req = CommandRequest(m.command, m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
        else:
            lat, lon = (math.nan if v == 2**31 - 1 else v / 1e7 for v in (m.x, m.y))
            req = CommandRequest(m.command, m.param1, m.param2, m.param3, m.param4, lat, lon, m.z, frame=m.frame,
                                 is_int=True)
        assert first_unused_param_set(req) <= 0, m.to_dict()
        assert m.command != 511 or message_interval_unused_param_set(req) == 0, m.to_dict()
