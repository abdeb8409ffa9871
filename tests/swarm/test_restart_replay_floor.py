"""A restarted node seeded with its peers' sequence numbers rejects replays of their captures."""

from swarmot.swarm import Join, SequenceSource, SwarmNode, encode
from swarmot.swarm.replay import ReplayGuard

KEY = b"r" * 32


def test_floor_marks_everything_up_to_it_as_used():
    guard = ReplayGuard()
    guard.floor(4, 1000)
    assert guard.check(4, 1000) == "replay" and guard.check(4, 999) == "replay"
    assert guard.check(4, 1001) is None and guard.check(5, 1) is None
    guard.floor(4, 10)  # an older floor never lowers the guard
    assert guard.highest(4) == 1000 and guard.senders() == {4: 1000}


def test_restarted_node_rejects_captured_packets():
    captured = [encode(Join(2, v), key=KEY, mission=3, sender=2, seq=(1 << 20) + v) for v in range(1, 4)]
    before = SwarmNode(1, mission=3, key=KEY, sequence=SequenceSource(boot_ms=5))
    for packet in captured:
        before.receive_datagram(packet, 0.0)
    seqs = before.peer_sequences()
    after = SwarmNode(1, mission=3, key=KEY, sequence=SequenceSource(boot_ms=6), peer_sequences=seqs)
    for packet in captured:
        after.receive_datagram(packet, 1.0)
    assert sum(after.rejections.values()) == 3 and after.state.status(2) is None
    fresh = encode(Join(2, 9), key=KEY, mission=3, sender=2, seq=(2 << 20))
    after.receive_datagram(fresh, 2.0)
    assert after.state.status(2) is not None
