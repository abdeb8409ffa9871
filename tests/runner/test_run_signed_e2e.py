"""`swarmot run` on a mission with per-drone signatures (issue #23, item 4): out of the box, with
fresh per-flight keys in the run directory, each companion given only its own."""

from __future__ import annotations

import json
import stat
import subprocess
import sys

import pytest

from swarmot.log_kinds import LogKind
from swarmot.mission import load_mission
from swarmot.swarm.keys import generate_drone_keys, public_keys_toml

from .runner_support import REPO, run_env

pytestmark = pytest.mark.realtime

DEFAULT = REPO / "missions" / "default.toml"


def test_a_signed_mission_flies_with_per_flight_keys(tmp_path):
    public = generate_drone_keys(tmp_path / "mission-keys", [1, 2, 3])  # the mission's own (real drones')
    text = DEFAULT.read_text(encoding="utf-8").replace(
        'key_file = "default.key"', f'key_file = "{REPO / "missions" / "default.key"}"')
    mission = tmp_path / "signed.toml"
    mission.write_text(text + "\n" + public_keys_toml(public), encoding="utf-8")
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "swarmot", "run", str(mission), "--strategy", "ot", "--speed-up", "6",
                        "--out", str(out)], capture_output=True, text=True, cwd=REPO, env=run_env(), timeout=400)
    assert r.returncode == 0, f"stdout:\n{r.stdout[-4000:]}\nstderr:\n{r.stderr[-4000:]}"
    s = json.loads((out / "results.json").read_text())["strategies"]["ot"]
    assert s["complete"] and sorted(v["waypoint"] for v in s["visit_order"]) == list(range(1, 13))
    flown = load_mission(out / "ot" / "mission.toml")  # what the companions flew: this flight's keys
    assert flown.signatures is not None and flown.signatures.as_dict() != public
    for drone in (1, 2, 3):
        key_file = out / "ot" / "keys" / f"drone-{drone}.key"
        assert stat.S_IMODE(key_file.stat().st_mode) == 0o600
        log = (out / "ot" / "logs" / f"companion_{drone}.jsonl").read_text()
        records = [json.loads(line) for line in log.splitlines() if line.strip()]
        final = [rec for rec in records if rec["kind"] == LogKind.FINAL_STATE][-1]
        assert final["rejections"].get("signature", 0) == 0, final["rejections"]
        assert final["rejections"].get("version", 0) == 0, final["rejections"]
    observer = s["files"]["observer"]  # the runner's listener verified every report it counted
    assert observer["accepted"] > 0 and observer["rejected"].get("signature", 0) == 0, observer
