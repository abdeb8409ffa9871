"""End to end at swarm size (#11): `swarmot run large --strategy ot` flies 10 drones x 60
waypoints as 10 companion processes (real MAVSDK, real UDP) against the simulator, and the
run's own results say what matters: every waypoint visited exactly once by reports and by
ground truth, report latency from the companions' logs within 0.5 s at p99."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from .runner_support import REPO, processes_mentioning, run_env


@pytest.mark.realtime
def test_ten_drones_visit_sixty_waypoints_once_with_low_latency(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "swarmot", "run", "large", "--strategy", "ot", "--speed-up", "3",
                        "--no-maps", "--out", str(out)], capture_output=True, text=True, cwd=REPO, env=run_env(),
                       timeout=600)
    assert r.returncode == 0, f"stdout:\n{r.stdout[-4000:]}\nstderr:\n{r.stderr[-4000:]}"
    doc = json.loads((out / "results.json").read_text())
    ot = doc["strategies"]["ot"]
    assert doc["complete"] and ot["unvisited"] == [] and ot["visited_more_than_once"] == []
    assert sorted(v["waypoint"] for v in ot["visit_order"]) == list(range(1, 61))
    latency = ot["report_latency"]
    assert latency["deliveries"] >= 60 * 2 * 9 * 0.9  # HEADING + ARRIVED per waypoint, to 9 peers each
    assert latency["p99_s"] <= 0.5, latency
    assert "report latency p50" in r.stdout and "VISITED MORE THAN ONCE" not in r.stdout
    assert all(d["exit_code"] == 0 and d["landed"] for d in ot["drones"].values())
    assert processes_mentioning(str(out)) == []
