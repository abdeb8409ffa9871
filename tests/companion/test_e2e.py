"""Whole missions: real companion processes, real MAVSDK, our simulator, real UDP on loopback."""

from __future__ import annotations

import signal
import time

import pytest

from companion_harness import SwarmRun, fast_mission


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


def test_three_companions_fly_twelve_waypoints(swarm):
    run = swarm().start()
    codes = run.wait()
    run.assert_mission_complete(codes)
    chem = {r["waypoint"]: r["reading"] for d in run.ids for r in run.records(d)
            if r["kind"] == "report_sent" and r.get("report") == "Arrived"}
    assert {w for w, raw in chem.items() if raw > 0} == {5, 7, 8}
    first = {d: run.arrivals_sent(d)[0] for d in run.ids}
    assert first == {1: 1, 2: 2, 3: 3}  # the fixed first hops of §V-A


def test_drained_battery_drops_out_and_others_take_over(swarm):
    run = swarm().start()
    run.wait_for(lambda: len(run.arrivals_sent(3)) >= 1, 60, "drone 3's first arrival")
    run.control(3, "battery", percent=20)
    codes = run.wait()
    run.assert_mission_complete(codes)
    dropouts = [r for r in run.records(3) if r["kind"] == "dropout"]
    assert dropouts and dropouts[0]["cause"] == "LOW_BATTERY"
    after = dropouts[0]["t"]
    assert not [r for r in run.records(3) if r["kind"] == "report_sent"
                and r.get("report") == "Arrived" and r["t"] > after]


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
    boots = [r for r in run.records(2) if r["kind"] == "boot"]
    assert len(boots) == 2 and boots[1]["recovered_reports"] > 0
    assert run.arrivals_sent(2)[: len(before)] == before
    assert any(r["kind"] == "resume" for r in run.records(2))


def test_autopilot_link_drop_is_survived(swarm):
    run = swarm().start()
    run.wait_for(lambda: len(run.arrivals_sent(1)) >= 1, 60, "drone 1's first arrival")
    run.control(1, "link_cut", seconds=5)
    codes = run.wait()
    run.assert_mission_complete(codes)
    link = [r["state"] for r in run.records(1) if r["kind"] == "vehicle_link"]
    assert link[:2] == ["lost", "restored"]
