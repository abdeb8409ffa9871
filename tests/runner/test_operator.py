"""The runner's operator (`runner/operator.py`) over real loopback sockets: what it sends is
admitted by the runner's own listener (the node's admission) as the flight's operator command,
copies spaced and bounded; a mission's drones only; a signed mission without the operator's key
sends nothing."""

from __future__ import annotations

import time

from swarmot.runner.observer import SwarmListener, SwarmObserver
from swarmot.runner.operator import SwarmOperator
from swarmot.swarm import OPERATOR_SENDER, Operator, OperatorCommand
from swarmot.swarm.flight import new_flight_id
from swarmot.swarm.signatures import private_key_from_bytes, public_bytes
from tests.sitl.sitl_support import free_ports

KEY = b"m" * 32
MISSION = 5
IDS = (1, 2, 3)


def test_return_all_reaches_the_listener_as_three_spaced_copies():
    flight = new_flight_id()
    port = free_ports(1)
    observer = SwarmObserver.for_flight(KEY, flight, MISSION, members=IDS)
    operator = SwarmOperator(KEY, flight, MISSION, "127.255.255.255", port, frozenset(IDS), spacing_s=0.2)
    with SwarmListener(observer, "127.255.255.255", port) as listener:
        said = operator.return_all()
        deadline = time.monotonic() + 5
        while len(observer.orders) < 3 and time.monotonic() < deadline:
            listener.poll(time.time())
            time.sleep(0.05)
    assert said.startswith("RETURN_ALL sent to every drone: 3 signed copies 0.2 s apart")
    assert [o for _, o in observer.orders] == [Operator(OperatorCommand.RETURN_ALL)] * 3
    times = [t for t, _ in observer.orders]
    assert times[-1] - times[0] >= 0.3  # spaced, not a burst
    assert observer.rejected == {} and OPERATOR_SENDER not in observer.last_heard
    assert operator.history()[0]["sent"] == 3
    # another flight's observer refuses the same packets
    other = SwarmObserver.for_flight(KEY, new_flight_id(), MISSION, members=IDS)
    with SwarmListener(other, "127.255.255.255", port) as listener:
        operator.land(2)
        operator.wait_sent()
        deadline = time.monotonic() + 3
        while sum(other.rejected.values()) < 3 and time.monotonic() < deadline:
            listener.poll(time.time())
            time.sleep(0.05)
    assert other.orders == [] and other.rejected.get("tag") == 3


def test_land_for_a_stranger_and_a_signed_mission_without_the_key_send_nothing():
    flight = new_flight_id()
    operator = SwarmOperator(KEY, flight, MISSION, "127.255.255.255", free_ports(1), frozenset(IDS))
    assert operator.land(9).startswith("no drone 9 in this mission") and operator.sent == []
    drones = {d: public_bytes(private_key_from_bytes(bytes([d]) * 32)) for d in IDS}
    keyless = SwarmOperator(KEY, flight, MISSION, "127.255.255.255", free_ports(1), frozenset(IDS),
                            public_keys={**drones, OPERATOR_SENDER: public_bytes(private_key_from_bytes(b"o" * 32))})
    assert "not sent" in keyless.return_all() and keyless.sent == []


def test_signed_operator_commands_verify_with_the_operator_key():
    flight = new_flight_id()
    port = free_ports(1)
    operator_key = private_key_from_bytes(b"o" * 32)
    table = {**{d: public_bytes(private_key_from_bytes(bytes([d]) * 32)) for d in IDS},
             OPERATOR_SENDER: public_bytes(operator_key)}
    observer = SwarmObserver.for_flight(KEY, flight, MISSION, members=IDS, public_keys=table)
    operator = SwarmOperator(KEY, flight, MISSION, "127.255.255.255", port, frozenset(IDS),
                             private_key=operator_key, public_keys=table, repeats=2, spacing_s=0.1)
    with SwarmListener(observer, "127.255.255.255", port) as listener:
        operator.land(3)
        operator.wait_sent()
        deadline = time.monotonic() + 5
        while len(observer.orders) < 2 and time.monotonic() < deadline:
            listener.poll(time.time())
            time.sleep(0.05)
    assert [o for _, o in observer.orders] == [Operator(OperatorCommand.LAND, 3)] * 2 and observer.rejected == {}
