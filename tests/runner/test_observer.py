"""The passive swarm listener: real signed packets over loopback broadcast, never a send."""

from __future__ import annotations

import socket
import time

import pytest

from swarmot.ports import pick_ports
from swarmot.runner.observer import SwarmListener, SwarmObserver
from swarmot.swarm import (
    Arrived,
    DropCause,
    Dropout,
    Heading,
    Heartbeat,
    NodeConfig,
    SequenceSource,
    SwarmNode,
    encode,
    reading_to_raw,
)
from swarmot.swarm.node import FIELD_CLOCK_SKEW_S

KEY = bytes(range(32))
MISSION = 7


def packet(report, sender=None, seq=[0], key=KEY, mission=MISSION):  # noqa: B006 - a counter kept across calls
    seq[0] += 1
    return encode(report, key=key, mission=mission, sender=sender if sender is not None else report.payload()[0],
                  seq=seq[0])


def test_pure_observer_state_arrivals_and_rejections():
    obs = SwarmObserver(KEY, MISSION)
    assert obs.feed(packet(Heading(1, 4, 1)), 10.0) is not None
    obs.feed(packet(Heading(2, 4, 1)), 10.1)  # conflict: the lower id holds it
    assert obs.targets() == {1: 4}
    obs.feed(packet(Arrived(1, 4, reading_to_raw(None))), 12.0)
    obs.feed(packet(Arrived(1, 4, reading_to_raw(1.0))), 12.5)  # same arrival, now with a reading
    obs.feed(packet(Arrived(1, 4, reading_to_raw(1.0))), 13.0)  # duplicate
    obs.feed(packet(Heading(2, 6, 2)), 13.1)
    obs.feed(packet(Heartbeat(5, 123, 4), sender=2), 13.2)
    assert obs.visited() == {4}
    assert [(a.t, a.drone, a.waypoint, a.reading) for a in obs.arrivals] == [(12.0, 1, 4, 1.0)]
    assert obs.visited_count(1) == 1 and obs.visited_count(2) == 0
    assert obs.targets() == {2: 6}
    assert [a.waypoint for a in obs.positive_finds()] == [4]
    assert obs.last_heard == {1: 13.0, 2: 13.2}
    # rejected: wrong key, other mission, garbage
    assert obs.feed(packet(Arrived(2, 6, 0), key=bytes(32)), 14.0) is None
    assert obs.feed(packet(Arrived(2, 6, 0), mission=8), 14.0) is None
    assert obs.feed(b"hello", 14.0) is None
    assert dict(obs.rejected) == {"tag": 1, "mission": 1, "short": 1}
    assert obs.visited() == {4}
    obs.feed(packet(Dropout(2, 3, DropCause.MISSION_COMPLETE)), 15.0)
    assert obs.dropped() == (2,) and obs.targets() == {}


def wall_packet(report, sender=None, key=KEY, mission=MISSION, seq=[0]):  # noqa: B006 - a counter kept across calls
    """A packet whose sequence carries the wall clock, as a companion's does."""
    seq[0] += 1
    return packet(report, sender, seq=[(int(time.time() * 1000) << 20) + seq[0] - 1], key=key, mission=mission)


def test_listener_receives_loopback_broadcast_from_several_senders():
    port = pick_ports([0])
    obs = SwarmObserver(KEY, MISSION)
    listener = SwarmListener(obs, "127.255.255.255", port)
    # a second socket on the same port (as a companion would) still gets every datagram too
    from swarmot.swarm.transport import TransportConfig, open_socket

    peer = open_socket(TransportConfig(address="127.255.255.255", port=port))
    senders = []
    try:
        for drone in (1, 2, 3):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            senders.append(s)
            s.sendto(wall_packet(Heading(drone, drone, 1)), ("127.255.255.255", port))
            s.sendto(wall_packet(Arrived(drone, 10 + drone, reading_to_raw(float(drone == 2)))),
                     ("127.255.255.255", port))
        s.sendto(wall_packet(Arrived(3, 20, 0), key=b"x" * 32), ("127.255.255.255", port))
        deadline = time.monotonic() + 3
        got = 0
        while got < 7 and time.monotonic() < deadline:
            got += listener.poll(time.time())
            time.sleep(0.02)
        assert got == 7
        assert obs.visited() == {11, 12, 13}
        assert [a.waypoint for a in obs.positive_finds()] == [12]
        assert obs.rejected["tag"] == 1
        peer_got = 0
        while True:
            try:
                peer.recvfrom(100)
                peer_got += 1
            except BlockingIOError:
                break
        assert peer_got == 7
        assert listener.poll(time.time()) == 0  # drained; the listener itself never sent
    finally:
        listener.close()
        peer.close()
        for s in senders:
            s.close()
    assert listener.poll(time.time()) == 0  # closed: no error


def test_listener_reports_a_bad_address():
    with pytest.raises(ValueError):
        SwarmListener(SwarmObserver(KEY, MISSION), "not-an-address", 5000)


def test_a_signed_missions_observer_counts_only_what_each_drone_signed():
    """Per-drone signatures (#23): drone 3's key cannot put drone 2's arrival in the results, nor
    retire drone 2 with a SILENT verdict while the listener hears drone 2."""
    from swarmot.swarm.signatures import Signatures, private_key_from_bytes, public_bytes

    flight = bytes(range(16))
    keys = {d: private_key_from_bytes(bytes([d]) * 32) for d in (1, 2, 3)}
    public = {d: public_bytes(k) for d, k in keys.items()}
    signer = {d: Signatures.for_flight(MISSION, flight, public, k) for d, k in keys.items()}
    from swarmot.swarm.flight import flight_key

    fkey = flight_key(KEY, flight, mission_id=MISSION)
    obs = SwarmObserver(fkey, MISSION, signatures=Signatures.for_flight(MISSION, flight, public))

    def signed(report, by, sender, envelope_signed=False, seq=[0]):  # noqa: B006 - a counter kept across calls
        seq[0] += 1
        kind, payload = report.kind, report.payload()
        proof = (lambda env: signer[by].sign(kind, payload, env)) if envelope_signed else signer[by].sign(kind, payload)
        return encode(report, key=fkey, mission=MISSION, sender=sender, seq=seq[0], signature=proof)

    assert obs.feed(signed(Heading(2, 4, 1), by=2, sender=2), 10.0) is not None
    assert obs.feed(signed(Heartbeat(1, 0, 0), by=2, sender=2, envelope_signed=True), 10.1) is not None
    assert obs.feed(signed(Arrived(2, 4, 0), by=3, sender=3), 10.2) is None  # drone 3 forging drone 2's
    assert obs.feed(signed(Arrived(2, 4, 0), by=3, sender=2), 10.3) is None
    assert obs.rejected == {"signature": 2} and obs.visited() == frozenset()
    verdict = Dropout(2, 1, DropCause.SILENT)
    assert obs.feed(signed(verdict, by=3, sender=3, envelope_signed=True), 11.0) is not None  # genuine, by 3 ...
    assert obs.dropped() == ()  # ... but drone 2 was heard 0.9 s ago
    obs.feed(signed(Arrived(2, 4, 0), by=2, sender=1), 12.0)  # relayed by drone 1: still drone 2's
    assert obs.visited() == {4}
    obs.feed(signed(verdict, by=3, sender=3, envelope_signed=True), 20.0)  # 9.9 s of silence: agreed
    assert obs.dropped() == (2,)
    plain = SwarmObserver(fkey, MISSION)
    assert plain.feed(signed(Heading(1, 5, 1), by=1, sender=1), 1.0) is None and plain.rejected == {"version": 1}


def test_listener_refuses_what_the_companions_refuse_counted_by_reason():
    """#23: a flood of signed reports for waypoints 0, 13, 99 and 2**31 - 1 became visits. The
    listener admits with the node's own `Admission`: same verdicts, same counts, no visits."""
    members, waypoints = [1, 2, 3], list(range(1, 13))
    obs = SwarmObserver(KEY, MISSION, members=members, waypoints=waypoints)
    node = SwarmNode(1, mission=MISSION, key=KEY, sequence=SequenceSource(boot_ms=0),
                     config=NodeConfig(max_clock_skew_s=FIELD_CLOCK_SKEW_S), members=members, waypoints=waypoints)
    now = 1_700_000_000.0
    ms = int(now * 1000)

    def at(report, sender, t_ms, k=0):
        return encode(report, key=KEY, mission=MISSION, sender=sender, seq=(t_ms << 20) | k)

    genuine = at(Arrived(2, 5, reading_to_raw(0.0)), 2, ms)
    flood = [at(Arrived(2, w, reading_to_raw(0.0)), 2, ms, 1 + i) for i, w in enumerate((0, 13, 99, 2**31 - 1))]
    others = [at(Arrived(2, 6, 0), 9, ms),  # a sender the mission has not
              at(Arrived(9, 6, 0), 2, ms, 10),  # about a drone it has not
              genuine,  # the same datagram again: a replay
              at(Arrived(3, 7, 0), 3, ms - 600_000),  # made 10 minutes ago
              at(Arrived(3, 8, 0), 3, ms + 600_000)]  # made 10 minutes ahead
    batch = [genuine, *flood, *others]
    for data in batch:
        obs.feed(data, now)
    node.receive_datagrams(batch, now)  # wall_offset 0: `now` is the wall clock
    expected = {"waypoint": 4, "sender": 1, "drone": 1, "replay": 1, "stale": 1, "future": 1}
    assert dict(obs.rejected) == expected
    assert dict(node.rejections) == expected  # one owner: the companion refuses exactly these
    assert [(a.drone, a.waypoint) for a in obs.arrivals] == [(2, 5)]
    assert obs.visited() == {5} and obs.accepted == 1


def test_the_listener_bounds_status_versions_as_the_node_does():
    """#23 item 3 at the listener: a key holder's `Dropout(2, VERSION_MAX, SILENT)` is refused as
    "jump" by the runner's listener of a flight, exactly as by the companions, so the run's view
    never holds drone 2 dropped for good."""
    from swarmot.swarm.flight import flight_key, flight_started_ms, new_flight_id
    from swarmot.swarm.reports import VERSION_MAX

    start_ms = 1_700_000_000_000
    flight = new_flight_id(now_ms=start_ms)
    assert flight_started_ms(flight) == start_ms
    key = flight_key(KEY, flight, mission_id=MISSION)
    obs = SwarmObserver.for_flight(KEY, flight, MISSION, members=[1, 2, 3], waypoints=range(1, 13))
    node = SwarmNode(1, mission=MISSION, key=key, sequence=SequenceSource(boot_ms=0),
                     config=NodeConfig(max_clock_skew_s=FIELD_CLOCK_SKEW_S), members=[1, 2, 3],
                     waypoints=range(1, 13), flight_start_ms=start_ms)
    now_ms = start_ms + 13_000
    forged = [encode(report, key=key, mission=MISSION, sender=3, seq=(now_ms << 20) | k) for k, report in
              enumerate([Dropout(2, VERSION_MAX, DropCause.SILENT), Heading(2, 4, VERSION_MAX)])]
    real = encode(Heading(2, 5, 3), key=key, mission=MISSION, sender=2, seq=now_ms << 20)
    for data in [*forged, real]:
        obs.feed(data, now_ms / 1000)
    node.receive_datagrams([*forged, real], now_ms / 1000)
    assert dict(obs.rejected) == dict(node.rejections) == {"jump": 2}
    assert obs.dropped() == () and obs.targets() == {2: 5}
