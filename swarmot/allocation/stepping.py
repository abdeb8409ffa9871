"""The stepping loops: one round at a time, with its certificate, for `solve` and `DynamicAllocator`.

A stepper owns one network's solver and iterate. `step()` runs one synchronous round (and the
certificate check the schedule asks for); `certificate` is the latest check; `final()` is the
best certificate the iterate gives when rounds run out. `solve` steps a fresh one until it
is certified; `DynamicAllocator` keeps one per network and rebuilds it warm after a change.
So each loop (schedule, widening, fallbacks) exists once.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from swarmot.allocation.admm import ADMMState, admm_step
from swarmot.allocation.certificate import Certificate, certify
from swarmot.allocation.cycle_cancelling import CycleCancelling
from swarmot.allocation.dense_certifier import DenseCertifier
from swarmot.allocation.problem import FloatArray, Problem
from swarmot.allocation.pruned_admm import DEEP_CHECK_EVERY, DEFAULT_KEEP, PrunedADMM, PrunedState, check_due
from swarmot.allocation.rounding import round_assignment


class Stepper(Protocol):
    rounds: int
    certificate: Certificate | None

    def step(self) -> Certificate | None: ...

    def final(self) -> Certificate: ...

    @property
    def check_passes(self) -> int: ...


def certified(stepper: Stepper) -> bool:
    return stepper.certificate is not None and stepper.certificate.certified


def run(stepper: Stepper, max_rounds: int) -> Certificate:
    """Step until certified or `stepper.rounds` reaches `max_rounds`; the final certificate."""
    while stepper.rounds < max_rounds and not certified(stepper):
        stepper.step()
    return stepper.final()


class PaperADMMStepper:
    """The paper's Alg. 1 on the full network, certified after every round.

    One-to-one problems use the price certificate (`DenseCertifier`), others the general
    dual certificate of `certificate.py`.
    """

    def __init__(self, problem: Problem, eta: float, tolerance: float, state: ADMMState | None = None) -> None:
        self.problem = problem
        self.eta = float(eta)
        self.tolerance = float(tolerance)
        self.state = ADMMState.zeros(problem.shape) if state is None else state
        self._dense = DenseCertifier(problem) if problem.is_one_to_one else None
        self.rounds = 0
        self.certificate: Certificate | None = None

    @property
    def check_passes(self) -> int:
        """Price passes the certificate checks ran, on top of the rounds."""
        return 0 if self._dense is None else self._dense.prices.passes

    def step(self) -> Certificate:
        self.state = admm_step(self.problem, self.state, self.eta)
        self.rounds += 1
        self.certificate = self.current()
        return self.certificate

    def current(self) -> Certificate:
        """The certificate of the iterate as it stands (no round run)."""
        plan, alpha = self.state.plan, self.state.alpha
        if self._dense is not None:
            return self._dense.certify(plan, alpha, self.tolerance)
        return certify(self.problem, plan, alpha, self.tolerance)

    def final(self) -> Certificate:
        """The latest certificate, or the general one (its multiplier rounding can settle
        tied optima the price certificate's rounding misses)."""
        if self.certificate is not None and self.certificate.certified:
            return self.certificate
        return certify(self.problem, self.state.plan, self.state.alpha, self.tolerance)

    @property
    def plan(self) -> FloatArray:
        return self.state.plan


class PrunedADMMStepper:
    """The pruned ADMM (`pruned_admm.py`): checked on `check_due`'s schedule, the table widened
    when it asks (`PrunedADMM.wants_wider`), rebuilt warm.

    `cycles`: also run the cycle-cancelling price relaxation (`cycle_cancelling.py`), one
    pass per round on the better of its incumbent and the round's rounding, where it
    applies (every drone one waypoint, waypoints optional): the "admm-bellman-ford" method.
    `warm`: (plan, alpha, prices) as (n, m), (n, m), (m,) arrays, NaN on unknown edges,
    from an earlier network (`export`); None starts cold.
    """

    def __init__(
        self, problem: Problem, eta: float, tolerance: float, keep: int | None = DEFAULT_KEEP,
        warm: tuple[FloatArray, FloatArray, FloatArray] | None = None, cycles: bool = False,
    ) -> None:
        self.tolerance = float(tolerance)
        self.solver = PrunedADMM(problem, eta, keep=keep)
        self.state: PrunedState = self.solver.initial_state() if warm is None else self.solver.warm_state(*warm)
        self.cycles = self._cycles_for(self.solver, self.tolerance) if cycles else None
        self.rounds = 0
        self.rounds_on_layout = 0
        self.widened_at: list[int] = []  # rounds after which the table was widened
        self.certificate: Certificate | None = None
        self._earlier_passes = 0  # check passes of certifiers replaced by widening

    @staticmethod
    def _cycles_for(solver: PrunedADMM, tolerance: float) -> CycleCancelling | None:
        if solver.certifier is None or not solver.problem.is_rectangular_assignment:
            return None
        return CycleCancelling(solver.problem, solver.layout, solver.certifier, tolerance)

    @property
    def check_passes(self) -> int:
        """Price passes the certificate checks ran, on top of the rounds (the cycle
        cancelling's one pass per round rides on the round's exchange)."""
        certifier = self.solver.certifier
        return self._earlier_passes + (0 if certifier is None else certifier.passes)

    @property
    def keep(self) -> int | None:
        """The table's width (None: exact), kept by the dynamic allocator across changes."""
        return self.solver.keep

    def step(self) -> Certificate | None:
        solver = self.solver
        self.state = solver.step(self.state)
        self.rounds += 1
        self.rounds_on_layout += 1
        rounding = None
        if check_due(self.rounds_on_layout):
            deep = self.rounds_on_layout % DEEP_CHECK_EVERY == 0
            self.certificate = solver.certify(self.state, self.tolerance, deep=deep)
            if certified(self):
                return self.certificate
            rounding = solver.last_rounding
        if self.cycles is not None:
            # Between checks only the cheap rounding (each drone's largest entry) is offered;
            # the checks' greedy one costs about a round.
            if rounding is None:
                rounding = round_assignment(solver.problem, solver.layout, self.state.plan)
            self.cycles.offer(rounding, solver.prices(self.state))
            # No incumbent yet while every rounding needs an edge off a narrow table.
            if self.cycles.own is not None:
                # The bound at the pass's prices is checked after every pass, settled or
                # not: prices that still fall by hairs can leave the gap within tolerance.
                self.cycles.step()
                cert = self.cycles.certificate(self.tolerance)
                if cert.certified:
                    # The ADMM iterate takes the proven optimum, so a warm start after the
                    # next change starts there, not from the rougher iterate of this round.
                    self.state = solver.proven_state(self.cycles.own, self.cycles.prices)
                    self.certificate = cert
                    return cert
                solver.dropped_edges_bind |= solver.certifier is not None and solver.certifier.dropped_edges_bind
        if not certified(self) and solver.wants_wider(self.rounds_on_layout):
            self._widen()
        return self.certificate

    def _widen(self) -> None:
        old, cycles = self.solver, self.cycles
        self._earlier_passes += 0 if old.certifier is None else old.certifier.passes
        self.solver, self.state = old.widened(self.state)
        self.rounds_on_layout = 0
        self.widened_at.append(self.rounds)
        if cycles is not None:
            self.cycles = self._cycles_for(self.solver, self.tolerance)
            if self.cycles is not None and cycles.own is not None:
                # The incumbent and its prices carry over: the wider table holds every kept edge.
                self.cycles.offer(cycles.own, cycles.prices)

    def current(self) -> Certificate:
        return self.solver.certify(self.state, self.tolerance)

    def final(self) -> Certificate:
        """The latest certificate if it holds; else the better of the plan's rounding and the
        cycle cancelling's incumbent, each with the bound its prices give."""
        if self.certificate is not None and self.certificate.certified:
            return self.certificate
        cert = self.solver.certify(self.state, self.tolerance, always_bound=True)
        if self.cycles is not None and self.cycles.own is not None and self.cycles.value > cert.value:
            return self.cycles.certificate(self.tolerance)
        return cert

    @property
    def plan(self) -> FloatArray:
        return self.solver.layout.dense(self.state.plan)

    def export(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Plan, multipliers (NaN off the table) and finite waypoint prices, for a warm start."""
        plan, alpha = self.solver.export(self.state)
        prices = self.solver.prices(self.state)
        return plan, alpha, np.where(np.isfinite(prices), prices, 0.0)
