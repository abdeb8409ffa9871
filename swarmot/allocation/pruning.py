"""Exact edge pruning and the padded edge tables the accelerated ADMM iterates on.

Why pruning is exact. Let every waypoint take at most one drone and need none (col bounds
(0, <= 1)), and let drone i take at most hi_i waypoints. Keep, for each drone i, only its
K_i = sum_k hi_k best allowed edges by utility gamma + delta (waypoints with capacity 0
excluded; ties broken by the lower waypoint index). Take any optimal plan in which drone i
uses a dropped edge (i, j). The other drones use at most sum_{k != i} hi_k waypoints and
drone i itself at most hi_i - 1 others, so one of i's K_i kept waypoints is free. Moving i
from j to it keeps every bound and loses nothing (its utility is at least u_ij); repeating
this for each dropped edge gives an optimal plan on kept edges only. So the pruned problem has
the same optimum as the full one. With the paper's one-to-one bounds K_i = N, the number of
drones: at 100 x 1,000 a tenth of the edges.

The certificate still bounds the full network: it prices every dropped edge with the
waypoint's price (see `price_certificate.py`), so pruning never makes a wrong answer look certified.
That is what lets the fast solver start narrower than exact (`keep` < K_i, its first guess):
on random instances at 100 x 1,000 every drone's optimal waypoint is among its best seven,
so a narrow table almost always holds the optimum; when it does not, the certificate cannot
pass and the solver widens the table (`pruned_admm.py`), up to the exact K_i.

Each drone decides its own kept list from its own row of utilities and the count of drones
(a sum every drone can agree on); a waypoint's edges are the drones that kept it.

Layout. Edge values live in a drone-major table (n, Kd): row i holds drone i's kept edges,
sorted by waypoint index, padded to the widest drone. The waypoint view is a gather into
(m, Ks) (each waypoint's drones, in drone order, padded); `back` scatters it home. Both
views are plain 2-D arrays, so a node's step is the same row-wise code in batch or alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from swarmot.allocation.problem import BoolArray, FloatArray, Problem

IntArray = NDArray[np.intp]


def can_prune(problem: Problem) -> bool:
    """Pruning is exact when waypoints take at most one drone and none is required."""
    cols = problem.col_bounds
    return bool(np.all(cols[:, 1] <= 1) and not np.any(cols[:, 0] > 0))


def exact_keep_count(problem: Problem) -> int | None:
    """K_i of the module docstring (the same for every drone), or None when nothing can be
    dropped exactly (not prunable, or K_i covers every waypoint)."""
    if not can_prune(problem):
        return None
    keep_count = int(problem.row_bounds[:, 1].sum())
    return keep_count if keep_count < problem.shape[1] else None


def kept_edges(problem: Problem, keep: int | None = None) -> BoolArray:
    """The edges an optimal plan needs (module docstring); all allowed edges if not prunable.

    `keep`: at most this many per drone (never fewer than a drone's own bound), a guess
    narrower than exact that the caller must back with the full-network certificate.
    """
    edges = problem.edges & (problem.col_bounds[:, 1] >= 1)[None, :]
    exact = exact_keep_count(problem)
    if exact is None:
        return edges
    keep_count = exact if keep is None else min(exact, max(int(keep), int(problem.row_bounds[:, 1].max())))
    ranked = np.where(edges, problem.utility, -np.inf)
    # The K-th largest utility per row by selection, not a sort; everything above it is kept,
    # and of the entries equal to it the lowest waypoint indices fill the remaining places.
    threshold = _kth_largest(ranked, keep_count)
    above = ranked > threshold[:, None]
    level = edges & (ranked == threshold[:, None])
    places = keep_count - above.sum(axis=1)
    kept: BoolArray = above | (level & (np.cumsum(level, axis=1) <= places[:, None]))
    return kept


def exact_spread(problem: Problem) -> FloatArray:
    """Per drone, its best utility less the worst one the exact table keeps (0 for a drone
    with no usable edge): the utility range the fast solver's penalty is scaled to."""
    edges = problem.edges & (problem.col_bounds[:, 1] >= 1)[None, :]
    ranked = np.where(edges, problem.utility, -np.inf)
    exact = exact_keep_count(problem)
    top = np.max(ranked, axis=1, initial=-np.inf)
    low = np.min(np.where(edges, problem.utility, np.inf), axis=1, initial=np.inf)
    if exact is not None:  # rows with fewer usable edges than the table keep them all
        kth = _kth_largest(ranked, exact)
        low = np.where(np.isfinite(kth), kth, low)
    return np.where(np.isfinite(top) & np.isfinite(low), top - low, 0.0)


def utility_spread(problem: Problem) -> float:
    """The mean of `exact_spread` over drones (a sum every drone can agree on by
    sum-consensus), or the utility scale for flat rows: the unit both the pruned ADMM's
    penalty and the auction's first bids are measured in.

    Always over the exact table, whatever table a solver iterates on: a narrow first guess
    then runs the same iterates as the exact table would.
    """
    spread = exact_spread(problem)
    scale = float(spread.mean()) if spread.size else 0.0
    return scale if scale > 0 else problem.scale()


def _kth_largest(ranked: FloatArray, k: int) -> FloatArray:
    return -np.partition(-ranked, k - 1, axis=1)[:, k - 1]


@dataclass(frozen=True, eq=False)
class EdgeLayout:
    """Kept edges as a drone-major table and a waypoint-major gather of it."""

    shape: tuple[int, int]
    cols: IntArray          # (n, Kd) waypoint of each drone slot (0 on padding)
    drone_mask: BoolArray   # (n, Kd)
    slots: IntArray         # (m, Ks) flat drone-slot index of each waypoint slot (pad: n*Kd)
    waypoint_mask: BoolArray  # (m, Ks)
    back: IntArray          # (n, Kd) flat waypoint-slot index of each drone slot (pad: 0)
    edge_rows: IntArray     # (E,) drone of each kept edge ...
    edge_slots: IntArray    # (E,) ... and its slot in the drone's row
    by_waypoint: IntArray   # (E,) flat drone slots grouped by waypoint (for segment reductions)
    segment_starts: IntArray  # start of each non-empty waypoint's group in `by_waypoint`
    segment_waypoints: IntArray  # which waypoint each group is

    @classmethod
    def build(cls, keep: BoolArray) -> EdgeLayout:
        n, m = keep.shape
        degree = keep.sum(axis=1)
        width = max(int(degree.max(initial=0)), 1)
        rank = np.cumsum(keep, axis=1) - 1  # slot of each kept edge within its drone row
        ii, jj = np.nonzero(keep)  # row-major: drone order, then waypoint order
        cols = np.zeros((n, width), dtype=np.intp)
        drone_mask = np.zeros((n, width), dtype=bool)
        cols[ii, rank[ii, jj]] = jj
        drone_mask[ii, rank[ii, jj]] = True
        flat = ii * width + rank[ii, jj]
        by_waypoint = np.lexsort((ii, jj))
        jj_w, flat_w = jj[by_waypoint], flat[by_waypoint]
        in_degree = np.bincount(jj, minlength=m)
        w_width = max(int(in_degree.max(initial=0)), 1)
        starts = np.concatenate([[0], np.cumsum(in_degree)[:-1]])
        w_rank = np.arange(jj_w.size) - starts[jj_w]
        slots = np.full((m, w_width), n * width, dtype=np.intp)
        waypoint_mask = np.zeros((m, w_width), dtype=bool)
        slots[jj_w, w_rank] = flat_w
        waypoint_mask[jj_w, w_rank] = True
        back = np.zeros(n * width, dtype=np.intp)
        back[flat_w] = jj_w * w_width + w_rank
        present = np.flatnonzero(in_degree)
        return cls((n, m), cols, drone_mask, slots, waypoint_mask, back.reshape(n, width),
                   ii, rank[ii, jj], flat_w, starts[present], present)

    def gather(self, matrix: FloatArray) -> FloatArray:
        """A dense (n, m) matrix read into the drone-major table (0 on padding)."""
        rows = np.arange(self.shape[0])[:, None]
        return np.where(self.drone_mask, matrix[rows, self.cols], 0.0)

    def waypoint_max(self, values: FloatArray) -> FloatArray:
        """Per waypoint, the largest of its edges' drone-major `values` (-inf if it has none)."""
        out = np.full(self.shape[1], -np.inf)
        if self.segment_starts.size:
            out[self.segment_waypoints] = np.maximum.reduceat(
                values.ravel()[self.by_waypoint], self.segment_starts)
        return out

    def from_waypoints(self, values: FloatArray) -> FloatArray:
        """The waypoint view (m, Ks) scattered back to drone-major (n, Kd) (0 on padding)."""
        return np.where(self.drone_mask, values.ravel()[self.back], 0.0)

    def dense(self, values: FloatArray, fill: float = 0.0) -> FloatArray:
        """Drone-major values as an (n, m) matrix, `fill` off the kept edges."""
        out = np.full(self.shape, fill)
        ii, kk = self.edge_rows, self.edge_slots
        out[ii, self.cols[ii, kk]] = values[ii, kk]
        return out

    def keep_matrix(self) -> BoolArray:
        out = np.zeros(self.shape, dtype=bool)
        out[self.edge_rows, self.cols[self.edge_rows, self.edge_slots]] = True
        return out
