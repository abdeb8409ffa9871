"""How one drone's core flies: `CoreSettings`, and `core_settings`, the one place that builds
them from a mission (pure).

The mission's values (altitude by rank, cruise speed, acceptance radius, dwell, battery
policy, strategy and the greedy route) come from the validated `Mission`; everything else is
the companion's own tuning. Defaults the mission schema also has are the schema's constants,
not copies of them. The process shell (`process.py`), the in-memory fleet (`swarmot.virtual`)
and tests all get their settings here, through `build.build_core`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from swarmot.allocation.greedy import greedy_routes
from swarmot.companion.separation import SeparationRules
from swarmot.mission import Mission
from swarmot.mission.airspace import VERTICAL_MARGIN_M, altitude_plan
from swarmot.mission.fence import Geofence
from swarmot.mission.model import (
    DEFAULT_ACCEPTANCE_RADIUS_M,
    DEFAULT_ALTITUDE_M,
    DEFAULT_CRUISE_SPEED_M_S,
    DEFAULT_DROPOUT_PERCENT,
    DEFAULT_DWELL_S,
    DEFAULT_STRATEGY,
)


@dataclass(frozen=True)
class CoreSettings:
    # from the mission (`core_settings`)
    altitude_m: float = DEFAULT_ALTITUDE_M  # this drone's cruise altitude above home (by rank)
    cruise_speed_m_s: float = DEFAULT_CRUISE_SPEED_M_S
    acceptance_radius_m: float = DEFAULT_ACCEPTANCE_RADIUS_M
    dwell_s: float = DEFAULT_DWELL_S
    dropout_percent: float = DEFAULT_DROPOUT_PERCENT
    reserve_percent: float | None = None  # the floor predictions must stay above; None: dropout_percent
    strategy: str = DEFAULT_STRATEGY  # or "greedy": a fixed route, no allocator
    greedy_route: tuple[int, ...] = ()
    # separation (`separation.py`, `mission/airspace.py`); None: the core flies as before it
    # (one altitude, no positions shared, the autopilot's own return)
    separation: SeparationRules | None = None
    passing_altitude_m: float | None = None  # this drone's passing band above its layer
    peer_cruise_m: dict[int, float] = field(default_factory=dict)  # every drone's layer
    launch_slot: tuple[float, float] | None = None  # east, north of this drone's slot
    peer_slots: dict[int, tuple[float, float]] = field(default_factory=dict)  # every drone's slot: where it returns
    fence: Geofence | None = None  # the mission's (`fence_guard.py`); None: no fence is checked or uploaded
    max_slot_offset_m: float | None = None  # a vehicle homed farther from its slot won't fly
    position_period_s: float = 0.5
    # the companion's own
    settle_speed_m_s: float = 0.5
    settle_timeout_s: float = 3.0
    reading_timeout_s: float = 3.0
    decide_timeout_s: float = 2.0
    rejoin_percent: float = 90.0
    release_grace_s: float = 4.0
    catch_up_timeout_s: float = 10.0
    stale_wait_s: float = 6.0  # how long to wait for a fresh view before choosing or reporting anyway
    think_ahead_s: float = 0.0  # also solve while this close (in seconds of flight) to the target
    command_retry_s: float = 1.0
    command_attempts: int = 3  # refusals (or unanswered tries) in a row before deciding otherwise
    preflight_timeout_s: float = 180.0  # ArduCopter's EKF alone needs ~40 s; a cold GPS minutes
    readiness_report_s: float = 10.0
    link_timeout_s: float = 3.0
    link_dropout_s: float = 30.0
    drain_window_s: float = 60.0
    drain_min_span_s: float = 20.0
    battery_dropout_limit: int = 2
    battery_dropout_window_s: float = 300.0
    max_home_offset_m: float = 1000.0  # a vehicle homed farther from the mission home won't fly

    @property
    def reserve_floor(self) -> float:
        """The charge a predicted flight must end above: `reserve_percent` when set (an
        explicit 0 included), else the dropout threshold."""
        return self.dropout_percent if self.reserve_percent is None else self.reserve_percent


def inside_waypoints(mission: Mission) -> list[int]:
    """The ids of the waypoints inside the mission's fence, in order: the only ones a companion
    flies to (`mission check` refuses a mission with others; an imported one may have them)."""
    from swarmot.companion.fence_guard import COMMAND_TOLERANCE_M

    fence = mission.geofence
    return [w.id for w in sorted(mission.waypoints, key=lambda w: w.id)
            if fence.outside_m(w.east, w.north) <= COMMAND_TOLERANCE_M]


def core_settings(mission: Mission, drone_id: int, *, strategy: str = DEFAULT_STRATEGY,
                  speed_m_s: float | None = None, preflight_timeout_s: float | None = None,
                  separation: bool = True, sim_speed_up: float = 1.0) -> CoreSettings:
    """`drone_id`'s settings: its altitude layer and passing band, its launch slot, the greedy
    route when flying the baseline (drones in id order take the closest waypoints in turn,
    §V-A), battery rules from the mission; `speed_m_s` and `preflight_timeout_s` override
    (`--speed`, `--preflight-timeout`). `separation=False` flies the drones as before layers
    and slots existed (for measuring what separation costs)."""
    drone = mission.drone(drone_id)
    drone_ids = sorted(d.id for d in mission.drones)
    rank = drone_ids.index(drone_id)
    route: tuple[int, ...] = ()
    if strategy == "greedy":
        waypoint_ids = inside_waypoints(mission)
        positions = {w.id: (w.east, w.north) for w in mission.waypoints}
        routes = greedy_routes([(0.0, 0.0)] * len(drone_ids), [positions[w] for w in waypoint_ids])
        route = tuple(waypoint_ids[j] for j in routes[rank])
    extra: dict[str, Any] = {} if preflight_timeout_s is None else {"preflight_timeout_s": preflight_timeout_s}
    altitude = mission.altitude_m + rank * mission.altitude_step_m
    if separation:
        plan = altitude_plan(mission)
        altitude = plan.cruise_m(drone_id)
        sep = mission.min_separation_m
        extra.update(
            separation=SeparationRules(separation_m=sep).sped_up(sim_speed_up),
            passing_altitude_m=plan.passing_m(drone_id),
            peer_cruise_m={d.id: plan.cruise_m(d.id) for d in mission.drones}, launch_slot=mission.slot(drone_id),
            peer_slots={d.id: mission.slot(d.id) for d in mission.drones},
            max_slot_offset_m=sep / 2 + 2 * VERTICAL_MARGIN_M)
    return CoreSettings(
        altitude_m=altitude,
        cruise_speed_m_s=speed_m_s or mission.cruise_speed_m_s,
        acceptance_radius_m=mission.acceptance_radius_m,
        dwell_s=mission.dwell_s,
        dropout_percent=drone.dropout_percent,
        reserve_percent=drone.reserve_percent,
        strategy=strategy,
        greedy_route=route,
        fence=mission.geofence,
        **extra,
    )


__all__ = ["CoreSettings", "core_settings", "inside_waypoints"]
