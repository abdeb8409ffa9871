"""How far a drone's status version can really have counted: the bound that keeps one forged
packet from using up a drone's versions (issue #23, item 3).

A status version is a drone's own counter, bumped once per status it issues (JOIN, HEADING,
DROPOUT, a refutation): about two per waypoint, a few more when reservations are lost and
re-planned. It is capped at `reports.VERSION_MAX` (2**24 - 1) so that `version + 1` always
encodes; without a further bound a key holder's single `Dropout(d, VERSION_MAX, SILENT)` left
drone d no version to refute with, and d went home (exit 6).

The bound is time, like sequence numbers (README, "Time-stamped sequences"): since its flight
started, no real drone can have issued more than

    limit(now) = VERSION_ALLOWANCE + VERSION_RATE_PER_S * (now - flight start + clock skew)

statuses (seconds; the flight starts when its id was made, `flight.flight_started_ms`). A
receiver refuses a status (or a heartbeat claiming a version) above the limit on its own clock
as "jump" (`packet.Reason.JUMP`). The rule needs nothing but the flight id and a clock, so it
holds the same for a node that has heard everything, one restarted from its journal and a fresh
one joining late with no journal (which must, and does, accept a real drone's legitimately high
version learnt by anti-entropy), and across partitions (nothing is remembered between packets).
The clock skew (the companions' 120 s) is added so that a receiver whose clock runs behind the
sender's still accepts everything the sender could really have counted.

What a key holder can still do: push a drone to today's limit, which is 19 days of counting
short of the cap. The victim then issues limit + 1, + 2, ... which a receiver accepts as soon as
its own limit has grown past them, 1/VERSION_RATE_PER_S s a version (plus how far its clock runs
behind the victim's); the node's report repeats and anti-entropy deliver them then. So a forged
jump delays a victim's next status by a fraction of a second at NTP clock agreement, and cannot
ground it unless a flight id is used for more than 19 days.
"""

from __future__ import annotations

from .reports import VERSION_MAX

# A real drone issues about two statuses per waypoint (seconds to fly each) and at most one
# refutation per silence timeout; 10 a second sustained over a whole flight is far above that.
VERSION_RATE_PER_S = 10
# What any drone may have counted at the very start: re-plans at launch, a burst of lost
# reservations. Also covers a flight id made by a laptop whose clock runs a little ahead.
VERSION_ALLOWANCE = 1_000


def version_limit(now_ms: int, flight_start_ms: int, skew_ms: int = 0) -> int:
    """The highest status version any drone can really have issued by `now_ms` (capped)."""
    elapsed_s = max(now_ms - flight_start_ms + skew_ms, 0) // 1000
    return min(VERSION_ALLOWANCE + VERSION_RATE_PER_S * elapsed_s, VERSION_MAX)


def days_to_cap() -> float:
    """How long a flight id can be flown before a forged jump could reach `VERSION_MAX`."""
    return (VERSION_MAX - VERSION_ALLOWANCE) / VERSION_RATE_PER_S / 86_400
