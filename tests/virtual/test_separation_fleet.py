"""Separation from ground truth, in memory, at the swarm sizes users fly (#20).

Every check reads the simulator's own trajectories, sampled at every physics step (0.05 s),
never what the companions said: the closest approach of every pair of airborne drones, the
highest drone, and every waypoint visited once (reports *and* ground-truth stops). Seeds are
ones the other tests do not use, on missions nobody tuned for.
"""

from __future__ import annotations

import dataclasses

import pytest

from swarmot.log_kinds import LogKind
from swarmot.mission.synthetic import survey_mission
from swarmot.swarm import FaultConfig
from swarmot.virtual import FleetOptions, VirtualFleet, Window

from .test_fleet import assert_visited_once

EVERY_STEP = dict(truth_period_s=0.05)


def assert_separated(result, mission) -> None:
    verdict = result.separation
    assert verdict.closest is not None and verdict.closest.distance_m >= mission.min_separation_m, verdict.summary()
    assert verdict.highest is not None and verdict.highest.up <= mission.max_altitude_m, verdict.summary()
    assert verdict.ok


@pytest.mark.slow
def test_fifty_drones_keep_their_distance_under_loss():
    mission = survey_mission(50, 100, seed=91)
    result = VirtualFleet(mission, options=FleetOptions(seed=5, radio=FaultConfig(drop=0.2, seed=5),
                                                         **EVERY_STEP)).run()
    assert_visited_once(result)
    assert_separated(result, mission)


@pytest.mark.slow
def test_without_separation_the_same_swarm_comes_too_close():
    """The check above can fail: the same kind of swarm on one altitude, no shared positions."""
    mission = survey_mission(20, 60, seed=92)
    result = VirtualFleet(mission, options=FleetOptions(seed=5, keep_separation=False, **EVERY_STEP)).run()
    assert not result.separation.ok and not result.complete
    assert result.separation.closest.distance_m < mission.min_separation_m


@pytest.mark.slow
def test_a_drone_that_drops_out_and_a_radio_cut_keep_their_distance():
    mission = survey_mission(12, 48, seed=93)
    drones = tuple(dataclasses.replace(d, start_percent=27.0) if d.id == 4 else d for d in mission.drones)
    mission = dataclasses.replace(mission, drones=drones)
    options = FleetOptions(seed=6, partitions=(Window(7, 30.0, 6.0),), radio=FaultConfig(drop=0.1, seed=6),
                           **EVERY_STEP)
    result = VirtualFleet(mission, options=options).run()
    dropouts = [r for r in result.tracks[4].records if r["kind"] == LogKind.DROPOUT]
    assert dropouts and dropouts[0]["cause"] == "LOW_BATTERY"  # it really left mid-flight
    assert result.visited == set(range(1, result.waypoints + 1))
    assert_separated(result, mission)


def test_launch_slots_keep_the_drones_apart_on_the_ground():
    mission = survey_mission(9, 9, seed=94)
    result = VirtualFleet(mission, options=FleetOptions(seed=1, **EVERY_STEP)).run()
    assert_visited_once(result)
    assert_separated(result, mission)
    starts = {d: (t.truth[0]["east"], t.truth[0]["north"]) for d, t in result.tracks.items()}
    assert starts == {d.id: mission.slot(d.id) for d in mission.drones}
