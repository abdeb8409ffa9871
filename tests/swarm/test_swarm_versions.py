"""One packet cannot ground a drone (issue #23, item 3): status versions are bounded by time.

`Dropout(2, VERSION_MAX, SILENT)` signed with the flight key as sender 3 used to leave drone 2
no version to refute with (companion exit 6); a JOIN or HEADING at the cap did the same. With
the flight's start known, a node refuses a version further than any drone can have counted
since as "jump" (`swarm/versions.py`), about itself and about a peer, live, from a journal,
and in a heartbeat's claim, while a fresh node joining late still takes a real drone's
legitimately high version.
"""

from __future__ import annotations

import hashlib
import hmac
import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmot.swarm import (
    CannotReport,
    DropCause,
    Dropout,
    Heading,
    Heartbeat,
    Join,
    NodeConfig,
    Reason,
    ReportApplied,
    SequenceSource,
    SwarmNode,
    encode,
)
from swarmot.swarm.packet import MAGIC, WIRE_VERSION
from swarmot.swarm.replay import COUNTER_BITS
from swarmot.swarm.reports import INT32_MAX, INT32_MIN, VERSION_MAX, Kind
from swarmot.swarm.versions import VERSION_ALLOWANCE, VERSION_RATE_PER_S, days_to_cap, version_limit

from .swarm_strategies import KEY, MISSION

MEMBERS = (1, 2, 3)
WAYPOINTS = tuple(range(1, 13))
START_MS = 1_800_000_000_000  # the flight's start (its id's stamp)
SKEW_S = 120.0
T = 13.0  # seconds into the flight: when the forged DROPOUT came


def node(drone: int = 2, *, at_s: float = 0.0, flight: bool = True, reports=(), **config) -> SwarmNode:
    """A companion-like node booted `at_s` into the flight; `now` is seconds since the start."""
    cfg = NodeConfig(heartbeat_interval=1.0, silence_timeout=5.0, max_clock_skew_s=SKEW_S, **config)
    return SwarmNode(drone, mission=MISSION, key=KEY, config=cfg,
                     sequence=SequenceSource(START_MS + int(at_s * 1000)), members=MEMBERS,
                     waypoints=WAYPOINTS, wall_offset_s=START_MS / 1000, reports=reports,
                     flight_start_ms=START_MS if flight else None)


def signed(kind: Kind, a: int, b: int, c: int, *, sender: int = 3, at_s: float = T, counter: int = 0) -> bytes:
    """Any three integers, signed with the flight key (what an insider can put on the air)."""
    seq = (START_MS + int(at_s * 1000)) << COUNTER_BITS | counter
    body = struct.pack("!2sBBIHQiii", MAGIC, WIRE_VERSION, kind, MISSION, sender, seq, a, b, c)
    return body + hmac.digest(KEY, body, hashlib.sha256)[:8]


def sent(report, *, sender: int, at_s: float, counter: int = 0) -> bytes:
    return encode(report, key=KEY, mission=MISSION, sender=sender,
                  seq=(START_MS + int(at_s * 1000)) << COUNTER_BITS | counter)


CAP_FORGERIES = {  # the three kinds at the cap, about drone `d`
    "dropout-silent": lambda d: (Kind.DROPOUT, d, VERSION_MAX, DropCause.SILENT),
    "dropout-battery": lambda d: (Kind.DROPOUT, d, VERSION_MAX, DropCause.LOW_BATTERY),
    "join": lambda d: (Kind.JOIN, d, VERSION_MAX, 0),
    "heading": lambda d: (Kind.HEADING, d, 4, VERSION_MAX),
}


def test_the_limit_grows_with_time_and_leaves_weeks_to_the_cap():
    assert version_limit(START_MS, START_MS) == VERSION_ALLOWANCE
    assert version_limit(START_MS + 60_000, START_MS) == VERSION_ALLOWANCE + 60 * VERSION_RATE_PER_S
    assert version_limit(START_MS, START_MS, skew_ms=120_000) == VERSION_ALLOWANCE + 120 * VERSION_RATE_PER_S
    assert version_limit(START_MS - 10**9, START_MS) == VERSION_ALLOWANCE  # a clock behind the id's maker
    assert version_limit(2**62, 0) == VERSION_MAX  # never past the cap
    assert days_to_cap() > 19


@pytest.mark.parametrize("kind", sorted(CAP_FORGERIES))
def test_a_cap_version_about_this_drone_itself_is_refused_and_it_flies_on(kind):
    victim = node(2)
    victim.join(1.0)
    victim.head_to(3, 2.0)
    events = victim.receive_datagram(signed(*CAP_FORGERIES[kind](2)), T)
    assert [getattr(e, "reason", None) for e in events] == [Reason.JUMP]
    assert victim.rejections["jump"] == 1 and victim.state.version_of(2) == 2
    assert victim.state.reservations() == {2: 3}  # nothing changed
    for step in (victim.head_to(5, T + 0.1), victim.drop_out(T + 0.2), victim.join(T + 0.3)):
        assert not any(isinstance(e, CannotReport) for e in step), step
    assert victim.state.version_of(2) == 5


@pytest.mark.parametrize("kind", sorted(CAP_FORGERIES))
def test_a_cap_version_about_a_peer_is_refused_and_the_peer_is_heard_after(kind):
    observer = node(1)
    observer.receive_datagram(sent(Join(2, 1), sender=2, at_s=1.0), 1.0)
    events = observer.receive_datagram(signed(*CAP_FORGERIES[kind](2)), T)
    assert [getattr(e, "reason", None) for e in events] == [Reason.JUMP]
    assert observer.rejections["jump"] == 1 and observer.state.version_of(2) == 1
    applied = observer.receive_datagram(sent(Heading(2, 6, 2), sender=2, at_s=T + 0.5), T + 0.5)
    assert [type(e) for e in applied][:1] == [ReportApplied] and observer.state.reservations() == {2: 6}


def test_without_the_flight_start_the_cap_still_grounds_a_drone():
    """What the bound fixes: the same packet on a node that does not know its flight's start."""
    victim = node(2, flight=False)
    victim.join(1.0)
    victim.receive_datagram(signed(*CAP_FORGERIES["dropout-silent"](2)), T)
    assert victim.state.version_of(2) == VERSION_MAX
    assert isinstance(victim.head_to(3, T + 0.1)[0], CannotReport)


def test_a_forged_jump_to_the_limit_delays_the_victim_a_moment_and_grounds_nobody():
    """The most a key holder can do: push a drone to today's limit. Its refutation, one above,
    is refused for a fraction of a second and accepted when repeated (report repeats)."""
    victim, peer = node(2, report_repeats=3), node(1)
    victim.join(1.0)
    peer.receive_datagrams(victim.datagrams_to_send(1.0), 1.0)
    limit = victim.version_limit(T)
    assert limit == peer.version_limit(T) == version_limit(START_MS + int(T * 1000), START_MS, 120_000)
    forged = signed(Kind.DROPOUT, 2, limit, DropCause.SILENT)
    peer.receive_datagram(forged, T)
    assert victim.receive_datagram(forged, T)[-1].__class__.__name__ == "SilenceRefuted"
    assert victim.state.version_of(2) == limit + 1  # refuted, one above the limit
    now = T
    for _ in range(4):  # heartbeats: the refutation's repeats reach the peer
        peer.receive_datagrams(victim.datagrams_to_send(now), now)
        now += 1.0
        victim.tick(now)
    assert peer.rejections["jump"] >= 1  # the first copy, a moment too early
    assert peer.state.status(2) == victim.state.status(2) and peer.state.status(2).active
    assert not any(isinstance(e, CannotReport) for e in victim.head_to(4, now) + victim.drop_out(now + 1))


def test_a_fresh_node_joining_late_accepts_a_real_drones_high_version_from_anyone():
    """No journal, booted an hour into the flight: drone 3's real version (a busy hour, far
    above the allowance) reaches it relayed by drone 1 (anti-entropy) and is taken."""
    hour = 3600.0
    late = node(2, at_s=hour)
    real = 5 * 3600  # five statuses a second for an hour
    assert real > VERSION_ALLOWANCE
    events = late.receive_datagram(sent(Heading(3, 7, real), sender=1, at_s=hour + 0.1), hour + 0.1)
    assert [type(e) for e in events][:1] == [ReportApplied] and late.state.version_of(3) == real
    assert late.receive_datagram(sent(Heartbeat(real, 0, 0), sender=3, at_s=hour + 0.2), hour + 0.2) == []
    too_far = late.version_limit(hour + 0.3) + 1
    events = late.receive_datagram(sent(Heading(3, 8, too_far), sender=1, at_s=hour + 0.3), hour + 0.3)
    assert [getattr(e, "reason", None) for e in events] == [Reason.JUMP]


def test_a_heartbeat_claiming_a_cap_version_is_refused():
    """Else it makes every peer's view "missing" statuses of that drone (stale) until its next heartbeat."""
    observer = node(1)
    events = observer.receive_datagram(signed(Kind.HEARTBEAT, VERSION_MAX, 0, 0, sender=2), T)
    assert [getattr(e, "reason", None) for e in events] == [Reason.JUMP] and observer.missing_from() == {}


def test_a_journal_with_a_forged_cap_version_restarts_a_drone_that_can_still_report():
    """A journal written before the bound (or edited) holding the forged status: left out, counted."""
    restarted = node(2, at_s=T + 5, reports=[Join(2, 1), Heading(2, 3, 2), Dropout(2, VERSION_MAX, DropCause.SILENT)])
    assert restarted.stats["journal_refused"] == 1 and restarted.state.version_of(2) == 2
    assert not any(isinstance(e, CannotReport) for e in restarted.head_to(5, T + 5.1))


def test_a_packet_made_before_the_flight_began_is_stale():
    observer = node(1, at_s=60.0)
    old = sent(Join(2, 1), sender=2, at_s=-SKEW_S - 1)
    assert [getattr(e, "reason", None) for e in observer.receive_datagram(old, 60.0)] == [Reason.STALE]
    within = sent(Join(2, 1), sender=2, at_s=-SKEW_S + 100)  # a clock behind the id's maker: accepted
    assert [type(e) for e in observer.receive_datagram(within, 60.0)][:1] == [ReportApplied]


STATUS_KINDS = st.sampled_from([Kind.JOIN, Kind.HEADING, Kind.DROPOUT, Kind.HEARTBEAT, Kind.WANT, Kind.ARRIVED])
INTS = st.one_of(st.integers(INT32_MIN, INT32_MAX), st.sampled_from([0, 1, 2, 3, 4, 5, VERSION_MAX - 1, VERSION_MAX,
                                                                     VERSION_MAX + 1, INT32_MAX]))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=STATUS_KINDS, a=st.one_of(st.sampled_from(MEMBERS), INTS), b=INTS, c=INTS,
       sender=st.sampled_from(MEMBERS), receiver=st.sampled_from(MEMBERS),
       sent_s=st.floats(-200.0, 7 * 86_400.0), lag_s=st.floats(0.0, 100.0),
       joined=st.booleans())
def test_no_single_signed_packet_makes_a_drone_unable_to_report(kind, a, b, c, sender, receiver, sent_s, lag_s,
                                                               joined):
    """Whatever one packet signed with the flight key says, about whom, stamped whenever in a
    week-long flight: afterwards the receiver can still join, head to a waypoint and drop out."""
    now = sent_s + lag_s
    rx = node(receiver, at_s=max(now - 1.0, 0.0))
    if joined:
        rx.join(now)
    try:
        data = signed(kind, a, b, c, sender=sender, at_s=sent_s)
    except struct.error:
        return  # not three int32s: nobody can send it
    events = rx.receive_datagram(data, now)
    events += rx.tick(now + 0.01)
    events += rx.head_to(5, now + 0.02) + rx.drop_out(now + 0.03) + rx.join(now + 0.04) + rx.head_to(6, now + 0.05)
    assert not any(isinstance(e, CannotReport) for e in events), events
    assert rx.stats["version_exhausted"] == 0
