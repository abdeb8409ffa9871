"""The paper's ADMM (Alg. 1) with linear utilities, in per-node and vectorised forms.

Per-node form: what one drone, one waypoint and one edge compute.

- drone i (eq. 5): `plan_d[i] = P_i(plan[i] + (gamma[i] - alpha[i]) / eta)`
- waypoint j (eq. 6): `plan_s[:, j] = P_j(plan[:, j] + (delta[:, j] + alpha[:, j]) / eta)`
- edge (i, j) (eq. 7-8): `plan = (plan_d + plan_s) / 2`, `alpha += eta / 2 * (plan_d - plan_s)`

where P projects onto the node's own flow bounds (`projection.py`). A drone needs only its
row of gamma, plan and alpha; a waypoint only its column; an edge only the two proposals.
The vectorised form runs every node at once through the same batched projection, so both forms
produce identical numbers (the tests check bit-equality).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmot.allocation.methods import PAPER_ETA
from swarmot.allocation.problem import BoolArray, FloatArray, Problem
from swarmot.allocation.projection import project_capped_simplex, segment_sums


@dataclass
class ADMMState:
    """The iterate a (dynamic) solver carries: consensus plan and multipliers."""

    plan: FloatArray
    alpha: FloatArray

    @classmethod
    def zeros(cls, shape: tuple[int, int]) -> ADMMState:
        return cls(np.zeros(shape), np.zeros(shape))


# --- per-node form -----------------------------------------------------------------------


def drone_proposal(
    plan_row: FloatArray,
    gamma_row: FloatArray,
    alpha_row: FloatArray,
    edges_row: BoolArray,
    bounds: FloatArray,
    eta: float,
) -> FloatArray:
    """Drone i's proposal (eq. 5) from its own utilities and the shared plan/multipliers."""
    target = plan_row + (gamma_row - alpha_row) / eta
    proposal: FloatArray = project_capped_simplex(
        target[None, :], edges_row[None, :], bounds[0:1], bounds[1:2]
    )[0]
    return proposal


def waypoint_proposal(
    plan_col: FloatArray,
    delta_col: FloatArray,
    alpha_col: FloatArray,
    edges_col: BoolArray,
    bounds: FloatArray,
    eta: float,
    summed: bool = False,
) -> FloatArray:
    """Waypoint j's proposal (eq. 6) from its own utilities and the shared plan/multipliers.

    `summed`: total its edges with `segment_sums`, as the accelerated solver's vectorised
    waypoint step does (the paper's form sums rows with `row_sums`).
    """
    target = plan_col + (delta_col + alpha_col) / eta
    totals = None
    if summed:
        kept = np.clip(target[edges_col], 0.0, 1.0)
        totals = segment_sums(kept, np.zeros(1, dtype=np.intp)) if kept.size else np.zeros(1)
    proposal: FloatArray = project_capped_simplex(
        target[None, :], edges_col[None, :], bounds[0:1], bounds[1:2], totals
    )[0]
    return proposal


def edge_update(
    plan_d: FloatArray, plan_s: FloatArray, alpha: FloatArray, eta: float
) -> tuple[FloatArray, FloatArray]:
    """Consensus and multiplier update (eq. 7-8); elementwise, so any edge can do its own."""
    return (plan_d + plan_s) / 2.0, alpha + eta / 2.0 * (plan_d - plan_s)


# --- vectorised form ---------------------------------------------------------------------


def drone_proposals(problem: Problem, plan: FloatArray, alpha: FloatArray, eta: float) -> FloatArray:
    """Every drone's eq. (5) at once."""
    target = plan + (problem.gamma - alpha) / eta
    return project_capped_simplex(
        target, problem.edges, problem.row_bounds[:, 0], problem.row_bounds[:, 1]
    )


def waypoint_proposals(
    problem: Problem, plan: FloatArray, alpha: FloatArray, eta: float
) -> FloatArray:
    """Every waypoint's eq. (6) at once (columns projected as rows of the transpose)."""
    target = (plan + (problem.delta + alpha) / eta).T
    return project_capped_simplex(
        np.ascontiguousarray(target),
        np.ascontiguousarray(problem.edges.T),
        problem.col_bounds[:, 0],
        problem.col_bounds[:, 1],
    ).T


def admm_step(problem: Problem, state: ADMMState, eta: float = PAPER_ETA) -> ADMMState:
    """One synchronous round of Alg. 1 over the whole network."""
    plan_d = drone_proposals(problem, state.plan, state.alpha, eta)
    plan_s = waypoint_proposals(problem, state.plan, state.alpha, eta)
    return ADMMState(*edge_update(plan_d, plan_s, state.alpha, eta))


def admm_step_per_node(problem: Problem, state: ADMMState, eta: float = PAPER_ETA) -> ADMMState:
    """The same round as `admm_step`, computed node by node as the swarm would."""
    n, m = problem.shape
    plan_d = np.zeros((n, m))
    plan_s = np.zeros((n, m))
    for i in range(n):
        plan_d[i] = drone_proposal(
            state.plan[i], problem.gamma[i], state.alpha[i], problem.edges[i],
            problem.row_bounds[i], eta,
        )
    for j in range(m):
        plan_s[:, j] = waypoint_proposal(
            np.ascontiguousarray(state.plan[:, j]), np.ascontiguousarray(problem.delta[:, j]),
            np.ascontiguousarray(state.alpha[:, j]), np.ascontiguousarray(problem.edges[:, j]),
            problem.col_bounds[j], eta,
        )
    return ADMMState(*edge_update(plan_d, plan_s, state.alpha, eta))
