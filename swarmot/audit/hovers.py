"""Visits from ground truth: when a vehicle really stopped at a waypoint."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

HOVER_SPEED_M_S = 1.0
HOVER_CLIMB_M_S = 0.3  # a vehicle climbing or descending in place (take-off, landing) is not dwelling
HOVER_SLACK_M = 0.5
DWELL_FRACTION = 0.8  # a stop this much of the mission's dwell or longer is a visit
STOPPED_FRACTION = 0.5  # of that time, at least this much spent at hover speed (samples' intervals)


def min_visit_s(dwell_s: float) -> float:
    """How long a stop at a waypoint must last to count as a visit (a dwell, not a pause)."""
    return DWELL_FRACTION * dwell_s


def hover_visits(truth: Iterable[Mapping[str, Any]], waypoints: Mapping[int, tuple[float, float]], *,
                 radius_m: float, min_s: float) -> list[tuple[int, float, float]]:
    """(waypoint, t_start, t_end) for each time the vehicle stopped at a waypoint.

    A visit is a maximal stay in the air within `radius_m` (+ slack) of one waypoint
    horizontally, lasting at least `min_s` between its first and last level sample, during
    which the vehicle really stopped: at least `STOPPED_FRACTION` of `min_s`, summed over the
    sample intervals flown level at hover speed (`HOVER_SPEED_M_S`, `HOVER_CLIMB_M_S`). So:
    - flying over a waypoint at cruise speed is no visit, nor is turning back inside its radius
      (a battery failure on the way in: the speed passes through zero for an instant);
    - climbing or descending over it (a launch slot under a waypoint) opens no visit: a stay
      opens on a level sample only. Moving vertically in place during a stay (a manoeuvre begun
      and given up) neither ends it nor counts as stopped time: one stay of 33 s with a 2 s dip
      was two visits (swarm50, a loaded host);
    - hovering over the vehicle's own take-off point (its first sample) is a drone holding in its
      launch column, waiting to climb on or to land, not surveying what lies there.
    """
    out: list[tuple[int, float, float]] = []
    run: list[Any] | None = None  # [waypoint, first level t, last level t, seconds stopped level]
    prev = None
    start: tuple[float, float] | None = None

    def close() -> None:
        if run is not None and run[2] - run[1] >= min_s and run[3] >= STOPPED_FRACTION * min_s:
            out.append((run[0], run[1], run[2]))

    for rec in truth:
        try:
            t, e, n = float(rec["t"]), float(rec["east"]), float(rec["north"])
        except (KeyError, TypeError, ValueError):
            continue
        u = _up(rec)
        speed, climb, interval = math.inf, 0.0, 0.0
        if prev is not None and t > prev[0]:
            interval = t - prev[0]
            speed = math.hypot(e - prev[1], n - prev[2]) / interval
            if u is not None and prev[3] is not None:
                climb = abs(u - prev[3]) / interval
        prev = (t, e, n, u)
        if start is None:
            start = (e, n)
        at = None
        over_start = math.hypot(e - start[0], n - start[1]) <= radius_m + HOVER_SLACK_M
        if rec.get("in_air") and not over_start:
            at = next((w for w, (we, wn) in waypoints.items()
                       if math.hypot(e - we, n - wn) <= radius_m + HOVER_SLACK_M), None)
        level = climb <= HOVER_CLIMB_M_S
        if run is not None and at == run[0]:
            if level:
                run[2] = t
                run[3] += interval if speed <= HOVER_SPEED_M_S else 0.0
            continue
        close()
        run = [at, t, t, 0.0] if at is not None and level else None
    close()
    return out


def _up(rec: Mapping[str, Any]) -> float | None:
    try:
        return float(rec["up"])
    except (KeyError, TypeError, ValueError):
        return None
