"""`swarmot run` starts the simulator with its strictest PX4, as it always has (issue #24).

The simulator's defaults follow today's PX4 (COMMAND_INT frame ignored since PX4 PR #26626);
the runner, the drill and the companion's end-to-end harness keep asking for #26408's
GLOBAL_INT-only frames and #27541's unused-param check, so the companion stays tested strictly.
"""

from __future__ import annotations

import sys
from pathlib import Path

from sitl.cli import build_run_parser
from swarmot.mission import load_mission
from swarmot.runner import mission_run
from swarmot.runner.mission_run import SIM_READY, RunOptions, StrategyFlight
from swarmot.runner.settings import STRICT_PX4, flight_settings

REPO = Path(__file__).resolve().parents[2]


def test_strict_px4_is_what_the_simulator_calls_strict():
    args = build_run_parser().parse_args(list(STRICT_PX4))
    assert (args.px4_command_int_frames, args.px4_unused_params) == ("global-int", "deny")
    defaults = build_run_parser().parse_args([])
    assert (defaults.px4_command_int_frames, defaults.px4_unused_params) == ("any", "deny")


def test_swarmot_run_starts_the_simulator_with_strict_px4(tmp_path, monkeypatch):
    started: list[list[str]] = []

    class FakeChild:
        def __init__(self, name, argv, *args, **kwargs):
            started.append(list(argv))

        def start(self):
            return self

        def stdout_text(self):
            return SIM_READY

    monkeypatch.setattr(mission_run, "Child", FakeChild)
    mission = load_mission(REPO / "missions" / "default.toml")
    fs = flight_settings(mission, None, None, None)
    flight = StrategyFlight(mission, "greedy", RunOptions(mission_path=REPO / "missions" / "default.toml"), fs,
                            tmp_path, tmp_path / "k.key", bytes(32), mission_run.Interrupts(), None)
    flight._start_sim(30000, 30100, tmp_path / "scenario.toml")
    [argv] = started
    assert argv[:3] == [sys.executable, "-m", "sitl"]
    args = build_run_parser().parse_args(argv[3:])
    assert (args.px4_command_int_frames, args.px4_unused_params) == ("global-int", "deny")
