"""How close two drones came and how high any drone flew, from ground truth (pure).

Truth records are the simulator's (`sitl.truth`), the in-memory fleet's or a tlog's
(`swarmot.runner.tracks`): dicts with `t`, `east`, `north`, `up` (metres in the mission's ENU
frame, origin the mission home on the ground) and `in_air`. They are the only evidence here:
what the companions believe about each other never enters.

**The trajectory between samples.** Drones are sampled at different instants (each vehicle's
truth recorder runs on its own schedule) and at 5 Hz two drones closing at 16 m/s move 3 m
between samples, so comparing samples would both miss approaches and depend on the phase of
the samplers. Each track is taken as the piecewise-linear path through its samples; for a pair
the two sample time sets are merged, on every sub-interval both drones move linearly, so their
separation is the norm of a linear function of time and its minimum has a closed form. The
figure is the exact minimum of the two interpolated paths, not of the samples.

**Airborne.** A drone on the ground is no collision risk for this figure (the whole swarm
starts on one field). A drone counts as airborne over the span between two consecutive
samples when either of them says `in_air`: the state flipped somewhere in between and the
unknown moment is not given away, so take-off and landing are in. A flip span longer than
`FLIP_SPAN_S` is not a sampled track's (5 Hz truth, tlogs at several Hz) but a gap in the
record, and a drone still parked then is not taken for airborne. A pair is compared only
while both are airborne (`airborne_only=False`: over every overlapping span).

**Speed.** 50 drones x 2,000 samples are 1,225 pairs. Time is cut into bins, and each drone's
airborne path in a bin lies in the bounding box of the samples of its segments there; the
distance between two boxes is a lower bound on the pair's distance in that bin. Only bins (and
pairs) whose bound could beat the current best (or the given threshold) are computed exactly,
best bound first, so no true minimum is missed and a spread swarm costs a few pairs.

Records missing `t`, `east`, `north` or `up` (or holding None there) are skipped; samples at
the same `t` keep the last.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

FLIP_SPAN_S = 1.0  # the longest span across a take-off or landing that counts as airborne

Track = Sequence[Mapping[str, Any]]
Tracks = Mapping[int, Track]

MAX_BINS = 256  # coarse time bins of the pruning boxes
MIN_BIN_S = 1.0
_SLACK_M = 1e-6  # bounds are compared with this much room, so rounding never prunes a true minimum


@dataclass(frozen=True)
class Approach:
    """Two drones' closest approach: `distance_m` apart at truth time `t`, around the point
    (`east`, `north`, `up`) halfway between them."""

    drones: tuple[int, int]
    distance_m: float
    t: float
    east: float
    north: float
    up: float

    def as_dict(self) -> dict[str, Any]:
        return {"drones": list(self.drones), "distance_m": round(self.distance_m, 3), "t": round(self.t, 3),
                "east": round(self.east, 3), "north": round(self.north, 3), "up": round(self.up, 3)}


@dataclass(frozen=True)
class Peak:
    """`drone` was `up` metres above the mission home at truth time `t`, over (`east`, `north`)."""

    drone: int
    up: float
    t: float
    east: float
    north: float

    def as_dict(self) -> dict[str, Any]:
        return {"drone": self.drone, "up": round(self.up, 3), "t": round(self.t, 3),
                "east": round(self.east, 3), "north": round(self.north, 3)}


@dataclass(frozen=True)
class SeparationVerdict:
    """Whether a flight kept `min_separation_m` between every two airborne drones and stayed
    at or below `max_altitude_m`.

    `violations`: every pair whose closest approach was below the separation, closest first;
    `breaches`: each drone's highest point, for the drones that went above the ceiling.
    """

    min_separation_m: float
    max_altitude_m: float
    closest: Approach | None
    highest: Peak | None
    violations: tuple[Approach, ...] = ()
    breaches: tuple[Peak, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.violations and not self.breaches

    def reasons(self) -> list[str]:
        """One line per broken rule (empty when the verdict is ok): what a results file says
        to explain why the run is not complete."""
        out = []
        if self.violations:
            worst = self.violations[0]
            out.append(f"separation {self.min_separation_m:g} m broken by {_count(len(self.violations), 'pair')} "
                       f"(closest: drones {worst.drones[0]} and {worst.drones[1]}, {worst.distance_m:.1f} m "
                       f"at {worst.t:.1f} s)")
        if self.breaches:
            top = max(self.breaches, key=lambda p: p.up)
            out.append(f"ceiling {self.max_altitude_m:g} m broken by {_count(len(self.breaches), 'drone')} "
                       f"(highest: drone {top.drone}, {top.up:.1f} m at {top.t:.1f} s)")
        return out

    def summary(self) -> str:
        """One line for humans: the closest approach, the highest drone, and whether both rules held."""
        if self.closest is None:
            near = "no two drones in the air together"
        else:
            c = self.closest
            near = (f"closest approach {c.distance_m:.1f} m (drones {c.drones[0]} and {c.drones[1]} at {c.t:.1f} s, "
                    f"{_place(c.east, c.north)} {c.up:.0f} m up)")
        high = "no altitude recorded" if self.highest is None else \
            f"highest {self.highest.up:.1f} m (drone {self.highest.drone})"
        if self.ok:
            return (f"{near}; {high}; separation {self.min_separation_m:g} m and ceiling "
                    f"{self.max_altitude_m:g} m held")
        return "BROKEN: " + "; ".join(self.reasons()) + f"; {near}; {high}"

    def as_dict(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "min_separation_m": self.min_separation_m,
            "max_altitude_m": self.max_altitude_m,
            "closest_approach": None if self.closest is None else self.closest.as_dict(),
            "highest": None if self.highest is None else self.highest.as_dict(),
            "violations": [a.as_dict() for a in self.violations],
            "altitude_breaches": [p.as_dict() for p in self.breaches],
            "broken": self.reasons(),
            "summary": self.summary(),
        }


def _count(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _place(east: float, north: float) -> str:
    return (f"{abs(east):.0f} m {'E' if east >= 0 else 'W'} "
            f"{abs(north):.0f} m {'N' if north >= 0 else 'S'}")


# --------------------------------------------------------------------------- tracks as arrays


@dataclass(frozen=True)
class _Path:
    """One drone's samples (sorted, unique times) and the spans it counts as airborne."""

    drone: int
    t: np.ndarray  # (n,)
    p: np.ndarray  # (n, 3) east, north, up
    seg: np.ndarray  # indices i of the segments [i, i + 1] that count (airborne)
    runs: list[tuple[float, float]]  # maximal time spans of consecutive counted segments


def finite_number(value: Any) -> float | None:
    """A track record's coordinate as a finite float (None: missing, a boolean, not a number)."""
    if value is None or isinstance(value, bool):
        return None
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _samples(records: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """(n, 5) rows of t, east, north, up, in_air, sorted by time, equal times keeping the last."""
    try:  # the common case, in one pass: every record complete and numeric
        a = np.array([(r["t"], r["east"], r["north"], r["up"], 1.0 if r.get("in_air") else 0.0) for r in records],
                     dtype=float).reshape(-1, 5)
        a = a[np.isfinite(a).all(axis=1)]
    except (KeyError, TypeError, ValueError):
        rows = []
        for r in records:
            vals = [finite_number(r.get(k)) for k in ("t", "east", "north", "up")]
            if None not in vals:
                rows.append((*vals, 1.0 if r.get("in_air") else 0.0))
        a = np.array(rows, dtype=float).reshape(-1, 5)
    a = a[np.argsort(a[:, 0], kind="stable")]
    return a[np.append(a[1:, 0] != a[:-1, 0], True)] if len(a) else a


def _path(drone: int, a: np.ndarray, airborne_only: bool) -> _Path | None:
    if not len(a):
        return None
    if len(a) == 1:  # one sample: a zero-length segment, so the point still counts
        a = np.vstack([a, a])
    t, p, air = a[:, 0], a[:, 1:4], a[:, 4] > 0
    if airborne_only:
        flip = (air[:-1] ^ air[1:]) & (np.diff(t) <= FLIP_SPAN_S)
        counted = (air[:-1] & air[1:]) | flip
    else:
        counted = np.ones(len(t) - 1, dtype=bool)
    seg = np.flatnonzero(counted)
    if len(seg) == 0:
        return None
    breaks = np.flatnonzero(np.diff(seg) > 1)
    starts = np.concatenate([[seg[0]], seg[breaks + 1]])
    ends = np.concatenate([seg[breaks], [seg[-1]]])
    runs = [(float(t[s]), float(t[e + 1])) for s, e in zip(starts, ends, strict=True)]
    return _Path(drone, t, p, seg, runs)


def _all_samples(tracks: Tracks) -> dict[int, np.ndarray]:
    return {int(drone): _samples(tracks[drone]) for drone in sorted(tracks)}


def _paths(samples: Mapping[int, np.ndarray], airborne_only: bool) -> list[_Path]:
    out = []
    for drone, a in samples.items():
        path = _path(drone, a, airborne_only)
        if path is not None:
            out.append(path)
    return out


# --------------------------------------------------------------------------- exact minimum of one pair


def _intersect(a: Sequence[tuple[float, float]], b: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """Intersection of two sorted lists of disjoint closed intervals (touching ends count)."""
    out, i, j = [], 0, 0
    while i < len(a) and j < len(b):
        lo, hi = max(a[i][0], b[j][0]), min(a[i][1], b[j][1])
        if lo <= hi:
            out.append((lo, hi))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out


def _at(path: _Path, times: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(times, path.t, path.p[:, k]) for k in range(3)])


def _exact(a: _Path, b: _Path, windows: Sequence[tuple[float, float]]) -> tuple[float, float, np.ndarray] | None:
    """(distance, t, midpoint) of the closest approach of `a` and `b` within `windows`
    (times when both count), exactly for their piecewise-linear paths."""
    best: tuple[float, float, np.ndarray] | None = None
    for lo, hi in windows:
        inner = [x[(x > lo) & (x < hi)] for x in (a.t, b.t)]
        times = np.unique(np.concatenate([[lo, hi], *inner]))
        pa, pb = _at(a, times), _at(b, times)
        d = pa - pb  # the relative position: linear in time on each sub-interval
        if len(times) == 1:  # the two were both airborne at one instant only
            dist = float(np.linalg.norm(d[0]))
            if best is None or dist < best[0]:
                best = (dist, float(times[0]), (pa[0] + pb[0]) / 2.0)
            continue
        v = d[1:] - d[:-1]
        vv = np.einsum("ij,ij->i", v, v)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(vv > 0, -np.einsum("ij,ij->i", d[:-1], v) / vv, 0.0)
        s = np.clip(s, 0.0, 1.0)  # where |d0 + v s| is smallest for s in [0, 1]
        rel = d[:-1] + v * s[:, None]
        dist_all = np.sqrt(np.einsum("ij,ij->i", rel, rel))
        k = int(np.argmin(dist_all))  # the first of equals: the earliest
        if best is not None and not dist_all[k] < best[0]:
            continue
        f = float(s[k])
        at_a, at_b = pa[k] + (pa[k + 1] - pa[k]) * f, pb[k] + (pb[k + 1] - pb[k]) * f
        best = (float(dist_all[k]), float(times[k] + (times[k + 1] - times[k]) * f), (at_a + at_b) / 2.0)
    return best


def _approach(a: _Path, b: _Path, found: tuple[float, float, np.ndarray]) -> Approach:
    dist, t, mid = found
    return Approach((a.drone, b.drone), dist, t, float(mid[0]), float(mid[1]), float(mid[2]))


# --------------------------------------------------------------------------- pruning


class _Pairs:
    """Every pair of paths with a lower bound on its distance in each time bin."""

    def __init__(self, paths: list[_Path]) -> None:
        self.paths = paths
        n = len(paths)
        self.pairs: list[tuple[int, int]] = [(i, j) for i in range(n) for j in range(i + 1, n)]
        if not self.pairs:
            self.bins = np.zeros((0, 1))
            self.edges = np.array([-np.inf, np.inf])
            self.pad = 0.0
            self.bound = np.zeros(0)
            return
        t0 = min(p.runs[0][0] for p in paths)
        t1 = max(p.runs[-1][1] for p in paths)
        k = int(min(MAX_BINS, max(1, math.ceil((t1 - t0) / MIN_BIN_S))))
        width = (t1 - t0) / k if t1 > t0 else 1.0
        edges = t0 + width * np.arange(k + 1)
        edges[0], edges[-1] = -np.inf, np.inf  # every time falls in some bin's window
        self.edges = edges
        self.pad = 1e-9 * max(1.0, abs(t0), abs(t1))
        lo = np.full((n, k, 3), np.inf)
        hi = np.full((n, k, 3), -np.inf)
        for i, path in enumerate(paths):
            s = path.seg
            b0 = np.clip(np.floor((path.t[s] - t0) / width).astype(np.int64), 0, k - 1)
            b1 = np.clip(np.floor((path.t[s + 1] - t0) / width).astype(np.int64), 0, k - 1)
            # a segment touching the edge of the next bin belongs to both
            count = b1 - b0 + 1
            which = np.repeat(np.arange(len(s)), count)
            offset = np.arange(len(which)) - np.repeat(np.cumsum(count) - count, count)
            bins = b0[which] + offset
            seg_lo = np.minimum(path.p[s], path.p[s + 1])[which]
            seg_hi = np.maximum(path.p[s], path.p[s + 1])[which]
            np.minimum.at(lo[i], bins, seg_lo)
            np.maximum.at(hi[i], bins, seg_hi)
        rows = []
        for i in range(n - 1):
            gap = np.maximum(np.maximum(lo[i + 1:] - hi[i], lo[i] - hi[i + 1:]), 0.0)  # (n-i-1, k, 3)
            rows.append(np.sqrt(np.einsum("jkc,jkc->jk", gap, gap)))
        self.bins = np.concatenate(rows)  # (pairs, k): lower bound of each pair's distance per bin
        self.bound = self.bins.min(axis=1)

    def evaluate(self, index: int, below: float) -> Approach | None:
        """The pair's exact minimum over the bins whose bound is below `below` (+ slack): the
        true minimum whenever that is below `below`."""
        i, j = self.pairs[index]
        a, b = self.paths[i], self.paths[j]
        candidate = np.flatnonzero(self.bins[index] <= below + _SLACK_M)
        if len(candidate) == 0:
            return None
        breaks = np.flatnonzero(np.diff(candidate) > 1)
        first = np.concatenate([[candidate[0]], candidate[breaks + 1]])
        last = np.concatenate([candidate[breaks], [candidate[-1]]])
        # a hair wider than the bins, so a time rounded across an edge still falls in
        span = [(float(self.edges[f]) - self.pad, float(self.edges[e + 1]) + self.pad)
                for f, e in zip(first, last, strict=True)]
        windows = _intersect(_intersect(a.runs, b.runs), span)
        found = _exact(a, b, windows) if windows else None
        return None if found is None else _approach(a, b, found)


def _key(a: Approach) -> tuple[float, float, tuple[int, int]]:
    return (a.distance_m, a.t, a.drones)


def _closest(pairs: _Pairs) -> Approach | None:
    if not pairs.pairs:
        return None
    best: Approach | None = None
    for index in np.argsort(pairs.bound, kind="stable"):
        limit = math.inf if best is None else best.distance_m
        if not pairs.bound[index] <= limit + _SLACK_M:  # also stops at pairs never both airborne (inf)
            break
        found = pairs.evaluate(int(index), limit)
        if found is not None and (best is None or _key(found) < _key(best)):
            best = found
    return best


def _within(pairs: _Pairs, distance_m: float) -> list[Approach]:
    if not pairs.pairs:
        return []
    out = []
    for index in np.flatnonzero(pairs.bound <= distance_m + _SLACK_M):
        found = pairs.evaluate(int(index), distance_m)
        if found is not None and found.distance_m < distance_m:
            out.append(found)
    return sorted(out, key=_key)


# --------------------------------------------------------------------------- the public figures


def closest_approach(tracks: Tracks, *, airborne_only: bool = True) -> Approach | None:
    """The smallest 3-D distance between any two drones' interpolated paths while both were
    airborne (`airborne_only=False`: at any time both were recorded); None with fewer than two
    drones in the air together."""
    return _closest(_Pairs(_paths(_all_samples(tracks), airborne_only)))


def pairs_within(tracks: Tracks, distance_m: float, *, airborne_only: bool = True) -> list[Approach]:
    """Every pair whose own closest approach was below `distance_m`, closest first: a report
    lists each violating pair, not only the worst."""
    return _within(_Pairs(_paths(_all_samples(tracks), airborne_only)), distance_m)


def _peaks(samples: Mapping[int, np.ndarray]) -> list[Peak]:
    """Each drone's highest sample (the first of equals)."""
    out = []
    for drone, a in samples.items():
        if len(a):
            k = int(np.argmax(a[:, 3]))
            out.append(Peak(drone, float(a[k, 3]), float(a[k, 0]), float(a[k, 1]), float(a[k, 2])))
    return out


def _top(peaks: Sequence[Peak]) -> Peak | None:
    return max(peaks, key=lambda p: (p.up, -p.drone), default=None)  # the lowest id of equals


def highest_altitude(tracks: Tracks) -> Peak | None:
    """The highest any drone was above the mission home (the frame's origin, on the ground),
    over every sample, airborne or not; None without a sample."""
    return _top(_peaks(_all_samples(tracks)))


def separation_verdict(tracks: Tracks, min_separation_m: float, max_altitude_m: float) -> SeparationVerdict:
    """Both rules at once: every pair closer than `min_separation_m` while airborne, every drone
    above `max_altitude_m`, with the closest approach and the highest point for the record."""
    samples = _all_samples(tracks)
    pairs = _Pairs(_paths(samples, True))
    violations = _within(pairs, min_separation_m)
    closest = violations[0] if violations else _closest(pairs)  # the worst violation is the closest
    peaks = _peaks(samples)
    breaches = tuple(p for p in peaks if p.up > max_altitude_m)
    return SeparationVerdict(float(min_separation_m), float(max_altitude_m), closest, _top(peaks),
                             tuple(violations), breaches)


__all__ = ["Approach", "Peak", "SeparationVerdict", "closest_approach", "highest_altitude", "pairs_within",
           "separation_verdict"]
