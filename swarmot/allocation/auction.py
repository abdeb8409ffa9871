"""A distributed baseline: Bertsekas' auction with epsilon-scaling, in synchronous rounds.

Each round every unassigned drone bids for its best waypoint at current prices, raising that
waypoint's price by (best surplus - second best surplus + eps); every waypoint that received
bids takes the highest (ties to the lower drone index) and evicts its previous holder. A drone
needs only the prices of its own waypoints, a waypoint only the bids it receives: one round
is one exchange of messages, like one ADMM round. Epsilon-scaling (Bertsekas 1988) runs
phases with eps shrinking by `EPS_FACTOR`, keeping prices between phases.

With more waypoints than drones a waypoint left over may still carry a price from an earlier
phase, which breaks the optimality conditions (a free waypoint must charge no more than any
taken one, lambda = the lowest taken price). Each phase therefore ends with Bertsekas'
reverse auction for asymmetric problems (Bertsekas & Castanon 1992; Bertsekas, Network
Optimization, 1998, §7.2.3): every left-over waypoint priced above lambda bids for its best
drone (by that drone's profit), lowering its own price to max(lambda, second best - eps), or
to lambda if no drone would come. Then eps-complementary slackness holds with the lambda
condition, which proves the assignment within N * eps of optimal. Each phase ends with the
price certificate of `price_certificate.py` (prices shifted by lambda), which stops the auction as soon
as its assignment is proven optimal over the full network; the last phase's eps is below
tolerance / (N + 1), where the conditions alone prove it.

Scope: one-to-one problems with every drone taking exactly one waypoint and waypoints
optional (the mission's case), on the same exactly pruned edges as the accelerated ADMM.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from swarmot.allocation.certificate import Certificate
from swarmot.allocation.price_certificate import PriceCertifier
from swarmot.allocation.problem import FloatArray, Problem
from swarmot.allocation.pruning import EdgeLayout, kept_edges, utility_spread
from swarmot.allocation.rounding import greedy_assignment

EPS_FACTOR = 5.0


@dataclass(frozen=True)
class AuctionResult:
    certificate: Certificate
    rounds: int
    prices: FloatArray
    setup_seconds: float = 0.0
    check_passes: int = 0  # price passes of its certificate checks, on top of the rounds


def solve_auction(
    problem: Problem, tolerance: float, max_rounds: int = 100_000,
    prices: FloatArray | None = None, eps_start: float | None = None,
) -> AuctionResult:
    """Run eps-scaled synchronous auction rounds until certified or `max_rounds`.

    A warm start passes the previous `prices` (and a smaller `eps_start`, as prices near the
    optimum need only fine bids); a cold one starts from zero prices and eps = scale / 5.
    """
    if not problem.is_rectangular_assignment:
        raise ValueError(
            "the auction baseline needs every drone to take exactly one waypoint and waypoints "
            "to take at most one drone (optional); use method='admm-bellman-ford' or 'highs'"
        )
    n, m = problem.shape
    started = time.perf_counter()
    layout = EdgeLayout.build(kept_edges(problem))
    certifier = PriceCertifier(problem, layout)
    setup = time.perf_counter() - started
    utility = layout.gather(problem.utility)
    scale = utility_spread(problem)
    eps_final = tolerance / (n + 1)
    eps = max(scale / EPS_FACTOR if eps_start is None else eps_start, eps_final)
    usable = problem.col_bounds[:, 1] >= 1
    price = np.zeros(m) if prices is None else np.where(usable, np.nan_to_num(prices, posinf=0.0), 0.0)
    price = np.where(usable, price, np.inf)
    holder = np.full(m, -1)
    choice = np.full(n, -1)
    rounds = 0
    certificate: Certificate | None = None
    while True:
        rounds += _bid_until_assigned(layout, utility, price, holder, choice, eps, scale,
                                      max_rounds - rounds)
        if rounds >= max_rounds:
            break
        if rounds >= max_rounds:
            break
        rounds += _reverse_until_clean(layout, utility, price, holder, choice, eps, scale,
                                       max_rounds - rounds)
        certificate = certifier.certify(choice, price - _lowest_taken(price, holder), tolerance)
        if certificate.certified or eps <= eps_final or rounds >= max_rounds:
            break
        eps = max(eps / EPS_FACTOR, eps_final)
        # Keep the assignments that still satisfy eps-complementary slackness.
        _evict_unhappy(layout, utility, price, holder, choice, eps)
    if certificate is None or not certificate.certified:
        complete = choice.copy()
        if np.any(complete < 0):
            complete = greedy_assignment(problem, layout, layout.gather(np.zeros((n, m))))
        certificate = certifier.certify(
            complete, price - _lowest_taken(price, holder), tolerance, always_bound=True)
    return AuctionResult(certificate, rounds, price, setup, certifier.passes)


def _surplus(layout: EdgeLayout, utility: FloatArray, price: FloatArray, drones: np.ndarray) -> FloatArray:
    return np.where(layout.drone_mask[drones], utility[drones] - price[layout.cols[drones]], -np.inf)


def _bid_until_assigned(
    layout: EdgeLayout, utility: FloatArray, price: FloatArray, holder: np.ndarray,
    choice: np.ndarray, eps: float, scale: float, budget: int,
) -> int:
    """Synchronous rounds until every drone holds a waypoint; returns the rounds used."""
    rounds = 0
    while rounds < budget:
        bidders = np.flatnonzero(choice < 0)
        if bidders.size == 0:
            break
        rounds += 1
        surplus = _surplus(layout, utility, price, bidders)
        if surplus.shape[1] >= 2:
            top2 = np.argpartition(-surplus, 1, axis=1)[:, :2]
            a, b = surplus[np.arange(bidders.size), top2[:, 0]], surplus[np.arange(bidders.size), top2[:, 1]]
            best_slot = np.where(a >= b, top2[:, 0], top2[:, 1])
            best, second = np.maximum(a, b), np.minimum(a, b)
        else:
            best_slot = np.zeros(bidders.size, dtype=np.intp)
            best, second = surplus[:, 0], np.full(bidders.size, -np.inf)
        second = np.where(np.isfinite(second), second, best - 2.0 * scale - eps)
        target = layout.cols[bidders, best_slot]
        bid = price[target] + (best - second) + eps
        order = np.lexsort((bidders, -bid, target))
        first = np.unique(target[order], return_index=True)[1]
        win = order[first]
        for j, i, amount in zip(target[win], bidders[win], bid[win], strict=True):
            previous = holder[j]
            if previous >= 0:
                choice[previous] = -1
            holder[j], choice[i], price[j] = i, j, amount
    return rounds


def _lowest_taken(price: FloatArray, holder: np.ndarray) -> float:
    taken = price[holder >= 0]
    return float(taken.min()) if taken.size else 0.0


def _reverse_until_clean(
    layout: EdgeLayout, utility: FloatArray, price: FloatArray, holder: np.ndarray,
    choice: np.ndarray, eps: float, scale: float, budget: int,
) -> int:
    """Synchronous reverse-auction rounds until no left-over waypoint is priced above lambda."""
    if np.any(choice < 0):
        return 0
    lam = _lowest_taken(price, holder)
    n = choice.size
    rows = np.arange(n)
    own_slot = np.argmax(layout.cols == choice[:, None], axis=1)
    profit = utility[rows, own_slot] - price[choice]
    flat_utility = np.append(utility.ravel(), -np.inf)
    drone_of_slot = np.append(np.repeat(rows, layout.cols.shape[1]), -1)
    rounds = 0
    while rounds < budget:
        bidders = np.flatnonzero((holder < 0) & np.isfinite(price) & (price > lam))
        if bidders.size == 0:
            break
        rounds += 1
        slots = layout.slots[bidders]
        drones = drone_of_slot[slots]
        value = np.where(layout.waypoint_mask[bidders], flat_utility[slots] - profit[drones], -np.inf)
        if value.shape[1] >= 2:
            top2 = np.argpartition(-value, 1, axis=1)[:, :2]
            a = value[np.arange(bidders.size), top2[:, 0]]
            b = value[np.arange(bidders.size), top2[:, 1]]
            best_at = np.where(a >= b, top2[:, 0], top2[:, 1])
            best, second = np.maximum(a, b), np.minimum(a, b)
        else:
            best_at = np.zeros(bidders.size, dtype=np.intp)
            best, second = value[:, 0], np.full(bidders.size, -np.inf)
        # No drone would come even at lambda: the waypoint just drops its price to lambda.
        idle = lam >= best - eps
        price[bidders[idle]] = lam
        active = ~idle
        if not active.any():
            continue
        objects = bidders[active]
        target = drones[active, best_at[active]]
        offer_price = np.maximum(lam, second[active] - eps)
        offer_profit = flat_utility[slots[active, best_at[active]]] - offer_price
        order = np.lexsort((objects, -offer_profit, target))
        win = order[np.unique(target[order], return_index=True)[1]]
        for j, i, p_new, gain, _slot in zip(objects[win], target[win], offer_price[win],
                                           offer_profit[win], slots[active, best_at[active]][win], strict=True):
            holder[choice[i]] = -1
            holder[j], choice[i], price[j], profit[i] = i, j, p_new, gain
    return rounds


def _evict_unhappy(
    layout: EdgeLayout, utility: FloatArray, price: FloatArray, holder: np.ndarray,
    choice: np.ndarray, eps: float,
) -> bool:
    """Unassign every drone whose waypoint is more than eps worse than its best."""
    drones = np.flatnonzero(choice >= 0)
    if drones.size == 0:
        return False
    surplus = _surplus(layout, utility, price, drones)
    best = np.max(surplus, axis=1)
    own_slot = np.argmax(layout.cols[drones] == choice[drones][:, None], axis=1)
    own = surplus[np.arange(drones.size), own_slot]
    unhappy = drones[own < best - eps]
    holder[choice[unhappy]] = -1
    choice[unhappy] = -1
    return bool(unhappy.size)
