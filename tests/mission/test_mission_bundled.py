"""Every bundled mission loads, and default.toml has the shape of the paper's §V field."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from swarmot.mission import import_plan_file, load_mission
from swarmot.mission.summary import waypoints_in_sources

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


@pytest.mark.parametrize("path", sorted(MISSIONS.rglob("*.toml")) + sorted((MISSIONS / "samples").iterdir()),
                         ids=lambda p: p.name)
def test_bundled_mission_loads(path: Path) -> None:
    mission = load_mission(path)
    assert mission.waypoints and mission.drones
    assert len(mission.drones) <= len(mission.waypoints)


def test_default_mission_is_the_paper_simulation() -> None:
    m = load_mission(MISSIONS / "default.toml")
    assert [d.id for d in m.drones] == [1, 2, 3]
    assert len(m.waypoints) == 12
    assert m.world.sensor.model == "binary"
    assert [w.id for w in waypoints_in_sources(m)] == [5, 7, 8]
    easts = [w.east for w in m.waypoints]
    norths = [w.north for w in m.waypoints]
    assert 100 <= max(easts) - min(easts) <= 150
    assert 100 <= max(norths) - min(norths) <= 150
    assert m.swarm.key is not None and len(m.swarm.key) >= 16


def test_default_waypoints_have_consistent_geodetic_and_local_coordinates() -> None:
    m = load_mission(MISSIONS / "default.toml")
    for w in m.waypoints:
        east, north, up = m.frame.to_enu(w.geo)
        assert math.isclose(east, w.east, abs_tol=1e-6)
        assert math.isclose(north, w.north, abs_tol=1e-6)
        assert math.isclose(up, m.altitude_m) and w.enu[2] == m.altitude_m


def test_large_and_case_study_sizes() -> None:
    large = load_mission(MISSIONS / "large.toml")
    case = load_mission(MISSIONS / "case_study.toml")
    assert (len(large.drones), len(large.waypoints)) == (10, 60)
    assert (len(case.drones), len(case.waypoints)) == (3, 10)


def test_generated_missions_are_up_to_date() -> None:
    result = subprocess.run([sys.executable, str(MISSIONS / "generate.py"), "--check"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_samples_import_with_skips_counted() -> None:
    plan = import_plan_file(MISSIONS / "samples" / "survey.plan")
    assert len(plan.waypoints) == 8
    assert plan.skipped["TAKEOFF (22)"] == 1 and plan.skipped["RETURN_TO_LAUNCH (20)"] == 1
    wpl = import_plan_file(MISSIONS / "samples" / "survey.waypoints")
    assert len(wpl.waypoints) == 7
    assert wpl.waypoints[-1].alt_m == pytest.approx(25.0)  # AMSL frame 0 converted to relative
