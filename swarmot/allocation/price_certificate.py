"""A cheap, exact certificate for one-to-one problems: waypoint prices instead of edge multipliers.

Every waypoint j gets a price w_j; setting the edge multipliers to alpha_ij = w_j - delta_ij
turns the dual bound of `certificate.py` into

    bound(w) = sum_i best_i(u_i - w)  +  sum_j col_j(w_j)

(u = gamma + delta; best_i: drone i's best surplus max_j (u_ij - w_j), or that and 0 when it
may stay idle; col_j: w_j, or max(w_j, 0) when the waypoint is optional). It is the dual
function at a particular alpha, so it bounds the optimum for *any* prices. Crucially the
drone terms run over the drone's whole row of allowed edges, pruned ones included: a dropped
edge is priced by its waypoint's price, so the bound covers the full network (`pruning.py`).

Where the prices come from. For a candidate assignment, an optional waypoint no drone takes
charges nothing (w_j = 0), as complementary slackness requires. The taken waypoints' prices are
then found by price passes (`_Relaxation`): each drone lowers the price of its own waypoint to
u_i,own - (its best alternative surplus), the most it can charge while the drone still wants it
(a dropped edge counts at its utility less the lowest price, an upper bound on its surplus).
Started from "a taken waypoint may cost anything", this is Bellman-Ford on the assignment's
optimality conditions (Kuhn's potentials): if the assignment is optimal (and the dropped edges'
bound does not bind) the passes settle (typically in two or three; at most `REPAIR_PASSES`) at
prices where every drone is happy, and then bound == value exactly. If they do not settle, the
passes restart from the ADMM waypoints' own terms, w_j = max_i (delta_ij + alpha_ij), which is
where the multipliers' implied node prices enter. Each pass is one exchange of prices between
neighbours, the same communication as an ADMM round.

Only when the bound over the kept edges already meets the tolerance is the full-network term
checked, and even that is a few rows at most (a pruned edge can only matter when its
utility, less the lowest price, beats the kept best).
"""

from __future__ import annotations

import numpy as np

from swarmot.allocation.certificate import Certificate
from swarmot.allocation.problem import BoolArray, FloatArray, Problem
from swarmot.allocation.pruning import EdgeLayout

REPAIR_PASSES = 6
WARM_PASSES = 4


def waypoint_prices(problem: Problem, layout: EdgeLayout, delta_plus_alpha: FloatArray) -> FloatArray:
    """Each waypoint's own term max_i (delta + alpha) over its kept edges (and 0 if optional)."""
    top = layout.waypoint_max(delta_plus_alpha)
    optional = problem.col_bounds[:, 0] < 1
    prices = np.where(optional, np.maximum(top, 0.0), top)
    prices = np.where(np.isfinite(prices), prices, 0.0)
    # A waypoint of capacity 0 takes no drone whatever it charges: price it out of reach.
    return np.where(problem.col_bounds[:, 1] >= 1, prices, np.inf)


def _column_terms(problem: Problem, prices: FloatArray) -> FloatArray:
    lo, hi = problem.col_bounds[:, 0], problem.col_bounds[:, 1]
    return np.where(hi < 1, 0.0, np.where(lo >= 1, prices, np.maximum(prices, 0.0)))


def _drone_terms(problem: Problem, surplus_best: FloatArray) -> FloatArray:
    lo, hi = problem.row_bounds[:, 0], problem.row_bounds[:, 1]
    # A required drone with no finite surplus leaves the bound undefined: call it unbounded.
    required = np.where(np.isfinite(surplus_best), surplus_best, np.inf)
    optional = np.maximum(np.where(np.isfinite(surplus_best), surplus_best, 0.0), 0.0)
    return np.where(hi < 1, 0.0, np.where(lo >= 1, required, optional))


class PriceCertifier:
    """Certifies assignments of one problem; precomputes what does not change between checks."""

    def __init__(self, problem: Problem, layout: EdgeLayout) -> None:
        if not problem.is_one_to_one:
            raise ValueError("price certificates need one-to-one bounds")
        self.problem = problem
        self.layout = layout
        self.kept_utility = layout.gather(problem.utility)
        # -inf on padding, so a surplus needs no mask: -inf minus any price stays -inf.
        self.kept_or_never = np.where(layout.drone_mask, self.kept_utility, -np.inf)
        # Usable columns only: a waypoint of capacity 0 never takes a drone.
        self.usable = problem.edges & (problem.col_bounds[:, 1] >= 1)[None, :]
        self.kept = layout.keep_matrix()  # (n, m): the edges on the table
        dropped = self.usable & ~self.kept
        self.best_dropped = np.max(np.where(dropped, problem.utility, -np.inf), axis=1)
        self.capacity = problem.col_bounds[:, 1] >= 1
        self.dropped_edges_bind = False  # of the latest `certify`
        self.passes = 0  # price passes run so far (each one exchange between neighbours)

    def certify(
        self, assignment: np.ndarray, prices: FloatArray, tolerance: float,
        passes: int = REPAIR_PASSES, always_bound: bool = False,
    ) -> Certificate:
        """Certificate for `assignment` (waypoint per drone, -1: none), helped by `prices`.

        The prices are first derived from the assignment alone (`relax` from "taken waypoints
        cost anything"), which is exact whenever the assignment is optimal and the passes
        settle; if they do not settle, from the given (ADMM) prices instead.
        """
        problem, layout = self.problem, self.layout
        self.dropped_edges_bind = False
        n, m = problem.shape
        rows = np.arange(n)
        assigned = assignment >= 0
        taken = np.zeros(m, dtype=bool)
        taken[assignment[assigned]] = True
        if not always_bound and not self._no_free_upgrade(assignment, assigned, taken, tolerance):
            return _unproven(problem, assignment, tolerance)
        optional = problem.col_bounds[:, 0] < 1
        base = np.where(~taken & optional, 0.0, prices)
        own_slot = np.argmax(layout.cols == assignment[:, None], axis=1)
        on_kept = assigned & layout.drone_mask[rows, own_slot] & (
            layout.cols[rows, own_slot] == assignment)
        held = np.zeros(m, dtype=bool)
        held[assignment[on_kept]] = True
        relax = _Relaxation(self, assignment, on_kept, own_slot, held, base)
        w, settled = relax.run(np.where(held, np.inf, base), passes)
        # A waypoint whose holder has no alternative at all may charge any finite price.
        w = np.where(np.isinf(w) & held, np.where(np.isfinite(base), base, 0.0), w)
        matrix = np.zeros((n, m), dtype=bool)
        matrix[rows[assigned], assignment[assigned]] = True
        value = float(problem.utility[rows[assigned], assignment[assigned]].sum())
        kept_best, column_sum, kept_bound = self._kept_bound(w)
        if kept_bound - value > tolerance and not settled:
            w2, _ = relax.run(base.copy(), WARM_PASSES)
            best2, sum2, bound2 = self._kept_bound(w2)
            if bound2 < kept_bound:
                w, kept_best, column_sum, kept_bound = w2, best2, sum2, bound2
        if kept_bound - value > tolerance and not always_bound:
            # Not certifiable: the kept-edge bound is a lower estimate of the full one, and the
            # full one is only worth computing when it could pass. Report the estimate as
            # unbounded so nothing mistakes it for a proof.
            return Certificate(matrix, value, np.inf, np.inf, tolerance)
        bound, gap = self._full_bound(w, kept_best, column_sum, value)
        # Proven on the kept edges but not over the full network: a dropped edge could do
        # better, which only a narrower-than-exact layout allows (`pruning.py`).
        self.dropped_edges_bind = gap > tolerance >= kept_bound - value
        return Certificate(matrix, value, bound, gap, tolerance)

    def bound_at(self, assignment: np.ndarray, prices: FloatArray, tolerance: float) -> Certificate:
        """The certificate of `assignment` at the given waypoint prices, without passes
        (free waypoints must charge 0): the bound over the full network, dropped edges priced
        by their waypoints."""
        n, m = self.problem.shape
        rows = np.arange(n)
        assigned = assignment >= 0
        matrix = np.zeros((n, m), dtype=bool)
        matrix[rows[assigned], assignment[assigned]] = True
        value = float(self.problem.utility[rows[assigned], assignment[assigned]].sum())
        kept_best, column_sum, kept_bound = self._kept_bound(prices)
        bound, gap = self._full_bound(prices, kept_best, column_sum, value)
        self.dropped_edges_bind = gap > tolerance >= kept_bound - value
        return Certificate(matrix, value, bound, gap, tolerance)

    def _no_free_upgrade(
        self, assignment: np.ndarray, assigned: BoolArray, taken: BoolArray, tolerance: float
    ) -> bool:
        """The cheap test first: no drone gains more than the tolerance by moving to a waypoint
        nobody takes (or, if idle, by taking one). Otherwise the assignment is provably not
        within tolerance of optimal, and no price can certify it."""
        layout = self.layout
        free = np.where(taken[layout.cols], -np.inf, self.kept_or_never)
        best_free = np.max(free, axis=1)
        rows = np.flatnonzero(assigned)
        own = np.zeros(assignment.size)  # an idle drone's utility is 0
        own[rows] = self.problem.utility[rows, assignment[rows]]
        can_move = np.isfinite(best_free) & (self.problem.row_bounds[:, 1] >= 1)
        return bool(np.all(np.where(can_move, best_free - own, -np.inf) <= tolerance))

    def _kept_bound(self, w: FloatArray) -> tuple[FloatArray, float, float]:
        kept_best = np.max(self.kept_or_never - w[self.layout.cols], axis=1)
        column_sum = float(_column_terms(self.problem, w).sum())
        return kept_best, column_sum, float(_drone_terms(self.problem, kept_best).sum()) + column_sum

    def _full_bound(
        self, w: FloatArray, kept_best: FloatArray, column_sum: float, value: float
    ) -> tuple[float, float]:
        """Add the dropped edges, priced by their waypoints: exact, touching only rows that could change."""
        lowest = float(np.min(np.where(self.capacity, w, np.inf), initial=np.inf))
        lowest = lowest if np.isfinite(lowest) else 0.0
        could_change = np.flatnonzero(self.best_dropped - lowest > kept_best)
        best = kept_best.copy()
        if could_change.size:
            sub = self.usable[could_change]
            full = np.where(sub, self.problem.utility[could_change] - w[None, :], -np.inf)
            best[could_change] = np.max(full, axis=1)
        bound = float(_drone_terms(self.problem, best).sum()) + column_sum
        return bound, max(bound - value, 0.0)


class _Relaxation:
    """Price passes for one assignment: each holder lowers its waypoint's price until it is
    happy there (its own surplus at least every alternative's). One pass is one exchange of
    prices between neighbours: Bellman-Ford on the assignment's optimality conditions.

    Only the held waypoints' prices move (the rest stay at `base`), so each drone's best
    alternative among the others is computed once, and a pass touches only the kept edges
    that lead to held waypoints: a few per drone instead of the whole row. The maxima are
    exact, so this is the same pass, just cheaper.
    """

    def __init__(self, certifier: PriceCertifier, assignment: np.ndarray, on_kept: BoolArray,
                 own_slot: np.ndarray, held: BoolArray, base: FloatArray) -> None:
        problem, layout = certifier.problem, certifier.layout
        n = problem.shape[0]
        self.certifier = certifier
        mine = np.flatnonzero(on_kept)
        slot = own_slot[mine]
        self.mine = mine
        self.own_utility = certifier.kept_utility[mine, slot]
        self.idle_ok = problem.row_bounds[mine, 0] < 1
        everyone = mine.size == n
        others = (certifier.kept_or_never if everyone else certifier.kept_or_never[mine]).copy()
        others[np.arange(mine.size), slot] = -np.inf  # a drone's alternatives exclude its own
        cols = layout.cols if everyone else layout.cols[mine]
        to_held = held[cols] & np.isfinite(others)
        with np.errstate(invalid="ignore"):  # -inf - inf on waypoints priced out of reach
            fixed = np.where(held[cols] | ~np.isfinite(others), -np.inf, others - base[cols])
        self.fixed_best = np.max(fixed, axis=1, initial=-np.inf)
        # The edges to held waypoints, packed into rows of the widest count (padding: -inf).
        ii, kk = np.nonzero(to_held)
        counts = np.bincount(ii, minlength=mine.size)
        width = int(counts.max(initial=0))
        rank = np.arange(ii.size) - np.repeat(np.cumsum(counts) - counts, counts)
        self.held_utility = np.full((mine.size, width), -np.inf)
        self.held_cols = np.zeros((mine.size, width), dtype=np.intp)
        self.held_utility[ii, rank] = others[ii, kk]
        self.held_cols[ii, rank] = cols[ii, kk]
        self.own_waypoint = assignment[mine]

    def run(self, w: FloatArray, passes: int) -> tuple[FloatArray, bool]:
        """Relax `w` (equal to `base` off the held waypoints) in place for up to `passes`;
        True if it settled (a fixed point)."""
        certifier = self.certifier
        for _ in range(passes):
            certifier.passes += 1
            alternative = np.maximum(
                self.fixed_best, np.max(self.held_utility - w[self.held_cols], axis=1, initial=-np.inf))
            # A dropped edge is worth at most its utility less the lowest price anywhere.
            lowest = float(np.min(np.where(certifier.capacity, w, np.inf), initial=np.inf))
            if np.isfinite(lowest):
                alternative = np.maximum(alternative, certifier.best_dropped[self.mine] - lowest)
            alternative = np.where(self.idle_ok, np.maximum(alternative, 0.0), alternative)
            current = w[self.own_waypoint]
            lowered = np.minimum(current, self.own_utility - alternative)
            if np.array_equal(lowered, current):
                return w, True
            w[self.own_waypoint] = lowered
        return w, False


def _unproven(problem: Problem, assignment: np.ndarray, tolerance: float) -> Certificate:
    n, m = problem.shape
    rows = np.flatnonzero(assignment >= 0)
    matrix = np.zeros((n, m), dtype=bool)
    matrix[rows, assignment[rows]] = True
    value = float(problem.utility[rows, assignment[rows]].sum())
    return Certificate(matrix, value, np.inf, np.inf, tolerance)
