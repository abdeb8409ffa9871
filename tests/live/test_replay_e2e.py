"""`swarmot replay --check` on a run flown now, with faults: a companion SIGKILLed and restarted
from its log (a torn line its next boot counts, reports from two boots) and a battery dropout.
The replay's end state must be the run's results.json, the dropout included."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarmot.live.replay_session import ReplaySession, results_end_state, snapshot_end_state
from swarmot.live.run_dir import load_run
from swarmot.log_kinds import LogKind

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.realtime
def test_a_faulted_run_replays_to_its_results(tmp_path: Path) -> None:
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run([sys.executable, "-m", "swarmot", "run", "--speed-up", "6", "--strategy", "ot", "--no-maps",
                          "--fault", "battery:2:15@12", "--fault", "kill:3@10", "--out", str(out)],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=400)
    assert (out / "results.json").exists(), run.stdout[-2000:] + run.stderr[-2000:]
    check = subprocess.run([sys.executable, "-m", "swarmot", "replay", str(out), "--check"], cwd=ROOT, env=env,
                           capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stdout + check.stderr
    assert "same end state as results.json" in check.stdout
    session = ReplaySession(load_run(out))
    boots = [r for r in session.strategy.drones[3].log if r["kind"] == LogKind.BOOT]
    assert len(boots) == 2  # the kill and the restart happened
    end = snapshot_end_state(session.snapshot(session.end))
    want = results_end_state(session.strategy.results, {d: r.log for d, r in session.strategy.drones.items()})
    assert end == want and 2 in end.dropped  # the battery dropout, as drone 2's own log says
