"""Geometry of a vehicle's true track (pure): take-off, touch-down, arrivals, path lengths.

Truth records are the simulator's (`sitl.truth`) or a tlog's (`swarmot.runner.tracks`): dicts
with `t`, `east`, `north` (metres from home) and `in_air`. The runner's Table I measures its
distances with these; `hovers` decides which stops were visits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any


def takeoff_t(truth: Sequence[Mapping[str, Any]]) -> float | None:
    """Truth time of the first record in the air (None if the drone never flew)."""
    for r in truth:
        if r.get("in_air"):
            return float(r["t"])
    return None


def touchdown_t(truth: Sequence[Mapping[str, Any]]) -> float | None:
    """Truth time of the first record on the ground after the last one in the air.

    None if the drone never flew or was still in the air at the end of the record.
    """
    last_air = None
    for i, r in enumerate(truth):
        if r.get("in_air"):
            last_air = i
    if last_air is None or last_air + 1 >= len(truth):
        return None
    return float(truth[last_air + 1]["t"])


def landed(truth: Sequence[Mapping[str, Any]]) -> bool:
    return bool(truth) and takeoff_t(truth) is not None and not truth[-1].get("in_air")


def _polyline(truth: Sequence[Mapping[str, Any]], start: int, stop: int) -> float:
    total = 0.0
    for a, b in zip(truth[start:stop], truth[start + 1:stop + 1], strict=False):
        total += math.hypot(float(b["east"]) - float(a["east"]), float(b["north"]) - float(a["north"]))
    return total


def arrival_indices(truth: Sequence[Mapping[str, Any]], points: Sequence[tuple[float, float]],
                    tolerance_m: float) -> list[int | None]:
    """For each point in visiting order, the first truth index (not before the previous one's)
    within `tolerance_m` of it horizontally; None from the first point never reached."""
    out: list[int | None] = []
    i = 0
    for east, north in points:
        found = None
        for k in range(i, len(truth)):
            r = truth[k]
            if math.hypot(float(r["east"]) - east, float(r["north"]) - north) <= tolerance_m:
                found = k
                break
        out.append(found)
        if found is None:
            out.extend([None] * (len(points) - len(out)))
            break
        i = found
    return out


def between_waypoints_distance(truth: Sequence[Mapping[str, Any]], points: Sequence[tuple[float, float]],
                               tolerance_m: float) -> float:
    """Truth path length from arriving at the first of `points` to arriving at the last reached."""
    if len(points) < 2 or not truth:
        return 0.0
    idx = [k for k in arrival_indices(truth, points, tolerance_m) if k is not None]
    if len(idx) < 2:
        return 0.0
    return _polyline(truth, idx[0], idx[-1])


def truth_path(truth: Sequence[Mapping[str, Any]]) -> list[tuple[float, float]]:
    return [(float(r["east"]), float(r["north"])) for r in truth]
