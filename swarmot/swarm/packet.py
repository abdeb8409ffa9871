"""Sans-IO wire codec: one authenticated 38-byte datagram per report.

Byte layout (network byte order, 38 bytes in total)::

    offset size field    type   meaning
    ------ ---- -------- ------ ------------------------------------------------------
     0      2   magic    bytes  b"SW"
     2      1   version  u8     wire format version: 2 (HMAC only), 3 (with a signature)
     3      1   kind     u8     `Kind` (ARRIVED=1 .. POSITION=7)
     4      4   mission  u32    mission id; packets for another mission are rejected
     8      2   sender   u16    drone id of the companion that sent (or relayed) it
    10      8   seq      u64    sender's sequence number, see `replay.py`
    18     12   payload  !iii   the three signed 32-bit integers of the report
    30      8   tag      bytes  HMAC-SHA256(key, bytes 0..29) truncated to 64 bits
    38     64   sig      bytes  only missions with [signatures] (version 3): Ed25519, `signatures.py`

What the three integers mean per kind is defined in `reports.py`::

    ARRIVED   (drone, waypoint, reading)    reading: value*1000, or NO_READING = INT32_MIN
    HEADING   (drone, waypoint, version)
    DROPOUT   (drone, version, cause)
    JOIN      (drone, version, 0)
    HEARTBEAT (version, arrivals, digest)    the sender's own fact counts and its view's hash
    WANT      (origin, version, arrivals)    "send me origin's facts beyond these counts"
    POSITION  (east|v_east, north|v_north, up|v_up|motion)   bit fields, see `reports.Position`

`decode` checks, in this order, and raises `PacketError` with `reason` set to the first
failure: short, long, magic, version, kind, tag, mission, payload, replay / stale / future.
(`SwarmNode` adds sender, drone and waypoint: ids the mission does not have; and jump: a
status version further than any drone can have counted since the flight started.) The
signature (version 3) is checked by `admission.py` after those: "signature". Only what
the tag vouches for reaches the mission or replay checks, and the replay guard records a
sequence only once everything else has passed.
"""

from __future__ import annotations

import enum
import hashlib
import hmac
import struct
from collections.abc import Callable
from dataclasses import dataclass

from swarmot.errors import SwarmotError

from .replay import ReplayGuard
from .reports import Kind, Report, report_from_payload

MAGIC = b"SW"
WIRE_VERSION = 2  # 2: heartbeats carry origin counts, WANT kind, time-stamped sequences
SIGNED_WIRE_VERSION = 3  # 3: version 2 plus a 64-byte Ed25519 signature (missions with [signatures])
SIGNATURE_SIZE = 64
TAG_SIZE = 8  # bytes; 64 bits is the floor the design allows
HEADER = struct.Struct("!2sBBIHQ")
PAYLOAD = struct.Struct("!iii")
SIGNED_SIZE = HEADER.size + PAYLOAD.size
PACKET_SIZE = SIGNED_SIZE + TAG_SIZE
_SIGNED = struct.Struct("!2sBBIHQiii")
_KINDS = {int(k): k for k in Kind}
SENDER_OFFSET = HEADER.size - 8 - 2  # the u16 sender sits before the u64 sequence

SIGNED_PACKET_SIZE = PACKET_SIZE + SIGNATURE_SIZE

assert PACKET_SIZE == 38
assert SIGNED_PACKET_SIZE == 102


class Reason(str, enum.Enum):  # noqa: UP042 - a StrEnum would print differently (str(), format())
    """Why a datagram was rejected. A str enum so counters and logs print plain words."""

    SHORT = "short"
    LONG = "long"
    MAGIC = "magic"
    VERSION = "version"
    KIND = "kind"
    TAG = "tag"
    MISSION = "mission"
    PAYLOAD = "payload"
    REPLAY = "replay"
    STALE = "stale"
    FUTURE = "future"
    SENDER = "sender"
    DRONE = "drone"
    WAYPOINT = "waypoint"
    JUMP = "jump"  # a status version further than any drone can have counted (`versions.py`)
    SIGNATURE = "signature"  # signed missions: not signed by the drone it speaks for
    OPERATOR = "operator"  # an operator command not from the operator's id, or the operator's id sending another kind

    def __str__(self) -> str:
        return self.value


class PacketError(SwarmotError, ValueError):
    """Any invalid datagram. `reason` says which check failed."""

    def __init__(self, reason: Reason, detail: str = "") -> None:
        super().__init__(f"{reason.value}: {detail}" if detail else reason.value)
        self.reason = reason


@dataclass(frozen=True)
class Packet:
    """A decoded, authenticated datagram."""

    mission: int
    sender: int
    seq: int
    report: Report
    signature: bytes = b""  # signed missions: the Ed25519 signature (verified by the node, not here)
    envelope: bytes = b""  # the 30 bytes the tag covers (what a sender signature is over)

    @property
    def kind(self) -> Kind:
        return self.report.kind


def _tag(key: bytes, signed: bytes) -> bytes:
    return hmac.digest(key, signed, hashlib.sha256)[:TAG_SIZE]


Signer = Callable[[bytes], bytes]  # the 30 envelope bytes -> their 64-byte sender signature


def claimed_sender(data: bytes) -> int:
    """The sender a 38- or 102-byte datagram claims, unverified (0 for any other length): enough
    to drop our own looped-back broadcasts and to label captures, never to trust."""
    if len(data) == SIGNED_PACKET_SIZE and (data[:2] != MAGIC or data[2] != SIGNED_WIRE_VERSION):
        return 0  # a 102-byte datagram claims a sender only if it says it is a signed packet
    if len(data) not in (PACKET_SIZE, SIGNED_PACKET_SIZE):
        return 0
    return int.from_bytes(data[SENDER_OFFSET:SENDER_OFFSET + 2], "big")


def encode(report: Report, *, key: bytes, mission: int, sender: int, seq: int,
           signature: Signer | bytes | None = None) -> bytes:
    """Serialize and sign `report` as sent by drone `sender` with sequence `seq`.

    `signature` (signed missions only): the 64-byte Ed25519 signature to append, or a function
    of the 30 envelope bytes that makes it (a sender signature covers the envelope)."""
    return encode_fields(report.kind, report.payload(), key=key, mission=mission, sender=sender, seq=seq,
                         signature=signature)


def encode_fields(kind: int, payload: tuple[int, int, int], *, key: bytes, mission: int, sender: int,
                  seq: int, signature: Signer | bytes | None = None) -> bytes:
    """Sign any three int32s as a packet of `kind`, without the reports' own checks: what a
    key holder can put on the air (the drill's insider and the tests use it)."""
    version = WIRE_VERSION if signature is None else SIGNED_WIRE_VERSION
    try:
        signed = _SIGNED.pack(MAGIC, version, kind, mission, sender, seq, *payload)
    except struct.error as exc:
        raise ValueError(f"cannot encode kind {kind} {payload!r}: {exc}") from None
    if signature is None:
        return signed + _tag(key, signed)
    proof = signature if isinstance(signature, bytes) else signature(signed)
    if len(proof) != SIGNATURE_SIZE:
        raise ValueError(f"a signature is {SIGNATURE_SIZE} bytes, got {len(proof)}")
    return signed + _tag(key, signed) + proof


def decode(
    data: bytes,
    key: bytes,
    *,
    mission: int | None = None,
    replay: ReplayGuard | None = None,
    now_ms: int | None = None,
    signed: bool = False,
) -> Packet:
    """Verify and parse one datagram; raise `PacketError` for anything invalid.

    With `mission`, packets for another mission id are rejected. With `replay`, sequence
    numbers are checked against and then recorded in that guard; with `now_ms` (the
    receiver's clock) the guard also refuses packets made too far in the past or future.
    `signed`: the mission has per-drone signatures, so only version-3 packets of 102 bytes are
    accepted (their signature is returned, for the node to verify: it knows the keys), and an
    HMAC-only node refuses those as "version", saying so.
    """
    size = len(data)
    expected = SIGNED_PACKET_SIZE if signed else PACKET_SIZE
    if size not in (PACKET_SIZE, SIGNED_PACKET_SIZE):
        if size < expected:
            raise PacketError(Reason.SHORT, f"{size} bytes")
        raise PacketError(Reason.LONG, f"{size} bytes")
    data = bytes(data)
    if data[:2] != MAGIC:
        raise PacketError(Reason.MAGIC)
    version = data[2]
    if version != (SIGNED_WIRE_VERSION if signed else WIRE_VERSION):
        if version == SIGNED_WIRE_VERSION:
            raise PacketError(Reason.VERSION, "a signed packet (version 3), but this mission has no [signatures]")
        if version == WIRE_VERSION:
            raise PacketError(Reason.VERSION, "an HMAC-only packet (version 2), but this mission requires "
                                              "per-drone signatures")
        raise PacketError(Reason.VERSION, f"version {version}")
    if size != expected:
        raise PacketError(Reason.SHORT if size < expected else Reason.LONG, f"{size} bytes")
    kind = _KINDS.get(data[3])
    if kind is None:
        raise PacketError(Reason.KIND, f"kind {data[3]}")
    envelope = data[:SIGNED_SIZE]
    if not hmac.compare_digest(_tag(key, envelope), data[SIGNED_SIZE:PACKET_SIZE]):
        raise PacketError(Reason.TAG)
    _, _, _, packet_mission, sender, seq, a, b, c = _SIGNED.unpack(envelope)
    if mission is not None and packet_mission != mission:
        raise PacketError(Reason.MISSION, f"mission {packet_mission}, expected {mission}")
    try:
        report = report_from_payload(kind, a, b, c)
    except ValueError as exc:
        raise PacketError(Reason.PAYLOAD, str(exc)) from None
    if replay is not None:
        verdict = replay.check(sender, seq, now_ms)
        if verdict is not None:
            raise PacketError(Reason(verdict), f"sender {sender} seq {seq}")
        replay.accept(sender, seq)
    return Packet(packet_mission, sender, seq, report, data[PACKET_SIZE:], envelope)
