"""Per-drone Ed25519 signatures (a mission option): a captured drone can lie only about itself.

The flight HMAC (`packet.py`) authenticates *the swarm*: whoever holds the mission key and the
flight id can sign anything as anyone. With `[signatures]` in the mission every drone also holds
a private key of its own and every drone knows every drone's public key, so a receiver can tell
*who* vouches for what. Two kinds of signature, both over `context` (mission id and flight id,
so none can be replayed into another mission or flight):

* **fact signatures** (ARRIVED, HEADING, JOIN, and DROPOUT but for SILENT verdicts) are made by
  the fact's origin, the drone the fact is about, over what the fact *is*: kind and the three
  integers. Not over the envelope (sender, sequence), so a fact relayed by anyone -- an answer
  to a WANT, an orphan push -- still carries its origin's signature and verifies at any node.
* **sender signatures** (HEARTBEAT, WANT, POSITION, and SILENT verdicts) are made by the
  packet's sender over the whole 30-byte header and payload: these are never relayed, and
  binding the sequence number means nobody can speak for a drone's liveness or take its
  sequence numbers.

Pure: keys are objects here, computation only; files are read in `keys.py`.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass, field

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey as Ed25519PrivateKey  # re-exported
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey

from .packet import Packet
from .reports import Arrived, DropCause, Dropout, Heading, Join, Kind, Report

SIGNATURE_SIZE = 64
PUBLIC_KEY_SIZE = 32
PRIVATE_KEY_SIZE = 32  # the raw Ed25519 seed
CONTEXT_LABEL = b"swarmot-sig-v1"
_FACT = struct.Struct("!Biii")


def is_fact_signed(kind: int, payload: tuple[int, int, int]) -> bool:
    """True if a packet of `kind` carries its origin's fact signature (relayable); False if its
    sender signs it (heartbeats, WANT, POSITION, and a peer's SILENT verdict: not relayable)."""
    if kind in (Kind.ARRIVED, Kind.HEADING, Kind.JOIN):
        return True
    return kind == Kind.DROPOUT and payload[2] != DropCause.SILENT


def is_verdict(report: Report) -> bool:
    """A peer's SILENT verdict about a drone: the one fact about a drone it did not issue."""
    return isinstance(report, Dropout) and report.cause == DropCause.SILENT


def flight_context(mission_id: int, flight_id: bytes) -> bytes:
    """What every signature of one flight is bound to."""
    return CONTEXT_LABEL + struct.pack("!I", mission_id & 0xFFFFFFFF) + bytes(flight_id)


def private_key_from_bytes(raw: bytes) -> Ed25519PrivateKey:
    if len(raw) != PRIVATE_KEY_SIZE:
        raise ValueError(f"an Ed25519 private key is {PRIVATE_KEY_SIZE} bytes, got {len(raw)}")
    return Ed25519PrivateKey.from_private_bytes(raw)


def public_key_from_bytes(raw: bytes) -> Ed25519PublicKey:
    if len(raw) != PUBLIC_KEY_SIZE:
        raise ValueError(f"an Ed25519 public key is {PUBLIC_KEY_SIZE} bytes, got {len(raw)}")
    return Ed25519PublicKey.from_public_bytes(raw)


def public_bytes(key: Ed25519PrivateKey | Ed25519PublicKey) -> bytes:
    """The raw 32-byte public key (of a private key: its public half)."""
    public = key.public_key() if isinstance(key, Ed25519PrivateKey) else key
    return public.public_bytes_raw()


def new_private_key() -> Ed25519PrivateKey:
    return Ed25519PrivateKey.generate()


@dataclass
class Signatures:
    """One flight's signing context: every drone's public key and, on a drone, its own private key.

    `public_keys` maps drone id -> raw 32-byte public key (the mission's table); `private_key`
    is None for a listener that only verifies (the runner's observer).
    """

    context: bytes
    public_keys: Mapping[int, bytes]
    private_key: Ed25519PrivateKey | None = None
    _verifiers: dict[int, Ed25519PublicKey] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self._verifiers = {d: public_key_from_bytes(k) for d, k in self.public_keys.items()}

    @classmethod
    def for_flight(cls, mission_id: int, flight_id: bytes, public_keys: Mapping[int, bytes],
                   private_key: Ed25519PrivateKey | None = None) -> Signatures:
        return cls(flight_context(mission_id, flight_id), dict(public_keys), private_key)

    def holds_key_of(self, drone: int) -> bool:
        """True if our private key is `drone`'s (the mission's public key for it matches)."""
        return self.private_key is not None and self.public_keys.get(drone) == public_bytes(self.private_key)

    def message(self, kind: int, payload: tuple[int, int, int], envelope: bytes | None) -> bytes:
        """What is signed: the fact alone, or the sender's whole header and payload."""
        if envelope is not None:
            return self.context + b"\x00" + envelope
        return self.context + b"\x01" + _FACT.pack(kind, *payload)

    def sign(self, kind: int, payload: tuple[int, int, int], envelope: bytes | None = None) -> bytes:
        if self.private_key is None:
            raise ValueError("no private key: this node can verify but not sign")
        return self.private_key.sign(self.message(kind, payload, envelope))

    def verify(self, signer: int, signature: bytes, kind: int, payload: tuple[int, int, int],
               envelope: bytes | None = None) -> bool:
        """True if `signer`'s key made `signature` (False for a drone without a key)."""
        verifier = self._verifiers.get(signer)
        if verifier is None or len(signature) != SIGNATURE_SIZE:
            return False
        try:
            verifier.verify(signature, self.message(kind, payload, envelope))
        except InvalidSignature:
            return False
        return True


def verify_packet(signatures: Signatures, packet: Packet) -> bool:
    """The one signature check of the receive path (node and listener): a fact must be signed by
    its origin, anything else by its sender (over the envelope)."""
    report = packet.report
    payload = report.payload()
    if is_fact_signed(report.kind, payload):
        return signatures.verify(getattr(report, "drone", packet.sender), packet.signature, report.kind, payload)
    return signatures.verify(packet.sender, packet.signature, report.kind, payload, packet.envelope)


class FactSignatures:
    """The origin's signature of each fact a node holds, kept next to `MissionState` so the node
    can relay any fact with its proof. One entry per drone status and per (drone, waypoint)
    arrival, replaced when the state's fact is: bounded by the state's own size."""

    def __init__(self) -> None:
        self._status: dict[int, tuple[Report, bytes]] = {}
        self._arrivals: dict[tuple[int, int], tuple[Report, bytes]] = {}

    def keep(self, report: Report, signature: bytes) -> None:
        if isinstance(report, Arrived):
            self._arrivals[(report.drone, report.waypoint)] = (report, signature)
        elif isinstance(report, (Join, Heading, Dropout)):
            self._status[report.drone] = (report, signature)

    def get(self, report: Report) -> bytes | None:
        """The signature of exactly `report`, if we have it."""
        if isinstance(report, Arrived):
            entry = self._arrivals.get((report.drone, report.waypoint))
        elif isinstance(report, (Join, Heading, Dropout)):
            entry = self._status.get(report.drone)
        else:
            return None
        return entry[1] if entry is not None and entry[0] == report else None

    def status_of(self, drone: int) -> tuple[Report, bytes] | None:
        """`drone`'s latest signed status we heard (a SILENT verdict about it supersedes it in the
        state, but a node that never heard the drone needs it to judge the verdict)."""
        return self._status.get(drone)

    def __len__(self) -> int:
        return len(self._status) + len(self._arrivals)
