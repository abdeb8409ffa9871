"""Synthetic drill evidence for the checker's unit tests: a clean run, then targeted damage.

`good_run()` builds what a flawless three-drone, four-waypoint mission leaves behind — the
companions' durable logs, the simulator's ground truth (each vehicle stops at its waypoints),
exit codes and nft counters — in the exact record shapes the real processes write.
"""

from __future__ import annotations

import copy

from swarmot.drill.checker import MissionFacts, RunData
from swarmot.drill.drill_scenarios import Expect, Scenario
from swarmot.log_kinds import LogKind

WAYPOINTS = {1: (-40.0, 30.0), 2: (0.0, 40.0), 3: (40.0, 30.0), 4: (0.0, 90.0)}
DRONES = (1, 2, 3)
ROUTES = {1: [1], 2: [2, 4], 3: [3]}
READINGS = {1: 0, 2: 1000, 3: 0, 4: -2147483648}  # raw; wp 4 had no reading
T0 = 1_800_000_000.0


def mission() -> MissionFacts:
    return MissionFacts(waypoints=dict(WAYPOINTS), drones=DRONES, dwell_s=0.5, acceptance_radius_m=1.5)


def _truth(drone: int) -> list[dict]:
    """10 Hz track: take off at home, fly to each waypoint of the route, stop 1 s, come home."""
    recs, t = [], 0.0
    pos = (0.0, 0.0)

    def add(e, n, in_air=True, armed=True):
        recs.append({"t": round(t, 3), "east": e, "north": n, "up": 8.0 if in_air else 0.0,
                     "mode": "HOLD", "armed": armed, "in_air": in_air, "battery_pct": 99.0, "killed": False})

    for _ in range(5):
        add(*pos, in_air=False, armed=False)
        t += 0.1
    for w in ROUTES[drone] + [None]:
        target = WAYPOINTS[w] if w is not None else (0.0, 0.0)
        steps = 10
        for k in range(1, steps + 1):  # 20 m/s-ish legs
            add(pos[0] + (target[0] - pos[0]) * k / steps, pos[1] + (target[1] - pos[1]) * k / steps)
            t += 0.1
        pos = target
        if w is not None:
            for _ in range(10):  # hover 1 s
                add(*pos)
                t += 0.1
    for _ in range(5):
        add(*pos, in_air=False, armed=False)
        t += 0.1
    return recs


def _log(drone: int) -> list[dict]:
    t = T0 + drone * 0.01
    recs = [{"t": t, "kind": LogKind.BOOT, "drone": drone, "recovered_records": 0, "recovered_reports": 0},
            {"t": t + 1, "kind": LogKind.REPORT_SENT, "report": "Join", "drone": drone, "version": 1, "sequence": 10}]
    seq = 11
    for k, w in enumerate(ROUTES[drone]):
        at = t + 5 + 4 * k
        raw = READINGS[w]
        recs.append({"t": at, "kind": LogKind.READING, "waypoint": w,
                     "value": None if raw == -2147483648 else raw / 1000, "no_reading": raw == -2147483648})
        recs.append({"t": at, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": drone, "waypoint": w,
                     "reading": raw, "sequence": seq})
        seq += 1
        for other in DRONES:
            if other != drone:
                pass  # the others' report_received records are added below
    return recs


def good_run(scenario: Scenario | None = None) -> RunData:
    logs = {d: _log(d) for d in DRONES}
    for d in DRONES:  # everyone receives everyone's arrivals
        for other in DRONES:
            if other == d:
                continue
            for r in list(logs[other]):
                if r["kind"] == LogKind.REPORT_SENT and r["report"] == "Arrived":
                    logs[d].append({"t": r["t"] + 0.01, "kind": LogKind.REPORT_RECEIVED, "sender": other,
                                    "report": "Arrived", "drone": other, "waypoint": r["waypoint"],
                                    "reading": r["reading"]})
    arrivals = {str(w): {str(d): READINGS[w]} for d, ws in ROUTES.items() for w in ws}
    for d in DRONES:
        logs[d].sort(key=lambda r: r["t"])
        end = T0 + 30 + d
        logs[d].append({"t": end, "kind": LogKind.FINAL_STATE, "visited": sorted(WAYPOINTS),
                        "arrivals": copy.deepcopy(arrivals), "members": {},
                        "rejections": {}, "allocator_iterations": 10})
        logs[d].append({"t": end + 0.01, "kind": LogKind.EXIT, "code": 0, "reason": "mission complete"})
    return RunData(
        scenario=scenario or Scenario("plain", "a clean run"),
        mission=mission(), logs=logs, truth={d: _truth(d) for d in DRONES},
        exit_codes={d: 0 for d in DRONES},
        counters={d: {"swarm-in": 100} for d in DRONES}, udp_errors={d: 0 for d in DRONES})


def scenario(**kw) -> Scenario:
    expect = kw.pop("expect", Expect())
    return Scenario(kw.pop("name", "test"), "test scenario", expect=expect, **kw)


def final(run: RunData, drone: int) -> dict:
    return [r for r in run.logs[drone] if r["kind"] == LogKind.FINAL_STATE][-1]
