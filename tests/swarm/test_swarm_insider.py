"""A key holder's packets (issue #13, items 2 and 3): never a crash, always a bound.

Every packet here carries a valid tag under the mission key: what an insider, or a drone with
a bug, can send. None of it may raise in the node or the companion core, and what it can do to
the swarm is bounded and counted.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
import time

import pytest

from swarmot.companion.core import Command, CompanionCore, CoreSettings, Exit, Phase, Record, ReturnToLaunch
from swarmot.companion.planner import Planner
from swarmot.exit_codes import ExitCode
from swarmot.geo import GeoPoint, LocalFrame
from swarmot.swarm import (
    Arrived,
    CannotReport,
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
from swarmot.swarm.packet import MAGIC, WIRE_VERSION
from swarmot.swarm.replay import COUNTER_BITS
from swarmot.swarm.reports import INT32_MAX, VERSION_MAX, Kind, Want

from .swarm_strategies import KEY, MISSION

MEMBERS = (1, 2, 3)
WAYPOINTS = tuple(range(1, 13))
NOW_MS = 1_800_000_000_000


def node(drone: int = 2, **config) -> SwarmNode:
    cfg = NodeConfig(heartbeat_interval=1.0, silence_timeout=5.0, max_clock_skew_s=60.0, **config)
    return SwarmNode(drone, mission=MISSION, key=KEY, config=cfg, sequence=SequenceSource(NOW_MS),
                     members=MEMBERS, waypoints=WAYPOINTS, wall_offset_s=NOW_MS / 1000)


def forged(report, sender: int = 1, ms: int = NOW_MS, counter: int = 0) -> bytes:
    return encode(report, key=KEY, mission=MISSION, sender=sender, seq=ms << COUNTER_BITS | counter)


def signed(kind: Kind, a: int, b: int, c: int, *, sender: int = 1, counter: int = 0) -> bytes:
    """Any three integers, signed with the mission key (what `Report` itself would refuse)."""
    body = struct.pack("!2sBBIHQiii", MAGIC, WIRE_VERSION, kind, MISSION, sender,
                       NOW_MS << COUNTER_BITS | counter, a, b, c)
    return body + hmac.digest(KEY, body, hashlib.sha256)[:8]


def test_status_versions_at_the_int32_limit_are_refused_not_obeyed():
    victim = node(2)
    victim.join(0.0)
    for k, payload in enumerate([(Kind.DROPOUT, 2, INT32_MAX, 1), (Kind.JOIN, 2, INT32_MAX, 0),
                                 (Kind.DROPOUT, 2, INT32_MAX, DropCause.SILENT), (Kind.HEADING, 2, 3, VERSION_MAX + 1),
                                 (Kind.DROPOUT, 2, 5, 99)]):
        events = victim.receive_datagram(signed(*payload, counter=k), 0.1)
        assert [e.reason for e in events] == [Reason.PAYLOAD]  # it cannot even be decoded as a report
    assert victim.state.version_of(2) == 1
    assert victim.head_to(3, 0.2) and victim.state.reservations() == {2: 3}  # and the victim carries on


def test_a_victim_pushed_to_the_version_limit_says_so_and_goes_home_instead_of_raising():
    victim = node(2)
    victim.join(0.0)
    victim.receive_datagram(forged(Dropout(2, VERSION_MAX, DropCause.SILENT)), 0.1)  # within the cap
    assert victim.stats["version_exhausted"] == 1  # it could not refute (version + 1 is over the cap)
    assert isinstance(victim.head_to(3, 0.2)[0], CannotReport)
    core = CompanionCore(2, node(2), Planner({w: (10.0 * w, 0.0) for w in WAYPOINTS}, {}, home=(0, 0)),
                         LocalFrame(GeoPoint(41.0, -73.0, 50.0)), 1, CoreSettings())
    core.node = victim
    core.phase, core.target = Phase.FLYING, 3
    out = core.on_datagram(forged(Dropout(2, VERSION_MAX, DropCause.SILENT), counter=1), 0.3)
    out += core._swarm_events(victim.head_to(4, 0.4), 0.4)
    assert any(isinstance(a, Record) and a.kind == "cannot_report" for a in out)
    assert any(isinstance(a, Command) and isinstance(a.command, ReturnToLaunch) for a in out)
    assert core.phase is Phase.RETURNING and isinstance(core._fatal, Exit)
    assert core._fatal.code == ExitCode.CANNOT_REPORT


def test_a_far_future_sequence_cannot_mute_a_drone():
    receiver = node(2)
    assert [e.reason for e in receiver.receive_datagram(
        encode(Join(1, 1), key=KEY, mission=MISSION, sender=1, seq=2**64 - 1), 0.0)] == [Reason.FUTURE]
    assert [e.reason for e in receiver.receive_datagram(forged(Join(1, 1), ms=NOW_MS + 61_000), 0.0)] == [Reason.FUTURE]
    assert receiver.receive_datagram(forged(Join(1, 1)), 0.0)[0].report == Join(1, 1)  # the real drone 1
    assert receiver.peer_sequence(1) == NOW_MS << COUNTER_BITS


def test_a_jump_just_inside_the_clock_skew_cannot_mute_a_drone_live_or_after_a_restart():
    """A key holder's sequence 59 s ahead (skew 60 s, window 30 s) is accepted, but the real
    drone's packets made now are still fresh: "stale" is judged against the receiver's clock,
    not against the highest sequence a sender ever claimed."""
    receiver = node(2)
    assert receiver.receive_datagram(forged(Join(1, 7), ms=NOW_MS + 59_000), 0.0)[0].report == Join(1, 7)
    for k in range(1, 4):
        events = receiver.receive_datagram(forged(Heading(1, k, 7 + k), ms=NOW_MS + 100 * k), 0.1 * k)
        assert [type(e).__name__ for e in events] != ["PacketRejected"], events
    assert receiver.state.claims().get(1) == 3
    replayed = receiver.receive_datagram(forged(Heading(1, 1, 8), ms=NOW_MS + 100), 0.5)
    assert [e.reason for e in replayed] == [Reason.REPLAY]  # still refused once seen
    restarted = SwarmNode(2, mission=MISSION, key=KEY, sequence=SequenceSource(NOW_MS + 1_000),
                          config=NodeConfig(max_clock_skew_s=60.0), members=MEMBERS, waypoints=WAYPOINTS,
                          wall_offset_s=NOW_MS / 1000, peer_sequences=receiver.peer_sequences())
    events = restarted.receive_datagram(forged(Heading(1, 5, 20), ms=NOW_MS + 1_500), 0.0)
    assert [type(e).__name__ for e in events] != ["PacketRejected"], events


def test_one_packet_stamped_in_the_future_makes_the_view_stale_for_two_minutes_at_most():
    """Accepted from just inside the skew, it sets that sender's fastest delivery 59 s ahead:
    every real packet then looks 59 s late. The memory of the fastest delivery is bounded."""
    receiver = node(2)
    receiver.receive_datagram(forged(Join(1, 7), ms=NOW_MS + 59_000), 0.0)
    lags = []
    for k in range(1, 181):  # the real drone 1 and 3, one heartbeat a second, delivered at once
        for sender in (3, 1):  # drone 1's last: the lag is the newest batch's
            receiver.receive_datagram(forged(Heartbeat(0, 0, 0), sender=sender, ms=NOW_MS + 1000 * k), float(k))
        lags.append(receiver.receive_lag_s)
    assert max(lags[:50]) > 50  # poisoned at first: it does look late
    assert max(lags[121:]) == 0.0  # ... but not after two minutes
    late = forged(Heartbeat(0, 0, 0), sender=1, ms=NOW_MS + 181_000)
    receiver.receive_datagram(late, 186.0)  # a companion starved for 5 s still sees it
    assert 4.9 < receiver.receive_lag_s < 5.1


def test_a_future_floor_from_the_journal_cannot_mute_a_drone_after_a_restart():
    far = (NOW_MS + 3_600_000) << COUNTER_BITS  # journaled from a forged packet before the fix
    restarted = SwarmNode(2, mission=MISSION, key=KEY, sequence=SequenceSource(NOW_MS),
                          config=NodeConfig(max_clock_skew_s=60.0), members=MEMBERS, waypoints=WAYPOINTS,
                          wall_offset_s=NOW_MS / 1000, peer_sequences={1: far})
    assert restarted.receive_datagram(forged(Join(1, 1)), 0.0)[0].report == Join(1, 1)


def test_a_capture_from_an_earlier_flight_is_stale():
    receiver = node(2)
    yesterday = NOW_MS - 86_400_000
    assert [e.reason for e in receiver.receive_datagram(forged(Arrived(1, 6, 0), ms=yesterday), 0.0)] == [Reason.STALE]
    assert receiver.state.visited() == frozenset()


@pytest.mark.parametrize("report, sender, reason", [
    (Arrived(9, 3, 0), 1, Reason.DRONE),  # a drone the mission does not have
    (Heading(1, 99, 1), 1, Reason.WAYPOINT),  # a waypoint it does not have
    (Arrived(1, 0, 0), 1, Reason.WAYPOINT),
    (Join(0, 1), 0, Reason.SENDER),  # the phantom drone 0 that would win every reservation
    (Heading(0, 3, 5), 1, Reason.DRONE),
    (Want(7, 0, 0), 1, Reason.DRONE),
    (Join(1, 1), 77, Reason.SENDER),
])
def test_ids_outside_the_mission_are_refused(report, sender, reason):
    receiver = node(2)
    assert [e.reason for e in receiver.receive_datagram(forged(report, sender=sender), 0.0)] == [reason]
    assert receiver.state.fact_count() == 0 and receiver.rejections[reason.value] == 1


def test_refused_packets_use_up_no_sequence_number_of_the_real_sender():
    """A real sender's sequence numbers are predictable ((t_ms << 20) | 0): a key holder who
    sends refused packets (a waypoint the mission has not) under them must not make the real
    packets made at those milliseconds look like replays (they did: the guard recorded the
    sequence before the node refused the packet)."""
    receiver = node(2)
    junk = [forged(Heading(1, 99, 1), sender=1, ms=NOW_MS + k) for k in range(50)]
    assert {e.reason for e in receiver.receive_datagrams(junk, 0.0)} == {Reason.WAYPOINT}
    real = [forged(Join(1, 1), sender=1, ms=NOW_MS + 10), forged(Heading(1, 3, 2), sender=1, ms=NOW_MS + 20)]
    assert [e for e in receiver.receive_datagrams(real, 0.03) if hasattr(e, "reason")] == []
    assert receiver.state.version_of(1) == 2
    # an accepted packet is still one: its replay is refused
    assert [e.reason for e in receiver.receive_datagram(real[1], 0.04)] == [Reason.REPLAY]


def test_applying_junk_facts_costs_linear_time():
    """Every legal (drone, waypoint) arrival, many times over: the digest is kept incrementally."""
    receiver = node(2)
    packets = [forged(Arrived(d, w, k), sender=1, counter=n)
               for n, (d, w, k) in enumerate((d, w, k) for k in range(40) for d in MEMBERS for w in WAYPOINTS)]
    start = time.perf_counter()
    receiver.receive_datagrams(packets, 0.0)
    elapsed = time.perf_counter() - start
    assert len(packets) == 1440 and receiver.state.fact_count() == 36
    assert elapsed < 3.0, elapsed  # a complexity guard, not a benchmark: O(F^2) took 11 s here (50 s for 3,000)


def test_a_forged_restart_heartbeat_costs_at_most_one_origin_answer():
    """The old protocol answered a heartbeat with facts=0 by a full push of every fact."""
    holder = node(1, report_repeats=0)
    holder.join(0.0)
    for w in WAYPOINTS:
        holder.publish(Arrived(1, w, 0), 0.0)
    for d in (2, 3):  # facts of the others too
        holder.state.apply(Join(d, 1))
    holder.datagrams_to_send(0.0)
    holder.receive_datagram(forged(Heartbeat(0, 0, 0), sender=2), 0.1)
    for k in range(20):  # a flood of forged WANTs for everything
        for origin in MEMBERS:
            holder.receive_datagram(forged(Want(origin, 0, 0), sender=3, counter=k * 3 + origin), 0.2 + 0.001 * k)
    holder.tick(0.3)
    sent = holder.datagrams_to_send(0.3)
    # one answer with its own 13 facts (others' facts are theirs to answer while they live),
    # plus this tick's heartbeat; nothing scales with the number of requests
    assert holder.stats["answers"] == 1 and len(sent) <= 13 + 1 + 3


def test_received_garbage_never_raises_in_node_or_core():
    import random

    rng = random.Random(13)
    receiver = node(2)
    kinds = [Arrived, Heading, Dropout, Join, Heartbeat, Want]
    for n in range(3000):
        kind = rng.choice(kinds)
        values = [rng.choice([0, 1, 2, 3, 12, 13, VERSION_MAX, VERSION_MAX + 1, INT32_MAX, -1, -(2**31)])
                  for _ in range(3)]
        try:
            report = kind(*values[: len(kind.__dataclass_fields__)])
        except (ValueError, TypeError):
            continue
        receiver.receive_datagram(forged(report, sender=rng.choice([1, 3, 0, 9]), counter=n), n * 0.001)
        receiver.tick(n * 0.001)
    assert sum(receiver.rejections.values()) > 0
