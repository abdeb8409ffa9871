"""Wire codec: round trips for every kind, rejection reasons, wrong keys, replays, fuzzing."""

from __future__ import annotations

import random
import struct
import time
from collections import Counter

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import swarmot.swarm as swarm
from swarmot.swarm import (
    NO_READING,
    PACKET_SIZE,
    Arrived,
    Dropout,
    Heading,
    Heartbeat,
    Join,
    Kind,
    PacketError,
    Reason,
    ReplayGuard,
    decode,
    encode,
    raw_to_reading,
    reading_to_raw,
)

from ..hypothesis_profiles import examples
from .swarm_strategies import KEY, MISSION, OTHER_KEY, any_report, arrived, dropout, heading, heartbeat, join, want

seqs = st.integers(0, 2**64 - 1)
senders = st.integers(0, 0xFFFF)
missions = st.integers(0, 2**32 - 1)


def packet(report=Arrived(3, 7, 1500), *, key=KEY, mission=MISSION, sender=3, seq=1) -> bytes:
    return encode(report, key=key, mission=mission, sender=sender, seq=seq)


def test_packet_is_38_bytes_and_payload_is_three_int32():
    data = packet(Arrived(3, 7, 1500))
    assert len(data) == PACKET_SIZE == 38
    assert struct.unpack("!iii", data[18:30]) == (3, 7, 1500)
    assert data[:2] == b"SW" and data[2] == 2 and data[3] == Kind.ARRIVED


@pytest.mark.parametrize("strategy", [arrived, heading, dropout, join, heartbeat, want], ids=lambda s: repr(s)[:30])
@settings(max_examples=examples(150), deadline=None)
@given(data=st.data())
def test_round_trip_every_kind(strategy, data):
    report = data.draw(strategy)
    mission, sender, seq = data.draw(missions), data.draw(senders), data.draw(seqs)
    wire = encode(report, key=KEY, mission=mission, sender=sender, seq=seq)
    assert len(wire) == PACKET_SIZE
    decoded = decode(wire, KEY, mission=mission)
    assert (decoded.report, decoded.mission, decoded.sender, decoded.seq) == (report, mission, sender, seq)
    assert decoded.kind is report.kind


def test_public_entry_points_are_reexported():
    assert swarm.encode is encode and swarm.decode is decode and swarm.PacketError is PacketError


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-2_000_000, max_value=2_000_000))
def test_reading_fixed_point_round_trip(value):
    raw = reading_to_raw(value)
    assert raw != NO_READING
    assert abs(raw_to_reading(raw) - value) <= 0.0005 + 1e-9 * abs(value)


def test_no_reading_is_explicit_and_never_a_number():
    assert reading_to_raw(None) == NO_READING == -(2**31)
    assert raw_to_reading(NO_READING) is None
    decoded = decode(packet(Arrived(1, 2, reading_to_raw(None))), KEY)
    assert decoded.report.value is None
    for bad in (float("nan"), float("inf"), 3e6, -3e6, True):
        with pytest.raises(ValueError):
            reading_to_raw(bad)


@pytest.mark.parametrize(
    "mutate, reason",
    [
        (lambda d: d[:-1], Reason.SHORT),
        (lambda d: b"", Reason.SHORT),
        (lambda d: d + b"\0", Reason.LONG),
        (lambda d: b"XX" + d[2:], Reason.MAGIC),
        (lambda d: d[:2] + b"\x01" + d[3:], Reason.VERSION),
        (lambda d: d[:3] + b"\x09" + d[4:], Reason.KIND),
        (lambda d: d[:3] + b"\x00" + d[4:], Reason.KIND),
        (lambda d: d[:20] + bytes([d[20] ^ 1]) + d[21:], Reason.TAG),
        (lambda d: d[:-1] + bytes([d[-1] ^ 0x80]), Reason.TAG),
    ],
)
def test_each_malformation_has_its_reason(mutate, reason):
    with pytest.raises(PacketError) as info:
        decode(mutate(packet()), KEY, mission=MISSION)
    assert info.value.reason is reason
    assert str(reason) == reason.value


def test_wrong_key_is_rejected_as_tag():
    with pytest.raises(PacketError) as info:
        decode(packet(key=OTHER_KEY), KEY)
    assert info.value.reason is Reason.TAG


def test_other_mission_is_rejected():
    with pytest.raises(PacketError) as info:
        decode(packet(mission=MISSION + 1), KEY, mission=MISSION)
    assert info.value.reason is Reason.MISSION


def test_signed_but_illegal_payload_is_rejected():
    # a key holder could sign nonsense; it is still refused, not obeyed
    signed = struct.pack("!2sBBIHQiii", b"SW", 2, Kind.ARRIVED, MISSION, 1, 1, -5, 3, 0)
    import hashlib
    import hmac

    data = signed + hmac.digest(KEY, signed, hashlib.sha256)[:8]
    with pytest.raises(PacketError) as info:
        decode(data, KEY, mission=MISSION)
    assert info.value.reason is Reason.PAYLOAD
    join_with_junk = struct.pack("!2sBBIHQiii", b"SW", 2, Kind.JOIN, MISSION, 1, 1, 1, 1, 9)
    with pytest.raises(PacketError) as info:
        decode(join_with_junk + hmac.digest(KEY, join_with_junk, hashlib.sha256)[:8], KEY)
    assert info.value.reason is Reason.PAYLOAD


def _seq(ms: int, counter: int = 0) -> int:
    return ms << 20 | counter


def test_replayed_packet_is_rejected_and_reordering_within_window_is_not():
    guard = ReplayGuard()
    first, second, third = (packet(seq=s) for s in (_seq(100_000), _seq(100_000, 1), _seq(100_001)))
    decode(third, KEY, replay=guard)
    decode(first, KEY, replay=guard)  # late but inside the window: fine once
    for again in (first, third):
        with pytest.raises(PacketError) as info:
            decode(again, KEY, replay=guard)
        assert info.value.reason is Reason.REPLAY
    decode(second, KEY, replay=guard)
    very_old = packet(seq=_seq(100_001 - guard.window_ms - 1))
    with pytest.raises(PacketError) as info:
        decode(very_old, KEY, replay=guard)
    assert info.value.reason is Reason.STALE


def test_packets_made_far_from_the_receivers_clock_are_refused():
    """A capture from an earlier flight is stale, and an insider's 2**64 - 1 is "future"."""
    now_ms = 1_800_000_000_000
    guard = ReplayGuard(skew_ms=60_000)
    for seq, reason in ((_seq(now_ms - 61_000), Reason.STALE), (2**64 - 1, Reason.FUTURE),
                        (_seq(now_ms + 61_000), Reason.FUTURE)):
        with pytest.raises(PacketError) as info:
            decode(packet(seq=seq), KEY, replay=guard, now_ms=now_ms)
        assert info.value.reason is reason
    decode(packet(seq=_seq(now_ms - 59_000)), KEY, replay=guard, now_ms=now_ms)  # within the skew: fine
    assert guard.highest(3) == _seq(now_ms - 59_000)  # the refused ones left no trace


def test_forged_packet_does_not_advance_the_replay_window():
    guard = ReplayGuard()
    with pytest.raises(PacketError):
        decode(packet(seq=2**63, key=OTHER_KEY), KEY, replay=guard)
    decode(packet(seq=5), KEY, replay=guard)  # would be "stale" had the forgery been recorded


def test_encode_refuses_out_of_range_header():
    with pytest.raises(ValueError):
        packet(sender=70_000)
    with pytest.raises(ValueError):
        packet(seq=-1)
    with pytest.raises(ValueError):
        Heading(1, -1, 1)


def _mutations(rng: random.Random, valid: list[bytes]):
    """Random bytes, bit flips, truncations, extensions and splices of valid packets."""
    while True:
        base = rng.choice(valid)
        choice = rng.randrange(6)
        if choice == 0:
            yield rng.randbytes(rng.randrange(0, 80))
        elif choice == 1:
            data = bytearray(base)
            for _ in range(rng.randrange(1, 4)):
                data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            yield bytes(data)
        elif choice == 2:
            yield base[: rng.randrange(len(base))]
        elif choice == 3:
            yield base + rng.randbytes(rng.randrange(1, 8))
        elif choice == 4:
            other = rng.choice(valid)
            cut = rng.randrange(len(base))
            yield base[:cut] + other[cut:]
        else:
            yield base  # an exact copy: a replay once the guard has seen it


def _signed(kind: int, mission: int, sender: int, seq: int, a: int, b: int, c: int) -> bytes:
    import hashlib
    import hmac

    body = struct.pack("!2sBBIHQiii", b"SW", 2, kind, mission, sender, seq, a, b, c)
    return body + hmac.digest(KEY, body, hashlib.sha256)[:8]


def test_fuzz_decode_only_raises_packet_error_and_counts_every_rejection():
    rng = random.Random(20261213)
    reports = [Arrived(1, 2, 3), Heading(2, 5, 9), Dropout(3, 4, 1), Join(4, 2), Heartbeat(10, 3, -7)]
    valid = [packet(r, sender=i, seq=1000 + i) for i, r in enumerate(reports)]
    old_and_new = [packet(Join(9, 1), sender=9, seq=_seq(1)), packet(Join(9, 2), sender=9, seq=_seq(40_000))]
    corpus = valid + old_and_new + [
        packet(Join(5, 1), mission=MISSION + 1, sender=5, seq=7),  # right key, other mission
        _signed(Kind.HEADING, MISSION, 6, 7, 1, -3, 1),  # right key, illegal waypoint
        packet(Join(8, 1), sender=8, seq=2**63),  # right key, made in the far future
    ]
    guard = ReplayGuard(skew_ms=60_000)
    rejected: Counter[str] = Counter()
    accepted = 0
    count = 120_000
    start = time.perf_counter()
    mutations = _mutations(rng, corpus)
    for _ in range(count):
        data = next(mutations)
        try:
            decode(data, KEY, mission=MISSION, replay=guard, now_ms=45_000)  # 45 s after the first
        except PacketError as exc:
            rejected[exc.reason.value] += 1
        else:
            accepted += 1
    elapsed = time.perf_counter() - start
    assert accepted + sum(rejected.values()) == count
    # each valid packet is accepted at most once; every later copy is a replay (or stale)
    assert len(valid) + 1 <= accepted <= len(valid) + len(old_and_new)
    node_only = {Reason.SENDER, Reason.DRONE, Reason.WAYPOINT, Reason.JUMP,  # judged by the node: ids, versions
                 Reason.SIGNATURE, Reason.OPERATOR}  # ... signatures, with the keys; the operator id
    assert set(rejected) == {r.value for r in Reason if r not in node_only}, rejected  # all reachable
    assert elapsed < 10, elapsed


@given(any_report)
def test_report_text_lines_round_trip(report):
    line = swarm.format_report(report)
    assert swarm.parse_report(line) == report
    assert line.split()[0] == report.kind.name


@pytest.mark.parametrize("line", ["", "ARRIVED 1 2", "BOGUS 1 2 3", "JOIN 1 2 3", "HEADING 1 -2 3", "ARRIVED a b c"])
def test_bad_report_lines_are_value_errors(line):
    with pytest.raises(ValueError):
        swarm.parse_report(line)
