"""The companion log's schema: the record kinds a companion writes, and the one reader of its
ARRIVED reports (pure: records in, facts out).

A log is one JSON object per line (`journal.Journal` writes it): `{"t": unix seconds, "kind":
KIND, ...}`. A report the companion sent or applied is `{"kind": "report_sent" |
"report_received", "report": NAME, ...fields}` with NAME the report's class name in
`swarmot.swarm.reports` ("Arrived", "Heading", "Dropout", "Join") and its fields by name; an
arrival is `{"kind": "report_sent", "report": "Arrived", "drone": D, "waypoint": W,
"reading": RAW, "sequence": S}`, RAW being the report's third integer as on the wire (the
reading in fixed point, x1000; INT32_MIN for "no reading").

The journal's recovery takes its kinds from here; the runner's results, the drill's checker
and triggers, the in-memory fleet and the benchmarks read arrivals through `arrivals` /
`first_arrivals`, so they agree on what one is: names match exactly (a companion writes
nothing else), and a record whose content no companion writes (a time that is not a finite
number, a waypoint that is not an integer) is skipped. (`swarmot.audit`, a floor below the
companion, takes records in and never reads the log's schema from here.)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from swarmot.log_kinds import LogKind
from swarmot.swarm.reports import NO_READING, READING_SCALE, DropCause
from swarmot.swarm.state import NO_WAYPOINT, MissionState, StatusKind

# The "report" field of an arrival record: the report's class name.
ARRIVED = "Arrived"


@dataclass(frozen=True)
class Arrival:
    """One ARRIVED report a companion sent: `drone` reached `waypoint` at unix time `t`."""

    drone: int
    waypoint: int
    t: float
    raw_reading: int | None  # the report's third integer (None: the record has none)
    sequence: int | None = None

    @property
    def reading(self) -> float | None:
        """The sensor value (None: no reading, or none in the record)."""
        if self.raw_reading is None or self.raw_reading == NO_READING:
            return None
        return self.raw_reading / READING_SCALE


def is_own_arrival(record: Mapping[str, Any]) -> bool:
    """True for the record of an ARRIVED report the companion itself sent."""
    return record.get("kind") == LogKind.REPORT_SENT and record.get("report") == ARRIVED


def arrivals(records: Iterable[Mapping[str, Any]], drone: int | None = None) -> list[Arrival]:
    """The ARRIVED reports a companion sent, in log order.

    With `drone`, only that drone's (a record without a "drone" field is taken as its). A line
    written twice (same drone, waypoint and sequence number) is one report; the same waypoint
    reported again under another sequence number is another one.
    """
    out: list[Arrival] = []
    seen: set[tuple[int, int, int | None]] = set()
    for record in records:
        if not is_own_arrival(record):
            continue
        t = _finite(record.get("t"))
        waypoint = _int(record.get("waypoint"))
        sender = _int(record.get("drone", drone))
        if t is None or waypoint is None or sender is None or (drone is not None and sender != drone):
            continue
        sequence = _int(record.get("sequence"))
        key = (sender, waypoint, sequence)
        if key in seen:
            continue
        seen.add(key)
        out.append(Arrival(sender, waypoint, t, _int(record.get("reading")), sequence))
    return out


def first_arrivals(records: Iterable[Mapping[str, Any]], drone: int) -> list[Arrival]:
    """`drone`'s first ARRIVED per waypoint, in log order (what it visited, once each)."""
    out: list[Arrival] = []
    seen: set[int] = set()
    for a in arrivals(records, drone):
        if a.waypoint not in seen:
            seen.add(a.waypoint)
            out.append(a)
    return out


def arrivals_from_logs(logs: Mapping[int, Iterable[Mapping[str, Any]]]) -> list[tuple[int, int, float]]:
    """(drone, waypoint, t) of each drone's first ARRIVED per waypoint, over several logs."""
    return [(drone, a.waypoint, a.t) for drone, records in logs.items() for a in first_arrivals(records, drone)]


def final_state_fields(state: MissionState) -> dict[str, Any]:
    """The replicated state as the `final_state` record holds it: plain JSON a tool reads.

    `arrivals`: waypoint -> drone -> the raw reading as on the wire (x1000), `null` for none
    (not the wire's INT32_MIN sentinel); `members`: drone -> `{"version", "status" ("joined",
    "heading", "dropped"), "waypoint" (null unless heading), "cause" (a `DropCause` name, null
    unless dropped)}`. Keys are strings (JSON objects).
    """
    return {
        "visited": sorted(state.visited()),
        "arrivals": {str(w): {str(d): None if raw == NO_READING else raw for d, raw in by.items()}
                     for w, by in state.arrivals().items()},
        "members": {str(d): {"version": s.version, "status": s.kind.name.lower(),
                             "waypoint": None if s.waypoint == NO_WAYPOINT else s.waypoint,
                             "cause": _cause_name(s.cause) if s.kind is StatusKind.DROPPED else None}
                    for d, s in state.members().items()},
    }


def _cause_name(cause: int) -> str:
    try:
        return DropCause(cause).name
    except ValueError:
        return str(cause)


def reported_arrivals(logs: Mapping[int, Iterable[Mapping[str, Any]]]) -> dict[tuple[int, int], float]:
    """(drone, waypoint) -> the earliest time any companion logged that ARRIVED, sent as its own
    or received from a peer: what the swarm came to believe, a key holder's forgeries included
    (`swarmot.audit.flown` then asks each reporter's track)."""
    out: dict[tuple[int, int], float] = {}
    for drone, records in logs.items():
        for record in records:
            if record.get("report") != ARRIVED or record.get("kind") not in (LogKind.REPORT_SENT,
                                                                             LogKind.REPORT_RECEIVED):
                continue
            t, waypoint = _finite(record.get("t")), _int(record.get("waypoint"))
            reporter = _int(record.get("drone", drone))
            if t is None or waypoint is None or reporter is None:
                continue
            key = (reporter, waypoint)
            out[key] = min(out.get(key, t), t)
    return out


def _int(value: Any) -> int | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return None


def _finite(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        value = float(value)
    except OverflowError:  # an int too large for a float
        return None
    return value if math.isfinite(value) else None
