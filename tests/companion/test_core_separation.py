"""Separation in the decision core: slots, giving way, and the companion's own way home (#20)."""

from __future__ import annotations

from swarmot.companion.core import HOME_TARGET, Exit, Goto, Land, Phase, Record, ReturnToLaunch
from swarmot.companion.separation import SeparationRules
from swarmot.exit_codes import ExitCode
from swarmot.swarm import Kind, Motion, Position, decode

from .test_core import HOME, KEY, at, commands, make_core, ok, peer_packet, preflight
from .test_core import fly_to_first_hop as _fly_to_first_hop


def fly_to_first_hop(core, drone=1) -> float:
    if drone == 1:
        return _fly_to_first_hop(core)
    a = preflight(core)
    a = ok(core, a, 0.2) + core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=True), 0.3)
    ok(core, a, 0.4)
    ok(core, core.on_telemetry(at(0, 0, alt=9.5), 1.0), 1.1)
    assert core.phase is Phase.FLYING
    return 1.1

SEPARATED = dict(separation=SeparationRules(separation_m=5.0), passing_altitude_m=16.0, launch_slot=(0.0, 0.0),
                 max_slot_offset_m=4.5, peer_cruise_m={1: 10.0, 2: 10.0, 3: 10.0})


def position(sender, east, north, up, velocity=(0.0, 0.0, 0.0), motion=Motion.CRUISE, seq=1):
    return peer_packet(sender, Position.of(east, north, up, velocity, motion), seq)


def records(actions, kind):
    return [a for a in actions if isinstance(a, Record) and a.kind == kind]


def test_a_vehicle_off_its_slot_does_not_fly():
    core = make_core(**{**SEPARATED, "launch_slot": (20.0, 0.0)})
    core.on_start(0.0)
    a = core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), 0.1)
    (exit_,) = [x for x in a if isinstance(x, Exit)]
    assert exit_.code == ExitCode.HOMED_ELSEWHERE and "20.0 m from drone 1's launch slot" in exit_.reason
    assert commands(a) == []


def test_a_drone_in_the_air_shares_where_it_is():
    core = make_core(**SEPARATED)
    now = fly_to_first_hop(core)
    a = core.on_telemetry(at(0, 20, speed=5.0), now + 1.0)
    shared = [x.datagram for x in a if hasattr(x, "datagram") and x.datagram[3] == Kind.POSITION]
    assert len(shared) == 1


def test_head_on_in_its_layer_the_higher_id_flies_over():
    core = make_core(drone=3, first_hop=1, **SEPARATED)
    now = fly_to_first_hop(core, drone=3)
    a = core.on_datagram(position(1, 0.0, 45.0, 10.0, (0.0, -5.0, 0.0)), now + 0.1)
    a += core.on_telemetry(at(0, 10, speed=5.0), now + 0.5)
    (goto,) = commands(a)
    assert isinstance(goto, Goto) and goto.waypoint == 1
    assert abs(goto.alt_amsl - (HOME.alt + 16.0)) < 1e-6  # its passing band
    (why,) = records(a, "separation")
    assert why.fields["giving_way_to"] == "drone 1" and why.fields["altitude_m"] == 16.0


def test_home_by_its_own_way_then_land_in_a_clear_column():
    core = make_core(**SEPARATED)
    now = fly_to_first_hop(core)
    ok(core, core.on_telemetry(at(0, 20, speed=5.0), now + 0.5), now + 0.6)
    a = core.stop(now + 1.0)
    (home,) = commands(a)
    assert isinstance(home, Goto) and home.waypoint == HOME_TARGET  # not the autopilot's RTL
    assert core.phase is Phase.RETURNING
    ok(core, a, now + 1.1)
    # over its slot, but a neighbour cruises low toward its column: wait
    ok(core, core.on_datagram(position(2, -25.0, 0.0, 10.0, (5.0, 0.0, 0.0)), now + 2.0), now + 2.05)
    a = core.on_telemetry(at(0, 0, speed=0.0), now + 2.1)
    assert records(a, "column_wait") and not any(isinstance(c, Land) for c in commands(a))
    ok(core, a, now + 2.2)
    # it has passed: land
    a = core.on_datagram(position(2, 40.0, 0.0, 10.0, (5.0, 0.0, 0.0), seq=2), now + 9.0)
    a += core.on_telemetry(at(0, 0, speed=0.0), now + 9.1)
    assert any(isinstance(c, Land) for c in commands(a)) and records(a, "column_clear")


def test_without_the_vehicle_link_the_autopilot_returns_on_its_own():
    core = make_core(**SEPARATED, link_dropout_s=2.0, link_timeout_s=1.0)
    now = fly_to_first_hop(core)
    core.on_telemetry(at(0, 10), now + 0.1)
    a = core.on_tick(now + 5.0)
    assert ReturnToLaunch() in commands(a)
    # the link is back while the autopilot flies its own return: the drone says so, so that
    # everyone gives way to it (it would not turn for anyone)
    a = core.on_telemetry(at(0, 10, speed=5.0), now + 6.0)
    (shared,) = [decode(x.datagram, KEY).report for x in a
                 if hasattr(x, "datagram") and x.datagram[3] == Kind.POSITION]
    assert shared.motion == Motion.AUTOPILOT


def test_layers_are_measured_from_the_ground_while_px4_moves_its_home():
    # PX4 re-estimates its home altitude after take-off (a real SIH flight: 53.7-57.3 m); the
    # layer stays where it was on the ground, in the gotos and in the positions shared
    import dataclasses

    from swarmot.geo import GeoPoint

    core = make_core(**SEPARATED)
    now = fly_to_first_hop(core)  # on the ground, home at HOME.alt
    moved = GeoPoint(HOME.lat, HOME.lon, HOME.alt + 2.5)
    t = dataclasses.replace(at(0, 20, speed=5.0), home=moved, relative_alt=10.0 - 2.5)
    a = core.on_telemetry(t, now + 1.0)
    (shared,) = [decode(x.datagram, KEY).report for x in a
                 if hasattr(x, "datagram") and x.datagram[3] == Kind.POSITION]
    assert abs(shared.enu[2] - 10.0) < 0.1  # from the AMSL altitude, not PX4's relative one
    ok(core, a, now + 1.05)
    a = core.stop(now + 2.0)  # home: a goto at its layer
    (home,) = commands(a)
    assert abs(home.alt_amsl - (HOME.alt + 10.0)) < 1e-6


def test_rejoining_waits_for_its_column():
    core = make_core(**SEPARATED)
    a = preflight(core)
    assert commands(a)  # arms at once: nobody around
    core2 = make_core(drone=2, first_hop=2, **SEPARATED)
    core2.on_datagram(position(1, -20.0, 0.0, 5.0, (5.0, 0.0, 0.0)), 0.01)
    a = preflight(core2)
    assert commands(a) == [] and records(a, "column_wait")
