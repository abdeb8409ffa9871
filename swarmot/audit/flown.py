"""Was a reported visit flown? (pure: reports and tracks in, a verdict out)

An ARRIVED report is a claim, and anyone holding the flight key can sign one: an insider's
forged `Arrived(3, 10)` is as genuine on the wire as drone 3's own. The evidence of a visit is
therefore the visiting drone's *own track* (simulator ground truth, or its tlog): a visit counts
only when that track came within the mission's acceptance radius of the waypoint.

The rule, for a report "drone D reached waypoint W at time t" (t on the track's clock):

* **where**: some record of D's track lies within `radius_m` + `HOVER_SLACK_M` of W
  *horizontally* (the slack is the hover audit's: the autopilot's own acceptance test and the
  track's sampling disagree by a few decimetres). Altitude is not checked: drones fly in
  separation layers at different heights, and a waypoint is a point on the ground to survey;
* **in the air**: the record is airborne (`in_air`): a drone standing on its launch slot under a
  waypoint has not surveyed it;
* **when**: at or before the report, `t_rec <= t + slack_s`. The slack (`REPORT_SLACK_S`, 2 s)
  covers the track's sampling period (truth 5 Hz, a tlog's positions 1-4 Hz) and the runner's
  two clocks (the listener's receive time against the simulator's "ready" time). A report
  whose time is unknown (`t` None) is checked for where only.

A drone with **no track at all** (no truth file, no tlog, an empty one) is not trusted and not
silently refused either: its reports are listed as unverified with `why = "no track"`, and a
run with any of them is not complete (the evidence cannot back its claim). A report for a
waypoint the mission does not have is `why = "unknown waypoint"`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from swarmot.audit.hovers import HOVER_SLACK_M

REPORT_SLACK_S = 2.0

NOT_FLOWN = "not flown"
NO_TRACK = "no track"
UNKNOWN_WAYPOINT = "unknown waypoint"


@dataclass(frozen=True)
class Claim:
    """A report: `drone` says it reached `waypoint` at `t` (track clock; None: unknown)."""

    drone: int
    waypoint: int
    t: float | None


@dataclass(frozen=True)
class Unflown:
    """A claim the evidence does not back, and why (`NOT_FLOWN`, `NO_TRACK`, `UNKNOWN_WAYPOINT`)."""

    claim: Claim
    why: str
    closest_m: float | None = None  # the track's closest airborne approach up to the report


@dataclass(frozen=True)
class FlownVerdict:
    flown: tuple[Claim, ...] = ()
    unflown: tuple[Unflown, ...] = field(default_factory=tuple)

    @property
    def ok(self) -> bool:
        return not self.unflown

    def reasons(self) -> list[str]:
        """One line for a result's `incomplete_because` per kind of unbacked claim."""
        out = []
        for why in (NOT_FLOWN, NO_TRACK, UNKNOWN_WAYPOINT):
            these = [u.claim for u in self.unflown if u.why == why]
            if these:
                listed = ", ".join(f"WP{c.waypoint} by drone {c.drone}" for c in these)
                out.append(f"reported, {why}: {listed}")
        return out


def _sample(rec: Mapping[str, Any]) -> tuple[float, float, float] | None:
    try:
        t, e, n = float(rec["t"]), float(rec["east"]), float(rec["north"])
    except (KeyError, TypeError, ValueError):
        return None
    if not (math.isfinite(t) and math.isfinite(e) and math.isfinite(n)):
        return None
    return t, e, n


def closest_approach_m(track: Iterable[Mapping[str, Any]], point: tuple[float, float],
                       until: float | None) -> float | None:
    """The closest horizontal distance of the airborne track to `point` at or before `until`
    (None: no airborne record by then)."""
    best: float | None = None
    for rec in track:
        s = _sample(rec)
        if s is None or not rec.get("in_air"):
            continue
        t, e, n = s
        if until is not None and t > until:
            continue  # (not `break`: nothing here relies on the records being in time order)
        d = math.hypot(e - point[0], n - point[1])
        if best is None or d < best:
            best = d
    return best


def flown_verdict(claims: Iterable[Claim], tracks: Mapping[int, Sequence[Mapping[str, Any]]],
                  waypoints: Mapping[int, tuple[float, float]], *, radius_m: float,
                  slack_s: float = REPORT_SLACK_S) -> FlownVerdict:
    """Split `claims` into those the drones' own tracks back and those they do not."""
    flown: list[Claim] = []
    unflown: list[Unflown] = []
    for c in claims:
        point = waypoints.get(c.waypoint)
        track = tracks.get(c.drone) or ()
        if point is None:
            unflown.append(Unflown(c, UNKNOWN_WAYPOINT))
            continue
        if not track:
            unflown.append(Unflown(c, NO_TRACK))
            continue
        closest = closest_approach_m(track, point, None if c.t is None else c.t + slack_s)
        if closest is not None and closest <= radius_m + HOVER_SLACK_M:
            flown.append(c)
        else:
            unflown.append(Unflown(c, NOT_FLOWN, None if closest is None else round(closest, 1)))
    return FlownVerdict(tuple(flown), tuple(unflown))
