"""The dynamic solver of the paper's Alg. 2: one long-lived ADMM iterate over a changing network.

Drones and waypoints are named by ids. A companion calls `step()` from its loop: once the
current network is certified, `step()` costs nothing until something changes.

Two methods, one interface:

- `method="fast"` (default): the accelerated ADMM of `fast.py`. Its iterate lives on the
  pruned edges; across a change it is carried over edge by edge, with waypoint prices for
  everything new: an edge that appears (a new drone or waypoint, or one that enters a
  drone's kept list), or whose drone-side utility gamma changed, restarts drone-priced
  (alpha = w_j - delta_ij, as a cold start does with w = 0); a change of delta is absorbed
  by the multiplier (alpha -= change), which leaves the waypoint's view unchanged and lets
  the drones re-bid. `eta` is relative to the utilities' scale (default 0.1).
- `method="admm"`: the paper's plain ADMM (eta = 10 absolute): removing a node drops its row
  or column, adding one starts it at zero, changing utilities keeps everything.

In a companion loop: `if not alloc.converged: alloc.step()` (or `alloc.run(k)` for k rounds
per tick). `converged` reads the cached certificate; `step()` returns at once while certified;
any change (remove/add/set_utilities with different values) clears it; `assignment()` is
valid (every bound met) at every round, certified or not.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from swarmot.allocation.admm import PAPER_ETA, ADMMState, admm_step
from swarmot.allocation.certificate import Certificate, certify, default_tolerance
from swarmot.allocation.fast import DEFAULT_ETA, DEFAULT_KEEP, FastADMM, FastState, check_due
from swarmot.allocation.prices import DenseCertifier
from swarmot.allocation.problem import FloatArray, Problem, default_bounds, make_problem

NodeId = Hashable


class DynamicAllocator:
    """Warm ADMM over drones x waypoints keyed by ids; bounds follow `default_bounds`.

    `method`: "fast" (default, `fast.py`) or "admm" (the paper's). `eta`: None for the
    method's default (fast: 0.1, relative to the utilities' scale; admm: 10, absolute).
    `tolerance`: the certificate's absolute gap (default 1e-6 x the largest |utility|).
    """

    def __init__(
        self,
        drone_ids: Sequence[NodeId],
        waypoint_ids: Sequence[NodeId],
        gamma: ArrayLike,
        delta: ArrayLike | None = None,
        *,
        eta: float | None = None,
        tolerance: float | None = None,
        method: str = "fast",
    ) -> None:
        self._drones = list(drone_ids)
        self._waypoints = list(waypoint_ids)
        self._gamma = np.array(gamma, dtype=float).reshape(len(self._drones), len(self._waypoints))
        self._delta = (
            np.zeros_like(self._gamma)
            if delta is None
            else np.array(delta, dtype=float).reshape(self._gamma.shape)
        )
        self._check_unique()
        if method not in ("fast", "admm"):
            raise ValueError(f"unknown method {method!r}; choose 'fast' or 'admm'")
        self.method = method
        self.eta = float(eta) if eta is not None else (DEFAULT_ETA if method == "fast" else PAPER_ETA)
        if not (np.isfinite(self.eta) and self.eta > 0):
            raise ValueError(f"eta must be a positive number, got {eta!r}")
        self.tolerance = tolerance
        self._state = ADMMState.zeros(self._gamma.shape)
        # Fast method: the live solver, its iterate, and the waypoint prices for warm starts.
        # Between changes the iterate is kept as (n, m) matrices with NaN on unknown edges.
        self._alpha_known = np.full(self._gamma.shape, np.nan)
        self._prices = np.zeros(len(self._waypoints))
        self._fast: FastADMM | None = None
        self._fast_state: FastState | None = None
        self._dense_checker: DenseCertifier | None = None
        self._problem: Problem | None = None
        self._certificate: Certificate | None = None
        self.iterations = 0
        self.iterations_since_change = 0
        # The fast method's table width (`fast.DEFAULT_KEEP` first; None: exact). Widened when
        # the certificate asks; kept across changes, which rarely make a mission easier.
        self._keep: int | None = DEFAULT_KEEP
        self._rounds_on_layout = 0

    # --- the network -------------------------------------------------------------------

    @property
    def drones(self) -> list[NodeId]:
        return list(self._drones)

    @property
    def waypoints(self) -> list[NodeId]:
        return list(self._waypoints)

    def remove_drone(self, drone: NodeId) -> None:
        i = self._drones.index(drone)
        self._sync_out()
        self._drones.pop(i)
        self._drop(axis=0, index=i)

    def remove_waypoint(self, waypoint: NodeId) -> None:
        j = self._waypoints.index(waypoint)
        self._sync_out()
        self._waypoints.pop(j)
        self._prices = np.delete(self._prices, j)
        self._drop(axis=1, index=j)

    def add_drone(self, drone: NodeId, gamma_row: ArrayLike, delta_row: ArrayLike | None = None) -> None:
        if drone in self._drones:
            raise ValueError(f"drone {drone!r} is already in the network")
        m = len(self._waypoints)
        self._sync_out()
        self._drones.append(drone)
        self._grow(axis=0, gamma=gamma_row, delta=delta_row, length=m)

    def add_waypoint(
        self, waypoint: NodeId, gamma_col: ArrayLike, delta_col: ArrayLike | None = None
    ) -> None:
        if waypoint in self._waypoints:
            raise ValueError(f"waypoint {waypoint!r} is already in the network")
        n = len(self._drones)
        self._sync_out()
        self._waypoints.append(waypoint)
        self._prices = np.append(self._prices, 0.0)
        self._grow(axis=1, gamma=gamma_col, delta=delta_col, length=n)

    def set_utilities(self, gamma: ArrayLike | None = None, delta: ArrayLike | None = None) -> None:
        """Replace gamma and/or delta (current drone x waypoint order), keeping the iterate."""
        shape = (len(self._drones), len(self._waypoints))
        new_gamma = self._gamma if gamma is None else _shaped(gamma, shape, "gamma")
        new_delta = self._delta if delta is None else _shaped(delta, shape, "delta")
        if np.array_equal(new_gamma, self._gamma) and np.array_equal(new_delta, self._delta):
            return
        self._sync_out()
        # Fast warm start: a delta change moves into the multiplier; a gamma change restarts
        # that edge drone-priced (module docstring).
        self._alpha_known = np.where(new_gamma != self._gamma, np.nan,
                                     self._alpha_known - (new_delta - self._delta))
        self._gamma, self._delta = new_gamma, new_delta
        self._changed()

    # --- iterating ---------------------------------------------------------------------

    @property
    def problem(self) -> Problem:
        if self._problem is None:
            rows, cols = default_bounds(len(self._drones), len(self._waypoints))
            self._problem = make_problem(self._gamma, self._delta, row_bounds=rows, col_bounds=cols)
        return self._problem

    @property
    def converged(self) -> bool:
        return self._certificate is not None and self._certificate.certified

    @property
    def certificate(self) -> Certificate | None:
        return self._certificate

    def step(self) -> Certificate:
        """One ADMM round and the latest certificate; free once certified and unchanged.

        The fast method checks on the rounds `check_due` names; between checks the
        certificate (and `assignment()`) is the previous round's.
        """
        if self.converged:
            assert self._certificate is not None
            return self._certificate
        problem = self.problem
        if self.method == "fast":
            solver = self._solver()
            assert self._fast_state is not None
            self._fast_state = solver.step(self._fast_state)
            self._rounds_on_layout += 1
            if check_due(self._rounds_on_layout):
                self._certificate = solver.certify(self._fast_state, self._tolerance(problem))
            if not self.converged and solver.wants_wider(self._rounds_on_layout):
                self._fast, self._fast_state = solver.widened(self._fast_state)
                self._keep, self._rounds_on_layout = self._fast.keep, 0
        else:
            self._state = admm_step(problem, self._state, self.eta)
            if problem.is_one_to_one:
                if self._dense_checker is None:
                    self._dense_checker = DenseCertifier(problem)
                self._certificate = self._dense_checker.certify(
                    self._state.plan, self._state.alpha, self._tolerance(problem))
            else:
                self._certificate = certify(problem, self._state.plan, self._state.alpha, self.tolerance)
        self.iterations += 1
        self.iterations_since_change += 1
        assert self._certificate is not None  # the first round after any change is checked
        return self._certificate

    def run(self, max_iterations: int = 10_000) -> bool:
        """Step until certified or `max_iterations` more rounds; returns `converged`."""
        for _ in range(max_iterations):
            if self.step().certified:
                break
        return self.converged

    def assignment(self) -> dict[NodeId, NodeId | None]:
        """Each drone's waypoint under the latest rounding (None: no waypoint for it)."""
        cert = self._certificate or self._current_certificate()
        out: dict[NodeId, NodeId | None] = {}
        for i, drone in enumerate(self._drones):
            cols = np.flatnonzero(cert.matrix[i])
            out[drone] = self._waypoints[int(cols[0])] if cols.size else None
        return out

    # --- internals ---------------------------------------------------------------------

    def _tolerance(self, problem: Problem) -> float:
        return default_tolerance(problem) if self.tolerance is None else float(self.tolerance)

    def _solver(self) -> FastADMM:
        """The fast solver for the current network, built (and warm-started) on first use."""
        if self._fast is None:
            self._fast = FastADMM(self.problem, self.eta, keep=self._keep)
            self._fast_state = self._fast.warm_state(self._state.plan, self._alpha_known, self._prices)
        return self._fast

    def _sync_out(self) -> None:
        """Before the network changes: park the fast iterate as (n, m) matrices."""
        if self._fast is None or self._fast_state is None:
            return
        plan, alpha = self._fast.export(self._fast_state)
        prices = self._fast.prices(self._fast_state)
        self._state = ADMMState(np.nan_to_num(plan, nan=0.0), self._state.alpha)
        self._alpha_known = alpha
        self._prices = np.where(np.isfinite(prices), prices, 0.0)
        self._fast = None
        self._fast_state = None

    def _current_certificate(self) -> Certificate:
        if self.method == "fast":
            solver = self._solver()
            assert self._fast_state is not None
            return solver.certify(self._fast_state, self._tolerance(self.problem))
        return certify(self.problem, self._state.plan, self._state.alpha, self.tolerance)

    def _changed(self) -> None:
        self._dense_checker = None
        self._fast = None
        self._fast_state = None
        self._problem = None
        self._certificate = None
        self.iterations_since_change = 0
        self._rounds_on_layout = 0

    def _drop(self, axis: int, index: int) -> None:
        self._gamma = np.delete(self._gamma, index, axis=axis)
        self._delta = np.delete(self._delta, index, axis=axis)
        self._state = ADMMState(
            np.delete(self._state.plan, index, axis=axis),
            np.delete(self._state.alpha, index, axis=axis),
        )
        self._alpha_known = np.delete(self._alpha_known, index, axis=axis)
        self._changed()

    def _grow(self, axis: int, gamma: ArrayLike, delta: ArrayLike | None, length: int) -> None:
        g = _shaped(gamma, (length,), "utilities of the new node")
        d = np.zeros(length) if delta is None else _shaped(delta, (length,), "utilities of the new node")
        insert = (lambda a, v: np.vstack([a, v[None, :]])) if axis == 0 else (
            lambda a, v: np.hstack([a, v[:, None]])
        )
        self._gamma = insert(self._gamma, g)
        self._delta = insert(self._delta, d)
        zeros = np.zeros(length)
        self._state = ADMMState(insert(self._state.plan, zeros), insert(self._state.alpha, zeros))
        self._alpha_known = insert(self._alpha_known, np.full(length, np.nan))
        self._changed()

    def _check_unique(self) -> None:
        if len(set(self._drones)) != len(self._drones):
            raise ValueError("drone ids must be unique")
        if len(set(self._waypoints)) != len(self._waypoints):
            raise ValueError("waypoint ids must be unique")


def _shaped(value: ArrayLike, shape: tuple[int, ...], name: str) -> FloatArray:
    arr = np.array(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr
