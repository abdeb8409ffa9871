"""The operator's commands in the decision core: RETURN_ALL and LAND are obeyed within the one
call that delivers them, whatever the drone is busy with (a goto not yet acknowledged, a dwell,
deciding, a catch-up after a restart), and after a restart from the journal."""

from __future__ import annotations

import pytest

from swarmot.companion.core import (
    CommandDone,
    CompanionCore,
    CoreSettings,
    Exit,
    Goto,
    Land,
    Phase,
    Record,
    ReturnToLaunch,
)
from swarmot.companion.planner import Planner
from swarmot.exit_codes import ExitCode
from swarmot.log_kinds import LogKind
from swarmot.swarm import OPERATOR_SENDER, DropCause, Operator, OperatorCommand, SequenceSource, SwarmNode, encode
from swarmot.swarm.state import StatusKind

from .test_core import FRAME, KEY, WAYPOINTS, at, commands, fly_to_first_hop, make_core, ok, preflight

RETURN_ALL = Operator(OperatorCommand.RETURN_ALL)
_seq = iter(range(1 << 30, 1 << 31, 7))


def order(o: Operator = RETURN_ALL) -> bytes:
    return encode(o, key=KEY, mission=7, sender=OPERATOR_SENDER, seq=next(_seq))


def flying_goto_pending(core: CompanionCore) -> float:
    """In the air, the first goto sent and not yet acknowledged."""
    a = preflight(core)
    a = ok(core, a, 0.2) + core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=True), 0.3)
    ok(core, a, 0.4)
    a = core.on_telemetry(at(0, 0, alt=9.5), 1.0)
    assert isinstance(commands(a)[0], Goto) and core.commands.pending is not None
    return 1.1


def dwelling(core: CompanionCore) -> float:
    now = fly_to_first_hop(core)
    core.on_telemetry(at(0, 50), now + 1)
    assert core.phase is Phase.DWELLING
    return now + 1.2


def deciding(core: CompanionCore) -> float:
    now = dwelling(core)
    core.on_reading(0.0, now)
    core.on_telemetry(at(0, 50), now + 1.5)  # reported: choosing the next (the allocator not run)
    assert core.phase is Phase.DECIDING
    return now + 1.6


@pytest.mark.parametrize("busy", [flying_goto_pending, dwelling, deciding])
def test_return_all_is_obeyed_at_once_whatever_the_drone_is_doing(busy):
    core = make_core()
    now = busy(core)
    a = core.on_datagram(order(), now)
    assert ReturnToLaunch() in commands(a) and not [c for c in commands(a) if isinstance(c, Goto)]
    assert core.phase is Phase.RETURNING and core.commands.pending == ReturnToLaunch()
    status = core.node.state.status(1)
    assert status.kind is StatusKind.DROPPED and status.cause == DropCause.OPERATOR
    kinds = [r.kind for r in a if isinstance(r, Record)]
    assert LogKind.OPERATOR_ORDER in kinds and LogKind.DROPOUT in kinds
    assert any(r.kind == LogKind.REPORT_RECEIVED and r.fields.get("report") == "Operator"
               for r in a if isinstance(r, Record))  # journaled: a restart obeys it still
    ok(core, a, now + 0.1)
    core.on_telemetry(at(0, 30), now + 1)  # the autopilot's own return: nothing for us to steer
    assert core.phase is Phase.RETURNING and not [c for c in commands(core.on_tick(now + 1.1)) if isinstance(c, Goto)]
    a = core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), now + 30)
    exits = [x for x in a + core.on_tick(now + 30.1) if isinstance(x, Exit)]
    assert exits and exits[0].code == ExitCode.OPERATOR
    # on the ground it stays: no rejoin although waypoints are free
    assert not [c for c in commands(core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), now + 31))]


def test_return_all_on_the_ground_keeps_it_there():
    core = make_core()
    core.on_start(0.0)
    ok(core, core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), 0.05), 0.06)  # the return altitude
    a = core.on_datagram(order(), 0.1) + core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), 0.2)
    exits = [x for x in a if isinstance(x, Exit)]
    assert exits and exits[0].code == ExitCode.OPERATOR
    assert core.node.state.status(1).cause == DropCause.OPERATOR


def test_land_lands_the_named_drone_only():
    core = make_core()
    now = flying_goto_pending(core)
    assert core.on_datagram(order(Operator(OperatorCommand.LAND, 2)), now) == [] or core.phase is Phase.FLYING
    assert core.phase is Phase.FLYING
    a = core.on_datagram(order(Operator(OperatorCommand.LAND, 1)), now + 0.1)
    assert Land() in commands(a) and ReturnToLaunch() not in commands(a)
    assert core.phase is Phase.RETURNING and core.keeping.landing
    # a RETURN_ALL after the LAND does not undo it
    assert ReturnToLaunch() not in commands(core.on_datagram(order(), now + 0.2))
    ok(core, a, now + 0.3)
    a = core.on_telemetry(at(0, 20, alt=0, in_air=False, armed=False), now + 10)
    assert [x.code for x in a + core.on_tick(now + 10.1) if isinstance(x, Exit)] == [ExitCode.OPERATOR]


def test_a_restarted_companion_obeys_the_order_it_had_heard():
    first = make_core()
    now = dwelling(first)
    first.on_datagram(order(), now)
    reports = first.node.export_reports() + list(first.node.orders)  # what the journal gives back
    node = SwarmNode(1, mission=7, key=KEY, sequence=SequenceSource(boot_ms=2), reports=reports)
    assert node.orders == [RETURN_ALL]
    core = CompanionCore(1, node, Planner(WAYPOINTS, {}, home=(0, 0)), FRAME, 1, CoreSettings(altitude_m=10))
    core.on_start(20.0)
    a = core.on_telemetry(at(0, 40), 20.1)  # in the air, catching up: the order comes first
    a += ok(core, a, 20.15) + core.on_telemetry(at(0, 40), 20.2)
    assert ReturnToLaunch() in commands(a) and not [c for c in commands(a) if isinstance(c, Goto)]
    assert core.phase is Phase.RETURNING and core.order == RETURN_ALL
    # restarted on the ground instead: it stays there
    node = SwarmNode(1, mission=7, key=KEY, sequence=SequenceSource(boot_ms=3), reports=reports)
    core = CompanionCore(1, node, Planner(WAYPOINTS, {}, home=(0, 0)), FRAME, 1, CoreSettings(altitude_m=10))
    core.on_start(30.0)
    a = core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), 30.1)
    a += core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), 30.2)
    assert [x.code for x in a if isinstance(x, Exit)] == [ExitCode.OPERATOR]


def test_command_done_of_the_abandoned_goto_is_ignored():
    core = make_core()
    now = flying_goto_pending(core)
    goto = core.commands.pending
    core.on_datagram(order(), now)
    a = core.on_command_done(CommandDone(goto, True), now + 0.1)
    assert not [c for c in commands(a) if isinstance(c, Goto)] and core.phase is Phase.RETURNING


def test_return_all_while_giving_way_drops_the_manoeuvre_for_the_autopilots_return():
    from swarmot.swarm import Kind, Motion, Position, decode

    from .test_core_separation import SEPARATED, position
    from .test_core_separation import fly_to_first_hop as fly_separated

    core = make_core(drone=3, first_hop=1, **SEPARATED)
    now = fly_separated(core, drone=3)
    core.on_datagram(position(1, 0.0, 45.0, 10.0, (0.0, -5.0, 0.0)), now + 0.1)
    core.on_telemetry(at(0, 10, speed=5.0), now + 0.5)
    assert core.keeping.manoeuvre is not None  # flying over drone 1 in its passing band
    a = core.on_datagram(order(), now + 0.6)
    assert ReturnToLaunch() in commands(a) and core.keeping.manoeuvre is None and not core.keeping.homing
    a = core.on_telemetry(at(0, 12, speed=5.0), now + 2.0)
    assert not [c for c in commands(a) if isinstance(c, Goto)]  # no own way home: the autopilot flies it
    shared = [decode(x.datagram, KEY).report for x in a if hasattr(x, "datagram") and x.datagram[3] == Kind.POSITION]
    assert shared and isinstance(shared[0], Position) and shared[0].motion == Motion.AUTOPILOT  # others give way
