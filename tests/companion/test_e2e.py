"""Whole missions: real companion processes, real MAVSDK, our simulator, real UDP on loopback.

The unchanged companion flies both of the simulator's autopilot personalities with their stock
parameters: PX4 (UDP; the simulator's strictest PX4, as `swarmot run` flies it: COMMAND_INT only
in MAV_FRAME_GLOBAL_INT, as PX4 main between #26408 and its revert #26626, and no unused command
param set, as PX4 main since #27541; SIH's battery, full again on every disarm) and ArduCopter 4.7
(TCP; nothing streamed until asked, GUIDED for take-off and goto, RTL_ALT_M, "PreArm:" texts until
its EKF uses GPS).
"""

from __future__ import annotations

import re
import signal
import time

import pytest

from swarmot.log_kinds import LogKind

from .companion_harness import SwarmRun, fast_mission


@pytest.fixture
def swarm(tmp_path):
    runs: list[SwarmRun] = []

    def make(**kw) -> SwarmRun:
        run = SwarmRun(tmp_path, fast_mission(tmp_path), **kw)
        runs.append(run)
        return run

    yield make
    for run in runs:
        run.stop()


PERSONALITIES = {
    "px4-sih": dict(autopilot="px4", sim_args=("--battery-model", "px4-sih")),
    "ardupilot": dict(autopilot="ardupilot"),
}


@pytest.mark.realtime
@pytest.mark.parametrize("personality", sorted(PERSONALITIES))
def test_three_companions_fly_twelve_waypoints(swarm, personality):
    run = swarm(**PERSONALITIES[personality]).start()
    codes = run.wait()
    run.assert_mission_complete(codes)
    for d in run.ids:
        recs = run.records(d)
        connected = next(r for r in recs if r["kind"] == LogKind.VEHICLE_CONNECTED)
        assert connected["autopilot"] == PERSONALITIES[personality]["autopilot"]
        assert connected["rates"]["position"] == "5 Hz"
        assert not [r for r in recs if r["kind"] in (LogKind.COMMAND_REFUSED, LogKind.COMMAND_GIVEN_UP)]
        gotos = [r for r in recs if r["kind"] == LogKind.COMMAND_RESULT and r["command"]["name"] == "Goto"]
        assert gotos and all(r["ok"] for r in gotos)
    if personality == "ardupilot":  # its EKF takes seconds to use GPS: the wait is explained
        assert "waiting for the vehicle" in run.stderr(1) and "vehicle ready after" in run.stderr(1)
    chem = {r["waypoint"]: r["reading"] for d in run.ids for r in run.records(d)
            if r["kind"] == LogKind.REPORT_SENT and r.get("report") == "Arrived"}
    assert {w for w, raw in chem.items() if raw > 0} == {5, 7, 8}
    first = {d: run.arrivals_sent(d)[0] for d in run.ids}
    assert first == {1: 1, 2: 2, 3: 3}  # the fixed first hops of §V-A


@pytest.mark.realtime
def test_a_vehicle_that_never_gets_ready_ends_the_companion_with_the_reason(swarm):
    """ArduCopter whose EKF never uses GPS: no position estimate and no home, ever (its GPS has a
    fix; MAVSDK's health follows EKF_STATUS_REPORT). Exit 7 within the bound, saying so."""
    run = swarm(autopilot="ardupilot", sim_args=("--ekf-ready-s", "600"),
                companion_args=("--preflight-timeout", "6")).start()
    codes = run.wait(60)
    assert codes == {1: 7, 2: 7, 3: 7}, codes
    last = run.stderr(1).strip().splitlines()[-1]
    assert re.fullmatch(r"swarmot companion 1: error: vehicle not ready after [67] s: no position, no home",
                        last), last
    assert re.search(r"waiting for the vehicle \([345] of 6 s\): no position, no home", run.stderr(1))
    failed = [r for r in run.records(1) if r["kind"] == LogKind.PREFLIGHT_FAILED]
    assert failed and failed[0]["missing"] == ["no position", "no home"]
    assert not [r for r in run.records(1) if r["kind"] == LogKind.COMMAND]  # nothing was commanded


@pytest.mark.realtime
def test_drained_battery_drops_out_and_others_take_over(swarm):
    run = swarm().start()
    run.wait_for(lambda: len(run.arrivals_sent(3)) >= 1, 60, "drone 3's first arrival")
    run.control(3, "battery", percent=20)
    codes = run.wait()
    run.assert_mission_complete(codes)
    dropouts = [r for r in run.records(3) if r["kind"] == LogKind.DROPOUT]
    assert dropouts and dropouts[0]["cause"] == "LOW_BATTERY"
    after = dropouts[0]["t"]
    assert not [r for r in run.records(3) if r["kind"] == LogKind.REPORT_SENT
                and r.get("report") == "Arrived" and r["t"] > after]


@pytest.mark.realtime
def test_companion_killed_and_restarted_mid_flight(swarm):
    run = swarm().start()
    run.wait_for(lambda: len(run.arrivals_sent(2)) >= 2, 60, "drone 2's second arrival")
    before = run.arrivals_sent(2)
    run.companions[2].send_signal(signal.SIGKILL)
    run.companions[2].wait(5)
    time.sleep(1.0)
    run.start_companion(2)
    codes = run.wait()
    run.assert_mission_complete(codes)
    boots = [r for r in run.records(2) if r["kind"] == LogKind.BOOT]
    assert len(boots) == 2 and boots[1]["recovered_reports"] > 0
    assert run.arrivals_sent(2)[: len(before)] == before
    assert any(r["kind"] == LogKind.RESUME for r in run.records(2))


@pytest.mark.realtime
def test_autopilot_link_drop_is_survived(swarm):
    run = swarm().start()
    run.wait_for(lambda: len(run.arrivals_sent(1)) >= 1, 60, "drone 1's first arrival")
    run.control(1, "link_cut", seconds=5)
    codes = run.wait()
    run.assert_mission_complete(codes)
    link = [r["state"] for r in run.records(1) if r["kind"] == LogKind.VEHICLE_LINK]
    assert link[:2] == ["lost", "restored"]
