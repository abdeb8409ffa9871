"""The sans-IO protocol node: events, rejections, anti-entropy, silence, restart."""

from __future__ import annotations

from swarmot.swarm import (
    Arrived,
    Heading,
    Join,
    MissionState,
    NodeConfig,
    PacketRejected,
    PeerSilent,
    Reason,
    ReportApplied,
    ReservationLost,
    SequenceSource,
    SilenceRefuted,
    SwarmNode,
    encode,
)
from swarmot.swarm.reports import DropCause

from .swarm_strategies import KEY, MISSION, OTHER_KEY

CONFIG = NodeConfig(heartbeat_interval=1.0, orphan_push_interval=1.0, silence_timeout=5.0)


def make(drone: int, boot_ms: int = 1000, reports=(), config=CONFIG) -> SwarmNode:
    return SwarmNode(drone, mission=MISSION, key=KEY, sequence=SequenceSource(boot_ms + drone), config=config,
                     reports=reports)


def deliver(src: SwarmNode, *dsts: SwarmNode, now: float) -> list:
    events = []
    for data in src.datagrams_to_send(now):
        for dst in dsts:
            events += dst.receive_datagram(data, now)
    return events


def exchange(nodes: list[SwarmNode], now: float) -> None:
    for node in nodes:
        node.tick(now)
    for node in nodes:
        deliver(node, *[n for n in nodes if n is not node], now=now)


def test_local_reports_reach_peers_as_events():
    a, b = make(1), make(2)
    a.join(0.0)
    a.head_to(4, 0.0)
    events = deliver(a, b, now=0.0)
    assert [e.report for e in events if isinstance(e, ReportApplied)] == [Join(1, 1), Heading(1, 4, 2)]
    assert b.state == a.state and b.state.reservations() == {1: 4}
    a.arrived(4, 2.5, 1.0)
    deliver(a, b, now=1.0)
    assert b.state.readings() == {4: 2.5} and b.state.reservations() == {}


def test_duplicates_and_own_echo_change_nothing():
    a, b = make(1), make(2)
    a.join(0.0)
    data = a.datagrams_to_send(0.0)
    assert b.receive_datagram(data[0], 0.0)
    assert b.receive_datagram(data[0], 0.0) == [PacketRejected(Reason.REPLAY)]
    assert a.receive_datagram(data[0], 0.0) == [] and a.stats["own_echo"] == 1


def test_rejections_are_counted_by_reason():
    b = make(2)
    wrong_key = encode(Join(1, 1), key=OTHER_KEY, mission=MISSION, sender=1, seq=5)
    other_mission = encode(Join(1, 1), key=KEY, mission=MISSION + 1, sender=1, seq=5)
    for data in (wrong_key, other_mission, b"garbage", b"x" * 100):
        events = b.receive_datagram(data, 0.0)
        assert len(events) == 1 and isinstance(events[0], PacketRejected)
    assert b.rejections == {"tag": 1, "mission": 1, "short": 1, "long": 1}
    assert b.state == MissionState()


def test_send_report_returns_signed_bytes_and_applies_locally():
    a, b = make(1), make(2)
    data = a.send_report(Join(1, 1), 0.0)
    assert a.state.active_drones() == (1,) and a.datagrams_to_send(0.0) == []
    b.receive_datagram(data, 0.0)
    assert b.state == a.state


def test_a_peer_missing_an_origins_facts_asks_and_the_origin_answers():
    quiet = NodeConfig(heartbeat_interval=1.0, orphan_push_interval=1.0, silence_timeout=None, report_repeats=0)
    a, b = make(1, config=quiet), make(2, config=quiet)
    for report in (Join(1, 1), Heading(1, 3, 2), Arrived(1, 3, 100)):
        a.publish(report, 0.0)
    a.datagrams_to_send(0.0)  # all lost
    assert b.state == MissionState()
    exchange([a, b], 1.0)  # a's heartbeat claims status version 2 and one arrival: b asks
    assert b.stats["wants"] == 1 and b.missing_from() == {1: (2, 1)}
    exchange([a, b], 1.5)  # a answers with its own facts, nobody else does
    assert a.stats["answers"] == 1 and a.stats["answered_facts"] == 2  # status + one arrival
    assert b.state == a.state and b.missing_from() == {}
    assert a.stats["pushes"] == b.stats["pushes"] == 0


def test_facts_of_a_drone_that_is_gone_are_pushed_as_orphans():
    quiet = NodeConfig(heartbeat_interval=1.0, orphan_push_interval=1.0, silence_timeout=None, report_repeats=0,
                       orphan_mismatches=2)
    a, b = make(1, config=quiet), make(2, config=quiet)
    a.state.apply(Join(3, 1))  # drone 3 reported to a only, then went quiet for good
    a.state.apply(Arrived(3, 5, 7))
    for t in range(1, 6):
        exchange([a, b], float(t))
    assert b.state == a.state
    assert a.stats["pushes"] >= 1 and a.stats["pushed_facts"] >= 2


def test_own_reports_are_repeated_once_so_a_single_loss_heals_without_a_push():
    a, b = make(1), make(2)
    a.join(0.0)
    a.datagrams_to_send(0.0)  # lost
    exchange([a, b], 1.0)
    assert b.state == a.state and a.stats["repeats"] == 1 and a.stats["pushes"] == 0


def test_peer_that_knows_nothing_gets_every_fact_even_old_ones():
    log = [Join(1, 1), Arrived(1, 3, 100), Arrived(2, 4, 0), Join(2, 1)]
    a, b = make(1, reports=log), make(2)  # a restored its facts from a durable log
    for t in range(1, 6):
        exchange([a, b], float(t))
    assert b.state == a.state
    assert a.stats["answered_facts"] >= 4  # a's own two facts on b's request, b's two back to b


def test_incomparable_views_converge_both_ways():
    a, b = make(1), make(2)
    a.publish(Arrived(1, 1, 0), 0.0)
    b.publish(Arrived(2, 2, 0), 0.0)
    a.datagrams_to_send(0.0), b.datagrams_to_send(0.0)
    for t in range(1, 6):
        exchange([a, b], float(t))
    assert a.state == b.state and a.state.visited() == {1, 2}


def test_reservation_conflict_tells_the_loser():
    a, b = make(1), make(2)
    a.join(0.0), b.join(0.0)
    a.head_to(7, 0.0)
    b.head_to(7, 0.0)
    lost = deliver(a, b, now=0.0)
    deliver(b, a, now=0.0)
    assert ReservationLost(7, 1) in lost
    assert a.state.reservations() == b.state.reservations() == {1: 7}
    # someone else visiting my target also costs me the reservation
    c = make(3)
    c.head_to(9, 1.0)
    events = c.receive_datagram(encode(Arrived(1, 9, 0), key=KEY, mission=MISSION, sender=1, seq=10**12), 1.0)
    assert ReservationLost(9, None) in events


def test_silent_peer_is_declared_dropped_everywhere_and_a_live_one_refutes():
    a, b, c = make(1), make(2), make(3)
    for n in (a, b, c):
        n.join(0.0)
    c.head_to(5, 0.0)
    for t in range(3):
        exchange([a, b, c], float(t))
    assert a.state.reservations() == {3: 5}
    # c's radio goes quiet: a and b stop hearing it
    events = []
    for t in range(3, 10):
        for n in (a, b):
            events += n.tick(float(t))
        deliver(a, b, now=float(t))
        deliver(b, a, now=float(t))
        c.datagrams_to_send(float(t))
    assert PeerSilent(3) in events
    assert a.state == b.state and 3 in a.state.dropped_drones() and a.state.reservations() == {}
    assert a.state.status(3).cause == DropCause.SILENT
    # c comes back, learns it was declared silent and re-asserts its heading with a higher version
    refuted = []
    for t in range(10, 20):
        for n in (a, b, c):
            refuted += n.tick(float(t))
        refuted += deliver(a, b, c, now=float(t))
        refuted += deliver(b, a, c, now=float(t))
        refuted += deliver(c, a, b, now=float(t))
    assert any(isinstance(e, SilenceRefuted) for e in refuted)
    assert a.state == b.state == c.state and a.state.reservations() == {3: 5}


def test_voluntary_dropout_is_not_refuted_and_rejoin_readmits():
    a, b = make(1), make(2)
    a.join(0.0), b.join(0.0)
    b.head_to(2, 0.0)
    b.drop_out(1.0)
    for t in range(1, 30):
        a.tick(float(t))
        deliver(a, b, now=float(t))
        deliver(b, a, now=float(t))
    assert a.state.dropped_drones() == (2,) and b.stats["refutations"] == 0
    b.join(30.0)
    deliver(b, a, now=30.0)
    assert a.state.active_drones() == (1, 2)
    assert a.state.status(2).kind.name == "JOINED"


def test_restart_rebuilds_state_from_exported_reports_and_peers_accept_fresh_packets():
    a, b = make(1), make(2)
    a.join(0.0)
    a.head_to(3, 0.0)
    a.arrived(3, None, 1.0)
    a.head_to(8, 1.0)
    deliver(a, b, now=1.0)
    log = a.export_reports()
    restarted = make(1, boot_ms=5000, reports=log)  # SIGKILL + restart: new boot epoch
    assert restarted.state == a.state
    restarted.head_to(9, 2.0)
    assert restarted.state.version_of(1) == a.state.version_of(1) + 1
    events = deliver(restarted, b, now=2.0)
    assert not any(isinstance(e, PacketRejected) for e in events)
    assert b.state.reservations() == {1: 9}
    assert restarted.last_sequence > a.last_sequence


def test_restart_from_an_older_log_follows_the_newer_own_status_peers_know():
    restarted = make(1, reports=[Join(1, 1)])  # its log missed the last heading
    peer = make(5, reports=[Join(1, 1), Heading(1, 4, 3)])
    data = peer.send_report(Heading(1, 4, 3), 0.0)  # e.g. part of an anti-entropy push
    restarted.receive_datagram(data, 0.0)
    assert restarted.state.version_of(1) == 3
    events = restarted.receive_datagram(peer.send_report(Heading(0, 4, 1), 0.0), 0.0)
    assert ReservationLost(4, 0) in events  # it knows the heading was its own
    restarted.head_to(6, 1.0)
    assert restarted.state.status(1).version == 4
