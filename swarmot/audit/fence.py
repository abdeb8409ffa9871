"""Every geofence breach of a flight, from its tracks, and what the autopilot did about it (pure).

Tracks are the records `swarmot.audit.separation` reads (simulator ground truth, or a tlog's
`swarmot.runner.tracks`): `t`, `east`, `north`, `up` in the mission's ENU frame and `in_air`;
`mode` (and a tlog's `mode_name`) and the simulator's `fence_breach` flag are used when present.
The fence is the mission's `Geofence` (`swarmot.mission.fence`; any object of its shape).

**A breach** is a maximal stretch of consecutive airborne records (`in_air`) each of which is
outside the fence: horizontally more than `FENCE_TOLERANCE_M` outside the allowed region, more
than that above the ceiling, or more than that below the floor -- the floor only once the drone
has climbed above it since it took off (every take-off starts below a floor). The tolerance
absorbs record rounding (millimetres) and a GPS position's jitter on a vehicle hovering at the
edge, so a drone that only touches the fence line is no breach.

**Times are the records' own** (no interpolation): a breach starts at its first record outside
and ends at the first record after it that is back inside or on the ground (`end_t` None: the
track ended outside), so at 5 Hz truth the edges are late by less than 0.2 s. The farthest
point is the farthest record.

**What the autopilot did**: the mode of the record before the breach and at its start, then
the first record from the breach's start on whose mode differs (`response_mode`, with its delay
after the start; the start's own mode, delay 0, if it differs from the record before's: ArduCopter
switches at once); whether the drone landed after the breach started (its first record on the
ground after it) and how far that was from its launch point (its first record); and whether the
autopilot's own `fence_breach` flag was raised from the breach's start until it landed (None:
the records do not carry the flag).

Records missing `t`, `east`, `north` or `up` (or holding None there) are skipped; records are
taken in time order.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from swarmot.audit.separation import finite_number

FENCE_TOLERANCE_M = 0.5  # this far past the fence line is no breach: record rounding and GPS jitter at the edge

SUMMARY_BREACHES = 3  # breaches the one-line summary spells out (worst first); results.json lists all

Track = Sequence[Mapping[str, Any]]
Tracks = Mapping[int, Track]


class Geofence(Protocol):
    """What the audit asks of a fence: `swarmot.mission.fence.Geofence` has it (the audit is a
    lower floor than the mission model, so it names the shape, not the class)."""

    @property
    def ceiling_m(self) -> float: ...

    @property
    def floor_m(self) -> float | None: ...

    @property
    def derived(self) -> bool: ...

    @property
    def zones(self) -> Sequence[object]: ...

    def outside_many_m(self, east: np.ndarray, north: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class Breach:
    """One drone's stretch outside the fence: from `start_t` to `end_t` (None: never back inside).

    `outside_m` is the farthest it was horizontally outside the allowed region, at (`east`,
    `north`) at time `farthest_t` (the highest or lowest point when it only broke the ceiling or
    the floor); `above_ceiling_m` / `below_floor_m` the most it was past the ceiling / floor (0:
    not). The autopilot's part: `mode_before`, `mode_at_start`, `response_mode` after
    `response_delay_s`, `landed_t` and `landed_from_launch_m` (None: it did not land), and
    `autopilot_flag` (its own fence-breach flag; None: not recorded)."""

    drone: int
    start_t: float
    end_t: float | None
    outside_m: float
    east: float
    north: float
    farthest_t: float
    above_ceiling_m: float = 0.0
    below_floor_m: float = 0.0
    mode_before: str | None = None
    mode_at_start: str | None = None
    response_mode: str | None = None
    response_delay_s: float | None = None
    landed_t: float | None = None
    landed_east: float | None = None
    landed_north: float | None = None
    landed_from_launch_m: float | None = None
    autopilot_flag: bool | None = None

    @property
    def kinds(self) -> tuple[str, ...]:
        """Which limits it broke: "horizontal", "ceiling", "floor"."""
        return tuple(k for k, v in (("horizontal", self.outside_m), ("ceiling", self.above_ceiling_m),
                                    ("floor", self.below_floor_m)) if v > 0)

    @property
    def severity_m(self) -> float:
        """The farthest it was past any limit (horizontal or vertical), for ordering."""
        return max(self.outside_m, self.above_ceiling_m, self.below_floor_m)

    def describe(self) -> str:
        """"drone 3 12.4 m out at t=41.2 s, autopilot RTL after 0.6 s, landed 1.1 m from its launch point"."""
        parts = []
        if self.outside_m > 0:
            parts.append(f"{self.outside_m:.1f} m out")
        if self.above_ceiling_m > 0:
            parts.append(f"{self.above_ceiling_m:.1f} m above the ceiling")
        if self.below_floor_m > 0:
            parts.append(f"{self.below_floor_m:.1f} m below the floor")
        what = f"drone {self.drone} " + " and ".join(parts) + f" at t={self.farthest_t:.1f} s"
        if self.response_mode is not None and self.response_delay_s is not None:
            autopilot = f"autopilot {self.response_mode} after {self.response_delay_s:.1f} s"
        elif self.mode_at_start is not None:
            autopilot = f"autopilot stayed in {self.mode_at_start}"
        else:
            autopilot = "no autopilot mode recorded"
        if self.autopilot_flag is not None:
            autopilot += ", its fence flag " + ("raised" if self.autopilot_flag else "never raised")
        if self.landed_from_launch_m is not None:
            landed = f"landed {self.landed_from_launch_m:.1f} m from its launch point"
        else:
            landed = "did not land" if self.end_t is not None else "track ended outside"
        return f"{what}, {autopilot}, {landed}"

    def as_dict(self) -> dict[str, Any]:
        return {
            "drone": self.drone, "kinds": list(self.kinds),
            "start_t": round(self.start_t, 3), "end_t": _r(self.end_t),
            "duration_s": None if self.end_t is None else round(self.end_t - self.start_t, 3),
            "outside_m": round(self.outside_m, 3), "east": round(self.east, 3), "north": round(self.north, 3),
            "farthest_t": round(self.farthest_t, 3),
            "above_ceiling_m": round(self.above_ceiling_m, 3), "below_floor_m": round(self.below_floor_m, 3),
            "autopilot": {
                "mode_before": self.mode_before, "mode_at_start": self.mode_at_start,
                "response_mode": self.response_mode, "response_delay_s": _r(self.response_delay_s),
                "landed_t": _r(self.landed_t), "landed_east": _r(self.landed_east),
                "landed_north": _r(self.landed_north), "landed_from_launch_m": _r(self.landed_from_launch_m),
                "fence_breach_flag": self.autopilot_flag,
            },
            "summary": self.describe(),
        }


@dataclass(frozen=True)
class FenceVerdict:
    """Whether a flight stayed inside its fence: every breach, worst first."""

    breaches: tuple[Breach, ...] = ()
    derived: bool = False
    zone_count: int = 0

    @property
    def ok(self) -> bool:
        return not self.breaches

    @property
    def count(self) -> int:
        return len(self.breaches)

    @property
    def worst(self) -> Breach | None:
        return self.breaches[0] if self.breaches else None

    @property
    def worst_m(self) -> float:
        return 0.0 if self.worst is None else self.worst.severity_m

    @property
    def drones(self) -> tuple[int, ...]:
        return tuple(sorted({b.drone for b in self.breaches}))

    def reasons(self) -> list[str]:
        """One line when the fence was broken (empty when ok), as results.json's `incomplete_because` says it."""
        if self.worst is None:
            return []
        w = self.worst
        how = f"{w.outside_m:.1f} m outside" if w.outside_m >= max(w.above_ceiling_m, w.below_floor_m) else \
            (f"{w.above_ceiling_m:.1f} m above the ceiling" if w.above_ceiling_m >= w.below_floor_m
             else f"{w.below_floor_m:.1f} m below the floor")
        return [f"fence broken by {_count(self.count, 'breach')} of {_count(len(self.drones), 'drone')} "
                f"(worst: drone {w.drone}, {how} at {w.farthest_t:.1f} s)"]

    def summary(self) -> str:
        """"fence: derived, 1 zone(s), no breach" or "fence: 2 breaches — <each breach>; ..."."""
        if self.ok:
            return f"fence: {'derived' if self.derived else 'given'}, {self.zone_count} zone(s), no breach"
        shown = "; ".join(b.describe() for b in self.breaches[:SUMMARY_BREACHES])
        more = self.count - SUMMARY_BREACHES
        return f"fence: {_count(self.count, 'breach')} — {shown}" + (f"; {more} more" if more > 0 else "")

    def to_dict(self) -> dict[str, Any]:
        return {"ok": self.ok, "breach_count": self.count, "worst_m": round(self.worst_m, 3),
                "drones": list(self.drones), "breaches": [b.as_dict() for b in self.breaches],
                "broken": self.reasons(), "summary": self.summary()}


def _r(value: float | None, digits: int = 3) -> float | None:
    return None if value is None else round(value, digits)


def _count(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else ("es" if word.endswith("ch") else "s"))


def _clean(records: Track) -> list[Mapping[str, Any]]:
    """The records with a numeric t, east, north and up, in time order (stable)."""
    good = [r for r in records if all(finite_number(r.get(k)) is not None for k in ("t", "east", "north", "up"))]
    return sorted(good, key=lambda r: float(r["t"]))


def mode_of(record: Mapping[str, Any]) -> str | None:
    """The record's flight mode as a name: a tlog's decoded `mode_name`, else `mode` (truth's name)."""
    name = record.get("mode_name")
    if name is None:
        name = record.get("mode")
    return None if name is None else str(name)


def _outside(geofence: Geofence, records: Sequence[Mapping[str, Any]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per record: horizontal metres outside, metres above the ceiling, metres below the floor
    (the floor counted only after the drone was above it since its last time on the ground)."""
    east = np.array([float(r["east"]) for r in records])
    north = np.array([float(r["north"]) for r in records])
    up = np.array([float(r["up"]) for r in records])
    horizontal = geofence.outside_many_m(east, north) if len(records) else np.zeros(0)
    above = np.maximum(up - geofence.ceiling_m, 0.0)
    below = np.zeros(len(records))
    if geofence.floor_m is not None:
        climbed = False
        for k, r in enumerate(records):
            if not r.get("in_air"):
                climbed = False
            elif up[k] >= geofence.floor_m:
                climbed = True
            elif climbed:
                below[k] = geofence.floor_m - up[k]
    return horizontal, above, below


def drone_breaches(drone: int, records: Track, geofence: Geofence,
                   tolerance_m: float = FENCE_TOLERANCE_M) -> list[Breach]:
    """One drone's breaches, in time order."""
    recs = _clean(records)
    if not recs:
        return []
    horizontal, above, below = _outside(geofence, recs)
    out_flags = [bool(r.get("in_air")) and max(h, a, b) > tolerance_m
                 for r, h, a, b in zip(recs, horizontal, above, below, strict=True)]
    launch = (float(recs[0]["east"]), float(recs[0]["north"]))
    found = []
    k = 0
    while k < len(recs):
        if not out_flags[k]:
            k += 1
            continue
        start = k
        while k < len(recs) and out_flags[k]:
            k += 1
        found.append(_breach(drone, recs, start, k, horizontal, above, below, launch))
    return found


def _breach(drone: int, recs: Sequence[Mapping[str, Any]], start: int, stop: int, horizontal: np.ndarray,
            above: np.ndarray, below: np.ndarray, launch: tuple[float, float]) -> Breach:
    """The breach of records `start`..`stop - 1` (`stop`: the first record back inside, or the end)."""
    span = slice(start, stop)
    h, a, b = horizontal[span], above[span], below[span]
    if h.max() > 0:
        far = start + int(np.argmax(h))
    else:
        far = start + int(np.argmax(np.maximum(a, b)))
    t0 = float(recs[start]["t"])
    # The lead-in: records already past the fence, but within the tolerance. An autopilot judges
    # the line itself (ArduCopter switches to RTL at once), so its answer may come there, a
    # sample before the audit's breach starts: `mode_before` is the mode before the lead-in.
    lead = start
    while lead > 0 and recs[lead - 1].get("in_air") and max(horizontal[lead - 1], above[lead - 1],
                                                             below[lead - 1]) > 0.0:
        lead -= 1
    at_start = mode_of(recs[start])
    before = mode_of(recs[lead - 1]) if lead > 0 else None
    switched = next((r for r in recs[lead:start + 1] if mode_of(r) != before), None) if before is not None else None
    if switched is not None:  # it switched on the line or on the breach's first record
        response: Mapping[str, Any] | None = switched
    else:
        response = next((r for r in recs[start:] if mode_of(r) != at_start), None)
    landing = next((r for r in recs[start:] if not r.get("in_air")), None)
    flags_until = recs.index(landing) if landing is not None else len(recs)
    flags = [r["fence_breach"] for r in recs[start:max(flags_until, stop)] if "fence_breach" in r]
    return Breach(
        drone=drone, start_t=t0, end_t=float(recs[stop]["t"]) if stop < len(recs) else None,
        outside_m=float(h.max()), east=float(recs[far]["east"]), north=float(recs[far]["north"]),
        farthest_t=float(recs[far]["t"]), above_ceiling_m=float(a.max()), below_floor_m=float(b.max()),
        mode_before=before, mode_at_start=at_start,
        response_mode=None if response is None else mode_of(response),
        response_delay_s=None if response is None else max(0.0, float(response["t"]) - t0),
        landed_t=None if landing is None else float(landing["t"]),
        landed_east=None if landing is None else float(landing["east"]),
        landed_north=None if landing is None else float(landing["north"]),
        landed_from_launch_m=None if landing is None else
        math.dist((float(landing["east"]), float(landing["north"])), launch),
        autopilot_flag=any(bool(f) for f in flags) if flags else None,
    )


def fence_breaches(tracks: Tracks, geofence: Geofence, tolerance_m: float = FENCE_TOLERANCE_M) -> list[Breach]:
    """Every drone's breaches, worst (farthest past any limit) first, then by time and drone."""
    found = [b for drone in sorted(tracks) for b in drone_breaches(int(drone), tracks[drone], geofence, tolerance_m)]
    return sorted(found, key=lambda b: (-b.severity_m, b.start_t, b.drone))


def fence_verdict(tracks: Tracks, geofence: Geofence, tolerance_m: float = FENCE_TOLERANCE_M) -> FenceVerdict:
    """The breaches with what the summary says about the fence (derived or given, how many zones)."""
    return FenceVerdict(tuple(fence_breaches(tracks, geofence, tolerance_m)), geofence.derived, len(geofence.zones))


__all__ = ["FENCE_TOLERANCE_M", "Breach", "FenceVerdict", "drone_breaches", "fence_breaches", "fence_verdict",
           "mode_of"]
