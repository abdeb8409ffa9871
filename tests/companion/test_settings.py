"""A drone's settings come from the mission in one place, with the schema's own defaults."""

from __future__ import annotations

import dataclasses

from swarmot.companion.build import build_core
from swarmot.companion.settings import CoreSettings, core_settings
from swarmot.mission import Drone, Mission, load_mission
from swarmot.swarm import SequenceSource, SwarmNode

from .companion_harness import fast_mission

FROM_MISSION = ("altitude_m", "cruise_speed_m_s", "acceptance_radius_m", "dwell_s", "strategy")


def defaults(cls) -> dict:
    return {f.name: f.default for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}


def test_core_defaults_are_the_mission_schemas():
    core, mission, drone = defaults(CoreSettings), defaults(Mission), defaults(Drone)
    for name in FROM_MISSION:
        assert core[name] == mission[name], name
    assert core["dropout_percent"] == drone["dropout_percent"]
    assert core["reserve_percent"] is drone["reserve_percent"] is None


def test_settings_from_a_mission(tmp_path):
    path = fast_mission(tmp_path, altitude_m="8.0\naltitude_step_m = 13.0")
    path.write_text(path.read_text().replace("dropout_percent = 25.0", "dropout_percent = 30.0\nreserve_percent = 0"))
    mission = load_mission(path)
    s = core_settings(mission, 2, speed_m_s=7.0, preflight_timeout_s=6.0)
    assert (s.altitude_m, s.cruise_speed_m_s, s.dwell_s, s.preflight_timeout_s) == (21.0, 7.0, 0.5, 6.0)
    assert s.passing_altitude_m == 27.5 and s.launch_slot == mission.slot(2) and s.separation is not None
    assert (s.dropout_percent, s.reserve_percent, s.reserve_floor) == (30.0, 0.0, 0.0)
    assert core_settings(mission, 1).preflight_timeout_s == CoreSettings().preflight_timeout_s
    greedy = core_settings(mission, 1, strategy="greedy")
    assert greedy.greedy_route and set(greedy.greedy_route) <= {w.id for w in mission.waypoints}
    node = SwarmNode(1, mission=mission.id, key=b"k" * 32, sequence=SequenceSource(boot_ms=1))
    core = build_core(mission, 1, node, strategy="greedy")
    assert core.settings == greedy and core.first_hop == greedy.greedy_route[0]
