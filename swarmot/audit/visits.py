"""Which waypoints were visited more than once, from reports and from ground truth."""

from __future__ import annotations

from collections.abc import Iterable


def repeated_waypoints(visits: Iterable[tuple[int, int]]) -> dict[int, list[int]]:
    """waypoint -> the drones (ascending, with repeats) of every waypoint visited more than once.

    `visits` are (drone, waypoint) pairs, one per visit: the same drone twice at a waypoint
    counts twice, since the swarm's promise is one visit per waypoint, whoever makes it.
    """
    by_waypoint: dict[int, list[int]] = {}
    for drone, waypoint in visits:
        by_waypoint.setdefault(int(waypoint), []).append(int(drone))
    return {w: sorted(ds) for w, ds in sorted(by_waypoint.items()) if len(ds) > 1}

