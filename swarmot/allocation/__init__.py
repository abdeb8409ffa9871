"""The allocator: drones x waypoints by the paper's dynamic, distributed ADMM optimal transport.

`solve` is the one-shot entry point; `DynamicAllocator` is the long-lived solver a companion
runs (Alg. 2). Methods:

- "fast" (default): the paper's ADMM, accelerated (`fast.py`: exact pruning, drone-priced
  start, scale-free penalty, over-relaxation, price certificate); `eta` is relative (0.1).
- "admm": the paper's plain ADMM (Alg. 1, eta = 10 absolute), as published.
- "auction": Bertsekas' distributed auction with eps-scaling (`auction.py`), a baseline.
- "assignment", "highs": exact central references (`exact.py`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from swarmot.allocation.admm import PAPER_ETA, ADMMState, admm_step
from swarmot.allocation.auction import solve_auction
from swarmot.allocation.certificate import Certificate, certify, default_tolerance
from swarmot.allocation.dynamic import DynamicAllocator
from swarmot.allocation.exact import solve_assignment, solve_highs
from swarmot.allocation.fast import DEFAULT_ETA, run_fast
from swarmot.allocation.greedy import greedy_routes
from swarmot.allocation.prices import DenseCertifier
from swarmot.allocation.problem import BoolArray, Problem, make_problem

METHODS = ("fast", "admm", "auction", "assignment", "highs")

__all__ = [
    "AllocationResult",
    "DynamicAllocator",
    "METHODS",
    "Problem",
    "greedy_routes",
    "make_problem",
    "solve",
]


@dataclass(frozen=True)
class AllocationResult:
    """An allocation: `assignment[i]` is drone i's waypoint (-1: none), `matrix` the full 0/1 plan.

    For ADMM, `converged` means certified (gap <= tolerance, see `certificate.py`); the exact
    methods are converged by construction, with `iterations` 0 and gap 0. `seconds` runs
    from the validated problem to the final assignment (setup included); turning the
    solver's own tables into these dense matrices afterwards is not counted.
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


def solve(
    gamma: ArrayLike,
    delta: ArrayLike | None = None,
    *,
    method: str = "fast",
    row_bounds: ArrayLike | None = None,
    col_bounds: ArrayLike | None = None,
    edges: ArrayLike | None = None,
    eta: float | None = None,
    max_iterations: int = 20_000,
    tolerance: float | None = None,
) -> AllocationResult:
    """Allocate drones (rows) to waypoints (columns) maximising sum (gamma + delta) * plan.

    `eta`: ADMM penalty; None picks the method's default (fast: 0.1 relative to the
    utilities' scale; admm: the paper's 10). `max_iterations` caps ADMM iterations and
    auction rounds; `tolerance` is the certificate's absolute gap (default 1e-6 x scale).
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if eta is None:
        eta = PAPER_ETA if method == "admm" else DEFAULT_ETA
    if not (isinstance(eta, (int, float)) and np.isfinite(eta) and eta > 0):
        raise ValueError(f"eta must be a positive number, got {eta!r}")
    problem = make_problem(gamma, delta, row_bounds=row_bounds, col_bounds=col_bounds, edges=edges)
    started = time.perf_counter()
    tol = default_tolerance(problem) if tolerance is None else float(tolerance)
    if method == "fast":
        run = run_fast(problem, float(eta), tol, max_iterations)
        return _result(problem, run.certificate.matrix, run.iterations, run.certificate.certified,
                       run.certificate.gap, run.certificate.bound, method, run.seconds,
                       run.solver.layout.dense(run.state.plan), run.setup_seconds)
    if method == "auction":
        auction = solve_auction(problem, tol, max_rounds=max_iterations)
        c = auction.certificate
        return _result(problem, c.matrix, auction.rounds, c.certified, c.gap, c.bound, method,
                       time.perf_counter() - started, None, auction.setup_seconds)
    if method == "admm":
        state = ADMMState.zeros(problem.shape)
        cert: Certificate | None = None
        iterations = 0
        checker = DenseCertifier(problem) if problem.is_one_to_one else None
        setup = time.perf_counter() - started
        while iterations < max_iterations:
            state = admm_step(problem, state, eta)
            iterations += 1
            if checker is not None:
                cert = checker.certify(state.plan, state.alpha, tol)
            else:
                cert = certify(problem, state.plan, state.alpha, tol)
            if cert.certified:
                break
        assert cert is not None
        if not cert.certified:
            cert = certify(problem, state.plan, state.alpha, tol)
        return _result(problem, cert.matrix, iterations, cert.certified, cert.gap, cert.bound,
                       method, time.perf_counter() - started, state.plan, setup)
    matrix = solve_assignment(problem) if method == "assignment" else solve_highs(problem)
    seconds = time.perf_counter() - started
    return _result(problem, matrix, 0, True, 0.0, problem.value(matrix), method, seconds, None)


def _result(
    problem: Problem, matrix: BoolArray, iterations: int, converged: bool, gap: float,
    bound: float, method: str, seconds: float, plan: np.ndarray | None, setup: float = 0.0,
) -> AllocationResult:
    assignment = np.where(matrix.any(axis=1), np.argmax(matrix, axis=1), -1)
    return AllocationResult(
        assignment=assignment, matrix=matrix, value=problem.value(matrix), iterations=iterations,
        converged=converged, gap=gap, bound=bound, method=method,
        seconds=seconds, plan=plan, setup_seconds=setup,
    )
