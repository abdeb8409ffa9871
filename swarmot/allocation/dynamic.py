"""The dynamic solver of the paper's Alg. 2: one long-lived ADMM iterate over a changing network.

Drones and waypoints are named by ids. A companion calls `step()` from its loop: once the
current network is certified, `step()` costs nothing until something changes.

Three methods, one interface:

- `method="admm-bellman-ford"` (default; "fast" is an alias): the pruned ADMM below with the
  cycle-cancelling price relaxation beside it (`cycle_cancelling.py`), rebuilt on every change
  from the warm ADMM's prices and rounding.
- `method="pruned-admm"`: the pruned ADMM of `pruned_admm.py`. Its iterate lives on the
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

from collections.abc import Callable, Hashable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from swarmot.allocation.admm import ADMMState
from swarmot.allocation.certificate import Certificate, default_tolerance
from swarmot.allocation.methods import default_eta
from swarmot.allocation.problem import FloatArray, Problem, default_bounds, make_problem
from swarmot.allocation.pruned_admm import DEFAULT_KEEP
from swarmot.allocation.stepping import PaperADMMStepper, PrunedADMMStepper

NodeId = Hashable
ALIASES = {"fast": "admm-bellman-ford"}
DYNAMIC_METHODS = ("admm-bellman-ford", "pruned-admm", "admm")


class DynamicAllocator:
    """Warm ADMM over drones x waypoints keyed by ids; bounds follow `default_bounds`.

    `method`: "admm-bellman-ford" (default; alias "fast"), "pruned-admm" (`pruned_admm.py`) or
    "admm" (the paper's). `eta`: None for the method's default (the pruned ones: 0.1,
    relative to the utilities' scale; admm: 10, absolute). `tolerance`: the certificate's
    absolute gap (default 1e-6 x the largest |utility|).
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
        method: str = "admm-bellman-ford",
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
        method = ALIASES.get(method, method)
        if method not in DYNAMIC_METHODS:
            raise ValueError(f"unknown method {method!r}; choose one of {', '.join(DYNAMIC_METHODS)} (or 'fast')")
        self.method = method
        self.eta = float(eta) if eta is not None else default_eta(method)
        if not (np.isfinite(self.eta) and self.eta > 0):
            raise ValueError(f"eta must be a positive number, got {eta!r}")
        self.tolerance = tolerance
        # The iterate between networks: the paper's as (n, m) matrices; the pruned method's as
        # (n, m) plan, multipliers with NaN on unknown edges, and waypoint prices for warm starts.
        self._state = ADMMState.zeros(self._gamma.shape)
        self._alpha_known = np.full(self._gamma.shape, np.nan)
        self._prices = np.zeros(len(self._waypoints))
        self._carried = False  # whether the pruned iterate above came from an earlier network
        self._stepper: PaperADMMStepper | PrunedADMMStepper | None = None
        self._problem: Problem | None = None
        self._certificate: Certificate | None = None
        self.iterations = 0
        self.iterations_since_change = 0
        # The pruned method's table width (`pruned_admm.DEFAULT_KEEP` first; None: exact).
        # Widened when the certificate asks; kept across changes, which rarely make a mission easier.
        self._keep: int | None = DEFAULT_KEEP

    # --- the network -------------------------------------------------------------------

    @property
    def drones(self) -> list[NodeId]:
        return list(self._drones)

    @property
    def waypoints(self) -> list[NodeId]:
        return list(self._waypoints)

    def remove_drone(self, drone: NodeId) -> None:
        i = self._drones.index(drone)
        held = self._certificate.matrix[i] if self.converged and self._certificate is not None else None
        self._sync_out()
        if held is not None and self.method != "admm":
            # The waypoint it held charges nothing until someone bids for it: its edges restart
            # drone-priced at price 0 (a proven iterate would otherwise keep its old price).
            self._prices = np.where(held, 0.0, self._prices)
            self._alpha_known[:, held] = np.nan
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

        The pruned method checks on the rounds `pruned_admm.check_due` names; between
        checks the certificate (and `assignment()`) is the previous round's.
        """
        if self.converged:
            assert self._certificate is not None
            return self._certificate
        stepper = self._current_stepper()
        stepper.step()
        if isinstance(stepper, PrunedADMMStepper):
            self._keep = stepper.keep
        self._certificate = stepper.certificate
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

    def _current_stepper(self) -> PaperADMMStepper | PrunedADMMStepper:
        """The stepper for the current network, built (and warm-started) on first use."""
        if self._stepper is None:
            problem = self.problem
            tol = self._tolerance(problem)
            if self.method == "admm":
                self._stepper = PaperADMMStepper(problem, self.eta, tol, self._state)
            else:
                warm = (self._state.plan, self._alpha_known, self._prices) if self._carried else None
                self._stepper = PrunedADMMStepper(problem, self.eta, tol, keep=self._keep, warm=warm,
                                                  cycles=self.method == "admm-bellman-ford")
        return self._stepper

    def _sync_out(self) -> None:
        """Before the network changes: park the iterate as (n, m) matrices."""
        stepper, self._stepper = self._stepper, None
        if isinstance(stepper, PaperADMMStepper):
            self._state = stepper.state
        elif isinstance(stepper, PrunedADMMStepper):
            plan, self._alpha_known, self._prices = stepper.export()
            self._state = ADMMState(np.nan_to_num(plan, nan=0.0), self._state.alpha)
            self._carried = True

    def _current_certificate(self) -> Certificate:
        return self._current_stepper().current()

    def _changed(self) -> None:
        self._stepper = None
        self._problem = None
        self._certificate = None
        self.iterations_since_change = 0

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
        insert: Callable[[FloatArray, FloatArray], FloatArray] = (
            (lambda a, v: np.vstack([a, v[None, :]])) if axis == 0 else (lambda a, v: np.hstack([a, v[:, None]]))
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
