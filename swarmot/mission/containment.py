"""Does the mission keep its drones inside its own fence? (pure)

`swarmot mission check` and `swarmot run` refuse a mission whose waypoints, launch slots or
straight legs leave the fence, or whose cruise layers and passing bands leave the altitudes
between floor and ceiling, naming each one and by how far. The companion loads such a mission
anyway (a team may fly what is inside) and never commands a point outside
(`swarmot.companion.fence_guard`): the check here is the one a person reads before flight.

Legs: drones fly straight lines between waypoints and from and to their slots (out to a first
hop, home from any waypoint). In a convex fence every such leg between inside points stays
inside; otherwise every leg is checked (vectorised: one shapely call for all of them).
"""

from __future__ import annotations

from swarmot.mission.airspace import altitude_plan
from swarmot.mission.model import Mission, MissionError

# Below this a point is on the line (coordinates round-trip through degrees at ~1e-9 m).
TOLERANCE_M = 0.01
MAX_LISTED = 12  # problems listed one by one; the rest are counted
MAX_CHECKED_LEGS = 2_000_000  # more legs than this are not enumerated (they are listed as unchecked)


def fence_problems(mission: Mission) -> list[str]:
    """Every way the mission leaves its fence, worst first within each kind (empty: none)."""
    fence = mission.geofence
    problems: list[str] = []
    for w in mission.waypoints:
        if (out := fence.outside_m(w.east, w.north)) > TOLERANCE_M:
            problems.append(f"waypoints[{w.id}] ({w.name!r}) is {out:.1f} m outside the fence")
    for d in mission.drones:
        east, north = mission.slot(d.id)
        if (out := fence.outside_m(east, north)) > TOLERANCE_M:
            problems.append(f"drone {d.id}'s launch slot ({east:g} m E, {north:g} m N) is {out:.1f} m "
                            "outside the fence")
    plan = altitude_plan(mission)
    for drone in sorted(d.id for d in mission.drones):
        for what, up in (("cruise layer", plan.cruise_m(drone)), ("passing band", plan.passing_m(drone))):
            if (off := fence.above_m(up)) > TOLERANCE_M:
                where = "above the ceiling" if up > fence.ceiling_m else "below the floor"
                problems.append(f"drone {drone}'s {what} at {up:g} m is {off:.1f} m {where}")
    if not problems and not fence.convex:
        problems += _leg_problems(mission)
    if len(problems) > MAX_LISTED:
        problems = [*problems[:MAX_LISTED], f"... and {len(problems) - MAX_LISTED} more"]
    return problems


def _leg_problems(mission: Mission) -> list[str]:
    """The straight legs (waypoint to waypoint, slot to waypoint and back) that leave a
    non-convex fence, each with how far out it goes."""
    import shapely

    fence = mission.geofence
    points = {f"waypoints[{w.id}]": (w.east, w.north) for w in mission.waypoints}
    slots = {f"drone {d.id}'s slot": mission.slot(d.id) for d in mission.drones}
    legs = [(a, b) for i, a in enumerate(points) for b in list(points)[i + 1:]]
    legs += [(s, w) for s in slots for w in points]
    if len(legs) > MAX_CHECKED_LEGS:
        return [f"the fence is not convex and the mission has {len(legs):,} legs, more than the "
                f"{MAX_CHECKED_LEGS:,} checked: use a convex fence or fewer waypoints"]
    where = {**points, **slots}
    lines = shapely.linestrings([[where[a], where[b]] for a, b in legs])
    inside = shapely.covers(fence.allowed, lines)
    out = []
    for (a, b), ok in zip(legs, inside, strict=True):
        if ok:
            continue
        far = fence.leg_outside_m(where[a], where[b])
        if far > TOLERANCE_M:
            out.append((far, f"the straight leg between {a} and {b} leaves the fence by {far:.1f} m "
                             "(drones fly straight legs: move a waypoint or the zone)"))
    return [text for _, text in sorted(out, key=lambda x: -x[0])]


def refuse_outside_fence(mission: Mission) -> None:
    """Raise a MissionError listing `fence_problems` (what `mission check` and `swarmot run` do)."""
    problems = fence_problems(mission)
    if problems:
        raise MissionError(f"{mission.source}: leaves its fence ({mission.geofence.describe()[0]}): "
                           + "; ".join(problems))


__all__ = ["fence_problems", "refuse_outside_fence"]
