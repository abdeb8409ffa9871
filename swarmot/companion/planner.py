"""From replicated mission state to each drone's next waypoint (pure: no clock, no I/O).

Every companion builds the allocator's input from the same replicated facts, in a canonical
order, so drones that saw the same reports compute the same network:

- drones: the active ones, ascending id. A drone's reference position (where it will be when
  it next chooses) is the waypoint of its latest HEADING, whether still in flight or just
  visited; a drone that has only JOINED is at home.
- waypoints: those neither visited nor reserved, ascending id.
- gamma from distance (reference -> waypoint), delta from importance after the readings so far
  (`swarmot.allocation.utilities` documents the mapping).

The long-lived `DynamicAllocator` is kept warm across changes: rows and columns are removed and
added by id, utilities replaced, and the iterate carried over (the paper's Alg. 2). If two
drones still pick the same waypoint (say, after a warm start settled on another of several
tied optima), the swarm's reservation rule (lowest id wins) decides and the loser re-plans.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from swarmot.allocation import DynamicAllocator
from swarmot.allocation.utilities import delta_from_importance, gamma_from_distance, importance
from swarmot.swarm import MissionState
from swarmot.swarm.state import StatusKind

Point = tuple[float, float]


@dataclass(frozen=True)
class PlannerSettings:
    distance_weight: float = 10.0
    importance_weight: float = 10.0
    detection_gain: float = 1.0
    detection_radius_m: float = 30.0


@dataclass(frozen=True)
class Network:
    """The allocator's input for one mission state, in canonical order."""

    drones: tuple[int, ...]
    waypoints: tuple[int, ...]
    gamma: np.ndarray
    delta: np.ndarray


class Planner:
    """Owns the warm allocator; `sync(state)` after every change, `step()` from the loop."""

    def __init__(
        self,
        waypoints: Mapping[int, Point],
        base_importance: Mapping[int, float],
        home: Point,
        settings: PlannerSettings = PlannerSettings(),
    ) -> None:
        self._positions = dict(sorted(waypoints.items()))
        self._ids = tuple(self._positions)
        self._base = np.array([base_importance.get(w, 1.0) for w in self._ids], dtype=float)
        self._home = home
        self.settings = settings
        xs = [p[0] for p in self._positions.values()] + [home[0]]
        ys = [p[1] for p in self._positions.values()] + [home[1]]
        self.distance_scale = max(math.hypot(max(xs) - min(xs), max(ys) - min(ys)), 1.0)
        self._allocator: DynamicAllocator | None = None
        self._network: Network | None = None

    @property
    def waypoint_ids(self) -> tuple[int, ...]:
        return self._ids

    def position(self, waypoint: int) -> Point:
        return self._positions[waypoint]

    def misplace(self, waypoint: int, position: Point) -> None:
        """Rehearsal only (`swarmot companion --stray-waypoint`): this copy of `waypoint` moves,
        as a corrupt import or a bug after the mission check would move it, so that the fence
        guard is seen refusing the goto. Nothing else ever changes a position."""
        self._positions[waypoint] = position
        self._network = None

    def reference(self, state: MissionState, drone: int) -> Point:
        status = state.status(drone)
        if status is not None and status.kind is StatusKind.HEADING and status.waypoint in self._positions:
            return self._positions[status.waypoint]
        return self._home

    def network(self, state: MissionState, held: frozenset[int] = frozenset()) -> Network:
        """The canonical allocator input for `state` (module docstring), without `held` waypoints."""
        drones = state.active_drones()
        free = tuple(w for w in state.free_waypoints(self._ids) if w not in held)
        refs = [self.reference(state, d) for d in drones]
        wp_pos = [self._positions[w] for w in free]
        if not drones or not free:
            return Network(tuple(drones), tuple(free), np.zeros((len(drones), len(free))),
                           np.zeros((len(drones), len(free))))
        gamma = gamma_from_distance(refs, wp_pos, distance_scale=self.distance_scale,
                                    distance_weight=self.settings.distance_weight)
        imp_all = importance(list(self._positions.values()), self._base, self._readings_by_index(state),
                             detection_gain=self.settings.detection_gain,
                             radius=self.settings.detection_radius_m)
        index = {w: k for k, w in enumerate(self._ids)}
        imp = imp_all[[index[w] for w in free]]
        delta = delta_from_importance(len(drones), imp, importance_weight=self.settings.importance_weight)
        return Network(tuple(drones), tuple(free), gamma, delta)

    def sync(self, state: MissionState, held: frozenset[int] = frozenset()) -> None:
        """Bring the warm allocator to the network of `state`, keeping its iterate."""
        net = self.network(state, held)
        if self._network is not None and _same(net, self._network):
            return
        self._network = net
        if not net.drones or not net.waypoints:
            self._allocator = None
            return
        alloc = self._allocator
        if alloc is None:
            self._allocator = DynamicAllocator(net.drones, net.waypoints, net.gamma, net.delta)
            return
        for d in [d for d in alloc.drones if d not in net.drones]:
            alloc.remove_drone(d)
        for w in [w for w in alloc.waypoints if w not in net.waypoints]:
            alloc.remove_waypoint(w)
        for w in [w for w in net.waypoints if w not in alloc.waypoints]:
            alloc.add_waypoint(w, np.zeros(len(alloc.drones)))
        for d in [d for d in net.drones if d not in alloc.drones]:
            alloc.add_drone(d, np.zeros(len(alloc.waypoints)))
        order_d = [net.drones.index(d) for d in alloc.drones]
        order_w = [net.waypoints.index(w) for w in alloc.waypoints]
        alloc.set_utilities(gamma=net.gamma[np.ix_(order_d, order_w)],
                            delta=net.delta[np.ix_(order_d, order_w)])

    @property
    def converged(self) -> bool:
        """Certified for the current network (an empty network is trivially settled)."""
        return self._allocator is None or self._allocator.converged

    def step(self, rounds: int = 1) -> bool:
        """Run up to `rounds` allocator iterations; returns `converged`. Free once certified."""
        if self._allocator is None:
            return True
        for _ in range(rounds):
            if self._allocator.step().certified:
                break
        return self._allocator.converged

    def choice(self, drone: int) -> int | None:
        """The drone's waypoint in the current allocation (None: nothing for it)."""
        if self._allocator is None or drone not in self._allocator.drones:
            return None
        waypoint = self._allocator.assignment().get(drone)
        return None if waypoint is None else int(waypoint)  # type: ignore[call-overload]

    @property
    def iterations(self) -> int:
        return 0 if self._allocator is None else self._allocator.iterations

    @property
    def rounds_since_change(self) -> int:
        """Allocator rounds on the current network (what the last decision cost)."""
        return 0 if self._allocator is None else self._allocator.iterations_since_change

    @property
    def size(self) -> tuple[int, int]:
        """(drones, waypoints) of the current network."""
        net = self._network
        return (0, 0) if net is None else (len(net.drones), len(net.waypoints))

    def _readings_by_index(self, state: MissionState) -> dict[int, float | None]:
        index = {w: k for k, w in enumerate(self._ids)}
        return {index[w]: r for w, r in state.readings().items() if w in index}


def _same(a: Network, b: Network) -> bool:
    return (a.drones == b.drones and a.waypoints == b.waypoints
            and np.array_equal(a.gamma, b.gamma) and np.array_equal(a.delta, b.delta))
