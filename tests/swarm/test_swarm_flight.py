"""Flight identity: a capture of one flight is rejected by the next flight of the same mission."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from swarmot.errors import FlightIdError, SwarmotError
from swarmot.swarm import NodeConfig, SequenceSource, SwarmNode
from swarmot.swarm.flight import FLIGHT_ID_BYTES, flight_key, format_flight_id, new_flight_id, parse_flight_id

MISSION_KEY = bytes(range(32))
MISSION = 1
CONFIG = NodeConfig(heartbeat_interval=1.0, silence_timeout=None)


def node(drone: int, flight: bytes, boot_ms: int) -> SwarmNode:
    key = flight_key(MISSION_KEY, flight, mission_id=MISSION)
    return SwarmNode(drone, mission=MISSION, key=key, sequence=SequenceSource(boot_ms=boot_ms), config=CONFIG)


def flight_one_capture(flight: bytes) -> list[bytes]:
    """Everything drone 2 broadcast in a whole flight: join, headings, arrivals everywhere, heartbeats."""
    drone = node(2, flight, boot_ms=1_000)
    drone.join(0.0)
    for t, waypoint in enumerate(range(1, 13), start=1):
        drone.head_to(waypoint, float(t))
        drone.arrived(waypoint, 1.0 if waypoint in (5, 7, 8) else 0.0, t + 0.5)
        drone.tick(t + 0.5)
    return drone.datagrams_to_send(20.0)


def test_capture_of_flight_one_is_rejected_by_flight_two_as_tag():
    one, two = new_flight_id(), new_flight_id()
    capture = flight_one_capture(one)
    assert len(capture) > 25
    receiver = node(1, two, boot_ms=5_000)  # flight 2: a later boot, nothing heard from drone 2 yet
    for data in capture:
        receiver.receive_datagram(data, 21.0)
    assert receiver.rejections == {"tag": len(capture)}
    assert receiver.state.visited() == frozenset() and receiver.state.status(2) is None


def test_the_same_capture_is_applied_within_its_own_flight():
    """Without the flight binding these packets are genuine: a node of flight one applies them,
    which is exactly what a replay into the next flight used to do (issue #13)."""
    one = new_flight_id()
    capture = flight_one_capture(one)
    receiver = node(1, one, boot_ms=5_000)
    for data in capture:
        receiver.receive_datagram(data, 21.0)
    assert sum(receiver.rejections.values()) == 0
    assert receiver.state.visited() == frozenset(range(1, 13))


def test_flight_key_separates_flights_missions_and_mission_keys():
    f = bytes(16)
    base = flight_key(MISSION_KEY, f, mission_id=1)
    assert len(base) == 32 and base == flight_key(MISSION_KEY, f, mission_id=1)
    assert base != flight_key(MISSION_KEY, bytes(15) + b"\x01", mission_id=1)
    assert base != flight_key(MISSION_KEY, f, mission_id=2)  # a flight id reused across missions
    assert base != flight_key(bytes(32), f, mission_id=1)
    with pytest.raises(FlightIdError):
        flight_key(MISSION_KEY, b"short", mission_id=1)


def test_new_flight_ids_are_random_and_format_round_trips():
    ids = {new_flight_id() for _ in range(100)}
    assert len(ids) == 100 and all(len(i) == FLIGHT_ID_BYTES for i in ids)
    for i in ids:
        assert parse_flight_id(format_flight_id(i)) == i
    assert parse_flight_id("  00112233445566778899AABBCCDDEEFF\n") == bytes.fromhex("00112233445566778899aabbccddeeff")


@given(st.text(max_size=40))
def test_parse_flight_id_accepts_only_32_hex_digits(text):
    stripped = text.strip()
    if len(stripped) == 32 and all(c in "0123456789abcdefABCDEF" for c in stripped):
        assert parse_flight_id(text) == bytes.fromhex(stripped)
    else:
        with pytest.raises(FlightIdError, match="32 hexadecimal digits") as info:
            parse_flight_id(text)
        assert isinstance(info.value, SwarmotError) and "\n" not in str(info.value)
        assert "swarmot flight-id" in str(info.value)


def test_flight_id_command_prints_a_fresh_id(capsys):
    from swarmot.cli import main

    assert main(["flight-id"]) == 0 and main(["flight-id"]) == 0
    first, second = capsys.readouterr().out.split()
    assert parse_flight_id(first) != parse_flight_id(second)


def test_a_flight_id_carries_when_it_was_made():
    """Issue #23, item 4: the id is bound to its launch time, so every node knows the flight's start."""
    import time

    from swarmot.swarm.flight import STAMP_BYTES, flight_started_ms

    before = int(time.time() * 1000)
    made = new_flight_id()
    assert before <= flight_started_ms(made) <= int(time.time() * 1000)
    assert flight_started_ms(new_flight_id(now_ms=1_800_000_000_123)) == 1_800_000_000_123
    assert len({new_flight_id(now_ms=5)[STAMP_BYTES:] for _ in range(100)}) == 100  # 80 random bits each


def test_a_companion_with_no_log_starts_only_a_fresh_flight():
    from swarmot.swarm.flight import LAUNCH_WINDOW_S, launch_problem

    now = 1_800_000_000_000
    assert launch_problem(new_flight_id(now_ms=now - 60_000), now, skew_s=120.0) is None  # started by hand, later
    assert launch_problem(new_flight_id(now_ms=now + 100_000), now, skew_s=120.0) is None  # a clock a little behind
    old = launch_problem(new_flight_id(now_ms=now - int(LAUNCH_WINDOW_S * 1000) - 1000), now, skew_s=120.0)
    assert old is not None and "60 min ago" in old and "swarmot flight-id" in old and "--log" in old
    day = launch_problem(new_flight_id(now_ms=now - 86_400_000), now, skew_s=120.0)
    assert day is not None and "24 h ago" in day
    future = launch_problem(new_flight_id(now_ms=now + 200_000), now, skew_s=120.0)
    assert future is not None and "in the future" in future
    legacy = launch_problem(bytes.fromhex("0123456789abcdef0123456789abcdef"), now, skew_s=120.0)
    assert legacy is not None and "days ago" in legacy  # a random id of before: its "stamp" is 2009
