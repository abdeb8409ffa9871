"""The drill's file helpers: its mission copy and tolerant JSONL reading."""

from __future__ import annotations

import dataclasses
import stat

from swarmot.drill.drill_run import DrillSettings, fast_mission
from swarmot.jsonl import last_jsonl, read_jsonl
from swarmot.log_kinds import LogKind
from swarmot.mission import load_mission
from swarmot.runner.bundled import resolve_mission


def test_fast_mission_keeps_everything_but_dwell_and_altitude(tmp_path):
    original = load_mission(resolve_mission(None))
    path = fast_mission(original, DrillSettings(dwell_s=0.5, altitude_m=8.0), tmp_path)
    copy = load_mission(path)
    assert (copy.dwell_s, copy.altitude_m) == (0.5, 8.0)
    assert copy.swarm.key == original.swarm.key and copy.id == original.id
    assert [w.id for w in copy.waypoints] == [w.id for w in original.waypoints]
    assert [d.dropout_percent for d in copy.drones] == [d.dropout_percent for d in original.drones]


def test_fast_mission_writes_a_key_file_for_a_key_from_the_environment(tmp_path):
    original = load_mission(resolve_mission(None))
    env_keyed = dataclasses.replace(original, swarm=dataclasses.replace(original.swarm, key_file=None))
    copy = load_mission(fast_mission(env_keyed, DrillSettings(), tmp_path))
    assert copy.swarm.key == original.swarm.key
    assert stat.S_IMODE((tmp_path / "mission.key").stat().st_mode) == 0o600


def test_jsonl_readers_skip_torn_and_foreign_lines(tmp_path):
    path = tmp_path / "log.jsonl"
    path.write_text('{"t": 1, "kind": "boot"}\n[1, 2]\nnot json\n{"t": 2, "kind": "exit", "code": 0}\n{"t": 3, "ki')
    assert [r["t"] for r in read_jsonl(path)] == [1, 2]
    assert last_jsonl(path) == {"t": 2, "kind": LogKind.EXIT, "code": 0}
    assert read_jsonl(tmp_path / "missing.jsonl") == [] and last_jsonl(tmp_path / "missing.jsonl") is None
