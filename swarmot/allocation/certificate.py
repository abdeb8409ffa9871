"""Convergence a drone can test: round the plan to a valid assignment and bound its optimality.

Rounding turns any plan (even an early, fractional one) into an assignment that respects every
bound and uses only allowed edges, so a drone always has something valid to act on. The
certificate compares that assignment's utility with an upper bound on every plan's utility:

    bound(alpha) = sum_i max_{p in F_i} (gamma_i - alpha_i) . p  +  sum_j max_{p in F_j} (delta_j + alpha_j) . p

Splitting the objective gamma + delta as (gamma - alpha) + (delta + alpha) and maximising the
two halves over the drone-side and waypoint-side feasible sets separately can only gain, so
this is an upper bound for every alpha; it is the dual function of the consensus constraint
plan_d = plan_s, and ADMM's multipliers converge to a minimiser where it equals the optimum.
Each term is one node's own closed-form maximum, so a swarm can sum it like any other scalar.

Two roundings compete and the better valid one is kept. The greedy one reads the plan. With
tied optima the plan can settle inside the optimal face, where greedy rounding may miss, so the
second reads the multipliers: by complementary slackness each node knows which of its own edges
an optimal plan may use (`may`) or must use (`must`), and how many it takes; any integral flow
on edges allowed by both ends is optimal, and one is found exactly (`flow.py`).

`gap = bound - value(assignment) >= 0`. The assignment is certified optimal when the gap is at
most the tolerance (absolute, in utility units). With utilities that are multiples of some g
(the paper's integers: g = 1), any tolerance below g certifies exact optimality.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmot.allocation.flow import feasible_flow
from swarmot.allocation.problem import BoolArray, FloatArray, Problem

DEFAULT_RTOL = 1e-6


@dataclass(frozen=True)
class Certificate:
    """An assignment, its utility, the dual bound, and whether the gap meets the tolerance."""

    matrix: BoolArray
    value: float
    bound: float
    gap: float
    tolerance: float

    @property
    def certified(self) -> bool:
        return self.gap <= self.tolerance


def default_tolerance(problem: Problem) -> float:
    """`DEFAULT_RTOL` times the utility scale: far below any real difference between plans."""
    return DEFAULT_RTOL * problem.scale()


def node_best(
    values: FloatArray, mask: BoolArray, lower: FloatArray, upper: FloatArray
) -> FloatArray:
    """Per row: max v . p over {0 <= p <= 1 on mask, lower <= sum p <= upper}.

    Take the `lower` largest entries whatever their sign, then more only while positive.
    """
    k = int(np.max(upper, initial=0))
    width = values.shape[1]
    if k == 0 or width == 0:
        return np.zeros(values.shape[0])
    masked = np.where(mask, values, -np.inf)
    if k == 1:
        top = np.max(masked, axis=1)
        top_ok = np.where(np.isfinite(top), top, 0.0)
        return np.where(upper >= 1, np.where(lower >= 1, top_ok, np.maximum(top_ok, 0.0)), 0.0)
    k = min(k, width)
    part = -np.partition(-masked, k - 1, axis=1)[:, :k] if k < width else masked
    part = -np.sort(-part, axis=1)
    rank = np.arange(part.shape[1])
    finite = np.where(np.isfinite(part), part, 0.0)
    taken = np.where(
        rank < lower[:, None], finite, np.where(rank < upper[:, None], np.maximum(finite, 0.0), 0.0)
    )
    total: FloatArray = taken.sum(axis=1)
    return total


def dual_bound(problem: Problem, alpha: FloatArray) -> float:
    """The upper bound on the optimum given the multipliers (module docstring)."""
    drones = node_best(
        problem.gamma - alpha, problem.edges, problem.row_bounds[:, 0], problem.row_bounds[:, 1]
    )
    waypoints = node_best(
        (problem.delta + alpha).T,
        problem.edges.T,
        problem.col_bounds[:, 0],
        problem.col_bounds[:, 1],
    )
    return float(drones.sum() + waypoints.sum())


def round_plan(problem: Problem, plan: FloatArray) -> BoolArray:
    """A valid 0/1 assignment close to `plan`, the same for the same plan on every drone.

    Edges carrying at least half a unit are taken greedily, largest first; equal values go to
    the lower (drone, waypoint) index, so ties break deterministically. Nodes still short of
    their lower bound then take their best remaining edge; if that cannot meet every bound, an
    exact feasible flow replaces the greedy result (valid, if not yet good: the certificate
    will say so).
    """
    n, m = problem.shape
    lo_r, hi_r = problem.row_bounds[:, 0], problem.row_bounds[:, 1]
    lo_c, hi_c = problem.col_bounds[:, 0], problem.col_bounds[:, 1]
    ii, jj = np.nonzero(problem.edges & (plan >= 0.5))
    order = np.lexsort((jj, ii, -plan[ii, jj]))
    chosen = np.zeros((n, m), dtype=bool)
    row_count = np.zeros(n)
    col_count = np.zeros(m)
    for k in order:
        i, j = ii[k], jj[k]
        if row_count[i] < hi_r[i] and col_count[j] < hi_c[j]:
            chosen[i, j] = True
            row_count[i] += 1
            col_count[j] += 1
    if np.all(row_count >= lo_r) and np.all(col_count >= lo_c):
        return chosen
    if _fill_deficits(problem, plan, chosen, row_count, col_count):
        return chosen
    fallback = feasible_flow(problem.row_bounds, problem.col_bounds, problem.edges)
    assert fallback is not None, "Problem validation guarantees a feasible flow"
    return fallback


def _fill_deficits(
    problem: Problem, plan: FloatArray, chosen: BoolArray, row_count: FloatArray, col_count: FloatArray
) -> bool:
    """Give each node below its lower bound its best free edge; False if one cannot be filled."""
    lo_r, hi_r = problem.row_bounds[:, 0], problem.row_bounds[:, 1]
    lo_c, hi_c = problem.col_bounds[:, 0], problem.col_bounds[:, 1]
    for i in np.flatnonzero(row_count < lo_r).tolist():
        while row_count[i] < lo_r[i]:
            free = problem.edges[i] & ~chosen[i] & (col_count < hi_c)
            if not free.any():
                return False
            j = int(np.argmax(np.where(free, plan[i], -np.inf)))
            chosen[i, j] = True
            row_count[i] += 1
            col_count[j] += 1
    for j in np.flatnonzero(col_count < lo_c).tolist():
        while col_count[j] < lo_c[j]:
            free = problem.edges[:, j] & ~chosen[:, j] & (row_count < hi_r)
            if not free.any():
                return False
            i = int(np.argmax(np.where(free, plan[:, j], -np.inf)))
            chosen[i, j] = True
            row_count[i] += 1
            col_count[j] += 1
    return True


def certify(
    problem: Problem, plan: FloatArray, alpha: FloatArray, tolerance: float | None = None
) -> Certificate:
    """Round `plan`, value it, and bound the optimum with `alpha`."""
    tol = default_tolerance(problem) if tolerance is None else float(tolerance)
    bound = dual_bound(problem, alpha)
    matrix = round_plan(problem, plan)
    value = problem.value(matrix)
    if bound - value > tol:
        assigned = max(1.0, min(problem.row_bounds[:, 1].sum(), problem.col_bounds[:, 1].sum()))
        slack = tol / (4.0 * assigned)
        tight = round_by_multipliers(problem, alpha, slack)
        if tight is not None and problem.value(tight) > value:
            matrix, value = tight, problem.value(tight)
    return Certificate(matrix, value, bound, max(bound - value, 0.0), tol)


def tight_sets(
    values: FloatArray, mask: BoolArray, lower: FloatArray, upper: FloatArray, slack: float
) -> tuple[BoolArray, BoolArray, FloatArray, FloatArray]:
    """Per row: edges any maximiser of v . p must use, edges it may use, and its count range.

    A maximiser over {0 <= p <= 1, lower <= sum p <= upper} takes the top-c entries for some c
    in [c_min, c_max]: at least `lower`, every clearly positive one up to `upper`, never a
    clearly negative one beyond `lower`. Values within `slack` count as equal.
    """
    k, _width = values.shape
    masked = np.where(mask, values, -np.inf)
    ordered = -np.sort(-masked, axis=1)
    positive = np.sum(masked > slack, axis=1)
    nonnegative = np.sum(masked >= -slack, axis=1)
    c_min = np.maximum(lower, np.minimum(positive, upper))
    c_max = np.minimum(upper, np.maximum(lower, nonnegative))
    rows = np.arange(k)
    padded = np.concatenate([ordered, np.full((k, 1), -np.inf)], axis=1)
    first_out = padded[rows, c_min.astype(int)]  # the (c_min + 1)-th largest
    last_in = np.where(c_max >= 1, padded[rows, np.maximum(c_max.astype(int) - 1, 0)], np.inf)
    must = mask & (masked > first_out[:, None] + slack)
    may = mask & (masked >= last_in[:, None] - slack)
    return must, may, c_min, c_max


def round_by_multipliers(problem: Problem, alpha: FloatArray, slack: float) -> BoolArray | None:
    """An integral plan using only edges both ends may use, or None if the multipliers are not
    yet accurate enough for one to exist."""
    d_must, d_may, d_min, d_max = tight_sets(
        problem.gamma - alpha, problem.edges, problem.row_bounds[:, 0], problem.row_bounds[:, 1], slack
    )
    s_must, s_may, s_min, s_max = tight_sets(
        (problem.delta + alpha).T, problem.edges.T, problem.col_bounds[:, 0], problem.col_bounds[:, 1], slack
    )
    allowed = d_may & s_may.T
    forced = d_must | s_must.T
    if np.any(forced & ~allowed):
        return None
    rows = np.stack([d_min, d_max], axis=1) - forced.sum(axis=1)[:, None]
    cols = np.stack([s_min, s_max], axis=1) - forced.sum(axis=0)[:, None]
    if np.any(rows[:, 1] < 0) or np.any(cols[:, 1] < 0):
        return None
    rows[:, 0] = np.maximum(rows[:, 0], 0)
    cols[:, 0] = np.maximum(cols[:, 0], 0)
    free = allowed & ~forced
    if not free.any():
        ok = not rows[:, 0].any() and not cols[:, 0].any()
        return forced.copy() if ok else None
    extra = feasible_flow(rows, cols, free)
    return None if extra is None else forced | extra
