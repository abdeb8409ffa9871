"""Roundings of a one-to-one plan to an assignment (waypoint per drone, -1: none).

Three ways, cheapest first: each drone's largest entry when they are all distinct
(`round_assignment`); the greedy rounding of `certificate.round_plan` on the kept edges, with
augmenting paths over the plan's support when tied optima leave a drone short
(`greedy_assignment`); and each drone's best waypoint at given prices (`best_response`), which
reads the dual side when the plan still splits near a tie. All run on the pruned edge table
(`pruning.EdgeLayout`) and break ties by the lower drone, then waypoint, index, so every
drone computes the same assignment.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from swarmot.allocation.certificate import round_plan
from swarmot.allocation.problem import BoolArray, FloatArray, Problem
from swarmot.allocation.pruning import EdgeLayout


def round_assignment(problem: Problem, layout: EdgeLayout, plan: FloatArray) -> np.ndarray | None:
    """Each drone's waypoint from a one-to-one plan: its largest entry, if all are distinct.

    None when two drones' largest entries collide or a required drone has no entry of at
    least one half; the caller then falls back to the general greedy rounding.
    """
    n = problem.shape[0]
    masked = np.where(layout.drone_mask, plan, -np.inf)
    slot = np.argmax(masked, axis=1)
    rows = np.arange(n)
    strong = masked[rows, slot] >= 0.5
    choice = np.where(strong & (problem.row_bounds[:, 1] >= 1), layout.cols[rows, slot], -1)
    if np.any((choice < 0) & (problem.row_bounds[:, 0] >= 1)):
        return None
    chosen = choice[choice >= 0]
    if np.unique(chosen).size != chosen.size:
        return None
    return choice


def greedy_assignment(problem: Problem, layout: EdgeLayout, plan: FloatArray) -> np.ndarray:
    """`certificate.round_plan` on the kept edges: entries >= 1/2 largest first (ties to the
    lower drone, then waypoint), then required drones take their best free kept edge; the
    dense general rounding only if that still leaves one short."""
    n, m = problem.shape
    ii, kk = np.nonzero(layout.drone_mask & (plan >= 0.5))
    jj = layout.cols[ii, kk]
    order = np.lexsort((jj, ii, -plan[ii, kk]))
    open_row = problem.row_bounds[:, 1] >= 1
    required = problem.row_bounds[:, 0] >= 1
    # At most two entries per row and column reach 1/2: a short loop over Python ints.
    picked: list[int] = [-1] * n
    holder: dict[int, int] = {}
    is_open = open_row.tolist()
    for i, j in zip(ii[order].tolist(), jj[order].tolist(), strict=True):
        if picked[i] < 0 and is_open[i] and j not in holder:
            picked[i], holder[j] = j, i
    short = [i for i in np.flatnonzero(required).tolist() if picked[i] < 0]
    if short:
        support = _Support(layout, plan, open_row)
        for i in short:
            _augment(i, picked, holder, support)
    choice = np.array(picked)
    taken = np.zeros(m, dtype=bool)
    taken[choice[choice >= 0]] = True
    for i in np.flatnonzero((choice < 0) & required):
        free = layout.drone_mask[i] & ~taken[layout.cols[i]]
        if not free.any():
            return assignment_of(round_plan(problem, layout.dense(plan)))
        j = layout.cols[i, int(np.argmax(np.where(free, plan[i], -np.inf)))]
        choice[i], taken[j] = j, True
    return choice


class _Support:
    """A drone's waypoints with weight in its plan row, largest first (ties: lower id).

    The plan's support is sparse (a few entries per drone), so one sort of its entries orders
    every row, kept as one Python list that the augmenting searches slice.
    """

    def __init__(self, layout: EdgeLayout, plan: FloatArray, open_row: np.ndarray) -> None:
        ii, kk = np.nonzero(layout.drone_mask & (plan > 1e-6) & open_row[:, None])
        jj = layout.cols[ii, kk]
        order = np.lexsort((jj, -plan[ii, kk], ii))
        self._cols: list[int] = jj[order].tolist()
        self._bounds: list[int] = np.searchsorted(ii[order], np.arange(plan.shape[0] + 1)).tolist()

    def __getitem__(self, drone: int) -> list[int]:
        return self._cols[self._bounds[drone]: self._bounds[drone + 1]]


def _augment(start: int, choice: list[int], holder: dict[int, int], support: _Support) -> bool:
    """Give drone `start` a waypoint by an augmenting path over supported edges (BFS).

    With tied optima the plan can settle on a convex combination of optimal assignments (e.g.
    halves around a cycle); greedy rounding of it may leave a drone short, and its best free
    edge may be a bad one. Every edge in the plan's support is tight, so re-seating drones
    along supported edges keeps the assignment inside the optimal face.
    """
    row = support[start]
    for waypoint in row:  # most often a supported waypoint is still free: no search needed
        if waypoint not in holder:
            choice[start], holder[waypoint] = waypoint, start
            return True
    reached_from: dict[int, int] = {}
    queue = deque([start])
    while queue:
        drone = queue.popleft()
        for waypoint in support[drone]:
            if waypoint in reached_from:
                continue
            reached_from[waypoint] = drone
            owner = holder.get(waypoint)
            if owner is None:  # free: shift every drone on the path one step along it
                while True:
                    d = reached_from[waypoint]
                    previous = choice[d]
                    choice[d], holder[waypoint] = waypoint, d
                    if d == start:
                        return True
                    waypoint = previous
            queue.append(owner)
    return False


def best_response(
    problem: Problem, layout: EdgeLayout, kept_utility: FloatArray, prices: FloatArray
) -> np.ndarray | None:
    """Every drone's best kept waypoint at the waypoints' prices, if that is an assignment
    (every drone open, every surplus finite, no two drones on one waypoint); else None."""
    surplus = np.where(layout.drone_mask, kept_utility - prices[layout.cols], -np.inf)
    best_slot = np.argmax(surplus, axis=1)
    rows = np.arange(problem.shape[0])
    choice: np.ndarray = layout.cols[rows, best_slot]
    valid = np.all(np.isfinite(surplus[rows, best_slot])) and np.all(problem.row_bounds[:, 1] >= 1)
    if not valid or np.unique(choice).size != choice.size:
        return None
    return choice


def assignment_of(matrix: BoolArray) -> np.ndarray:
    return np.where(matrix.any(axis=1), np.argmax(matrix, axis=1), -1)
