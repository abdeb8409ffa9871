"""From a validated mission to one drone's decision core (pure: no sockets, no MAVSDK).

The process shell (`process.py`), the in-memory fleet (`swarmot.virtual`) and tests all build
their cores here, so a drone decides the same way whatever it runs in. Its settings come from
`settings.core_settings`.
"""

from __future__ import annotations

from swarmot.companion.core import CompanionCore
from swarmot.companion.planner import Planner
from swarmot.companion.settings import core_settings, inside_waypoints
from swarmot.mission import Mission
from swarmot.swarm import SwarmNode
from swarmot.swarm.signatures import Signatures, private_key_from_bytes, public_bytes


def build_core(mission: Mission, drone_id: int, node: SwarmNode, *, strategy: str = "ot",
               speed_m_s: float | None = None, preflight_timeout_s: float | None = None,
               separation: bool = True, sim_speed_up: float = 1.0) -> CompanionCore:
    """The core for `drone_id`: its settings, its planner over the mission's waypoints and its
    first hop (§V-A: the k-th drone to the k-th waypoint; flying greedy, its route's first)."""
    settings = core_settings(mission, drone_id, strategy=strategy, speed_m_s=speed_m_s,
                             preflight_timeout_s=preflight_timeout_s, separation=separation,
                             sim_speed_up=sim_speed_up)
    rank = sorted(d.id for d in mission.drones).index(drone_id)
    inside = set(inside_waypoints(mission))  # outside the fence: never flown, by any drone
    flown = [w for w in mission.waypoints if w.id in inside]
    planner = Planner({w.id: (w.east, w.north) for w in flown}, {w.id: w.importance for w in flown}, home=(0.0, 0.0))
    if strategy == "greedy":
        first_hop = settings.greedy_route[0] if settings.greedy_route else None
    else:  # the k-th drone's first hop is the k-th waypoint, unless that one lies outside
        first_hop = rank + 1 if rank < len(mission.waypoints) and (rank + 1) in inside else None
    outside = tuple(w.id for w in mission.waypoints if w.id not in inside)
    return CompanionCore(drone_id, node, planner, mission.frame, first_hop, settings, outside_fence=outside)


def flight_signatures(mission: Mission, drone_id: int | None, flight_id: bytes,
                      private_key: bytes | None) -> Signatures | None:
    """The node's signer for a mission with `[signatures]` (None for an HMAC-only mission).

    `private_key` is the drone's own raw 32-byte key (`keys.load_drone_key`); None for a
    listener that only verifies. Raises ValueError, naming the drone, for a key the mission
    does not list for it, or for a key given to an HMAC-only mission."""
    if mission.signatures is None:
        if private_key is not None:
            raise ValueError(f"mission {mission.name!r} has no [signatures]: a drone key is not used")
        return None
    table = mission.signatures.as_dict()
    if private_key is None:
        return Signatures.for_flight(mission.id, flight_id, table)
    key = private_key_from_bytes(private_key)
    if drone_id is None or table.get(drone_id) != public_bytes(key):
        raise ValueError(f"the drone key is not drone {drone_id}'s: mission {mission.name!r} lists another "
                         "public key for it (`swarmot mission keys` writes drone-ID.key for each drone)")
    return Signatures.for_flight(mission.id, flight_id, table, key)
