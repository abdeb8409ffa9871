"""The decision core without I/O: scripted telemetry, peers' datagrams and time in, actions out."""

from __future__ import annotations

from pathlib import Path

import pytest

from swarmot.companion.core import (
    Arm,
    Broadcast,
    Command,
    CommandDone,
    CompanionCore,
    CoreSettings,
    Exit,
    Goto,
    Phase,
    Record,
    ReturnToLaunch,
    SetReturnAltitude,
    Takeoff,
    Telemetry,
)
from swarmot.companion.journal import FlightIdentity, Journal, read_log, recover, report_from_record
from swarmot.companion.planner import Planner
from swarmot.exit_codes import ExitCode
from swarmot.geo import GeoPoint, LocalFrame
from swarmot.log_kinds import LogKind
from swarmot.swarm import NO_READING, Arrived, Heading, Join, SequenceSource, SwarmNode, encode

KEY = b"k" * 32
HOME = GeoPoint(41.39, -73.957, 55.0)
FRAME = LocalFrame(HOME)
WAYPOINTS = {1: (0.0, 50.0), 2: (50.0, 50.0), 3: (-50.0, 50.0), 4: (0.0, 80.0)}


def make_core(drone=1, first_hop=1, **settings) -> CompanionCore:
    node = SwarmNode(drone, mission=7, key=KEY, sequence=SequenceSource(boot_ms=1))
    planner = Planner(WAYPOINTS, {}, home=(0.0, 0.0))
    base = dict(altitude_m=10.0, dwell_s=1.0, reading_timeout_s=1.0, decide_timeout_s=0.5)
    return CompanionCore(drone, node, planner, FRAME, first_hop, CoreSettings(**{**base, **settings}))


def at(east, north, *, alt=10.0, in_air=True, armed=True, battery=90.0, speed=None) -> Telemetry:
    g = FRAME.to_geo(east, north, alt)
    return Telemetry(g.lat, g.lon, g.alt, alt, in_air, armed, battery, True, HOME, speed)


def commands(actions) -> list:
    return [a.command for a in actions if isinstance(a, Command)]


def ok(core, actions, now):
    """Acknowledge every command in `actions` (as a compliant vehicle would)."""
    out = []
    for c in commands(actions):
        out += core.on_command_done(CommandDone(c, True), now)
    return out


def peer_packet(sender, report, seq):
    return encode(report, key=KEY, mission=7, sender=sender, seq=seq)


def preflight(core, battery=90.0) -> list:
    """Start, set the return altitude (acknowledged), and get to the arm command."""
    core.on_start(0.0)
    ground = at(0, 0, alt=0, in_air=False, armed=False, battery=battery)
    a = core.on_telemetry(ground, 0.05)
    assert commands(a) == [SetReturnAltitude(core.settings.altitude_m)]
    return ok(core, a, 0.06) + core.on_telemetry(ground, 0.1)


def fly_to_first_hop(core) -> float:
    a = preflight(core)
    assert commands(a) == [Arm()]
    a = ok(core, a, 0.2) + core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=True), 0.3)
    assert Takeoff(10.0) in commands(a)
    ok(core, a, 0.4)
    a = core.on_telemetry(at(0, 0, alt=9.5), 1.0)
    goto = commands(a)
    assert len(goto) == 1 and isinstance(goto[0], Goto) and goto[0].waypoint == 1
    ok(core, a, 1.1)
    assert core.phase is Phase.FLYING and core.node.state.reservations() == {1: 1}
    return 1.1


def test_takeoff_then_fixed_first_hop_then_allocated_hops():
    core = make_core()
    now = fly_to_first_hop(core)
    core.on_telemetry(at(0, 50), now + 1)
    assert core.phase is Phase.DWELLING
    core.on_reading(0.0, now + 1.5)
    a = core.on_telemetry(at(0, 50), now + 2.1)
    sent = [r for r in a if isinstance(r, Record) and r.kind == "report_sent"]
    assert sent[0].fields["report"] == "Arrived" and sent[0].fields["reading"] == 0
    assert core.node.state.visited() == {1}
    while core.phase is Phase.DECIDING:
        core.think(50, 0.0)
        a = core.on_tick(now + 2.2)
    goto = [c for c in commands(a) if isinstance(c, Goto)]
    assert core.phase is Phase.FLYING and goto and goto[0].waypoint == 4  # nearest from (0, 50)
    assert any(isinstance(x, Broadcast) for x in a)


def test_dwell_starts_only_once_the_vehicle_has_slowed_at_the_waypoint():
    core = make_core(settle_speed_m_s=0.5, settle_timeout_s=3.0)
    now = fly_to_first_hop(core)
    core.on_telemetry(at(0, 49, speed=6.0), now + 1)  # braking through the acceptance radius
    assert core.phase is Phase.FLYING
    core.on_telemetry(at(0, 50.2, speed=1.2), now + 1.2)
    assert core.phase is Phase.FLYING
    core.on_telemetry(at(0, 50, speed=0.1), now + 1.4)
    assert core.phase is Phase.DWELLING


def test_dwell_waits_for_the_vehicle_to_stop_climbing():
    # it reached the waypoint in its passing band and comes back down to its layer: the reading
    # is taken hovering, not on the way down (ground truth would see no hover there)
    import dataclasses
    core = make_core(settle_speed_m_s=0.5, settle_timeout_s=3.0)
    now = fly_to_first_hop(core)
    descending = dataclasses.replace(at(0, 50, speed=0.1), velocity_enu=(0.0, 0.0, -1.5))
    core.on_telemetry(descending, now + 1)
    assert core.phase is Phase.FLYING
    core.on_telemetry(dataclasses.replace(descending, velocity_enu=(0.0, 0.0, -0.1)), now + 1.2)
    assert core.phase is Phase.DWELLING


def test_dwell_waits_for_the_commanded_height_not_the_top_of_a_bounce():
    # sent up to its passing band and straight back down at the waypoint, the vehicle is for an
    # instant level and still at the top, 5 m high: the dwell (the reading) waits for the layer
    import dataclasses
    core = make_core(settle_speed_m_s=0.5, settle_timeout_s=3.0)
    now = fly_to_first_hop(core)
    apex = dataclasses.replace(at(0, 50, alt=14.8, speed=0.0), velocity_enu=(0.0, 0.0, 0.0))
    core.on_telemetry(apex, now + 1)
    assert core.phase is Phase.FLYING
    core.on_telemetry(dataclasses.replace(at(0, 50, alt=10.3, speed=0.0), velocity_enu=(0.0, 0.0, -0.1)), now + 1.6)
    assert core.phase is Phase.DWELLING


def test_a_vehicle_that_never_settles_still_dwells_after_the_settle_timeout():
    core = make_core(settle_speed_m_s=0.5, settle_timeout_s=3.0)
    now = fly_to_first_hop(core)
    core.on_telemetry(at(0, 49, speed=2.0), now + 1)
    core.on_telemetry(at(0, 60, speed=2.0), now + 2)  # blown out of the radius: the clock restarts
    core.on_telemetry(at(0, 49.5, speed=2.0), now + 3)
    core.on_telemetry(at(0, 50.5, speed=2.0), now + 5.9)
    assert core.phase is Phase.FLYING
    core.on_telemetry(at(0, 50.5, speed=2.0), now + 6.0)
    assert core.phase is Phase.DWELLING


def test_no_reading_is_reported_as_such_never_invented():
    core = make_core()
    now = fly_to_first_hop(core)
    core.on_telemetry(at(0, 50), now + 1)
    assert core.on_telemetry(at(0, 50), now + 2.5) == [] or core.phase is Phase.DWELLING
    a = core.on_telemetry(at(0, 50), now + 3.1)  # dwell 1 s + reading timeout 1 s passed
    rec = next(r for r in a if isinstance(r, Record) and r.kind == "reading")
    assert rec.fields["no_reading"] is True and rec.fields["value"] is None
    assert core.node.state.arrivals()[1][1] == NO_READING


def test_losing_a_reservation_to_a_lower_id_replans():
    core = make_core(drone=2, first_hop=2)
    now = fly_to_first_hop_as(core, 2)
    a = core.on_datagram(peer_packet(1, Heading(1, 2, 5), 1 << 21), now + 0.5)
    assert any(isinstance(r, Record) and r.kind == "reservation_lost" for r in a)
    for k in range(20):
        core.think(50, 0.0)
        a = core.on_tick(now + 1 + k * 0.1)
        if core.phase is Phase.FLYING:
            break
    assert core.phase is Phase.FLYING and core.target not in (None, 2)


def fly_to_first_hop_as(core, hop) -> float:
    ok(core, preflight(core), 0.2)
    ok(core, core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=True), 0.3), 0.4)
    a = core.on_telemetry(at(0, 0, alt=9.5), 1.0)
    assert commands(a)[0].waypoint == hop
    ok(core, a, 1.1)
    return 1.1


def test_battery_below_threshold_drops_out_and_returns():
    core = make_core(dropout_percent=25.0)
    now = fly_to_first_hop(core)
    a = core.on_telemetry(at(0, 20, battery=24.0), now + 1)
    assert ReturnToLaunch() in commands(a)
    assert core.phase is Phase.RETURNING
    assert not core.node.state.status(1).active and core.node.state.reservations() == {}


def test_predicted_shortfall_drops_out_before_the_next_hop():
    core = make_core(dropout_percent=25.0, cruise_speed_m_s=5.0)
    now = fly_to_first_hop(core)
    for k in range(25):  # observed drain: 1 %/s over 24 s of flight
        core.on_telemetry(at(0, 10 + 1.6 * k, battery=70.0 - k), now + k)
    assert core.phase is Phase.DWELLING
    a = core.on_reading(0.0, now + 25) + core.on_telemetry(at(0, 50, battery=44.0), now + 26.5)
    for k in range(20):
        core.think(50, 0.0)
        a += core.on_tick(now + 26.6 + 0.1 * k)
    # 44 % left, but the next hop (30 m), the way home (80 m), dwell and descent take ~33 s
    # at ~1 %/s: the drone would land below 25 %, so it leaves now.
    assert ReturnToLaunch() in commands(a)
    assert not any(isinstance(c, Goto) for c in commands(a))


@pytest.mark.parametrize("reserve, leaves", [(None, True), (0.0, False), (5.0, False), (12.0, True)])
def test_an_explicit_reserve_is_the_floor_even_zero(reserve, leaves):
    """Predicted ~11 % after the next hop and the way home (as above): below the 25 % dropout
    threshold, which is the floor only while reserve_percent is unset; 0 is a reserve too."""
    core = make_core(dropout_percent=25.0, cruise_speed_m_s=5.0, reserve_percent=reserve)
    now = fly_to_first_hop(core)
    for k in range(25):
        core.on_telemetry(at(0, 10 + 1.6 * k, battery=70.0 - k), now + k)
    a = core.on_reading(0.0, now + 25) + core.on_telemetry(at(0, 50, battery=44.0), now + 26.5)
    for k in range(20):
        core.think(50, 0.0)
        a += core.on_tick(now + 26.6 + 0.1 * k)
    assert (ReturnToLaunch() in commands(a)) is leaves
    assert any(isinstance(c, Goto) for c in commands(a)) is not leaves


def test_rejoins_after_battery_swap_when_waypoints_remain():
    core = make_core(dropout_percent=25.0, rejoin_percent=90.0)
    now = fly_to_first_hop(core)
    ok(core, core.on_telemetry(at(0, 20, battery=20.0), now + 1), now + 1.1)
    core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False, battery=20.0), now + 20)
    assert core.phase is Phase.LANDED
    assert commands(core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False, battery=20.0), now + 21)) == []
    a = core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False, battery=100.0), now + 30)
    a += core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False, battery=100.0), now + 30.1)
    assert core.node.state.status(1).active and Arm() in commands(a)


def test_mission_complete_exits_after_landing():
    core = make_core()
    core.on_start(0.0)
    for w, seq in zip(WAYPOINTS, range(1, 5), strict=True):
        core.on_datagram(peer_packet(9, Arrived(9, w, 0), (1 << 21) + seq), 0.1)
    a = core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), 0.2)
    assert any(isinstance(x, Exit) and x.code == 0 for x in a)


def test_greedy_flies_its_fixed_route():
    core = make_core(first_hop=3, strategy="greedy", greedy_route=(3, 4))
    ok(core, preflight(core), 0.2)
    ok(core, core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=True), 0.3), 0.4)
    assert commands(core.on_telemetry(at(0, 0, alt=9.5), 1.0))[0].waypoint == 3


def test_restart_in_air_resumes_the_reserved_waypoint():
    first = make_core()
    fly_to_first_hop(first)
    reports = first.node.export_reports()
    node = SwarmNode(1, mission=7, key=KEY, sequence=SequenceSource(boot_ms=2), reports=reports)
    core = CompanionCore(1, node, Planner(WAYPOINTS, {}, home=(0, 0)), FRAME, 1, CoreSettings(altitude_m=10))
    core.on_start(5.0)
    a = core.on_telemetry(at(0, 25), 5.1)
    assert [c.waypoint for c in commands(a) if isinstance(c, Goto)] == [1]
    assert core.phase is Phase.FLYING


def test_garbage_datagrams_are_counted_not_fatal():
    core = make_core()
    core.on_start(0.0)
    for junk in (b"", b"\x00" * 38, b"garbage" * 10):
        core.on_datagram(junk, 0.1)
    assert sum(core.node.rejections.values()) == 3


def test_journal_survives_a_torn_line_and_recovers_reports(tmp_path: Path):
    log = tmp_path / "d.jsonl"
    j = Journal(log, fsync=False)
    j.write(LogKind.REPORT_SENT, {"report": "Join", "drone": 1, "version": 1, "sequence": 42})
    j.write(LogKind.REPORT_RECEIVED, {"report": "Arrived", "drone": 2, "waypoint": 3, "reading": 1000, "sender": 2})
    j.close()
    with log.open("a") as fh:
        fh.write('{"t": 1, "kind": "report_sent", "rep')  # killed mid-write
    again = Journal(log, fsync=False)
    again.write(LogKind.BOOT, {})
    again.close()
    with log.open("a") as fh:
        fh.write('{"t": 2, "kind": "peer_sequences", "seqs": {"2": 77, "3": 5}}\n')
        fh.write('{"t": 3, "kind": "peer_sequences", "seqs": {"2": 90, "x": 1}}\n')
    rec = read_log(log)
    assert rec.peer_sequences == {2: 77, 3: 5}  # the line with sender "x" is corrupt: skipped whole
    assert rec.torn_lines == 1 and rec.bad_lines == 1 and rec.last_sequence == 42
    assert rec.reports == [Join(1, 1), Arrived(2, 3, 1000)]
    assert report_from_record({"kind": LogKind.REPORT_SENT, "report": "Heading", "drone": "x"}) is None
    assert recover(tmp_path / "missing.jsonl", FlightIdentity(1, "ab", "cd" * 16)).records == 0


def test_planner_network_is_canonical_whatever_the_report_order():
    reports = [Join(2, 1), Join(1, 1), Heading(1, 1, 2), Arrived(1, 1, 0), Heading(2, 3, 2)]
    a, b = SwarmNode(5, mission=7, key=KEY, sequence=SequenceSource(boot_ms=1), reports=reports), \
        SwarmNode(6, mission=7, key=KEY, sequence=SequenceSource(boot_ms=1), reports=reports[::-1])
    p = Planner(WAYPOINTS, {}, home=(0, 0))
    na, nb = p.network(a.state), p.network(b.state)
    assert na.drones == nb.drones == (1, 2) and na.waypoints == nb.waypoints == (2, 4)
    assert (na.gamma == nb.gamma).all() and (na.delta == nb.delta).all()
    with pytest.raises(KeyError):
        p.position(99)


def test_finished_drone_rejoins_only_when_nobody_else_can_fly():
    from swarmot.swarm import DropCause, Dropout

    core = make_core()
    now = fly_to_first_hop(core)
    core.on_datagram(peer_packet(2, Join(2, 1), (1 << 21) + 1), now)
    ok(core, core._finish(now + 1), now + 1.1)  # nothing left for drone 1, as if allocated
    landed = at(0, 0, alt=0, in_air=False, armed=False, battery=80.0)
    core.on_telemetry(landed, now + 20)
    assert core.phase is Phase.LANDED
    assert Arm() not in commands(core.on_telemetry(landed, now + 21))  # drone 2 is still active
    core.on_datagram(peer_packet(2, Dropout(2, 2, DropCause.LOW_BATTERY), (1 << 21) + 2), now + 22)
    a = core.on_telemetry(landed, now + 23) + core.on_telemetry(landed, now + 23.1)
    assert core.node.state.status(1).active and Arm() in commands(a)


def test_refuses_to_fly_when_the_vehicle_is_homed_elsewhere():
    core = make_core()
    core.on_start(0.0)
    far = GeoPoint(47.397742, 8.545594, 488.0)  # PX4 SITL's default home, not this mission's
    g = FRAME.to_geo(0, 0, 0)
    t = Telemetry(g.lat, g.lon, g.alt, 0.0, False, False, 100.0, True, far)
    a = core.on_telemetry(t, 0.1)
    exits = [x for x in a if isinstance(x, Exit)]
    assert exits and exits[0].code == ExitCode.HOMED_ELSEWHERE and "from the mission home" in exits[0].reason
    assert commands(a) == []


def test_drones_are_altitude_deconflicted_by_rank(tmp_path):
    import dataclasses

    from swarmot.companion.build import build_core
    from swarmot.mission import MissionError, load_mission

    from .companion_harness import fast_mission

    mission = dataclasses.replace(load_mission(fast_mission(tmp_path)), altitude_step_m=15.0)
    alts, unseparated = [], []
    for drone in (1, 2, 3):
        node = SwarmNode(drone, mission=1, key=KEY, sequence=SequenceSource(boot_ms=1))
        alts.append(build_core(mission, drone, node).settings.altitude_m)
        unseparated.append(build_core(mission, drone, node, separation=False).settings.altitude_m)
    # layers spaced by the step (more than two separations), two drones to a layer at least; the
    # third shares a layer with the drone whose slot is farther (drone 2, diagonal to it)
    assert alts == [8.0, 23.0, 23.0]
    assert unseparated == [8.0, 23.0, 38.0]  # as before layers: one step a rank
    with pytest.raises(MissionError, match="altitude_step_m"):
        load_mission(fast_mission(tmp_path, altitude_m="8.0\naltitude_step_m = -1"))


def test_waypoint_a_peer_moved_on_from_is_held_back_not_taken():
    """Peer 2 claimed WP4, then claimed WP2: its ARRIVED(4) may have been lost. WP4 is the
    nearest to drone 1, but drone 1 must not take it while it is held back."""
    core = make_core()
    now = fly_to_first_hop(core)
    core.on_datagram(peer_packet(2, Join(2, 1), (1 << 21) + 1), now)
    core.on_datagram(peer_packet(2, Heading(2, 4, 2), (1 << 21) + 2), now + 0.1)
    core.on_datagram(peer_packet(2, Heading(2, 2, 3), (1 << 21) + 3), now + 0.2)
    core.on_telemetry(at(0, 50), now + 0.5)
    core.on_reading(0.0, now + 1.0)
    a = core.on_telemetry(at(0, 50), now + 1.6)
    for k in range(20):
        core.think(50, now + 1.7)
        a += core.on_tick(now + 1.7 + 0.01 * k)
    gotos = [c.waypoint for c in commands(a) if isinstance(c, Goto)]
    assert gotos == [3]  # not 4 (held), not 2 (drone 2's)
    assert core._held_now(now + 1.7) == {4}
    assert core._held_now(now + 0.2 + core.settings.release_grace_s + 0.01) == frozenset()


def test_a_peer_this_drone_declares_silent_has_its_claim_held_back_not_freed():
    """Peer 2 claimed WP4 and fell silent (a crashed companion whose vehicle flew on to WP4 and
    hovered there; seen in the crash drill). The silence verdict this node reaches itself
    releases the claim, but WP4 is held back for `release_grace_s`, as when a peer's own
    dropout arrives, so the restarted peer can refute the verdict before anyone goes there."""
    core = make_core()
    now = fly_to_first_hop(core)
    core.on_datagram(peer_packet(2, Join(2, 1), (1 << 21) + 1), now)
    core.on_datagram(peer_packet(2, Heading(2, 4, 2), (1 << 21) + 2), now + 0.1)
    records = []
    t = now + 0.1
    while t < now + 8.0 and not any(r.kind == "peer_silent" for r in records):
        t += 0.1
        records += [a for a in core.on_telemetry(at(0, 10), t) + core.on_tick(t) if isinstance(a, Record)]
    assert any(r.kind == "peer_silent" and r.fields == {"drone": 2} for r in records)
    assert core.node.state.reservations().get(4) is None  # the claim itself is released ...
    assert core._held_now(t) == {4}  # ... but not yet free to take
    assert core._held_now(t + core.settings.release_grace_s + 0.01) == frozenset()


def test_learning_the_target_was_visited_while_dwelling_replans_without_reporting_it():
    core = make_core()
    now = fly_to_first_hop(core)
    core.on_telemetry(at(0, 50), now + 0.5)
    assert core.phase is Phase.DWELLING
    core.on_datagram(peer_packet(2, Arrived(2, 1, 0), (1 << 21) + 1), now + 0.8)
    assert core.phase is Phase.DECIDING
    assert core.node.state.arrivals()[1] == {2: 0}  # only drone 2's visit, none from us


def test_restarted_companion_waits_to_catch_up_before_deciding():
    from swarmot.swarm import Heartbeat

    first = make_core()
    fly_to_first_hop(first)
    first.on_datagram(peer_packet(2, Join(2, 1), (1 << 21) + 1), 1.2)
    reports = first.node.export_reports()
    node = SwarmNode(1, mission=7, key=KEY, sequence=SequenceSource(boot_ms=2), reports=reports)
    core = CompanionCore(1, node, Planner(WAYPOINTS, {}, home=(0, 0)), FRAME, 1,
                         CoreSettings(altitude_m=10, dwell_s=0.5, reading_timeout_s=0.5))
    assert any(isinstance(r, Record) and r.kind == "catching_up" for r in core.on_start(10.0))
    ok(core, core.on_telemetry(at(0, 50), 10.1), 10.15)  # resumes flying to WP1 (acknowledged)
    core.on_telemetry(at(0, 50), 10.2)  # ... and is there: dwelling
    core.on_reading(0.0, 10.3)
    core.on_telemetry(at(0, 50), 11.0)
    assert core.phase is Phase.DWELLING and core.node.state.visited() == frozenset()  # not reported yet
    # Peer 2 (which saw drone 3 visit WP1 meanwhile) catches us up, then confirms our view.
    core.on_datagram(peer_packet(2, Arrived(3, 1, 0), (1 << 21) + 2), 11.5)
    assert core.phase is Phase.DECIDING  # WP1 was visited by drone 3: we never report it
    state = core.node.state
    hb = Heartbeat(*state.own_summary(2), state.digest())  # peer 2 holds what we hold
    a = core.on_datagram(peer_packet(2, hb, (1 << 21) + 3), 11.6)
    assert not any(isinstance(r, Record) and r.kind == "caught_up" for r in a)  # two heartbeats first
    for k in range(10):
        core.think(50, 12.1)
        a += core.on_tick(12.1 + 0.01 * k)
    assert any(isinstance(r, Record) and r.kind == "caught_up" for r in a)
    assert [c.waypoint for c in commands(a) if isinstance(c, Goto)] and 1 not in state.arrivals().get(1, {})
