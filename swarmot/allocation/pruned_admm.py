"""The pruned ADMM: the paper's Alg. 1, on pruned edges, drone-priced, scaled, over-relaxed.

Every round is still the paper's round: drone i projects its own row, waypoint j its own
column, edge (i, j) averages the two proposals and moves its multiplier. What changes:

1. Pruned edges (`pruning.py`): each drone keeps only its N best waypoints, which provably
   loses no optimum; at 100 x 1,000 that is a tenth of the edges, and the waypoints no drone
   wants drop out of the competition instead of slowly being priced out of it. The solver
   starts narrower still, at `DEFAULT_KEEP` (16) per drone, because optimal waypoints sit
   near the top of a drone's list (rank <= 7 on every benchmark instance): a round then costs
   half as much. The certificate covers the full network, so a too-narrow table can never
   look optimal; it is widened (x4, up to exact, warm) as soon as a check proves the kept
   edges but not the full network, or the rounding needs an edge off the table, or after
   `WIDEN_AFTER` uncertified rounds. The penalty is scaled to the exact table either way,
   so the narrow table runs the same iterates whenever it holds the optimum.
2. Drone-priced start: alpha_ij = w_j - delta_ij with waypoint prices w. The waypoint side
   then starts indifferent and every drone sees its utility less the price, exactly an
   auction's opening position; most waypoints are never contested and their multipliers are
   right from round one, instead of having to drift from 0 to -delta over hundreds of rounds.
   A cold start takes w from the market estimate of `market.py` (zero unless drones compete
   for the same waypoints, as from one take-off field); a warm start passes the current
   prices, so new edges join consistent with them.
3. Scale-free penalty: eta = eta_rel * s, with s the mean spread of a drone's kept utilities
   (a sum every drone can agree on by sum-consensus). Multiplying the utilities by any factor
   multiplies s and leaves every iterate's plan unchanged, so eta_rel needs no tuning.
4. Over-relaxation (Boyd et al. 2011, §3.4.3): the edge update uses
   relax * proposal + (1 - relax) * plan, relax = 1.6; elementwise, so still per edge.
5. Early stop by certificate (`price_certificate.py`): the round's assignment (rounded from
   the plan, or each drone's best waypoint at the waypoints' prices, `rounding.py`) is proven
   optimal over the full network by node prices, usually on the round it first appears.
   Checked after each of the first rounds, then every other round (`check_due`).

Per-node and vectorised forms run the same row-wise code on the same padded rows, so they are
bit-identical (tested). Bounds other than one-to-one keep working: no pruning unless it is
exact, and the general dual certificate of `certificate.py` (with dropped edges priced).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmot.allocation.admm import drone_proposal, waypoint_proposal
from swarmot.allocation.certificate import Certificate, certify
from swarmot.allocation.market import starting_prices
from swarmot.allocation.methods import DEFAULT_ETA
from swarmot.allocation.price_certificate import REPAIR_PASSES, PriceCertifier, waypoint_prices
from swarmot.allocation.problem import FloatArray, Problem
from swarmot.allocation.projection import project_capped_simplex, row_sums, segment_sums, simplex_shifts
from swarmot.allocation.pruning import EdgeLayout, exact_keep_count, kept_edges, utility_spread
from swarmot.allocation.rounding import best_response, greedy_assignment, round_assignment

RELAXATION = 1.6
DEFAULT_KEEP = 16  # first guess of kept edges per drone (exact: the number of drones)
WIDEN_FACTOR = 4
WIDEN_AFTER = 60  # rounds without a certificate before a narrow table is widened anyway
ALWAYS_CHECKED = 3  # rounds after a start or change that each end with a certificate check
CHECK_EVERY = 2  # after those, every other round
# Every this many rounds without a certificate, the check's price passes may run to Bellman-Ford's
# full depth (one more than the drones): a chain of drones each nearly indifferent between its
# waypoint and the next one's needs a pass per link, more than `REPAIR_PASSES`, and with tied
# utilities the ADMM's own prices may never close the gap (seed 3003 of the narrow-table test:
# an optimal rounding, unproven after 20,000 rounds). Rare enough to cost ~2 % of a stalled solve.
DEEP_CHECK_EVERY = 50


def check_due(rounds: int) -> bool:
    """Whether round number `rounds` (counted from the start or last change) is checked.

    A check costs about what a round costs. Most solves are certified within their first
    rounds, which are all checked; a solve that is not takes dozens, and checking every
    other round then saves a third of its time for at most one extra round. The schedule
    counts rounds, never time, so every drone replaying the same reports stops on the same
    round with the same assignment.
    """
    return rounds <= ALWAYS_CHECKED or rounds % CHECK_EVERY == 0


@dataclass
class PrunedState:
    """Plan and multipliers on the kept edges, drone-major (see `EdgeLayout`)."""

    plan: FloatArray
    alpha: FloatArray


def _seats_everyone(problem: Problem, kept: np.ndarray) -> bool:
    """Whether the table has at least as many waypoints as drones that must take one (a
    count every waypoint contributes one bit to; necessary for an assignment on it)."""
    required = int(np.count_nonzero(problem.row_bounds[:, 0] >= 1))
    return int(np.count_nonzero(kept.any(axis=0))) >= required


def relaxed_edge_update(
    plan_d: FloatArray, plan_s: FloatArray, plan: FloatArray, alpha: FloatArray,
    eta: float, relax: float,
) -> tuple[FloatArray, FloatArray]:
    """Eq. (7-8) with over-relaxation; elementwise, so any edge can do its own."""
    mixed_d = relax * plan_d + (1.0 - relax) * plan
    mixed_s = relax * plan_s + (1.0 - relax) * plan
    return (mixed_d + mixed_s) / 2.0, alpha + eta / 2.0 * (mixed_d - mixed_s)


class PrunedADMM:
    """The accelerated solver bound to one problem (layout, scale and certifier precomputed)."""

    def __init__(
        self, problem: Problem, eta: float = DEFAULT_ETA, relaxation: float = RELAXATION,
        keep: int | None = DEFAULT_KEEP,
    ) -> None:
        self.problem = problem
        exact = exact_keep_count(problem)
        # Narrower than exact only where the price certificate can say a dropped edge binds.
        narrow = keep is not None and problem.is_one_to_one and exact is not None and keep < exact
        self.keep: int | None = int(keep) if narrow and keep is not None else None  # None: exact pruning
        kept = kept_edges(problem, self.keep)
        while self.keep is not None and not _seats_everyone(problem, kept):
            # Drones that share their favourites (one take-off field) leave too few waypoints
            # on a narrow table for any assignment: widen before the first round, not after
            # `WIDEN_AFTER` rounds that cannot certify.
            wider = self.keep * WIDEN_FACTOR
            self.keep = wider if exact is not None and wider < exact else None
            kept = kept_edges(problem, self.keep)
        self.layout = EdgeLayout.build(kept)
        self.eta_relative = float(eta)
        self.eta = float(eta) * utility_spread(problem)
        self.relaxation = float(relaxation)
        self.gamma = self.layout.gather(problem.gamma)
        self.delta = self.layout.gather(problem.delta)
        self.certifier = PriceCertifier(problem, self.layout) if problem.is_one_to_one else None
        self.dropped_edges_bind = False
        self.last_rounding: np.ndarray | None = None  # the latest check's assignment

    def initial_state(self, prices: FloatArray | None = None) -> PrunedState:
        """Drone-priced start: alpha = w - delta on every kept edge, plan 0; w = `prices`, or
        the market estimate for a cold start."""
        w = starting_prices(self.problem) if prices is None else np.nan_to_num(prices, posinf=0.0)
        alpha = np.where(self.layout.drone_mask, w[self.layout.cols] - self.delta, 0.0)
        return PrunedState(np.zeros_like(alpha), alpha)

    # --- one round ---------------------------------------------------------------------

    def step(self, state: PrunedState) -> PrunedState:
        """One synchronous round, vectorised over all nodes."""
        layout, eta = self.layout, self.eta
        rows = self.problem.row_bounds
        target_d = state.plan + (self.gamma - state.alpha) / eta
        target_s = state.plan + (self.delta + state.alpha) / eta
        if self.problem.is_one_to_one:
            plan_d, plan_s = self._both_sides_one_to_one(target_d, target_s)
        else:
            plan_d = project_capped_simplex(target_d, layout.drone_mask, rows[:, 0], rows[:, 1])
            plan_s = self._waypoint_side(target_s)
        plan, alpha = relaxed_edge_update(plan_d, plan_s, state.plan, state.alpha, eta, self.relaxation)
        return PrunedState(plan, alpha)

    def _both_sides_one_to_one(self, target_d: FloatArray, target_s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Both sides' projections when every bound is at most one (the everyday case).

        Every violated row is then a simplex projection, so the drones' rows and the
        contested waypoints' rows go through one batched shift: the same row-wise
        arithmetic as two calls (`project_capped_simplex`, per node), at half the calls.
        """
        layout = self.layout
        rows, cols = self.problem.row_bounds, self.problem.col_bounds
        mask_d = layout.drone_mask
        clipped_d = np.where(mask_d, np.clip(target_d, 0.0, 1.0), 0.0)
        totals_d = row_sums(clipped_d)
        todo_d = np.flatnonzero((totals_d > rows[:, 1]) | (totals_d < rows[:, 0]))
        clipped_s = np.where(mask_d, np.clip(target_s, 0.0, 1.0), 0.0)
        totals_s = np.zeros(self.problem.shape[1])
        totals_s[layout.segment_waypoints] = segment_sums(
            clipped_s.ravel()[layout.by_waypoint], layout.segment_starts)
        todo_s = np.flatnonzero((totals_s > cols[:, 1]) | (totals_s < cols[:, 0]))
        slots = layout.slots[todo_s]
        values_s = np.append(target_s.ravel(), 0.0)[slots]
        mask_s = layout.waypoint_mask[todo_s]
        aim_d = np.where(totals_d[todo_d] > rows[todo_d, 1], rows[todo_d, 1], rows[todo_d, 0])
        aim_s = np.where(totals_s[todo_s] > cols[todo_s, 1], cols[todo_s, 1], cols[todo_s, 0])
        tau_d, tau_s = simplex_shifts((target_d[todo_d], mask_d[todo_d], aim_d), (values_s, mask_s, aim_s))
        plan_d = clipped_d
        plan_d[todo_d] = np.where(mask_d[todo_d], np.clip(target_d[todo_d] - tau_d[:, None], 0.0, 1.0), 0.0)
        projected = np.where(mask_s, np.clip(values_s - tau_s[:, None], 0.0, 1.0), 0.0)
        flat = clipped_s.ravel()
        flat[slots[mask_s]] = projected[mask_s]
        return plan_d, flat.reshape(clipped_s.shape)

    def _waypoint_side(self, target: FloatArray) -> FloatArray:
        """Every waypoint's projection (eq. 6), given the targets in drone-major order.

        Most waypoints' clipped sums already meet their bounds, and those need nothing but
        the clip; only the rest are gathered into padded rows and projected.
        """
        layout = self.layout
        cols = self.problem.col_bounds
        clipped = np.where(layout.drone_mask, np.clip(target, 0.0, 1.0), 0.0)
        totals = np.zeros(self.problem.shape[1])
        totals[layout.segment_waypoints] = segment_sums(
            clipped.ravel()[layout.by_waypoint], layout.segment_starts)
        todo = np.flatnonzero((totals > cols[:, 1]) | (totals < cols[:, 0]))
        if todo.size == 0:
            return clipped
        slots = layout.slots[todo]
        mask = layout.waypoint_mask[todo]
        projected = project_capped_simplex(
            np.append(target.ravel(), 0.0)[slots], mask, cols[todo, 0], cols[todo, 1], totals[todo])
        flat = clipped.ravel()
        flat[slots[mask]] = projected[mask]
        return flat.reshape(clipped.shape)

    def step_per_node(self, state: PrunedState) -> PrunedState:
        """The same round node by node: each uses only its own row and its edges' values."""
        layout, eta = self.layout, self.eta
        n, m = self.problem.shape
        plan_d = np.zeros_like(state.plan)
        for i in range(n):
            plan_d[i] = drone_proposal(
                state.plan[i], self.gamma[i], state.alpha[i], layout.drone_mask[i],
                self.problem.row_bounds[i], eta)
        flat_plan = np.append(state.plan.ravel(), 0.0)
        flat_delta = np.append(self.delta.ravel(), 0.0)
        flat_alpha = np.append(state.alpha.ravel(), 0.0)
        view_s = np.zeros(layout.slots.shape)
        for j in range(m):
            mine = layout.slots[j]  # this waypoint's edges (padding reads a zero)
            view_s[j] = waypoint_proposal(
                flat_plan[mine], flat_delta[mine], flat_alpha[mine], layout.waypoint_mask[j],
                self.problem.col_bounds[j], eta, summed=True)
        plan_s = layout.from_waypoints(view_s)
        plan, alpha = relaxed_edge_update(plan_d, plan_s, state.plan, state.alpha, eta, self.relaxation)
        return PrunedState(plan, alpha)

    # --- convergence -------------------------------------------------------------------

    def prices(self, state: PrunedState) -> FloatArray:
        """Each waypoint's price: its own term of the dual bound."""
        return waypoint_prices(self.problem, self.layout, self.delta + state.alpha)

    def certify(self, state: PrunedState, tolerance: float, always_bound: bool = False,
                deep: bool = False) -> Certificate:
        """Round the plan and prove (or not) the result optimal over the full network; `deep`:
        with price passes to Bellman-Ford's full depth (`DEEP_CHECK_EVERY`)."""
        problem, layout = self.problem, self.layout
        if self.certifier is not None:
            self.dropped_edges_bind = False
            assignment = round_assignment(problem, layout, state.plan)
            if assignment is None:
                # Two drones still want one waypoint: settle it greedily, which is often
                # already the optimum (the prices then prove it).
                assignment = greedy_assignment(problem, layout, state.plan)
            self.last_rounding = assignment
            prices = self.prices(state)
            passes = problem.shape[0] + 1 if deep else REPAIR_PASSES
            cert = self.certifier.certify(assignment, prices, tolerance, passes=passes, always_bound=always_bound)
            # A rounding that had to leave the table (a required drone found no free kept
            # waypoint) says as much as a bound that a dropped edge beats.
            self.dropped_edges_bind = self.certifier.dropped_edges_bind or self._leaves_table(assignment)
            if cert.certified:
                return cert
            # A second candidate from the dual side: every drone's best waypoint at the
            # waypoints' prices. Near a tie the plan may still split while the prices
            # already tell the drones apart.
            choice = best_response(problem, layout, self.certifier.kept_utility, prices)
            if choice is not None and not np.array_equal(choice, assignment):
                other = self.certifier.certify(choice, prices, tolerance, passes=passes)
                self.dropped_edges_bind |= self.certifier.dropped_edges_bind
                if other.certified:
                    return other
            return cert
        prices = self.prices(state)
        return certify(problem, layout.dense(state.plan), self.full_alpha(state, prices), tolerance)

    # --- a narrow table --------------------------------------------------------------

    def _leaves_table(self, assignment: np.ndarray) -> bool:
        if self.keep is None or self.certifier is None:
            return False
        drones = np.flatnonzero(assignment >= 0)
        return not bool(np.all(self.certifier.kept[drones, assignment[drones]]))

    def wants_wider(self, rounds_on_layout: int) -> bool:
        """Whether a narrow table should grow: the latest check proved its assignment optimal
        on the kept edges but not over the full network (a dropped edge is better), or it
        has gone `WIDEN_AFTER` rounds uncertified (a dropped edge can also keep the price
        passes from settling, so the first sign may never come)."""
        if self.keep is None:
            return False
        return self.dropped_edges_bind or rounds_on_layout >= WIDEN_AFTER

    def widened(self, state: PrunedState) -> tuple[PrunedADMM, PrunedState]:
        """The solver on a table `WIDEN_FACTOR` times wider (at most exact), warm from `state`."""
        exact = exact_keep_count(self.problem)
        assert self.keep is not None and exact is not None
        keep = self.keep * WIDEN_FACTOR
        wider = PrunedADMM(self.problem, self.eta_relative, self.relaxation, keep if keep < exact else None)
        plan, alpha = self.export(state)
        return wider, wider.warm_state(plan, alpha, self.prices(state))

    def full_alpha(self, state: PrunedState, prices: FloatArray) -> FloatArray:
        """Multipliers on every edge: kept ones as iterated, dropped ones priced by the waypoint."""
        problem = self.problem
        finite = np.isfinite(prices)
        priced = np.where(finite[None, :], np.where(finite, prices, 0.0)[None, :] - problem.delta, 1e30)
        keep = self.layout.keep_matrix()
        return np.where(keep, self.layout.dense(state.alpha), priced)

    def export(self, state: PrunedState) -> tuple[FloatArray, FloatArray]:
        """Plan and multipliers as (n, m) matrices, NaN off the kept edges (for warm restarts)."""
        return self.layout.dense(state.plan, np.nan), self.layout.dense(state.alpha, np.nan)

    def proven_state(self, assignment: np.ndarray, prices: FloatArray) -> PrunedState:
        """The iterate of a proven optimum: the plan is the assignment and the multipliers are
        its waypoints' prices (alpha = w - delta), a fixed point of the round (every drone's
        proposal is its own waypoint, every waypoint's its holder). A warm start from it
        starts at the old optimum."""
        plan = np.where(self.layout.drone_mask & (self.layout.cols == assignment[:, None]), 1.0, 0.0)
        return PrunedState(plan, self.initial_state(prices).alpha)

    def warm_state(self, plan: FloatArray, alpha: FloatArray, prices: FloatArray) -> PrunedState:
        """Carry (n, m) plan/multipliers over; NaN entries start drone-priced."""
        fresh = self.initial_state(prices)
        carried_plan = self.layout.gather(np.nan_to_num(plan, nan=0.0))
        known = self.layout.drone_mask & ~np.isnan(self.layout.gather(alpha))
        carried_alpha = np.where(known, self.layout.gather(np.nan_to_num(alpha, nan=0.0)), fresh.alpha)
        return PrunedState(np.where(known, carried_plan, 0.0), carried_alpha)
