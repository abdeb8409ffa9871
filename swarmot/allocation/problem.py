"""The allocation problem of the paper's eq. (1): drones x waypoints, linear utilities, flow bounds.

A `Problem` is validated once, at construction, so every solver can trust it. Every defect a
user can make (NaN utilities, shapes that disagree, bounds that cannot all hold, an empty
network) raises `ValueError` with a message naming what is wrong, never a numpy traceback.

Flow bounds are whole numbers: a drone takes a whole number of waypoints and a waypoint is
visited by a whole number of drones. With integral bounds the constraint matrix of eq. (1) is
totally unimodular, so the linear program has an integral optimum and "rounding" a converged
plan to an assignment loses nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class Problem:
    """A validated instance: `gamma`, `delta` (n, m); bounds (n, 2) and (m, 2); `edges` (n, m)."""

    gamma: FloatArray
    delta: FloatArray
    row_bounds: FloatArray
    col_bounds: FloatArray
    edges: BoolArray
    utility: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "utility", np.where(self.edges, self.gamma + self.delta, 0.0))

    @property
    def shape(self) -> tuple[int, int]:
        return self.gamma.shape

    @property
    def is_one_to_one(self) -> bool:
        """Every drone at most one waypoint, every waypoint at most one drone."""
        return bool(np.all(self.row_bounds[:, 1] <= 1) and np.all(self.col_bounds[:, 1] <= 1))

    @property
    def is_rectangular_assignment(self) -> bool:
        """Every drone exactly one waypoint, every waypoint at most one drone and none required:
        the mission's case (`default_bounds` with enough waypoints)."""
        rows, cols = self.row_bounds, self.col_bounds
        return bool(np.all(rows == 1.0) and np.all(cols[:, 0] == 0) and np.all(cols[:, 1] <= 1))

    def value(self, matrix: ArrayLike) -> float:
        """Total utility (gamma + delta) of a plan or 0/1 assignment matrix."""
        return float(np.sum(self.utility * np.asarray(matrix, dtype=float)))

    def scale(self) -> float:
        """A utility scale (largest |gamma + delta| on an edge), for relative tolerances."""
        return float(np.max(np.abs(self.utility), initial=0.0)) or 1.0


def default_bounds(n_drones: int, n_waypoints: int) -> tuple[FloatArray, FloatArray]:
    """One waypoint per drone (exactly one when there are enough), each waypoint at most once."""
    drone_min = 1.0 if n_waypoints >= n_drones else 0.0
    rows = np.tile([drone_min, 1.0], (n_drones, 1))
    cols = np.tile([0.0, 1.0], (n_waypoints, 1))
    return rows, cols


def make_problem(
    gamma: ArrayLike,
    delta: ArrayLike | None = None,
    *,
    row_bounds: ArrayLike | None = None,
    col_bounds: ArrayLike | None = None,
    edges: ArrayLike | None = None,
) -> Problem:
    """Validate the inputs and build a `Problem`.

    `delta` defaults to zeros (only the sum gamma + delta sets the optimum). Bounds are pairs
    `(lower, upper)` per drone / per waypoint, or a single pair for all; they default to
    `default_bounds`. `edges` defaults to every drone allowed to every waypoint.
    """
    gamma_arr = _utility_matrix(gamma, "gamma")
    n, m = gamma_arr.shape
    delta_arr = np.zeros_like(gamma_arr) if delta is None else _utility_matrix(delta, "delta")
    if delta_arr.shape != gamma_arr.shape:
        raise ValueError(
            f"gamma and delta must have the same shape: gamma is {n}x{m}, "
            f"delta is {delta_arr.shape[0]}x{delta_arr.shape[1]}"
        )
    edge_arr = _edge_mask(edges, (n, m))
    rows_default, cols_default = default_bounds(n, m)
    rows = _bounds(row_bounds, n, "row_bounds", "drone", rows_default)
    cols = _bounds(col_bounds, m, "col_bounds", "waypoint", cols_default)
    _check_feasible(rows, cols, edge_arr)
    return Problem(gamma_arr, delta_arr, rows, cols, edge_arr)


def _utility_matrix(value: ArrayLike, name: str) -> FloatArray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a matrix of numbers: {exc}") from None
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D matrix (drones x waypoints), got {arr.ndim}-D")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(
            f"empty network: {name} is {arr.shape[0]}x{arr.shape[1]}; "
            "at least one drone and one waypoint are needed"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = map(int, np.argwhere(bad)[0])
        raise ValueError(
            f"{name} has {int(bad.sum())} non-finite value(s) (NaN or inf), first at "
            f"drone {i}, waypoint {j}: {arr[i, j]}"
        )
    return arr


def _edge_mask(edges: ArrayLike | None, shape: tuple[int, int]) -> BoolArray:
    if edges is None:
        return np.ones(shape, dtype=bool)
    arr = np.asarray(edges)
    if arr.shape != shape:
        raise ValueError(f"edges must be {shape[0]}x{shape[1]} like gamma, got shape {arr.shape}")
    if arr.dtype != bool and not np.all(np.isin(arr, (0, 1))):
        raise ValueError("edges must be a boolean (or 0/1) matrix")
    if not arr.any():
        raise ValueError("empty network: the edge mask allows no drone to go to any waypoint")
    return arr.astype(bool)


def _bounds(
    value: ArrayLike | None, count: int, name: str, node: str, default: FloatArray
) -> FloatArray:
    if value is None:
        return default
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be (lower, upper) numbers: {exc}") from None
    if arr.shape == (2,):
        arr = np.tile(arr, (count, 1))
    if arr.shape != (count, 2):
        raise ValueError(
            f"{name} must be one (lower, upper) pair or one per {node} ({count}x2), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite numbers")
    for k, (lo, hi) in enumerate(arr):
        if lo < 0 or lo > hi:
            raise ValueError(f"{name}: {node} {k} needs 0 <= lower <= upper, got ({lo:g}, {hi:g})")
        if lo != round(lo) or hi != round(hi):
            raise ValueError(
                f"{name}: {node} {k} has fractional bounds ({lo:g}, {hi:g}); "
                "flow bounds count waypoints or drones and must be whole numbers"
            )
    return arr


def _check_feasible(rows: FloatArray, cols: FloatArray, edges: BoolArray) -> None:
    """Reject bounds that no plan can satisfy, with the reason a user can act on."""
    n, m = edges.shape
    # Each edge carries at most one visit, so a node reaches at most one unit per neighbour.
    row_reach = edges @ np.minimum(cols[:, 1], 1.0)
    col_reach = np.minimum(rows[:, 1], 1.0) @ edges
    for i in np.flatnonzero(rows[:, 0] > row_reach):
        raise ValueError(
            f"infeasible: drone {i} must take at least {rows[i, 0]:g} waypoint(s) "
            f"but its allowed waypoints can take only {row_reach[i]:g}"
        )
    for j in np.flatnonzero(cols[:, 0] > col_reach):
        raise ValueError(
            f"infeasible: waypoint {j} needs at least {cols[j, 0]:g} drone(s) "
            f"but only {col_reach[j]:g} can reach it"
        )
    need_rows, cap_cols = rows[:, 0].sum(), cols[:, 1].sum()
    if need_rows > cap_cols:
        raise ValueError(
            f"infeasible: the {n} drones need at least {need_rows:g} waypoint visits in total "
            f"but the {m} waypoints take at most {cap_cols:g} (more drones than waypoints?)"
        )
    need_cols, cap_rows = cols[:, 0].sum(), rows[:, 1].sum()
    if need_cols > cap_rows:
        raise ValueError(
            f"infeasible: the {m} waypoints need at least {need_cols:g} visits in total "
            f"but the {n} drones can make at most {cap_rows:g}"
        )
    if not _obviously_feasible(rows, cols, edges):
        _check_flow_feasible(rows, cols, edges)


def _obviously_feasible(rows: FloatArray, cols: FloatArray, edges: BoolArray) -> bool:
    """The everyday case (full edges, drones need at most one, waypoints optional) in O(n + m)."""
    return bool(
        edges.all()
        and not cols[:, 0].any()
        and np.all(rows[:, 0] <= 1)
        and np.count_nonzero(rows[:, 0]) <= np.count_nonzero(cols[:, 1] >= 1)
    )


def _check_flow_feasible(rows: FloatArray, cols: FloatArray, edges: BoolArray) -> None:
    """Exact check for what the totals above cannot see (sparse edges): a max-flow with demands."""
    from swarmot.allocation.flow import feasible_flow

    if feasible_flow(rows, cols, edges) is None:
        raise ValueError(
            "infeasible: no plan satisfies every drone's and waypoint's bounds over the allowed "
            "edges (check the edge mask against the lower bounds)"
        )
