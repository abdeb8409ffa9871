"""End to end with the real mavsdk 4 package: the simulator must fly like a PX4 vehicle."""

from __future__ import annotations

import asyncio
import itertools
import json
import math
import subprocess
import sys

import pytest

from .mavsdk_flight import fly, wait_for
from .sitl_support import FAST, REPO

pytestmark = pytest.mark.realtime  # simulator subprocesses, real-time flights


def test_full_flight_one_vehicle(sim_factory, tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text('[sensor]\nname = "CHEM"\nrate_hz = 5.0\nmodel = "binary"\n'
                        "[[sources]]\neast = 0.0\nnorth = 100.0\nradius_m = 10.0\n")
    sim = sim_factory([*FAST, "--drain-multiplier", "20", "--truth-dir", str(tmp_path / "truth"),
                       "--scenario", str(scenario)])
    out = asyncio.run(asyncio.wait_for(fly(sim.port(1), 1, 100.0, sensor_name="CHEM"), 60))
    assert out["system_id"] == 1
    assert out["takeoff_alt_param"] == pytest.approx(10.0)
    assert out["takeoff_rel_alt"] == pytest.approx(10.0, abs=0.5)
    assert out["goto_result"] == 0  # DO_REPOSITION in MAV_FRAME_GLOBAL_INT through MavlinkDirect
    assert out["goto_s"] <= out["goto_bound_s"] + 1.0  # position stream 10 Hz, plus latency
    assert out["flight_mode_at_goal"] == "HOLD"
    assert out["sensor"] == 1.0  # inside the source's radius at the goal
    assert out["battery_after"] < out["battery_start"] and 12.0 < out["voltage"] < 17.0
    assert out["landed_offset_m"] < 1.0
    assert out["disarmed"]
    sim.stop()
    from sitl import truth

    records = truth.load(tmp_path / "truth" / "vehicle_1.jsonl")
    assert records[0]["armed"] is False and records[-1]["in_air"] is False
    assert max(r["up"] for r in records) == pytest.approx(20.0, abs=0.5)  # RTL_RETURN_ALT
    assert truth.flown_distance(records) == pytest.approx(200.0, abs=3.0)  # out and back


def test_five_vehicles_at_once_each_in_its_own_mavsdk_process(sim_factory):
    n = 5
    sim = sim_factory([*FAST, "--spacing", "5"], vehicles=n)
    worker = REPO / "tests" / "sitl" / "mavsdk_flight.py"
    procs = [
        subprocess.Popen([sys.executable, str(worker), str(sim.port(i)), str(i), str(60 + 10 * i)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for i in range(1, n + 1)
    ]
    results = []
    for p in procs:
        stdout, stderr = p.communicate(timeout=90)
        assert p.returncode == 0, stderr[-2000:]
        results.append(json.loads(stdout.strip().splitlines()[-1]))
    assert sorted(r["system_id"] for r in results) == list(range(1, n + 1))
    homes = sorted(r["home"][1] for r in results)
    assert all(b > a for a, b in itertools.pairwise(homes))  # --spacing puts them 5 m apart east
    for r in results:
        assert r["goto_s"] <= r["goto_bound_s"] + 1.5
        assert r["landed_offset_m"] < 1.0 and r["disarmed"]


def test_denied_and_rejected_actions_surface_in_mavsdk(sim_factory):
    from mavsdk.asyncio import Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
    from mavsdk.asyncio.plugins.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    from .sitl_support import quiet_mavsdk

    quiet_mavsdk()
    sim = sim_factory(FAST)

    async def scenario():
        async with Mavsdk(Configuration.create_manual(245, 190, True)) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{sim.port(1)}")
            system = await mavsdk.first_autopilot(timeout_s=10)
            act, tel, param = ActionAsync(system), TelemetryAsync(system), ParamAsync(system)
            await wait_for(tel.subscribe_position(), lambda p: math.isfinite(p.latitude_deg), 5)
            errors = {}
            # PX4 accepts both on the ground disarmed (recorded from real PX4 SIH: the conformance fixture)
            for name, call in [("takeoff_disarmed", act.takeoff()), ("rtl_landed", act.return_to_launch())]:
                try:
                    await call
                    errors[name] = None
                except ActionError as exc:
                    errors[name] = str(exc)
            await act.hold()
            await act.arm()
            await act.takeoff()
            await wait_for(tel.subscribe_position(), lambda p: p.relative_altitude_m > 5.0, 10)
            try:  # in the air PX4 refuses to disarm: TEMPORARILY_REJECTED, "Disarming denied: not landed"
                await act.disarm()
                errors["disarm_in_air"] = None
            except ActionError as exc:
                errors["disarm_in_air"] = str(exc)
            cruise = await param.get_param_float("MPC_XY_CRUISE")
            await param.set_param_float("MPC_XY_CRUISE", 12.5)
            cruise_after = await param.get_param_float("MPC_XY_CRUISE")
            sysid_param = await param.get_param_int("MAV_SYS_ID")
            return errors, cruise, cruise_after, sysid_param

    errors, cruise, cruise_after, sysid_param = asyncio.run(asyncio.wait_for(scenario(), 40))
    assert errors["takeoff_disarmed"] is None and errors["rtl_landed"] is None, errors
    assert errors["disarm_in_air"] is not None, errors
    assert cruise == pytest.approx(40.0)
    assert cruise_after == pytest.approx(12.5)
    assert sysid_param == 1


def test_link_cut_is_a_telemetry_gap_in_mavsdk(sim_factory):
    """MAVSDK 4.1 keeps is_connected() True on UDP during an outage (its UDP links are
    'always connected'), so a companion must watch telemetry age; this shows the gap it sees."""
    import time

    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    from sitl.control import send_command

    from .sitl_support import quiet_mavsdk

    quiet_mavsdk()
    sim = sim_factory(FAST)

    async def scenario():
        async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{sim.port(1)}")
            system = await mavsdk.first_autopilot(timeout_s=10)
            tel = TelemetryAsync(system)
            stamps = []

            async def collect():
                async for _ in tel.subscribe_position():
                    stamps.append(time.monotonic())

            task = asyncio.create_task(collect())
            await asyncio.sleep(1.0)
            cut_at = time.monotonic()
            assert send_command(sim.control_port, 1, "link_cut", seconds=2.0)["ok"]
            await asyncio.sleep(3.5)
            task.cancel()
            gaps = [b - a for a, b in itertools.pairwise(stamps)]
            return cut_at, stamps, max(gaps)

    cut_at, stamps, biggest_gap = asyncio.run(asyncio.wait_for(scenario(), 20))
    assert 1.8 < biggest_gap < 2.6
    assert stamps[-1] > cut_at + 2.0  # and it comes back
