"""`solve`: one call, one method, one `AllocationResult` (the shape of POT's `ot.solve`).

Methods, named by algorithm:

- "admm-bellman-ford" (default; "fast" is an alias): the pruned ADMM below, and alongside it,
  one Bellman-Ford price pass per round on an incumbent crossed with the ADMM's rounding and
  prices, cancelling the improving cycles the passes expose and carrying price falls down the
  pointer trees (`cycle_cancelling.py`, which also states the round model): a hybrid. The
  ADMM finds the neighbourhood of the optimum and the prices; the passes and the walks along
  their pointers carry prices along the long chains of nearly indifferent drones that a
  take-off field creates, and prove the optimum. Where it does not apply (bounds other than
  every drone one waypoint, waypoints optional) it is the pruned ADMM.
- "pruned-admm": the paper's ADMM on pruned edges, market-priced, scale-free, over-relaxed,
  stopped by a price certificate (`pruned_admm.py`); `eta` is relative (0.1).
- "admm": the paper's plain ADMM (Alg. 1, eta = 10 absolute), as published (`admm.py`).
- "auction": Bertsekas' distributed auction with eps-scaling (`auction.py`), a baseline.
- "assignment", "highs": exact central references (`exact.py`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from swarmot.allocation.certificate import default_tolerance
from swarmot.allocation.methods import ALIASES, METHODS, default_eta
from swarmot.allocation.problem import BoolArray, Problem, make_problem
from swarmot.allocation.stepping import PaperADMMStepper, PrunedADMMStepper, run


@dataclass(frozen=True)
class AllocationResult:
    """An allocation: `assignment[i]` is drone i's waypoint (-1: none), `matrix` the full 0/1 plan.

    For the distributed methods, `converged` means certified (gap <= tolerance, see
    `certificate.py`); the exact methods are converged by construction, with `iterations` 0
    and gap 0. `seconds` runs from the validated problem to the final assignment (setup
    included); turning the solver's own tables into these dense matrices afterwards is not
    counted.
    """

    assignment: np.ndarray
    matrix: BoolArray
    value: float
    iterations: int
    converged: bool
    gap: float
    bound: float
    method: str
    seconds: float
    plan: np.ndarray | None = None
    setup_seconds: float = 0.0  # of `seconds`: building the solver (pruning, tables), not iterating
    # Price passes the certificate checks ran on top of the rounds (each, like a round, one
    # exchange between neighbours; the cycle cancelling's pass per round is in the round).
    check_passes: int = 0


def solve(
    gamma: ArrayLike,
    delta: ArrayLike | None = None,
    *,
    method: str = "admm-bellman-ford",
    row_bounds: ArrayLike | None = None,
    col_bounds: ArrayLike | None = None,
    edges: ArrayLike | None = None,
    eta: float | None = None,
    max_iterations: int = 20_000,
    tolerance: float | None = None,
) -> AllocationResult:
    """Allocate drones (rows) to waypoints (columns) maximising sum (gamma + delta) * plan.

    `eta`: ADMM penalty; None picks the method's default (pruned and admm-bellman-ford: 0.1
    relative to the utilities' scale; admm: the paper's 10). `max_iterations` caps ADMM iterations and
    auction rounds; `tolerance` is the certificate's absolute gap (default 1e-6 x scale).
    """
    method = ALIASES.get(method, method)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)} (or 'fast')")
    if eta is None:
        eta = default_eta(method)
    if not (isinstance(eta, (int, float)) and np.isfinite(eta) and eta > 0):
        raise ValueError(f"eta must be a positive number, got {eta!r}")
    problem = make_problem(gamma, delta, row_bounds=row_bounds, col_bounds=col_bounds, edges=edges)
    started = time.perf_counter()
    tol = default_tolerance(problem) if tolerance is None else float(tolerance)
    if method in ("admm-bellman-ford", "pruned-admm", "admm"):
        stepper: PaperADMMStepper | PrunedADMMStepper = (
            PaperADMMStepper(problem, float(eta), tol) if method == "admm"
            else PrunedADMMStepper(problem, float(eta), tol, cycles=method == "admm-bellman-ford"))
        setup = time.perf_counter() - started
        cert = run(stepper, max_iterations)
        return _result(problem, cert.matrix, stepper.rounds, cert.certified, cert.gap, cert.bound,
                       method, time.perf_counter() - started, stepper.plan, setup, stepper.check_passes)
    if method == "auction":
        from swarmot.allocation.auction import solve_auction

        auction = solve_auction(problem, tol, max_rounds=max_iterations)
        c = auction.certificate
        return _result(problem, c.matrix, auction.rounds, c.certified, c.gap, c.bound, method,
                       time.perf_counter() - started, None, auction.setup_seconds, auction.check_passes)
    from swarmot.allocation.exact import solve_assignment, solve_highs

    matrix = solve_assignment(problem) if method == "assignment" else solve_highs(problem)
    seconds = time.perf_counter() - started
    return _result(problem, matrix, 0, True, 0.0, problem.value(matrix), method, seconds, None)


def _result(
    problem: Problem, matrix: BoolArray, iterations: int, converged: bool, gap: float,
    bound: float, method: str, seconds: float, plan: np.ndarray | None, setup: float = 0.0,
    check_passes: int = 0,
) -> AllocationResult:
    assignment = np.where(matrix.any(axis=1), np.argmax(matrix, axis=1), -1)
    return AllocationResult(
        assignment=assignment, matrix=matrix, value=problem.value(matrix), iterations=iterations,
        converged=converged, gap=gap, bound=bound, method=method,
        seconds=seconds, plan=plan, setup_seconds=setup, check_passes=check_passes,
    )
