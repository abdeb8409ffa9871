"""Flight identity: every packet is bound to one flight, so no capture of another flight applies.

The replay guard (`replay.py`) only knows the flight it is running in: a datagram captured
during an earlier flight of the same mission, with the same key, is a genuine, correctly signed
packet whose sequence numbers this flight's guards have never seen. Mission ids cannot tell the
flights apart (they are chosen by people, and every imported mission gets id 1). So each flight
gets a 128-bit *flight id* (its launch time and 80 random bits), chosen once at launch and
handed to every drone of that flight (`swarmot companion --flight HEX`; `swarmot run` makes a
fresh one per flight), and every packet of the flight is signed with a per-flight key derived
from the mission key:

    flight_key = HMAC-SHA256(mission_key, b"swarmot-flight-v1" || mission_id (u32) || flight_id)

The 38-byte wire format does not change: a packet from any other flight (or any other mission
with the same key) simply fails the tag check and is counted with reason "tag". Two ids share
their 80 random bits with probability 2**-40 after 2**20 flights, and then only matter if they
were also made in the same millisecond.

Why the mission id is mixed in as well: the header already carries it under the tag, so it adds
nothing while flight ids are fresh; but a flight id reused by mistake (the same `--flight` text
pasted into the launch scripts of two swarms that share a key) still yields two different keys,
so the two swarms cannot even be made to cross-talk by accident. The mission *file* is not mixed
in: its hash is checked where a mismatch can be explained to a person (the journal's boot record,
`companion/journal.py`), whereas a key derived from it would turn a drone with a stale copy of the
mission into a silent one that every peer rejects as "tag".

A flight id carries when it was made (issue #23, item 4): its first 6 bytes are the maker's
clock in milliseconds (big-endian, until the year 10889), the other 10 are random (80 bits: two
ids made in the same millisecond collide with probability 2**-80). What that buys:

* a companion with no journal of this flight refuses to *start* with an id made more than
  `LAUNCH_WINDOW_S` ago or more than the clock skew ahead (`launch_problem`), so a flight id
  cannot be reused for a later flight by mistake: the capture of one flight applied into a
  fresh node of the "next" flight with the same id (18 reports of a 5 s old capture did) is
  refused at the command line, before anything listens. A companion restarted with its
  journal of this flight rejoins whatever the id's age.
* every node knows when its flight started, on the same clock that stamps sequence numbers,
  so packets stamped before it are "stale" and status versions can be bounded by time
  (`versions.py`: no single packet can use up a drone's versions).

No I/O: `secrets` for randomness, `hmac` for the derivation; `new_flight_id` reads the clock
unless given the time, everything else is passed it.
"""

from __future__ import annotations

import datetime
import hashlib
import hmac
import secrets
import struct
import time

from swarmot.errors import FlightIdError

FLIGHT_ID_BYTES = 16
STAMP_BYTES = 6  # the maker's clock, ms, big-endian
# How long after its id was made a flight may still be started by a companion with no journal of
# it: a field team makes one id and starts its companions by hand, minutes apart; a companion
# replaced later in the day starts with a new flight (or its journal).
LAUNCH_WINDOW_S = 3600.0
DOMAIN = b"swarmot-flight-v1"
HOW_TO_GET_ONE = "`swarmot flight-id` prints a fresh one"


def new_flight_id(now_ms: int | None = None) -> bytes:
    """16 bytes: when it was made (ms, 6 bytes) and 80 random bits nobody can predict."""
    stamp = int(time.time() * 1000) if now_ms is None else int(now_ms)
    if not 0 <= stamp < 1 << (8 * STAMP_BYTES):
        raise FlightIdError(f"cannot stamp a flight id with time {stamp} ms")
    return stamp.to_bytes(STAMP_BYTES, "big") + secrets.token_bytes(FLIGHT_ID_BYTES - STAMP_BYTES)


def flight_started_ms(flight_id: bytes) -> int:
    """When the flight id was made, in ms of its maker's clock: the flight's start."""
    if len(flight_id) != FLIGHT_ID_BYTES:
        raise FlightIdError(f"a flight id is {FLIGHT_ID_BYTES} bytes, got {len(flight_id)}")
    return int.from_bytes(flight_id[:STAMP_BYTES], "big")


def launch_problem(flight_id: bytes, now_ms: int, *, skew_s: float,
                   window_s: float = LAUNCH_WINDOW_S) -> str | None:
    """Why a companion with no journal of this flight must not start it now, or None.

    An id made more than `window_s` ago is an old flight's (reusing it would let that flight's
    captures apply); one made more than `skew_s` ahead of our clock is not from a clock we
    agree with (or not made by `swarmot flight-id` at all).
    """
    started = flight_started_ms(flight_id)
    age_s = (now_ms - started) / 1000
    made = _utc(started)
    if age_s > window_s:
        return (f"flight {flight_id.hex()[:8]} was made {_ago(age_s)} ago ({made}); a companion with no log of it "
                f"starts a flight only within {_ago(window_s)} of its id being made, so that no flight id is "
                f"flown twice. Start a new flight ({HOW_TO_GET_ONE}), or restart this drone with its --log")
    if -age_s > skew_s:
        return (f"flight {flight_id.hex()[:8]} was made {_ago(-age_s)} in the future ({made}): this clock and the "
                f"one that made it disagree by more than {skew_s:g} s, or the id was not made by `swarmot "
                f"flight-id` ({HOW_TO_GET_ONE})")
    return None


def _ago(seconds: float) -> str:
    if seconds >= 2 * 86_400:
        return f"{seconds / 86_400:.0f} days"
    if seconds >= 2 * 3600:
        return f"{seconds / 3600:.0f} h"
    if seconds >= 120:
        return f"{seconds / 60:.0f} min"
    return f"{seconds:.0f} s"


def _utc(ms: int) -> str:
    try:
        return datetime.datetime.fromtimestamp(ms / 1000, datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    except (OverflowError, OSError, ValueError):
        return f"{ms} ms after 1970"


def format_flight_id(flight_id: bytes) -> str:
    """32 lowercase hex digits, as `--flight` takes it."""
    if len(flight_id) != FLIGHT_ID_BYTES:
        raise FlightIdError(f"a flight id is {FLIGHT_ID_BYTES} bytes, got {len(flight_id)}")
    return flight_id.hex()


def parse_flight_id(text: str) -> bytes:
    """The flight id written as 32 hex digits (surrounding space ignored, any case)."""
    stripped = text.strip()
    digits = FLIGHT_ID_BYTES * 2
    if len(stripped) != digits or not all(c in "0123456789abcdefABCDEF" for c in stripped):
        shown = stripped if len(stripped) <= 40 else stripped[:37] + "..."
        raise FlightIdError(f"a flight id is {digits} hexadecimal digits, got {shown!r} ({HOW_TO_GET_ONE})")
    return bytes.fromhex(stripped)


def flight_key(mission_key: bytes, flight_id: bytes, *, mission_id: int) -> bytes:
    """The key that signs and verifies every packet of this flight (32 bytes)."""
    if len(flight_id) != FLIGHT_ID_BYTES:
        raise FlightIdError(f"a flight id is {FLIGHT_ID_BYTES} bytes, got {len(flight_id)}")
    if not 0 <= mission_id <= 0xFFFFFFFF:
        raise ValueError(f"mission id {mission_id} does not fit the packet's u32 field")
    message = DOMAIN + struct.pack("!I", mission_id) + flight_id
    return hmac.digest(mission_key, message, hashlib.sha256)
