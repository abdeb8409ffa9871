"""Per-drone signatures (issue #23, item 4): a node holding only drone 3's private key (plus the
flight HMAC key, as any member does) cannot make any other drone's report accepted, relayed or not.

The attacker here is as strong as a captured drone 3: it signs anything with drone 3's key,
puts any sender and sequence on the envelope, and replays every genuine signature it heard.
"""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.swarm import (
    Arrived,
    DropCause,
    Dropout,
    Heading,
    Heartbeat,
    Join,
    NodeConfig,
    Reason,
    SequenceSource,
    SwarmNode,
    encode,
)
from swarmot.swarm.packet import PACKET_SIZE, SIGNED_PACKET_SIZE, PacketError, decode
from swarmot.swarm.replay import COUNTER_BITS
from swarmot.swarm.reports import VERSION_MAX, Kind, Report, Want
from swarmot.swarm.signatures import FactSignatures, Signatures, is_fact_signed, private_key_from_bytes, public_bytes

from .swarm_strategies import KEY, MISSION

MEMBERS = (1, 2, 3, 4)
WAYPOINTS = tuple(range(1, 13))
NOW_MS = 1_800_000_000_000
FLIGHT = bytes(range(16))
PRIVATE = {d: private_key_from_bytes(bytes([d]) * 32) for d in MEMBERS}
PUBLIC = {d: public_bytes(k) for d, k in PRIVATE.items()}


def signatures(drone: int | None, flight: bytes = FLIGHT) -> Signatures:
    return Signatures.for_flight(MISSION, flight, PUBLIC, PRIVATE[drone] if drone is not None else None)


def node(drone: int, *, signed: bool = True, **config) -> SwarmNode:
    cfg = NodeConfig(heartbeat_interval=1.0, silence_timeout=5.0, max_clock_skew_s=60.0, **config)
    return SwarmNode(drone, mission=MISSION, key=KEY, config=cfg, sequence=SequenceSource(NOW_MS),
                     members=MEMBERS, waypoints=WAYPOINTS, wall_offset_s=NOW_MS / 1000,
                     signatures=signatures(drone) if signed else None)


def seq(ms_after: int = 0, counter: int = 0) -> int:
    return (NOW_MS + ms_after) << COUNTER_BITS | counter


def as_drone_3(report: Report, *, sender: int, sequence: int, fact_style: bool, flight: bytes = FLIGHT) -> bytes:
    """`report` signed with drone 3's key, either as a fact signature or as a sender signature."""
    mine = signatures(3, flight)
    kind, payload = report.kind, report.payload()
    proof = mine.sign(kind, payload) if fact_style else (lambda env: mine.sign(kind, payload, env))
    return encode(report, key=KEY, mission=MISSION, sender=sender, seq=sequence, signature=proof)


def feed(receiver: SwarmNode, data: bytes, t: float = 0.1) -> list:
    return receiver.receive_datagrams([data], t)


def drone_2_report() -> st.SearchStrategy[Report]:
    wp = st.sampled_from(WAYPOINTS)
    version = st.integers(1, 1000)
    causes = st.sampled_from([c for c in DropCause if c != DropCause.SILENT])
    return st.one_of(
        st.builds(Arrived, st.just(2), wp, st.integers(-10**6, 10**6)),
        st.builds(Heading, st.just(2), wp, version),
        st.builds(Dropout, st.just(2), version, causes),
        st.builds(Join, st.just(2), version),
    )


@settings(max_examples=60, deadline=None)
@given(report=drone_2_report(), sender=st.sampled_from((1, 2, 3)), fact_style=st.booleans(),
       ms=st.integers(-5_000, 5_000))
def test_drone_3s_key_cannot_make_drone_2s_reports_accepted(report, sender, fact_style, ms):
    """As drone 2's own report or relayed by anyone (sender 1 or 3), signed as a fact or as a sender."""
    receiver = node(4)
    receiver.join(0.0)
    before = receiver.state.snapshot()
    data = as_drone_3(report, sender=sender, sequence=seq(ms), fact_style=fact_style)
    events = feed(receiver, data)
    assert receiver.rejections[Reason.SIGNATURE.value] == 1, (events, receiver.rejections)
    assert receiver.state.snapshot() == before


def test_the_same_forgery_is_accepted_without_signatures():
    """The control: an HMAC-only swarm accepts drone 3's forgery of drone 2 (what the signatures fix)."""
    receiver = node(1, signed=False)
    data = encode(Arrived(2, 5, 1000), key=KEY, mission=MISSION, sender=3, seq=seq())
    feed(receiver, data)
    assert receiver.state.is_visited(5)


@settings(max_examples=30, deadline=None)
@given(genuine=drone_2_report(), forged=drone_2_report(), sender=st.sampled_from((1, 2, 3)))
def test_a_genuine_signature_of_drone_2_does_not_carry_another_fact(genuine, forged, sender):
    """The attacker heard drone 2's real signature and puts it on a fact of its own making."""
    real = signatures(2).sign(genuine.kind, genuine.payload())
    receiver = node(4)
    data = encode(forged, key=KEY, mission=MISSION, sender=sender, seq=seq(), signature=real)
    feed(receiver, data)
    if forged == genuine:
        assert receiver.state.holds(forged)  # a replay of a true fact: harmless (idempotent)
    else:
        assert receiver.rejections[Reason.SIGNATURE.value] == 1
        assert not receiver.state.holds(forged)


def test_a_signature_of_another_flight_is_refused():
    other = bytes(16)
    report = Arrived(3, 4, 0)
    data = as_drone_3(report, sender=3, sequence=seq(), fact_style=True, flight=other)
    receiver = node(1)
    feed(receiver, data)
    assert receiver.rejections[Reason.SIGNATURE.value] == 1
    assert not receiver.state.is_visited(4)


def test_drone_3_may_still_report_for_itself():
    receiver = node(1)
    feed(receiver, as_drone_3(Arrived(3, 4, 250), sender=3, sequence=seq(), fact_style=True))
    assert receiver.state.is_visited(4)


def test_heartbeats_wants_and_positions_must_be_signed_by_their_sender():
    receiver = node(1)
    for k, report in enumerate([Heartbeat(9, 9, 0), Want(2, 0, 0)]):
        for fact_style in (True, False):
            sequence = seq(counter=2 * k + fact_style)
            feed(receiver, as_drone_3(report, sender=2, sequence=sequence, fact_style=fact_style))
    assert receiver.rejections[Reason.SIGNATURE.value] == 4
    assert receiver.peer_sequence(2) is None  # and drone 2's sequence numbers are untouched


def test_relaying_an_old_fact_under_drone_2s_name_takes_none_of_its_sequence_numbers():
    """A fact packet's envelope is vouched for by the flight HMAC only: its sequence must not count
    as the named sender's, or drone 3 could make drone 2's heartbeats replays and drone 2 silent."""
    receiver = node(1)
    genuine = Join(2, 1)
    real = signatures(2).sign(genuine.kind, genuine.payload())
    future = seq(50_000)  # within the skew
    feed(receiver, encode(genuine, key=KEY, mission=MISSION, sender=2, seq=future, signature=real))
    assert receiver.state.holds(genuine)
    assert receiver.peer_sequence(2) is None
    drone_2 = node(2)
    drone_2.join(0.0)
    drone_2.tick(0.2)
    receiver.receive_datagrams(drone_2.datagrams_to_send(0.2), 0.3)
    assert receiver.rejections == {}
    assert receiver.peer_sequence(2) is not None


def test_relayed_facts_carry_their_origins_signature_to_a_third_node():
    """Drone 2 reports and leaves; drone 1 heard it; drone 4 comes later and asks: drone 1
    answers with drone 2's own signatures, which drone 4 verifies."""
    two, one, four = node(2), node(1), node(4)
    two.join(0.0)
    two.head_to(5, 0.1)
    two.arrived(5, 1.5, 0.2)
    one.receive_datagrams(two.datagrams_to_send(0.3), 0.3)
    assert one.state.is_visited(5)
    one.join(0.4)
    four.join(0.4)
    # drone 2 is gone; drone 1's heartbeat shows drone 4 nothing of 2, so 4 learns of it by the digest
    t = 0.5
    for _ in range(40):
        for sender, receivers in ((one, [four]), (four, [one])):
            sender.tick(t)
            batch = sender.datagrams_to_send(t)
            for r in receivers:
                r.receive_datagrams(batch, t + 0.01)
        t += 0.5
        if four.state == one.state:
            break
    assert four.state.is_visited(5), (one.stats, four.stats)
    assert four.state.facts_of(2) == one.state.facts_of(2)  # drone 2's arrival, and it dropped (silent)
    assert not four.state.status(2).active
    assert four.rejections[Reason.SIGNATURE.value] == 0
    assert one.stats["pushed_facts"] + one.stats["answered_facts"] > 0


def test_a_restarted_node_does_not_relay_facts_it_has_no_signature_for():
    """From the journal: drone 2's arrival without its signature is kept but never re-sent
    (a relay without the origin's proof would be refused anyway)."""
    one = SwarmNode(1, mission=MISSION, key=KEY, config=NodeConfig(), sequence=SequenceSource(NOW_MS),
                    members=MEMBERS, waypoints=WAYPOINTS, wall_offset_s=NOW_MS / 1000,
                    reports=[Join(2, 1), Arrived(2, 5, 0)], signatures=signatures(1))
    one._resend_facts_of(2, 1.0)  # as if drone 4 had asked
    assert one.datagrams_to_send(1.0) == []
    assert one.stats["unsigned_not_relayed"] == 2


# -- SILENT verdicts --------------------------------------------------------------------------


def heard(receiver: SwarmNode, drone: int, t: float) -> None:
    """`receiver` hears `drone`'s heartbeat (a sender-signed packet) at `t`."""
    peer = node(drone)
    peer.join(0.0)
    peer.tick(t)
    receiver.receive_datagrams(peer.datagrams_to_send(t), t)


def test_drone_3_cannot_retire_a_drone_the_others_hear():
    receiver = node(1)
    heard(receiver, 2, 0.1)
    assert receiver.state.status(2) is not None and receiver.state.status(2).active
    verdict = Dropout(2, receiver.state.version_of(2), DropCause.SILENT)
    feed(receiver, as_drone_3(verdict, sender=3, sequence=seq(200), fact_style=False), 0.2)
    assert receiver.rejections == {}  # a genuine verdict of drone 3's ...
    assert receiver.stats["verdicts_ignored"] == 1  # ... that drone 1 does not follow: it hears drone 2
    assert receiver.state.status(2).active


def test_a_verdict_agreeing_with_the_receivers_own_silence_is_applied():
    receiver = node(1)
    heard(receiver, 2, 0.1)
    verdict = Dropout(2, receiver.state.version_of(2), DropCause.SILENT)
    feed(receiver, as_drone_3(verdict, sender=3, sequence=seq(6_000), fact_style=False), 6.0)  # 2 silent for 5.9 s
    assert not receiver.state.status(2).active


def test_a_verdict_above_the_drones_own_version_is_ignored_and_the_victim_refutes_the_rest():
    victim = node(2)
    victim.join(0.0)
    high = Dropout(2, VERSION_MAX - 1, DropCause.SILENT)
    feed(victim, as_drone_3(high, sender=3, sequence=seq(100), fact_style=False))
    assert victim.stats["verdicts_ignored"] == 1 and victim.state.version_of(2) == 1
    fair = Dropout(2, 1, DropCause.SILENT)
    feed(victim, as_drone_3(fair, sender=3, sequence=seq(200), fact_style=False), 0.2)
    assert victim.stats["refutations"] == 1 and victim.state.version_of(2) == 2
    assert victim.state.status(2).active


def test_a_verdict_signed_as_a_fact_or_by_another_sender_is_refused():
    receiver = node(1)
    verdict = Dropout(2, 0, DropCause.SILENT)
    feed(receiver, as_drone_3(verdict, sender=3, sequence=seq(1), fact_style=True))
    feed(receiver, as_drone_3(verdict, sender=4, sequence=seq(2), fact_style=False))
    assert receiver.rejections[Reason.SIGNATURE.value] == 2


# -- mode negotiation, sizes, the store -------------------------------------------------------


def test_signed_and_hmac_only_nodes_refuse_each_others_packets_saying_why():
    signed_node, plain_node = node(2), node(3, signed=False)
    signed_node.join(0.0)
    plain_node.join(0.0)
    signed_packets = signed_node.datagrams_to_send(0.0)
    plain_packets = plain_node.datagrams_to_send(0.0)
    assert {len(d) for d in signed_packets} == {SIGNED_PACKET_SIZE}
    assert {len(d) for d in plain_packets} == {PACKET_SIZE}
    with pytest.raises(PacketError, match="no \\[signatures\\]") as exc:
        decode(signed_packets[0], KEY, mission=MISSION)
    assert exc.value.reason is Reason.VERSION
    with pytest.raises(PacketError, match="requires per-drone signatures") as exc:
        decode(plain_packets[0], KEY, mission=MISSION, signed=True)
    assert exc.value.reason is Reason.VERSION
    plain_node.receive_datagrams(signed_packets, 0.1)
    signed_node.receive_datagrams(plain_packets, 0.1)
    assert plain_node.rejections == {"version": len(signed_packets)}
    assert signed_node.rejections == {"version": len(plain_packets)}


def test_a_node_given_another_drones_private_key_refuses_to_start():
    with pytest.raises(ValueError, match="not the one the mission lists"):
        SwarmNode(2, mission=MISSION, key=KEY, sequence=SequenceSource(NOW_MS), signatures=signatures(3))


def test_which_kinds_carry_a_fact_signature():
    assert is_fact_signed(Kind.ARRIVED, (1, 2, 3)) and is_fact_signed(Kind.HEADING, (1, 2, 3))
    assert is_fact_signed(Kind.JOIN, (1, 2, 0)) and is_fact_signed(Kind.DROPOUT, (1, 2, DropCause.LOW_BATTERY))
    assert not is_fact_signed(Kind.DROPOUT, (1, 2, DropCause.SILENT))
    assert not any(is_fact_signed(k, (1, 2, 3)) for k in (Kind.HEARTBEAT, Kind.WANT, Kind.POSITION))


def test_the_signature_store_keeps_one_entry_per_fact_slot():
    store = FactSignatures()
    for version in range(1, 100):
        store.keep(Join(2, version), bytes(64))
    store.keep(Arrived(2, 5, 0), bytes(64))
    store.keep(Arrived(2, 5, 7), b"\x01" * 64)
    assert len(store) == 2
    assert store.get(Join(2, 99)) == bytes(64) and store.get(Join(2, 98)) is None
    assert store.get(Arrived(2, 5, 7)) == b"\x01" * 64 and store.get(Arrived(2, 5, 0)) is None
