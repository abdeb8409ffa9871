"""The dynamic solver of the paper's Alg. 2: one long-lived ADMM iterate over a changing network.

Drones and waypoints are named by ids. Removing a node drops its row or column of plan and
multipliers; adding one starts its row or column at zero; changing utilities keeps everything.
The solver then re-converges from where it was. A companion calls `step()` from its loop: once
the current network is certified, `step()` costs nothing until something changes.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from swarmot.allocation.admm import PAPER_ETA, ADMMState, admm_step
from swarmot.allocation.certificate import Certificate, certify
from swarmot.allocation.problem import FloatArray, Problem, default_bounds, make_problem

NodeId = Hashable


class DynamicAllocator:
    """Warm ADMM over drones x waypoints keyed by ids; bounds follow `default_bounds`."""

    def __init__(
        self,
        drone_ids: Sequence[NodeId],
        waypoint_ids: Sequence[NodeId],
        gamma: ArrayLike,
        delta: ArrayLike | None = None,
        *,
        eta: float = PAPER_ETA,
        tolerance: float | None = None,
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
        self.eta = float(eta)
        self.tolerance = tolerance
        self._state = ADMMState.zeros(self._gamma.shape)
        self._problem: Problem | None = None
        self._certificate: Certificate | None = None
        self.iterations = 0
        self.iterations_since_change = 0

    # --- the network -------------------------------------------------------------------

    @property
    def drones(self) -> list[NodeId]:
        return list(self._drones)

    @property
    def waypoints(self) -> list[NodeId]:
        return list(self._waypoints)

    def remove_drone(self, drone: NodeId) -> None:
        i = self._drones.index(drone)
        self._drones.pop(i)
        self._drop(axis=0, index=i)

    def remove_waypoint(self, waypoint: NodeId) -> None:
        j = self._waypoints.index(waypoint)
        self._waypoints.pop(j)
        self._drop(axis=1, index=j)

    def add_drone(self, drone: NodeId, gamma_row: ArrayLike, delta_row: ArrayLike | None = None) -> None:
        if drone in self._drones:
            raise ValueError(f"drone {drone!r} is already in the network")
        m = len(self._waypoints)
        self._drones.append(drone)
        self._grow(axis=0, gamma=gamma_row, delta=delta_row, length=m)

    def add_waypoint(
        self, waypoint: NodeId, gamma_col: ArrayLike, delta_col: ArrayLike | None = None
    ) -> None:
        if waypoint in self._waypoints:
            raise ValueError(f"waypoint {waypoint!r} is already in the network")
        n = len(self._drones)
        self._waypoints.append(waypoint)
        self._grow(axis=1, gamma=gamma_col, delta=delta_col, length=n)

    def set_utilities(self, gamma: ArrayLike | None = None, delta: ArrayLike | None = None) -> None:
        """Replace gamma and/or delta (current drone x waypoint order), keeping the iterate."""
        shape = (len(self._drones), len(self._waypoints))
        if gamma is not None:
            self._gamma = _shaped(gamma, shape, "gamma")
        if delta is not None:
            self._delta = _shaped(delta, shape, "delta")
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
        """One ADMM round and a fresh certificate; free once certified and unchanged."""
        if self.converged:
            assert self._certificate is not None
            return self._certificate
        problem = self.problem
        self._state = admm_step(problem, self._state, self.eta)
        self.iterations += 1
        self.iterations_since_change += 1
        self._certificate = certify(problem, self._state.plan, self._state.alpha, self.tolerance)
        return self._certificate

    def run(self, max_iterations: int = 10_000) -> bool:
        """Step until certified or `max_iterations` more rounds; returns `converged`."""
        for _ in range(max_iterations):
            if self.step().certified:
                break
        return self.converged

    def assignment(self) -> dict[NodeId, NodeId | None]:
        """Each drone's waypoint under the latest rounding (None: no waypoint for it)."""
        cert = self._certificate or certify(self.problem, self._state.plan, self._state.alpha, self.tolerance)
        out: dict[NodeId, NodeId | None] = {}
        for i, drone in enumerate(self._drones):
            cols = np.flatnonzero(cert.matrix[i])
            out[drone] = self._waypoints[int(cols[0])] if cols.size else None
        return out

    # --- internals ---------------------------------------------------------------------

    def _changed(self) -> None:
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
