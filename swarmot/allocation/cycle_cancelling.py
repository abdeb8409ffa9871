"""Bellman-Ford price passes on an incumbent assignment, cancelling the improving cycles they expose.

The price certificate (`price_certificate.py`) proves an assignment optimal with waypoint
prices at which every drone is happy with its own waypoint. It finds them by price passes:
each holder lowers its waypoint's price to u_own - (its best alternative's surplus), which is
Bellman-Ford on the assignment's optimality conditions. When every drone wants the same
waypoints (one take-off field), the price of the most wanted one hangs on a chain of drones,
each nearly indifferent between its own waypoint and the next one's, down to a waypoint
nobody takes: 11 drones long at 20 x 200, 34 at 50 x 500, 54 at 100 x 1,000 (medians of the
passes needed from "taken waypoints cost anything"). No method whose information moves one
link per exchange can price the chain in fewer rounds. The ADMM's multipliers get there by
diffusion, far more slowly than a link per round; a check's few passes cannot cover it.

So this relaxation runs alongside the ADMM, one pass per round, and keeps its prices from
round to round. It works on an incumbent, crossed each round with two candidates before the
pass (Klein's cycles again, on the symmetric difference): the ADMM's latest rounding (taken
whole if it is better still) and, once that rounding is a whole assignment on the table,
every drone's best waypoint at the ADMM's prices. Each candidate is a pointer per drone (its
candidate waypoint), so the improving cycles and paths between it and the incumbent are
found like the price pointers' below and applied: the candidate's better parts are kept,
its worse ones left. In a pass one of three things happens:

- no price falls: every holder is happy at prices >= 0, so the incumbent is proven optimal on
  the table (`PriceCertifier.bound_at` adds the dropped edges: on a narrow table one of them
  may still beat it, which widens the table);
- prices fall: a drone whose price fell points at the alternative that set it. Following the
  pointers from a drone leads to a waypoint nobody holds, or around a cycle. If the utility
  gained along it is positive, moving every drone on it one step is a better assignment (the
  negative cycles of Bellman-Ford, cancelled as in Klein's algorithm, 1967; the path into a
  free waypoint trades a taken waypoint for it). The pointers form a functional graph, so the
  cycles and the paths into different free waypoints are disjoint: all of them are applied
  at once, the best path into each free waypoint;
- the falls are then carried down the pointer trees at once (`_relax_along_pointers`): a drone
  whose pointer leads to a waypoint whose price fell lowers its own price by what its
  constraint there needs, and so on down the tree, the pass's own rule restricted to the
  pointer edges and run to its fixed point. Without it a fall moves a link per pass along
  the chains of nearly indifferent drones (the creep of the proving rounds: at 100 x 1,000
  on one field, 3-62 passes after the optimum was found);
- prices fall below zero: their differences may be right while their level sank under the
  floor a free waypoint sets (it charges nothing, so a taken one cannot charge less). All are
  lifted by the same amount, which changes no drone's preference between taken waypoints and
  lets the free ones compete again, which is where an improving path into one shows.

Prices restart from the ADMM's (each waypoint's own term) when the incumbent is replaced, and
a waypoint that changes holder restarts from its ADMM price. One number sets both thresholds:
a price only falls by more than `slack` = tolerance / (4 N), and a change must gain more than
`slack`. A cycle that gains less makes prices creep by less than `slack` a pass, so they
settle, with every drone within `slack` of happy: a gap of at most a quarter of the tolerance.
The incumbent's value grows by more than `slack` per change, so it changes finitely often;
an incumbent kept for `RESTART_AFTER` x N passes unproven restarts from "cost anything", from
which the passes settle within N if it is optimal.

The round model. A pass is one exchange (a waypoint tells its drones its price, a drone tells
its own waypoint the price it can bear), so it rides on the ADMM round's exchange. The walks
along pointers (the two crossings, the price pointers' cycles, the trees) read only what each
drone can put in one constant-size record per round: its waypoint, that waypoint's price, its
three pointers (price, rounding, dual candidate) and its utility difference along each. The
swarm's network is a broadcast one (every drone hears every report), so after the exchange
every drone holds every record and computes all walks itself, the same on every drone: one
round. On a network of neighbours only, each walk is a token passed along a path and costs
its length in hops; the rounds counted here do not include those hops.
Each drone computes from its own row and its neighbours' prices, so the per-node form
(`step_per_node`) gives the vectorised form's bits (tested).

Scope: every drone takes exactly one waypoint, waypoints optional (`Problem.is_rectangular_assignment`).
"""

from __future__ import annotations

import numpy as np

from swarmot.allocation.certificate import Certificate
from swarmot.allocation.price_certificate import PriceCertifier
from swarmot.allocation.problem import FloatArray, Problem
from swarmot.allocation.pruning import EdgeLayout

SLACK_SHARE = 0.25  # of the tolerance, split over the drones: how far from happy a drone may stay
SLACK_FLOOR = 1e-12  # x the utility scale: above rounding, whatever the tolerance
RESTART_AFTER = 4  # x N passes on one unproven incumbent before restarting from above


class CycleCancelling:
    """The persistent price relaxation of the module docstring, on a pruned edge table."""

    def __init__(self, problem: Problem, layout: EdgeLayout, certifier: PriceCertifier, tolerance: float) -> None:
        if not problem.is_rectangular_assignment:
            raise ValueError("cycle cancelling needs every drone to take exactly one waypoint, "
                             "waypoints optional")
        self.problem, self.layout, self.certifier = problem, layout, certifier
        n, m = problem.shape
        self._rows = np.arange(n)
        self._slack = max(SLACK_SHARE * tolerance / n, SLACK_FLOOR * problem.scale())
        self.own: np.ndarray | None = None  # the incumbent: each drone's waypoint ...
        self._slot = np.zeros(n, dtype=np.intp)  # ... and its slot in the drone's row
        self.value = -np.inf
        self.prices = np.zeros(m)
        self._hint = np.zeros(m)
        self._holder = np.full(m, -1)
        self._pred = np.full(n, -1)  # the waypoint that last set a drone's price (-1: none)
        self._pred_slot = np.zeros(n, dtype=np.intp)
        self._since_change = 0
        self.passes = 0
        self.changes = 0  # incumbent changes by cancelled cycles or paths

    # --- the incumbent ---------------------------------------------------------------

    def offer(self, candidate: np.ndarray | None, hint: FloatArray) -> None:
        """Take the ADMM's latest prices as hints; cross the incumbent with `candidate` (the
        ADMM's rounding), take `candidate` whole if it is still the better assignment, and
        cross the incumbent with every drone's best waypoint at the hints."""
        self._hint = np.where(np.isfinite(hint), np.maximum(hint, 0.0), 0.0)
        if candidate is None:
            return
        pred, slot = self._pointers(candidate)
        whole = bool(np.all(pred >= 0))  # every drone has its candidate waypoint on the table
        if self.own is None:
            if whole:
                self._adopt(candidate, slot)
            return
        self._crossover(pred, slot)
        if whole:
            if self._value_of(slot) > self.value + self._slack:
                self._adopt(candidate, slot)
            # Only once the rounding is a whole assignment on the table: before, the hints
            # are far off, and crossing with their choices cost rounds (measured).
            surplus = self.certifier.kept_or_never - self._hint[self.layout.cols]
            self._crossover(*self._pointers(self.layout.cols[self._rows, np.argmax(surplus, axis=1)]))

    def _pointers(self, candidate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each drone's candidate waypoint (-1 if idle or off the drone's table) and its slot."""
        match = self.layout.drone_mask & (self.layout.cols == candidate[:, None])
        return np.where(match.any(axis=1), candidate, -1), np.argmax(match, axis=1)

    def _crossover(self, pred: np.ndarray, slot: np.ndarray) -> None:
        """Apply every improving cycle and path of the incumbent's and the candidate's
        symmetric difference (`pred`: each drone's candidate waypoint, from `_pointers`): the
        parts where the candidate is better, kept where it is worse. Drones whose candidate is
        off the table or their own waypoint point nowhere."""
        if self._move(self._improving_moves(pred, slot), pred, slot):
            self._since_change = 0

    def _value_of(self, slot: np.ndarray) -> float:
        return float(self.certifier.kept_utility[self._rows, slot].sum())

    def _adopt(self, assignment: np.ndarray, slot: np.ndarray) -> None:
        self.own, self._slot = assignment.copy(), slot.copy()
        self.value = self._value_of(slot)
        self._holder = np.full(self.problem.shape[1], -1)
        self._holder[assignment] = self._rows
        self.prices = np.where(self._holder >= 0, self._hint, 0.0)
        self._pred = np.full(self.problem.shape[0], -1)
        self._since_change = 0

    # --- one pass --------------------------------------------------------------------

    def step(self) -> bool:
        """One pass, vectorised over the drones; True when no price fell: every holder is
        happy on the table, and `certificate` says whether over the full network too."""
        alternative, waypoint, slot = self._alternatives(np.arange(self.problem.shape[0]))
        return self._apply(alternative, waypoint, slot)

    def step_per_node(self) -> bool:
        """The same pass drone by drone, each from its own row and its waypoints' prices."""
        parts = [self._alternatives(np.array([i])) for i in range(self.problem.shape[0])]
        alternative, waypoint, slot = (np.concatenate([p[k] for p in parts]) for k in range(3))
        return self._apply(alternative, waypoint, slot)

    def _alternatives(self, drones: np.ndarray) -> tuple[FloatArray, np.ndarray, np.ndarray]:
        """Per drone: its best alternative's surplus, that waypoint (-1: a dropped edge or none)
        and its slot. A dropped edge is worth at most its utility less the lowest price."""
        layout, cert = self.layout, self.certifier
        surplus = cert.kept_or_never[drones] - self.prices[layout.cols[drones]]
        surplus[np.arange(drones.size), self._slot[drones]] = -np.inf
        slot = np.argmax(surplus, axis=1)
        best = surplus[np.arange(drones.size), slot]
        lowest = float(np.min(np.where(cert.capacity, self.prices, np.inf), initial=np.inf))
        dropped = cert.best_dropped[drones] - (lowest if np.isfinite(lowest) else 0.0)
        off_table = (dropped > best) | ~np.isfinite(best)
        waypoint = np.where(off_table, -1, layout.cols[drones, slot])
        return np.maximum(best, dropped), waypoint, slot

    def _apply(self, alternative: FloatArray, waypoint: np.ndarray, slot: np.ndarray) -> bool:
        assert self.own is not None, "offer an assignment first"
        self.passes += 1
        self._since_change += 1
        bearable = self.certifier.kept_utility[self._rows, self._slot] - alternative
        current = self.prices[self.own]
        falls = bearable < current - self._slack
        if not falls.any():
            return True
        repoint = falls | (self._pred < 0)
        self._pred = np.where(repoint, waypoint, self._pred)
        self._pred_slot = np.where(repoint, slot, self._pred_slot)
        self.prices[self.own] = np.where(falls, bearable, current)
        if self._move(self._improving_moves(self._pred, self._pred_slot), self._pred, self._pred_slot):
            self._since_change = 0
        self._relax_along_pointers()
        self._lift()
        if self._since_change > RESTART_AFTER * self.problem.shape[0]:
            self.prices = np.where(self._holder >= 0, np.inf, 0.0)
            self._since_change = 0
        return False

    def _relax_along_pointers(self) -> None:
        """Carry this pass's falls down the pointer trees at once: a drone whose pointer leads
        to a waypoint whose price fell lowers its own by as much as its constraint there
        needs, and so on to the drones pointing at it (the pass's rule restricted to the
        pointer edges, run to its fixed point: a walk down each tree, see "The round model")."""
        assert self.own is not None
        pointing = np.flatnonzero((self._pred >= 0) & (self._pred != self.own))
        if not pointing.size:
            return
        utility = self.certifier.kept_utility
        step = (utility[pointing, self._slot[pointing]] - utility[pointing, self._pred_slot[pointing]])
        own, target = self.own[pointing], self._pred[pointing]
        for _ in range(self.problem.shape[0]):  # a tree's depth; an improving cycle ends it
            bearable = step + self.prices[target]
            lower = bearable < self.prices[own] - self._slack
            if not lower.any():
                break
            self.prices[own[lower]] = bearable[lower]

    def _lift(self) -> None:
        held = self._holder >= 0
        low = float(np.min(self.prices[held], initial=0.0))
        if low < 0:
            self.prices = np.where(held, self.prices - low, 0.0)

    # --- cancelling ------------------------------------------------------------------

    def _move(self, moves: set[int], pred: np.ndarray, pred_slot: np.ndarray) -> bool:
        """Move `moves` one step along `pred` (waypoint, and its slot in the drone's row);
        True if the incumbent changed."""
        assert self.own is not None
        if not moves:
            return False
        drones = np.array(sorted(moves), dtype=np.intp)
        self._holder[self.own[drones]] = -1
        self.own[drones] = pred[drones]
        self._slot[drones] = pred_slot[drones]
        self._holder[self.own[drones]] = drones
        self.value = self._value_of(self._slot)
        held = self._holder >= 0
        self.prices = np.where(held, self.prices, 0.0)
        self.prices[self.own[drones]] = self._hint[self.own[drones]]
        self._pred[drones] = -1
        self.changes += 1
        return True

    def _improving_moves(self, pred: np.ndarray, pred_slot: np.ndarray) -> set[int]:
        """Drones to move one step along their pointers `pred` (module docstring): every
        improving cycle and the best improving path into each free waypoint.

        Each drone's pointer leads to the holder of its alternative, to a free waypoint (a
        path's end) or nowhere; the walks are memoised, so every drone is visited once.
        """
        n = self.problem.shape[0]
        utility = self.certifier.kept_utility
        assert self.own is not None
        has = (pred >= 0) & (pred != self.own)
        nxt = np.where(has, self._holder[np.maximum(pred, 0)], -2).tolist()  # -1: free, -2: none
        gain_step = np.where(has, utility[self._rows, pred_slot] - utility[self._rows, self._slot],
                             0.0).tolist()
        state = [0] * n  # 0 unseen, 1 on the current walk, 2 done
        to_end = [float("nan")] * n  # utility gained from a drone to the end of its path
        end = [-1] * n  # the free waypoint its path ends at (-1: a cycle or no path)
        cycles: list[list[int]] = []
        for start in range(n):
            walk: list[int] = []
            i = start
            while state[i] == 0:
                state[i] = 1
                walk.append(i)
                j = nxt[i]
                if j < 0:
                    break
                i = j
            else:
                if state[i] == 1:  # closed a cycle: its drones are settled, the rest lead into it
                    k = walk.index(i)
                    cycles.append(walk[k:])
                    for c in walk[k:]:
                        state[c] = 2
                    walk = walk[:k]
            for c in reversed(walk):
                state[c] = 2
                j = nxt[c]
                if j == -1:
                    end[c], to_end[c] = int(pred[c]), gain_step[c]
                elif j >= 0 and end[j] >= 0:
                    end[c], to_end[c] = end[j], gain_step[c] + to_end[j]
        moves: set[int] = set()
        for cycle in cycles:
            if sum(gain_step[c] for c in cycle) > self._slack:
                moves.update(cycle)
        best: dict[int, int] = {}
        for i in range(n):
            t = end[i]
            if t >= 0 and to_end[i] > self._slack and (t not in best or to_end[i] > to_end[best[t]]):
                best[t] = i
        for i in best.values():
            while True:
                moves.add(i)
                if nxt[i] < 0:
                    break
                i = nxt[i]
        return moves

    def certificate(self, tolerance: float) -> Certificate:
        """The incumbent's certificate at the current prices (checked after every pass)."""
        assert self.own is not None
        return self.certifier.bound_at(self.own, self.prices, tolerance)
