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

    A visit is a maximal run of samples in the air within `radius_m` (+ slack) of one waypoint
    horizontally, lasting at least `min_s`, during which the vehicle came (nearly) to a stop
    (speed between two samples at most `HOVER_SPEED_M_S`). Flying over a waypoint at cruise
    speed is not a visit, and neither is climbing or descending over it (a launch slot under a
    waypoint): samples moving vertically faster than `HOVER_CLIMB_M_S` break a run. Nor is
    hovering over the vehicle's own take-off point (its first sample): that is a drone holding
    in its launch column, waiting to climb on or to land, not surveying what lies there. Nor is
    turning back inside the radius (a battery failure on the way in): its speed passes through
    zero for an instant, so the stop must last: at least `STOPPED_FRACTION` of `min_s` summed
    over the sample intervals flown at hover speed.
    """
    out: list[tuple[int, float, float]] = []
    run: list[Any] | None = None  # [waypoint, t_start, t_end, seconds at hover speed]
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
                climb = abs(u - prev[3]) / (t - prev[0])
        prev = (t, e, n, u)
        if start is None:
            start = (e, n)
        at = None
        over_start = math.hypot(e - start[0], n - start[1]) <= radius_m + HOVER_SLACK_M
        if rec.get("in_air") and climb <= HOVER_CLIMB_M_S and not over_start:
            at = next((w for w, (we, wn) in waypoints.items()
                       if math.hypot(e - we, n - wn) <= radius_m + HOVER_SLACK_M), None)
        if run is not None and at == run[0]:
            run[2] = t
            run[3] += interval if speed <= HOVER_SPEED_M_S else 0.0
            continue
        close()
        run = [at, t, t, 0.0] if at is not None else None
    close()
    return out


def _up(rec: Mapping[str, Any]) -> float | None:
    try:
        return float(rec["up"])
    except (KeyError, TypeError, ValueError):
        return None
