"""Which waypoints were visited more than once, from reports and from ground truth."""

from __future__ import annotations

from typing import Iterable, Mapping

from swarmot.companion.log_schema import first_arrivals


def repeated_waypoints(visits: Iterable[tuple[int, int]]) -> dict[int, list[int]]:
    """waypoint -> the drones (ascending, with repeats) of every waypoint visited more than once.

    `visits` are (drone, waypoint) pairs, one per visit: the same drone twice at a waypoint
    counts twice, since the swarm's promise is one visit per waypoint, whoever makes it.
    """
    by_waypoint: dict[int, list[int]] = {}
    for drone, waypoint in visits:
        by_waypoint.setdefault(int(waypoint), []).append(int(drone))
    return {w: sorted(ds) for w, ds in sorted(by_waypoint.items()) if len(ds) > 1}


def arrivals_from_logs(logs: Mapping[int, Iterable[Mapping]]) -> list[tuple[int, int, float]]:
    """(drone, waypoint, t) of every ARRIVED a drone sent itself (first record of each)."""
    return [(drone, a.waypoint, a.t) for drone, records in logs.items() for a in first_arrivals(records, drone)]
