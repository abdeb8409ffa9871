"""The greedy baseline of the paper's §V-A, as we read it.

"The greedy algorithm assigns four waypoints to each UAV before they start. It assigns
waypoints solely based on distance. The point that is closest and not taken by another UAV
already will be assigned to that agent. [...] the agent that comes online first will choose
the waypoints that are best for itself without considering the other UAVs."

Our reading: before take-off, drones come online in id order; each in turn takes its quota of
the waypoints closest to its own start position among those not yet taken (quota M // N, the
first M % N drones one more), and flies them in the order it took them (nearest first). No
re-planning happens in flight, which is exactly what the OT allocator improves on.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def greedy_routes(starts: ArrayLike, waypoints: ArrayLike) -> list[list[int]]:
    """Per drone (in the order given), the waypoint indices it flies, in flying order.

    `starts`: (n, 2) start positions; `waypoints`: (m, 2) positions, in metres (east, north).
    Equal distances go to the lower waypoint index, so the plan is deterministic.
    """
    start_arr = np.asarray(starts, dtype=float).reshape(-1, 2)
    wp_arr = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    n, m = len(start_arr), len(wp_arr)
    if n == 0:
        raise ValueError("greedy allocation needs at least one drone")
    quotas = [m // n + (1 if k < m % n else 0) for k in range(n)]
    free = np.ones(m, dtype=bool)
    routes: list[list[int]] = []
    for start, quota in zip(start_arr, quotas, strict=True):
        dist = np.hypot(*(wp_arr - start).T)
        order = [int(j) for j in np.lexsort((np.arange(m), dist)) if free[j]][:quota]
        free[order] = False
        routes.append(order)
    return routes
