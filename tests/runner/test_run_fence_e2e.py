"""End to end, the geofence through `swarmot run`: a mission with a waypoint outside its fence is
refused before anything starts; a companion whose copy of its first waypoint was moved outside
after the check (`--fault stray:2`) refuses the goto, the swarm flies that waypoint where it
really is, and ground truth shows no vehicle beyond the fence. Real simulator (PX4 personality,
fence uploaded and read back through MAVSDK), real companions, --speed-up 3."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from swarmot.mission import load_mission

from .runner_support import REPO, run_env

pytestmark = pytest.mark.realtime

DEFAULT = REPO / "missions" / "default.toml"


def test_a_mission_with_a_waypoint_outside_its_fence_is_refused_before_anything_flies(tmp_path):
    text = DEFAULT.read_text(encoding="utf-8").replace('name = "WP12"\neast = 20.0\nnorth = 135.0',
                                                       'name = "WP12"\neast = 20.0\nnorth = 190.0')
    mission = tmp_path / "outside.toml"
    mission.write_text(text.replace('key_file = "default.key"', f'key_file = "{REPO / "missions" / "default.key"}"'),
                       encoding="utf-8")
    r = subprocess.run([sys.executable, "-m", "swarmot", "run", str(mission), "--out", str(tmp_path / "run")],
                       capture_output=True, text=True, cwd=REPO, env=run_env(), timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "waypoints[12] ('WP12') is 30.0 m outside the fence" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "run" / "ot").exists()


def test_a_stray_copy_of_a_waypoint_is_refused_at_the_companion_and_flown_by_the_swarm(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "swarmot", "run", "--speed-up", "3", "--strategy", "ot",
                        "--fault", "stray:2", "--out", str(out)],
                       capture_output=True, text=True, cwd=REPO, env=run_env(), timeout=400)
    assert r.returncode == 0, f"stdout:\n{r.stdout[-4000:]}\nstderr:\n{r.stderr[-4000:]}"
    s = json.loads((out / "results.json").read_text())["strategies"]["ot"]
    assert s["complete"] and sorted(v["waypoint"] for v in s["visit_order"]) == list(range(1, 13))
    words = s["fence"]["companions"]
    refused = [e for e in words["fence_refused"] if e["drone"] == 2]
    assert refused and refused[0]["target"] == 2 and refused[0]["outside_m"] >= 29.0
    assert {e["drone"] for e in words["fence_held"]} == {1, 2, 3}  # every autopilot holds the fence
    assert all("read back" in e["detail"] for e in words["fence_held"])
    assert s["fence"]["ok"] and s["fence"]["breaches"] == []
    assert [v["drone"] for v in s["visit_order"] if v["waypoint"] == 2] != [2]  # flown by another drone
    fence = load_mission(DEFAULT).geofence
    for d in ("1", "2", "3"):
        truth = [json.loads(line) for line in (out / "ot" / "truth" / f"vehicle_{d}.jsonl").read_text().splitlines()]
        assert max(fence.outside_m(p["east"], p["north"]) for p in truth) == 0.0
    assert any(f["kind"] == "stray" and f["drone"] == 2 and f["ok"] for f in s["faults"])
