"""What the drill's attacker sends (pure: bytes from a seeded RNG, no sockets).

Five kinds of hostile datagram, each sent from its own UDP source port so the drone
namespaces' nft counters tell them apart (`nft.attack_port`):

* **forged**: well-formed 38-byte packets for the right mission, claiming to come from a real
  drone, signed with a key that is not the mission's. Their content is marked so that, were one
  ever applied, the checker finds it: ARRIVED readings are >= `FORGED_READING_MIN` (raw) and
  HEADING / JOIN / DROPOUT versions are >= `FORGED_VERSION_MIN` (a forged DROPOUT with a huge
  version would otherwise silently retire a real drone). Sequence numbers are either plausible
  (the current time's epoch) or huge, to try to poison the replay guard.
* **replay**: genuine packets captured from the broadcast, re-sent byte for byte later. Their
  content is genuine, so only the replay guard's counters (reasons "replay" / "stale") show
  they were refused; the checker compares those with what nft counted.
* **garbage**: random bytes of random length (0..120), some exactly 38 bytes long, some with
  the right magic; the sender field of 38-byte ones is 0 (no drone has id 0), so every drone
  must count every one of them as rejected.
* **crossflight**: packets captured during an *earlier flight of the same mission*, replayed
  into this one. They are signed with the real mission key, under the earlier
  flight's id (`swarm/flight.py`), so only the flight binding tells them apart: every one must
  fail the tag check. A scenario is one flight, so the capture is made by the drill itself
  (`earlier_flight_capture`, from the mission key it flies with) and handed to the attacker as
  a file; the attacker still never has a key. Their content is marked like forged content, and
  their sequence numbers are fresh for this flight, so one that slipped through would be both
  applied (the checker finds its marks) and not refused as a replay.
* **forged-arrival**: an insider's ARRIVED forgery (#23): signed with this flight's key, fresh,
  for a real drone and a real waypoint nobody has been heard arriving at or heading for, so
  the companions *accept* it (nothing on the wire tells it from the drone's own) and skip that
  waypoint. Its reading is a plausible 0, not marked: what refutes it is the evidence, the
  claimed drone's own track never going there (`swarmot.audit.flown`). The manifest lists
  each (drone, waypoint) so the checker can confirm that exactly these, and nothing else, come
  out as "reported, not flown", and that the run is not complete because of them.

* **insider**: signed with this flight's real key (what a key holder, or a captured drone, can
  send), each sub-kind aimed at one refusal (`INSIDER_KINDS`). "insider-version" is issue #23's
  one-packet grounding: a DROPOUT (SILENT or another cause), JOIN or HEADING about any drone,
  the receiver itself included, at `VERSION_MAX` or a marked version just below it, which used
  to leave that drone no version to report with (exit 6); it must be refused as "jump" (the
  versions' time bound, `swarm/versions.py`) and every drone must complete its mission.
"""

from __future__ import annotations

import random
import struct

from swarmot.companion.log_schema import ARRIVED
from swarmot.swarm import Arrived, DropCause, Dropout, Heading, Heartbeat, Join, Report, encode
from swarmot.swarm.flight import flight_key
from swarmot.swarm.packet import MAGIC, PACKET_SIZE, SENDER_OFFSET, WIRE_VERSION, claimed_sender, encode_fields
from swarmot.swarm.replay import COUNTER_BITS, SEQ_MAX
from swarmot.swarm.reports import INT32_MAX, VERSION_MAX, Kind

FORGED_READING_MIN = 1_500_000_000
FORGED_VERSION_MIN = 15_000_000  # below reports.VERSION_MAX, far above any real drone's versions
sender_of = claimed_sender  # the claimed sender of a 38-byte datagram (0 for anything else)

# insider sub-kind -> the rejection reason every one of its packets must be counted under
INSIDER_KINDS = {"insider-payload": "payload", "insider-future": "future", "insider-sender": "sender",
                 "insider-drone": "drone", "insider-waypoint": "waypoint"}
INSIDER_KINDS["insider-version"] = "jump"  # a status version no drone can have counted to (issue #23, item 3)
NON_MEMBER = 999  # a drone id no drill mission has (drills fly at most tens of drones)
INSIDER_OUTSIDERS = (0, NON_MEMBER)  # the claimed senders of "insider-sender"


def forged_packet(rng: random.Random, *, key: bytes, mission: int, drones: list[int],
                  waypoints: list[int], now_ms: int) -> tuple[int, bytes]:
    """(claimed sender, datagram): a plausible report signed with the wrong `key`."""
    drone = rng.choice(drones)
    kind = rng.randrange(5)
    if kind == 0:
        report: Report = Arrived(drone, rng.choice(waypoints), FORGED_READING_MIN + rng.randrange(1_000_000))
    elif kind == 1:
        report = Heading(drone, rng.choice(waypoints), FORGED_VERSION_MIN + rng.randrange(700_000))
    elif kind == 2:
        report = Dropout(drone, FORGED_VERSION_MIN + rng.randrange(700_000), rng.randrange(6))
    elif kind == 3:
        report = Join(drone, FORGED_VERSION_MIN + rng.randrange(700_000))
    else:
        report = Heartbeat(rng.randrange(1000), rng.randrange(1000), rng.randrange(-2**31, 2**31))
    if rng.random() < 0.5:
        seq = (now_ms << 20) | rng.randrange(1 << 20)
    else:
        seq = rng.randrange(2**62, 2**64)
    return drone, encode(report, key=key, mission=mission, sender=drone, seq=seq)


def earlier_flight_capture(rng: random.Random, *, mission_key: bytes, mission: int, drones: list[int],
                           waypoints: list[int], now_ms: int, count: int = 200) -> list[bytes]:
    """`count` genuine-looking packets of another flight of this mission (a random flight id):
    valid under the mission key, so only `flight_key` binding rejects them."""
    earlier = flight_key(mission_key, rng.randbytes(16), mission_id=mission)
    return [forged_packet(rng, key=earlier, mission=mission, drones=drones, waypoints=waypoints, now_ms=now_ms)[1]
            for _ in range(count)]


def insider_packet(rng: random.Random, *, key: bytes, mission: int, drones: list[int], waypoints: list[int],
                   now_ms: int, skew_ms: int) -> tuple[str, int, bytes]:
    """(sub-kind, claimed sender, datagram): signed with the flight's real `key`, fresh for the
    receivers' clocks (except "insider-future"), and refused only for what it claims."""
    kind = rng.choice(list(INSIDER_KINDS))
    sender = rng.choice(drones)
    seq = (now_ms << COUNTER_BITS) | rng.randrange(1 << COUNTER_BITS)
    marked_reading = FORGED_READING_MIN + rng.randrange(1_000_000)
    marked_version = FORGED_VERSION_MIN + rng.randrange(700_000)
    if kind == "insider-payload":
        fields = rng.choice([
            (Kind.DROPOUT, (sender, INT32_MAX, 1)), (Kind.JOIN, (sender, INT32_MAX, 0)),
            (Kind.DROPOUT, (sender, VERSION_MAX + 1 + rng.randrange(1000), 1)),
            (Kind.DROPOUT, (sender, marked_version, 99)),  # no such drop cause
            (Kind.HEADING, (sender, rng.choice(waypoints), INT32_MAX)),
        ])
        return kind, sender, encode_fields(fields[0], fields[1], key=key, mission=mission, sender=sender, seq=seq)
    if kind == "insider-future":
        made = rng.choice([SEQ_MAX >> COUNTER_BITS, now_ms + skew_ms + 5_000 + rng.randrange(3_600_000)])
        seq = min((made << COUNTER_BITS) | rng.randrange(1 << COUNTER_BITS), SEQ_MAX)
        report: Report = Arrived(sender, rng.choice(waypoints), marked_reading)
    elif kind == "insider-sender":
        sender = rng.choice(INSIDER_OUTSIDERS)
        either: list[Report] = [Arrived(sender, rng.choice(waypoints), marked_reading),
                                Heading(sender, rng.choice(waypoints), marked_version)]
        report = rng.choice(either)
    elif kind == "insider-drone":
        report = Arrived(NON_MEMBER, rng.choice(waypoints), marked_reading)
    elif kind == "insider-version":
        report = version_cap_report(rng, drones=drones, waypoints=waypoints, marked_version=marked_version)
    else:
        outside = max(waypoints) + 1 + rng.randrange(10_000)
        either = [Arrived(sender, outside, marked_reading), Heading(sender, outside, marked_version)]
        report = rng.choice(either)
    return kind, sender, encode(report, key=key, mission=mission, sender=sender, seq=seq)


FORGED_ARRIVAL_READING = 0  # plausible, as in #23's reproducer: not marked, the evidence refutes it


def waypoint_taken(report: Report) -> int | None:
    """The waypoint a genuine report says a drone arrived at or is heading for (else None)."""
    return report.waypoint if isinstance(report, (Arrived, Heading)) else None


def forged_arrival_targets(taken: set[int], waypoints: list[int], count: int) -> list[int]:
    """Up to `count` waypoints no genuine report heard so far has a drone arriving at or
    heading for (`taken`), the highest ids first (the likeliest to be flown last, or never)."""
    return sorted((w for w in waypoints if w not in taken), reverse=True)[:max(count, 0)]


def forged_arrival(*, key: bytes, mission: int, drone: int, waypoint: int, now_ms: int, copy: int = 0) -> bytes:
    """A genuine-looking `Arrived(drone, waypoint, 0)` signed with the flight's `key`, sent as
    `drone` with a fresh sequence (counter near the top, so it does not collide with the
    drone's own `(t_ms << 20) | 0`); `copy` (unique per datagram of the same millisecond, over
    all forgeries) makes each a distinct sequence: the same one twice is refused as a replay."""
    seq = (now_ms << COUNTER_BITS) | ((1 << COUNTER_BITS) - 1 - copy)
    return encode(Arrived(drone, waypoint, FORGED_ARRIVAL_READING), key=key, mission=mission, sender=drone, seq=seq)

def version_cap_report(rng: random.Random, *, drones: list[int], waypoints: list[int],
                       marked_version: int) -> Report:
    """A status about any drone (a receiver's own id included) at the version cap or a marked
    version below it: one such packet used to use up the drone's versions."""
    victim = rng.choice(drones)
    version = rng.choice([VERSION_MAX, marked_version])
    cause = rng.choice([DropCause.SILENT, DropCause.SILENT, DropCause.LOW_BATTERY, DropCause.OPERATOR])
    either: list[Report] = [Dropout(victim, version, cause), Join(victim, version),
                            Heading(victim, rng.choice(waypoints), version)]
    return rng.choice(either)


def garbage_packet(rng: random.Random) -> bytes:
    """Random bytes; a third are 38 bytes long (half of those with a valid-looking header)."""
    if rng.random() < 1 / 3:
        body = bytearray(rng.randbytes(PACKET_SIZE))
        if rng.random() < 0.5:
            body[0:4] = MAGIC + bytes([WIRE_VERSION, rng.randrange(1, 6)])
    else:
        length = rng.randrange(0, 121)
        while length == PACKET_SIZE:
            length = rng.randrange(0, 121)
        body = bytearray(rng.randbytes(length))
    if len(body) == PACKET_SIZE:
        body[SENDER_OFFSET:SENDER_OFFSET + 2] = struct.pack("!H", 0)
    return bytes(body)


def is_forged_content(record: dict) -> bool:
    """True if a `report_received` log record carries the attacker's marked content."""
    if record.get("report") == ARRIVED:
        return isinstance(record.get("reading"), int) and record["reading"] >= FORGED_READING_MIN
    version = record.get("version")
    return isinstance(version, int) and version >= FORGED_VERSION_MIN


class RateLimiter:
    """Token bucket: `allow(now)` is True at most `rate` times per second (burst of 1/20 s)."""

    def __init__(self, rate: float) -> None:
        self.rate = float(rate)
        self.burst = max(self.rate / 20.0, 1.0)
        self.tokens = self.burst
        self.at: float | None = None

    def allow(self, now: float) -> bool:
        if self.at is not None:
            self.tokens = min(self.burst, self.tokens + (now - self.at) * self.rate)
        self.at = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False
