"""The truth clock's zero comes from the simulator, not from when the runner noticed "ready".

On a loaded host (swarmot run swarm50, a Chromium viewer) the runner saw "ready" 6.8 s after
the simulator's truth clock started; the audit of reported visits compares each ARRIVED's time
with the reporter's own track, looked 6.8 s too early, and listed two real visits (drone 13 at
waypoint 170, drone 33 at 198) as "reported, not flown".
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from sitl.truth import TRUTH_CLOCK_PREFIX, truth_clock_origin
from swarmot.mission import load_mission
from swarmot.runner import mission_run
from swarmot.runner.mission_run import SIM_READY, RunOptions, StrategyFlight
from swarmot.runner.settings import flight_settings
from tests.sitl.sitl_support import free_ports

REPO = Path(__file__).resolve().parents[2]


def test_the_origin_is_read_from_the_simulator_s_lines():
    assert truth_clock_origin(f"swarmot-sitl: vehicle 1: ...\n{TRUTH_CLOCK_PREFIX}1798209775.300\n{SIM_READY}\n") \
        == 1798209775.3
    assert truth_clock_origin(SIM_READY) is None  # an older simulator: the runner's own stamp
    assert truth_clock_origin(f"{TRUTH_CLOCK_PREFIX}soon\n") is None
    assert truth_clock_origin(f"{TRUTH_CLOCK_PREFIX}nan\n") is None


def test_the_runner_takes_the_simulator_s_zero_not_its_own_late_stamp(tmp_path, monkeypatch):
    origin = time.time() - 6.8  # the simulator started its clock well before we looked

    class LateChild:
        def __init__(self, *args, **kwargs):
            pass

        def start(self):
            return self

        def stdout_text(self):
            return f"{TRUTH_CLOCK_PREFIX}{origin:.3f}\n{SIM_READY}\n"

    monkeypatch.setattr(mission_run, "Child", LateChild)
    mission = load_mission(REPO / "missions" / "default.toml")
    flight = StrategyFlight(mission, "greedy", RunOptions(mission_path=REPO / "missions" / "default.toml"),
                            flight_settings(mission, None, None, None), tmp_path, tmp_path / "k.key", bytes(32),
                            mission_run.Interrupts(), None)
    flight._start_sim(30000, 30100, tmp_path / "scenario.toml")
    assert abs(flight.result.sim_start - origin) < 1e-3


def test_the_simulator_prints_its_truth_clock_zero_before_ready(tmp_path):
    before = time.time()
    sim = subprocess.Popen([sys.executable, "-m", "sitl", "--vehicles", "2", "--base-port", str(free_ports(3)),
                            "--truth-dir", str(tmp_path)], cwd=REPO, stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    try:
        lines = [sim.stdout.readline() for _ in range(4)]
        after = time.time()
        assert lines[-1].strip() == SIM_READY, lines
        origin = truth_clock_origin("".join(lines))
        assert origin is not None and before <= origin <= after
    finally:
        sim.terminate()
        sim.wait(timeout=10)
