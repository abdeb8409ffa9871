"""End to end: `swarmot run` rehearses faults on one host without root: 30 % radio loss with
duplicates and delay, a battery failure and swap (the drone rejoins), a companion SIGKILLed and
restarted, a 4 s autopilot link cut. The mission still completes, each waypoint once, and every
reading a drone reported is known to every drone at the end."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter

import pytest

from swarmot.log_kinds import LogKind
from swarmot.swarm.reports import NO_READING

from .runner_support import REPO, run_env

pytestmark = pytest.mark.realtime  # `swarmot run` flies a faulted mission in real time


def test_rehearsed_faults_do_not_lose_the_mission(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, "-m", "swarmot", "run", "--strategy", "ot", "--speed-up", "4", "--out", str(out),
         "--swarm-faults", "drop=0.3,dup=0.1,delay=0.05:0.2", "--fault", "battery:3:20@12",
         "--fault", "swap:3", "--fault", "kill:2@15", "--fault", "link:1:4@10"],
        capture_output=True, text=True, cwd=REPO, env=run_env(), timeout=400)
    assert r.returncode == 0, f"stdout:\n{r.stdout[-4000:]}\nstderr:\n{r.stderr[-4000:]}"
    s = json.loads((out / "results.json").read_text())["strategies"]["ot"]
    assert s["complete"] and s["unvisited"] == []
    assert [f["kind"] for f in s["faults"]] == ["link", "battery", "kill", "swap"]
    assert all(f["ok"] for f in s["faults"])
    logs = {d: [json.loads(x) for x in (out / "ot" / "logs" / f"companion_{d}.jsonl").read_text().splitlines()
                if x.strip()] for d in (1, 2, 3)}
    sent = [(d, r["waypoint"], r["reading"]) for d, recs in logs.items() for r in recs
            if r["kind"] == LogKind.REPORT_SENT and r.get("report") == "Arrived"]
    visits = Counter(w for _, w, _ in sent)
    assert sorted(visits) == list(range(1, 13)) and set(visits.values()) == {1}
    assert len([r for r in logs[2] if r["kind"] == LogKind.BOOT]) == 2  # killed and restarted
    assert any(r["kind"] == LogKind.DROPOUT and r["cause"] == "LOW_BATTERY" for r in logs[3])
    for d, recs in logs.items():
        final = [r for r in recs if r["kind"] == LogKind.FINAL_STATE][-1]
        for drone, waypoint, raw in sent:
            # final_state holds plain JSON: null, not the wire's INT32_MIN, for "no reading"
            assert final["arrivals"][str(waypoint)][str(drone)] == (None if raw == NO_READING else raw), \
                (d, drone, waypoint)
