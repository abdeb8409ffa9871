"""A one-exchange estimate of the waypoints' market prices, to start the multipliers from.

Why. When drones start close together (one take-off field) every drone ranks the waypoints
alike, so each of the N nearest waypoints is wanted by every drone. A start from zero prices
(`pruned_admm.py`) then makes the ADMM raise those prices from 0 to their clearing level, up to
the spread of the utilities, through the consensus at about one penalty per round; the auction
fights the same price war. If every drone had drone i's utilities, the clearing price of
waypoint j would be u_ij - t_i, with t_i the utility of drone i's (N+1)-th best waypoint (the
best one left over when N drones take N waypoints), or 0 if j is not among i's N best. The
estimate averages that over the drones that compete for j (those with u_ij > t_i, K_j of them):

    w_j = (1 / K_j) sum_i max(u_ij - t_i, 0)   (0 if no drone competes).

Over the competitors, not over all N drones: on two take-off fields each waypoint is wanted by
one field's drones only, and dividing by N halved every price: two fields at 100 x 1,000
took a median of 51 rounds to a certificate that way (each field solved alone: 23-32, the
pair 55-60) and take 41 this way (40 instances); one field, where every drone competes, is
unchanged.

A drone needs its own row for t_i and its contribution; a waypoint sums what its drones send
and counts who sent anything (one exchange, in drone order: the same bits per node or
vectorised). Only a drone's N best
waypoints get anything, so the sums are over the exactly pruned edges (`pruning.py`). Drones that do not
compete for j contribute nothing, so on uniform instances, where few drones share a
favourite, the prices stay small; clustered, they land within the spread of the drones' own
differences (about a drone's offset in the field over ten metres, against a spread of tens).

The estimate can still overshoot where the drones do not compete, so the start is the best of
s * w for s in `SHRINK` by the dual bound, sum_i max_j (u_ij - s w_j) + sum_j s w_j, the
bound every price vector gives (`price_certificate.py`): four global sums, like the penalty's
scale. On uniform and distance-based instances the zero start usually wins, and the solver
runs exactly as before.

Scope: every drone takes exactly one waypoint and waypoints are optional (the mission's case,
`Problem.is_rectangular_assignment`); other bounds start from zero prices.
"""

from __future__ import annotations

import numpy as np

from swarmot.allocation.problem import FloatArray, Problem

SHRINK = (0.0, 0.25, 0.5, 1.0)


def usable_utility(problem: Problem) -> FloatArray:
    """Utilities on edges that can carry a drone (allowed, waypoint capacity 1); -inf elsewhere."""
    usable = problem.edges & (problem.col_bounds[:, 1] >= 1)[None, :]
    return np.where(usable, problem.utility, -np.inf)


def contributions(utility: FloatArray) -> FloatArray:
    """Drone i's price for each waypoint were every drone like it: max(u_ij - t_i, 0)."""
    n, m = utility.shape
    finite = np.isfinite(utility)
    # t_i: the (N+1)-th best usable utility (by selection, not a sort), or the worst usable
    # one for a drone with fewer edges.
    kth = min(n, m - 1)
    threshold = -np.partition(-utility, kth, axis=1)[:, kth]
    worst = np.min(np.where(finite, utility, np.inf), axis=1)
    threshold = np.where(np.isfinite(threshold), threshold, worst)
    return np.where(finite, np.maximum(utility - threshold[:, None], 0.0), 0.0)


def market_prices(problem: Problem, utility: FloatArray | None = None) -> FloatArray:
    """w_j of the module docstring (from `usable_utility`, if given): each waypoint's sum over
    its competing drones, divided by their number; zeros where the estimate does not apply."""
    _n, m = problem.shape
    if not problem.is_rectangular_assignment:
        return np.zeros(m)
    utility = usable_utility(problem) if utility is None else utility
    shares = contributions(utility)
    # Each waypoint adds what its drones send, in drone order (a drone-major scan meets a
    # waypoint's drones in that order): the sequential sum a waypoint computes on its own.
    ii, jj = np.nonzero(shares)
    total = np.bincount(jj, weights=shares[ii, jj], minlength=m)
    return total / np.maximum(np.bincount(jj, minlength=m), 1)


def price_bound(utility: FloatArray, prices: FloatArray) -> float:
    """sum_i max_j (u_ij - w_j) + sum_j max(w_j, 0): an upper bound on every assignment's value
    when each drone takes one waypoint and waypoints are optional."""
    return float(np.max(utility - prices[None, :], axis=1).sum() + np.maximum(prices, 0.0).sum())


def starting_prices(problem: Problem) -> FloatArray:
    """The shrunk market prices with the lowest dual bound (zeros first on a tie)."""
    utility = usable_utility(problem)
    prices = market_prices(problem, utility)
    if not prices.any():
        return prices
    candidates = [s * prices for s in SHRINK]
    bounds = [price_bound(utility, c) for c in candidates]
    return candidates[int(np.argmin(bounds))]
