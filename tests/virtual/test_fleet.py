"""The in-memory swarm: real decision cores, simulator physics, a lossy bus, virtual time (#11).

Guarantees are checked from the run's own evidence (`swarmot.audit`): every waypoint visited
exactly once by ARRIVED reports *and* by ground-truth stops, report latency from the cores'
log records, traffic from what each drone broadcast.
"""

from __future__ import annotations

import pytest

from swarmot.log_kinds import LogKind
from swarmot.mission.synthetic import survey_mission
from swarmot.swarm import DropCause, FaultConfig
from swarmot.virtual import FleetOptions, VirtualFleet, Window, fly


def assert_visited_once(result) -> None:
    assert result.visited == set(range(1, result.waypoints + 1))
    assert result.repeated_by_reports == {} and result.repeated_by_truth == {}
    assert not result.timed_out and result.complete
    assert result.fence.ok and result.summary()["fence_breaches"] == 0  # ground truth inside the survey's fence


def test_three_drones_survey_and_the_run_is_deterministic():
    mission = survey_mission(3, 12, seed=4)
    first, second = fly(mission, seed=3), fly(mission, seed=3)
    assert_visited_once(first)
    assert [r for r in first.tracks[2].records if r["kind"] == LogKind.REPORT_SENT] == \
        [r for r in second.tracks[2].records if r["kind"] == LogKind.REPORT_SENT]
    assert first.latency["p99_s"] <= 0.1  # one physics step: the bus itself adds ~2 ms


def test_a_drone_that_hovered_at_a_waypoint_twice_is_counted_by_ground_truth():
    from swarmot.audit import hover_visits, min_visit_s, repeated_waypoints

    mission = survey_mission(3, 12, seed=4)
    result = fly(mission, seed=3)
    positions = {w.id: (w.east, w.north) for w in mission.waypoints}
    stops = [(d, w) for d, t in result.tracks.items()
             for w, _, _ in hover_visits(t.truth, positions, radius_m=mission.acceptance_radius_m,
                                         min_s=min_visit_s(mission.dwell_s))]
    assert len(stops) == 12 and repeated_waypoints(stops) == {}
    assert repeated_waypoints([*stops, stops[0]]) == {stops[0][1]: sorted([stops[0][0]] * 2)}


@pytest.mark.slow
def test_twenty_drones_visit_every_waypoint_once_with_bounded_latency():
    result = fly(survey_mission(20, 80, seed=1), seed=1)
    assert_visited_once(result)
    assert result.latency["p99_s"] <= 0.5
    protocol = result.per_drone_rate("sent_datagrams") - result.per_drone_rate("sent_positions")
    assert protocol < 2.0  # heartbeat + own reports, no pushes
    assert result.per_drone_rate("sent_positions") <= 2.0  # at most one position a half second


@pytest.mark.slow
def test_traffic_per_drone_does_not_grow_with_the_swarm():
    small, large = (fly(survey_mission(n, 4 * n, seed=2), seed=2) for n in (5, 15))
    assert_visited_once(small) and assert_visited_once(large)
    ratio = large.per_drone_rate("sent_datagrams") / small.per_drone_rate("sent_datagrams")
    assert ratio < 1.3, ratio


@pytest.mark.slow
@pytest.mark.parametrize("name, options", [
    ("3 s delays and 30 % loss", dict(radio=FaultConfig(drop=0.3, delay=0.5, delay_max=3.0, seed=3))),
    ("CPU stalls of 6 and 8 s", dict(stalls=(Window(3, 20.0, 6.0), Window(7, 40.0, 8.0)))),
    ("radio cuts of 6 and 8 s", dict(partitions=(Window(4, 25.0, 6.0), Window(8, 45.0, 8.0)))),
])
def test_late_news_makes_the_swarm_slower_not_wrong(name, options):
    result = VirtualFleet(survey_mission(10, 40, seed=2), options=FleetOptions(seed=1, **options)).run()
    assert_visited_once(result)
    if "delays" in name:
        assert result.latency["p99_s"] > 1.0  # the injected latency is really there
        kinds = {r["kind"] for t in result.tracks.values() for r in t.records}
        assert "view_stale" in kinds and "view_fresh" in kinds  # and the drones knew it


@pytest.mark.parametrize("battery_model", ["physics", "px4-sih"])
def test_the_default_mission_flies_on_px4s_sitl_battery_at_its_own_speed(battery_model):
    """PX4 SITL's battery drains linearly to SIM_BAT_MIN_PCT (50 %) in the first minute and
    stays there. Real PX4 SIH showed it: every companion projected that drain past the floor,
    dropped out at its first decision and, after the swap, again (exit 9). The companion reads
    the floor (the parameter exists only in SITL) and never projects below it."""
    from swarmot.mission import load_mission
    from swarmot.runner.bundled import resolve_mission

    mission = load_mission(resolve_mission("default"))
    result = VirtualFleet(mission, options=FleetOptions(seed=2, battery_model=battery_model)).run()
    assert_visited_once(result)
    low_battery = [r for t in result.tracks.values() for r in t.records
                   if r["kind"] == LogKind.REPORT_SENT and r.get("report") == "Dropout"
                   and r.get("cause") == DropCause.LOW_BATTERY]
    assert low_battery == []


def test_a_breach_in_ground_truth_makes_the_fleet_incomplete():
    mission = survey_mission(3, 12, seed=4)
    result = fly(mission, seed=3)
    assert result.complete and result.fence.zone_count == 1 and not result.fence.derived
    from dataclasses import replace

    from swarmot.audit.fence import fence_verdict

    track = result.tracks[1]
    airborne = next(i for i, r in enumerate(track.truth) if r["in_air"])
    track.truth[airborne + 5] = {**track.truth[airborne + 5], "north": 10_000.0}
    broken = replace(result, fence=fence_verdict({d: t.truth for d, t in result.tracks.items()}, mission.geofence))
    assert broken.fence.count == 1 and not broken.complete


def test_a_signed_mission_flies_end_to_end_in_memory():
    """Per-drone signatures (#23): the same survey, every packet 102 bytes and signed; nothing
    the drones send one another is refused, at 20 % loss (relayed answers carry the origin's
    signature)."""
    import dataclasses

    from swarmot.mission.model import SignatureSettings

    mission = survey_mission(3, 12, seed=4)
    signed = dataclasses.replace(mission, signatures=SignatureSettings(tuple((d.id, bytes([d.id]) * 32)
                                                                             for d in mission.drones)))
    fleet = VirtualFleet(signed, options=FleetOptions(radio=FaultConfig(drop=0.2, seed=5), seed=3))
    result = fleet.run()
    assert_visited_once(result)
    for drone in fleet.drones.values():
        node = drone.core.node
        assert node._signatures is not None
        assert node.rejections.get("signature", 0) == 0, node.rejections
        assert node.stats["received"] > 0
    sent = sum(t.sent_datagrams for t in result.tracks.values())
    assert sum(t.sent_bytes for t in result.tracks.values()) == 102 * sent


@pytest.mark.slow
def test_a_signed_swarm_declares_cut_off_drones_silent_and_takes_them_back():
    """Radio cuts of 6 and 8 s on a signed mission: peers judge the silence themselves (a peer's
    SILENT verdict is advisory there), the cut-off drones refute, and every waypoint is still
    visited once."""
    result = VirtualFleet(survey_mission(10, 40, seed=2), options=FleetOptions(
        seed=1, signatures=True, partitions=(Window(4, 25.0, 6.0), Window(8, 45.0, 8.0)))).run()
    assert_visited_once(result)
    kinds = [r["kind"] for t in result.tracks.values() for r in t.records]
    assert LogKind.PEER_SILENT in kinds and LogKind.SILENCE_REFUTED in kinds, sorted(set(kinds))


def test_an_insiders_forged_arrival_is_reported_not_flown_and_the_run_is_not_complete():
    """#23: a signed `Arrived(3, w)` from an insider holding the key, for waypoints drone 3
    never flew to. The swarm believes it (the others skip those waypoints); the evidence does
    not: the drone's own true track never came near, so they are reported, not flown."""
    from swarmot.audit.flown import NOT_FLOWN
    from swarmot.swarm import Arrived, encode, reading_to_raw
    from swarmot.virtual import Injection
    from swarmot.virtual.fleet import KEY

    mission = survey_mission(3, 12, seed=4)
    honest = fly(mission, seed=3)
    assert honest.complete and honest.reported_not_flown == ()
    flown_by_3 = {w for (d, w) in _own(honest) if d == 3}
    forged = sorted(w.id for w in mission.waypoints if w.id not in flown_by_3)[-2:]  # two others flew
    t_ms = 12_000  # at 12 s, while the survey is under way
    injections = tuple(Injection(12.0, encode(Arrived(3, w, reading_to_raw(0.0)), key=KEY, mission=mission.id,
                                              sender=3, seq=(t_ms << 20) | (0xFFFFF - k)))
                       for k, w in enumerate(forged))
    result = fly(mission, seed=3, injections=injections)
    assert not result.complete
    listed = [(u.claim.drone, u.claim.waypoint, u.why) for u in result.reported_not_flown]
    assert listed == [(3, w, NOT_FLOWN) for w in forged], listed
    assert all(u.claim.t is not None and 12.0 <= u.claim.t < 13.0 for u in result.reported_not_flown)
    assert not set(forged) & result.visited  # nobody flew there: the swarm believed them visited
    assert [r["waypoint"] for r in result.summary()["reported_not_flown"]] == forged


def _own(result) -> set[tuple[int, int]]:
    return {(d, r["waypoint"]) for d, t in result.tracks.items() for r in t.records
            if r["kind"] == LogKind.REPORT_SENT and r.get("report") == "Arrived"}
