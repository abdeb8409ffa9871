"""In memory, a whole mission: the operator's RETURN_ALL mid-survey brings every drone home.
Ground truth: every vehicle ends on the ground at its launch slot, every companion exits
OPERATOR; a drone that missed the operator's datagram (cut off at that moment) still obeys,
from a peer's relay."""

from __future__ import annotations

import math

import pytest

from swarmot.exit_codes import ExitCode
from swarmot.log_kinds import LogKind
from swarmot.mission.synthetic import survey_mission
from swarmot.swarm import OPERATOR_SENDER, Operator, OperatorCommand, encode
from swarmot.virtual import Injection, Window, fly
from swarmot.virtual.fleet import KEY

pytestmark = pytest.mark.slow  # a whole mission in memory

AT_S = 25.0


def _order(mission, command=OperatorCommand.RETURN_ALL, target=0):
    t_ms = int(AT_S * 1000)
    return Injection(AT_S, encode(Operator(command, target), key=KEY, mission=mission.id, sender=OPERATOR_SENDER,
                                  seq=t_ms << 20))


def test_return_all_mid_mission_lands_every_drone_at_its_slot():
    mission = survey_mission(4, 16, seed=5)
    cut = 4  # drone 4 does not hear the operator itself: only the others' relays
    result = fly(mission, seed=2, injections=(_order(mission),), partitions=(Window(cut, AT_S - 0.02, 0.04),))
    assert not result.complete and len(result.visited) < 16  # cut short
    for drone, track in result.tracks.items():
        assert track.exit is not None and track.exit.code == ExitCode.OPERATOR, (drone, track.exit)
        last = track.truth[-1]
        assert not last["in_air"]
        east, north = mission.slot(drone)
        assert math.hypot(last["east"] - east, last["north"] - north) < 3.0, (drone, last)
        order = [r for r in track.records if r["kind"] == LogKind.OPERATOR_ORDER]
        assert order and AT_S <= order[0]["t"] < AT_S + 0.5, (drone, order)  # obeyed within a step or two
        flying_after = [r for r in track.records if r["kind"] == LogKind.COMMAND and r["t"] > AT_S
                        and r["command"]["name"] == "Goto"]
        assert flying_after == [], (drone, flying_after)  # no goto after the order: the autopilot's RTL only


def test_land_lands_one_drone_where_it_is_the_others_fly_on():
    mission = survey_mission(3, 12, seed=4)
    result = fly(mission, seed=3, injections=(_order(mission, OperatorCommand.LAND, 2),))
    landed = result.tracks[2]
    assert landed.exit is not None and landed.exit.code == ExitCode.OPERATOR
    at_order = min((r for r in landed.truth if r["t"] >= AT_S), key=lambda r: r["t"])
    last = landed.truth[-1]
    assert not last["in_air"]
    assert math.hypot(last["east"] - at_order["east"], last["north"] - at_order["north"]) < 15.0  # where it was
    others = [t.exit.code for d, t in result.tracks.items() if d != 2]
    assert others == [ExitCode.OK, ExitCode.OK] and len(result.visited) == 12  # the rest finished the survey
