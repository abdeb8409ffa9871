"""Where each drone may fly vertically: cruise layers and passing bands under the ceiling (pure).

Drones are spread over altitude *layers*, the same number to each (give or take one), and
within that each drone goes to the layer whose drones' launch slots are farthest from its own:
drones that take off side by side, and so set off together, cruise on different layers. Between
two layers lies each lower layer's *passing band*: a drone that must give way to a neighbour of
its own layer climbs into it and flies on over (or under) the neighbour,
`min_separation_m + VERTICAL_MARGIN_M` from both layers. So the layer spacing is twice that, and
the top layer's passing band must stay under the ceiling.

Everything here is derived from the mission alone, so every companion computes the same plan
for every peer (what altitude a climbing peer is heading for is known without asking it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarmot.mission.model import Mission

# How far a multicopter's altitude hold may wander from its setpoint (PX4 and ArduCopter hold
# well inside a metre in calm air); added to the separation between a layer and a passing band.
VERTICAL_MARGIN_M = 1.0
DRONES_PER_LAYER = 2  # the fewest drones a layer is shared by, while there are layers to spare


@dataclass(frozen=True)
class AltitudePlan:
    """The mission's layers (metres above home, lowest first) and their spacing."""

    layers: tuple[float, ...]
    spacing_m: float
    assignment: dict[int, int]  # drone id -> index of its layer

    @property
    def band_offset_m(self) -> float:
        """How far above its layer a drone flies while giving way (its passing band)."""
        return self.spacing_m / 2.0

    def layer_of(self, drone_id: int) -> int:
        return self.assignment[drone_id]

    def cruise_m(self, drone_id: int) -> float:
        return self.layers[self.layer_of(drone_id)]

    def passing_m(self, drone_id: int) -> float:
        return self.cruise_m(drone_id) + self.band_offset_m


def layer_spacing_m(mission: Mission) -> float:
    """Two separations plus margins: a passing band fits between two layers."""
    return max(mission.altitude_step_m, 2.0 * (_separation(mission) + VERTICAL_MARGIN_M))


def altitude_plan(mission: Mission) -> AltitudePlan:
    """The layers that fit between `altitude_m` and the ceiling (at least one, even if the
    mission is refused: `airspace_problems` says why)."""
    spacing = layer_spacing_m(mission)
    room = _ceiling(mission) - spacing / 2.0 - mission.altitude_m
    count = max(1, math.floor(room / spacing + 1e-9) + 1) if room >= 0 else 1
    # No more layers than half the drones: a high layer costs every drone in it the climb and
    # the descent, and two drones to a layer leave few pairs to give way to each other.
    count = min(count, max(1, math.ceil(len(mission.drones) / DRONES_PER_LAYER)))
    layers = tuple(round(mission.altitude_m + k * spacing, 3) for k in range(count))
    return AltitudePlan(layers, spacing, _assign(mission, count))


def _assign(mission: Mission, count: int) -> dict[int, int]:
    """Drones in id order, each to the least-filled layer whose drones' slots are farthest from
    its own (the lowest such layer on a tie): deterministic from the mission alone."""
    members: list[list[tuple[float, float]]] = [[] for _ in range(count)]
    out: dict[int, int] = {}
    for drone in sorted(d.id for d in mission.drones):
        slot = mission.slot(drone)
        fewest = min(len(m) for m in members)

        def spread(k: int, slot: tuple[float, float] = slot) -> float:
            return min((math.dist(slot, other) for other in members[k]), default=math.inf)

        layer = max((k for k in range(count) if len(members[k]) == fewest), key=lambda k: (spread(k), -k))
        members[layer].append(slot)
        out[drone] = layer
    return out


def airspace_problems(mission: Mission) -> list[str]:
    """Why this mission cannot keep its drones separated under its ceiling (empty: it can)."""
    problems = []
    spacing = layer_spacing_m(mission)
    ceiling = _ceiling(mission)
    top = mission.altitude_m + spacing / 2.0
    if top > ceiling + 1e-9:
        problems.append(
            f"cannot be separated under its ceiling: a drone giving way at altitude_m {mission.altitude_m:g} m "
            f"climbs to {top:g} m (half of the layer spacing 2 x (min_separation_m {_separation(mission):g} "
            f"+ {VERTICAL_MARGIN_M:g}) m above it), over max_altitude_m {ceiling:g} m; lower altitude_m, "
            "raise max_altitude_m or lower min_separation_m")
    return problems


def _separation(mission: Mission) -> float:
    return float(getattr(mission, "min_separation_m", 5.0))


def _ceiling(mission: Mission) -> float:
    return float(getattr(mission, "max_altitude_m", 120.0))


__all__ = ["VERTICAL_MARGIN_M", "AltitudePlan", "airspace_problems", "altitude_plan", "layer_spacing_m"]
