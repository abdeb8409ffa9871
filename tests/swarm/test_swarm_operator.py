"""Operator commands (issue #22, item 5): RETURN_ALL and LAND on the swarm channel.

Only the reserved operator sender may send them, and it sends nothing else; in HMAC mode they
need the flight key (a capture from an earlier flight fails as "tag"), on signed missions the
operator's own Ed25519 key (a captured drone's key cannot make one); a node hears each order
once, relays its first copy once, verbatim, and keeps it across a restart (`orders`)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from swarmot.runner.operator import command_datagrams
from swarmot.swarm import (
    OPERATOR_SENDER,
    NodeConfig,
    Operator,
    OperatorCommand,
    OperatorOrdered,
    Reason,
    SequenceSource,
    SwarmNode,
    encode,
)
from swarmot.swarm.admission import Admission
from swarmot.swarm.flight import flight_key
from swarmot.swarm.packet import decode, encode_fields
from swarmot.swarm.replay import COUNTER_BITS
from swarmot.swarm.reports import Heartbeat, Kind, format_report, parse_report
from swarmot.swarm.signatures import Signatures, private_key_from_bytes, public_bytes

from .swarm_strategies import KEY, MISSION

MEMBERS = (1, 2, 3)
NOW_MS = 1_800_000_000_000
FLIGHT = bytes(range(16))
OTHER_FLIGHT = bytes(range(1, 17))
DRONE_KEYS = {d: private_key_from_bytes(bytes([d]) * 32) for d in MEMBERS}
OPERATOR_KEY = private_key_from_bytes(b"\x77" * 32)
PUBLIC = {**{d: public_bytes(k) for d, k in DRONE_KEYS.items()}, OPERATOR_SENDER: public_bytes(OPERATOR_KEY)}
RETURN_ALL = Operator(OperatorCommand.RETURN_ALL)
CONFIG = NodeConfig(heartbeat_interval=1.0, silence_timeout=5.0, max_clock_skew_s=60.0)


def fkey(flight: bytes = FLIGHT) -> bytes:
    return flight_key(KEY, flight, mission_id=MISSION)


def seq(ms_after: int = 0) -> int:
    return (NOW_MS + ms_after) << COUNTER_BITS


def admission(signed: bool = False, flight: bytes = FLIGHT) -> Admission:
    sigs = Signatures.for_flight(MISSION, flight, PUBLIC) if signed else None
    return Admission(mission=MISSION, key=fkey(flight), config=CONFIG, members=MEMBERS, waypoints=range(1, 13),
                     flight_start_ms=NOW_MS - 60_000, signatures=sigs)


def operator_packet(order: Operator = RETURN_ALL, *, signed: bool = False, flight: bytes = FLIGHT,
                    signer=OPERATOR_KEY, ms_after: int = 0) -> bytes:
    sigs = Signatures.for_flight(MISSION, flight, PUBLIC, signer) if signed else None
    return command_datagrams(order, key=fkey(flight), mission=MISSION, sequences=[seq(ms_after)], signatures=sigs)[0]


def node(drone: int, *, signed: bool = False, reports=()) -> SwarmNode:
    sigs = Signatures.for_flight(MISSION, FLIGHT, PUBLIC, DRONE_KEYS[drone]) if signed else None
    return SwarmNode(drone, mission=MISSION, key=fkey(), config=CONFIG, sequence=SequenceSource(NOW_MS),
                     members=MEMBERS, waypoints=range(1, 13), wall_offset_s=NOW_MS / 1000,
                     flight_start_ms=NOW_MS - 60_000, signatures=sigs, reports=reports)


# -- the report ---------------------------------------------------------------------------------

@given(st.sampled_from(list(OperatorCommand)), st.integers(1, 255))
def test_operator_round_trips_on_the_wire_and_in_the_log(command, target):
    order = Operator(command, 0 if command == OperatorCommand.RETURN_ALL else target)
    packet = decode(encode(order, key=KEY, mission=MISSION, sender=OPERATOR_SENDER, seq=seq()), KEY)
    assert packet.report == order and packet.kind == Kind.OPERATOR and packet.sender == OPERATOR_SENDER
    assert parse_report(format_report(order)) == order


@pytest.mark.parametrize("payload", [(0, 0, 0), (9, 0, 0), (1, 2, 0), (2, 0, 0), (1, 0, 5), (2, 70000, 0)])
def test_illegal_operator_payloads_are_refused_as_payload(payload):
    data = encode_fields(Kind.OPERATOR, payload, key=fkey(), mission=MISSION, sender=OPERATOR_SENDER, seq=seq())
    assert admission().admit(data, NOW_MS) is Reason.PAYLOAD


# -- admission ------------------------------------------------------------------------------------

def test_genuine_command_admitted_in_both_modes():
    assert admission().admit(operator_packet(), NOW_MS).report == RETURN_ALL
    assert admission(signed=True).admit(operator_packet(signed=True), NOW_MS).report == RETURN_ALL


def test_forged_without_the_key_refused_as_tag():
    data = command_datagrams(RETURN_ALL, key=b"not the key" * 3, mission=MISSION, sequences=[seq()])[0]
    a = admission()
    assert a.admit(data, NOW_MS) is Reason.TAG
    assert a.rejections["tag"] == 1


def test_a_capture_from_an_earlier_flight_refused():
    old = operator_packet(flight=OTHER_FLIGHT)
    assert admission().admit(old, NOW_MS) is Reason.TAG
    assert admission(signed=True).admit(operator_packet(signed=True, flight=OTHER_FLIGHT), NOW_MS) is Reason.TAG


def test_made_before_the_flight_began_refused_as_stale():
    assert admission().admit(operator_packet(ms_after=-3_600_000), NOW_MS) is Reason.STALE


def test_wrong_operator_signature_refused():
    stranger = private_key_from_bytes(b"\x55" * 32)
    a = admission(signed=True)
    assert a.admit(operator_packet(signed=True, signer=stranger), NOW_MS) is Reason.SIGNATURE
    assert a.rejections["signature"] == 1


def test_a_drone_key_cannot_sign_it():
    """A captured drone holds the flight key and its own private key: neither makes an order."""
    a = admission(signed=True)
    assert a.admit(operator_packet(signed=True, signer=DRONE_KEYS[3]), NOW_MS) is Reason.SIGNATURE
    # ... nor as itself: drone 3 signing a command with its own id in the header
    sigs = Signatures.for_flight(MISSION, FLIGHT, PUBLIC, DRONE_KEYS[3])
    as_3 = encode(RETURN_ALL, key=fkey(), mission=MISSION, sender=3, seq=seq(),
                  signature=lambda env: sigs.sign(RETURN_ALL.kind, RETURN_ALL.payload(), env))
    assert a.admit(as_3, NOW_MS) is Reason.OPERATOR


def test_signed_mission_without_an_operator_key_refuses_every_command():
    no_operator = {d: k for d, k in PUBLIC.items() if d != OPERATOR_SENDER}
    a = Admission(mission=MISSION, key=fkey(), config=CONFIG, members=MEMBERS,
                  signatures=Signatures.for_flight(MISSION, FLIGHT, no_operator))
    assert a.admit(operator_packet(signed=True), NOW_MS) is Reason.SIGNATURE


def test_only_the_operator_sender_commands_and_it_sends_nothing_else():
    a = admission()
    from_drone = encode(RETURN_ALL, key=fkey(), mission=MISSION, sender=2, seq=seq())
    assert a.admit(from_drone, NOW_MS) is Reason.OPERATOR
    heartbeat = encode(Heartbeat(1, 0, 0), key=fkey(), mission=MISSION, sender=OPERATOR_SENDER, seq=seq())
    assert a.admit(heartbeat, NOW_MS) is Reason.OPERATOR


def test_land_for_a_drone_the_mission_has_not_refused():
    assert admission().admit(operator_packet(Operator(OperatorCommand.LAND, 9)), NOW_MS) is Reason.DRONE


# -- the node -------------------------------------------------------------------------------------

@pytest.mark.parametrize("signed", [False, True])
def test_node_hears_an_order_once_and_relays_each_copy_once(signed):
    n = node(2, signed=signed)
    data = operator_packet(signed=signed)
    now = 10.0
    events = n.receive_datagram(data, now)
    assert [e for e in events if isinstance(e, OperatorOrdered)] == [OperatorOrdered(RETURN_ALL)]
    assert n.datagrams_to_send(now) == [data]  # verbatim: the operator's signature still holds
    assert n.receive_datagram(data, now) == []  # the relay looped back, another drone's relay
    assert n.datagrams_to_send(now) == []
    again = operator_packet(signed=signed, ms_after=400)  # the operator's next copy: relayed, not obeyed twice
    assert n.receive_datagram(again, now) == []
    assert n.datagrams_to_send(now) == [again]
    assert n.orders == [RETURN_ALL] and n.stats["orders_relayed"] == 2
    # the relay is admitted by a third drone that never heard the operator (out of its range)
    far = node(3, signed=signed)
    assert [e for e in far.receive_datagram(data, now) if isinstance(e, OperatorOrdered)]


def test_orders_restored_from_the_journal():
    land = Operator(OperatorCommand.LAND, 2)
    n = node(1, reports=[RETURN_ALL, land])
    assert n.orders == [RETURN_ALL, land]
    assert n.state.fact_count() == 0  # not a fact of the mission state
