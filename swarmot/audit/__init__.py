"""What happened in a flight, from its evidence (pure: records in, facts out).

Ground truth (the simulator's true tracks: `truth` for take-off, touch-down and path lengths,
`hovers` for stops), the companions' durable logs (`latency`: how long reports took to reach
each peer) and the two together (`visits`: which waypoint was visited more than once); `separation`: how close two
airborne drones came and how high any flew, from ground truth alone; `fence`: every geofence breach and
what the autopilot did about it; `flown`: which reported visits the reporter's own track backs (a key holder
can sign an ARRIVED; only a track flies one). The runner's results, the drill's
checks, the in-memory fleet and the benchmarks all judge a flight with these same functions.
"""

from swarmot.audit.fence import FENCE_TOLERANCE_M, Breach, FenceVerdict, fence_breaches, fence_verdict
from swarmot.audit.flown import Claim, FlownVerdict, Unflown, flown_verdict
from swarmot.audit.hovers import HOVER_SLACK_M, HOVER_SPEED_M_S, hover_visits, min_visit_s
from swarmot.audit.latency import Delivery, LatencySummary, LatencyTracker, deliveries, summarize
from swarmot.audit.separation import (
    Approach,
    Peak,
    SeparationVerdict,
    closest_approach,
    highest_altitude,
    pairs_within,
    separation_verdict,
)
from swarmot.audit.visits import repeated_waypoints

__all__ = [
    "FENCE_TOLERANCE_M", "HOVER_SLACK_M", "HOVER_SPEED_M_S", "Approach", "Breach", "Claim", "Delivery", "FenceVerdict",
    "FlownVerdict", "LatencySummary", "LatencyTracker", "Peak", "SeparationVerdict", "Unflown", "closest_approach",
    "deliveries", "fence_breaches", "fence_verdict", "flown_verdict", "highest_altitude", "hover_visits",
    "min_visit_s", "pairs_within", "repeated_waypoints", "separation_verdict", "summarize",
]
