"""The fence held by the autopilot itself, end to end: three companions fly the default mission
(whose fence each uploads before arming) against our simulator's PX4 and ArduCopter; the first
companion seen flying towards the fence's north edge (to a waypoint 100 m or more north; the
edge is at 160 m) is SIGKILLed, and once its vehicle is out there a gust (30 m/s for 6 s,
which the 20 m/s position controller cannot hold) pushes it out through the fence. With nobody
left to command it, the autopilot turns it back (PX4: Hold for COM_FAIL_ACT_T, then Return;
ArduCopter: RTL at once) and lands it on its slot, while the other
two companions finish the survey. Ground truth decides, through the runner's own fence audit."""

from __future__ import annotations

import json

import pytest

from swarmot.audit.fence import fence_verdict
from swarmot.log_kinds import LogKind

from .companion_harness import SwarmRun, fast_mission

pytestmark = pytest.mark.realtime

GUST = {"east": 0.0, "north": 30.0, "seconds": 6.0}
NORTHERN_M = 100.0


def _truth(run: SwarmRun, drone: int) -> list[dict]:
    path = run.truth_dir / f"vehicle_{drone}.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


@pytest.mark.parametrize("personality", ["px4", "ardupilot"])
def test_a_vehicle_whose_companion_died_turns_back_at_the_fence(tmp_path, personality):
    run = SwarmRun(tmp_path, fast_mission(tmp_path), autopilot=personality).start()
    try:
        run.wait_for(lambda: all(any(r["kind"] == LogKind.FENCE_HELD for r in run.records(d)) for d in run.ids),
                     90, "every autopilot to hold the fence")
        northern = {w.id for w in run.mission.waypoints if w.north >= NORTHERN_M}
        flying_north: list[int] = []

        def someone_flies_north() -> bool:
            for d in run.ids:
                states = [r for r in run.records(d) if r["kind"] == LogKind.STATE]
                if states and states[-1].get("phase") == "flying" and states[-1].get("target") in northern:
                    flying_north.append(d)
                    return True
            return False

        run.wait_for(someone_flies_north, 90, "a drone flying towards the north edge")
        victim = flying_north[0]
        run.companions[victim].kill()
        run.wait_for(lambda: _truth(run, victim)[-1]["north"] >= NORTHERN_M - 5, 30, "the vehicle out north")
        assert run.control(victim, "wind", **GUST)["ok"]
        run.wait_for(lambda: (t := _truth(run, victim)) and not t[-1]["in_air"] and
                     any(r.get("fence_breach") for r in t), 120, f"vehicle {victim} out, back and landed")
        codes = {d: p.wait(150) for d, p in run.companions.items() if d != victim}
    finally:
        run.stop()
    assert all(c == 0 for c in codes.values()), {d: run.stderr(d)[-1500:] for d in codes}
    verdict = fence_verdict({d: _truth(run, d) for d in run.ids}, run.mission.geofence)
    assert {b.drone for b in verdict.breaches} == {victim}, verdict.summary()
    first = min((b for b in verdict.breaches), key=lambda b: b.start_t)
    assert first.response_mode == "RTL", first.describe()  # the autopilot's own return
    assert first.autopilot_flag is True
    assert first.outside_m < 60.0, first.describe()  # 6 s of a 10 m/s drift, and PX4 holds 5 s first
    assert first.landed_from_launch_m is not None and first.landed_from_launch_m < 3.0, first.describe()
    print(f"{personality}: {first.describe()}")
