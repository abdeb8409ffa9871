"""End to end: `swarmot run` on the bundled default mission (the paper's §V world) with both
strategies, real simulator, real companions, speeds raised (--speed-up 6: 30 m/s cruise, 1 s
dwell; about 80 s in all). Checks the whole chain: every waypoint visited once, the chemical found at 5, 7 and 8,
all drones landed and every companion exited 0, Table I printed with the OT/greedy ratio,
results.json / maps / logs / tlogs written, and no process left behind."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import pytest

from swarmot.mission import load_mission
from swarmot.mission.summary import waypoints_in_sources

from .runner_support import REPO, processes_mentioning, run_env

pytestmark = pytest.mark.realtime  # `swarmot run` flies both strategies in real time (~80 s)


def test_default_mission_both_strategies(tmp_path):
    out = tmp_path / "run"
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "swarmot", "run", "--speed-up", "6", "--out", str(out)],
                       capture_output=True, text=True, cwd=REPO, env=run_env(), timeout=400)
    elapsed = time.monotonic() - t0
    assert r.returncode == 0, f"stdout:\n{r.stdout[-4000:]}\nstderr:\n{r.stderr[-4000:]}"
    assert "Traceback" not in r.stdout + r.stderr
    mission = load_mission(REPO / "missions" / "default.toml")
    chemical = {w.id for w in waypoints_in_sources(mission)}
    assert chemical == {5, 7, 8}
    doc = json.loads((out / "results.json").read_text())
    assert doc["complete"]
    for strategy in ("ot", "greedy"):
        s = doc["strategies"][strategy]
        assert s["complete"] and s["unvisited"] == [] and s["crashed_drones"] == []
        visited = [v["waypoint"] for v in s["visit_order"]]
        assert sorted(visited) == list(range(1, 13))  # each waypoint exactly once
        assert {f["waypoint"] for f in s["chemical_finds"]} == chemical
        assert all(f["t_s"] > 0 for f in s["chemical_finds"])
        assert s["mission_time_s"] > 0
        assert s["fence"]["ok"] and s["fence"]["breaches"] == [] and s["fence"]["zones"]  # real flights stay inside
        for d in ("1", "2", "3"):
            drone = s["drones"][d]
            assert drone["exit_code"] == 0 and drone["landed"]
            assert drone["visited_count"] >= 1
            assert drone["distance_m"] > drone["between_waypoints_m"] >= 0
            # the track really went to each waypoint it reported
            assert drone["distance_m"] >= max(2 * math.hypot(w.east, w.north) for w in mission.waypoints
                                              if w.id in {v["waypoint"] for v in drone["visited"]}) - 2
            assert (out / strategy / "tlog" / f"vehicle_{d}.tlog").stat().st_size > 1000
            log = (out / strategy / "logs" / f"companion_{d}.jsonl").read_text().splitlines()
            kinds = {json.loads(line)["kind"] for line in log if line.strip()}
            assert {"report_sent", "report_received"} <= kinds
        total = sum(s["drones"][d]["distance_m"] for d in ("1", "2", "3"))
        assert abs(s["total_distance_m"] - total) < 0.5
    # OT's first hops are fixed: drone k -> waypoint k (paper §V-A)
    assert [doc["strategies"]["ot"]["drones"][str(k)]["visited"][0]["waypoint"] for k in (1, 2, 3)] == [1, 2, 3]
    ratio = doc["comparison"]["ratio_between_waypoints"]
    assert ratio is not None and 0 < ratio < 1.0  # OT flies less than greedy between waypoints
    assert "Table I" in r.stdout and "OT/greedy:" in r.stdout and "paper: 346 m / 426 m = 0.81" in r.stdout
    assert (out / "table1.txt").read_text().strip() in r.stdout
    assert "fence: " in r.stdout and "no breach" in r.stdout
    png = (out / "maps.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    assert processes_mentioning(str(out)) == []
    print(f"\n{r.stdout[r.stdout.index('Table I'):]}\n(e2e took {elapsed:.0f} s)")
    assert elapsed < 150
