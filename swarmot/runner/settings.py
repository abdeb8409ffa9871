"""What actually flies: mission values after `--speed`, `--speed-up` and `--dwell` (pure).

`swarmot run` and the in-memory fleet (`swarmot.virtual`) fly the same settings.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from swarmot.mission import Mission

MAX_CRUISE = 30.0  # the mission schema's limit

# The simulator's strictest PX4, which `swarmot run`, the drill and the companion's end-to-end
# tests fly the companions against, as `swarmot run` always has: COMMAND_INT only in
# MAV_FRAME_GLOBAL_INT (PX4 PR #26408, reverted by #26626, so no longer the simulator's
# default) and no unused command param set (PR #27541, PX4 main; the simulator's default).
# A companion that flies here flies on every PX4 (sitl/README.md).
STRICT_PX4 = ("--px4-command-int-frames", "global-int", "--px4-unused-params", "deny")


@dataclass(frozen=True)
class FlightSettings:
    """What actually flies: mission values after --speed / --speed-up / --dwell."""

    cruise_m_s: float
    dwell_s: float
    climb_m_s: float
    descent_m_s: float
    land_m_s: float
    accel_m_s2: float
    factor: float

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def flight_settings(mission: Mission, speed: float | None, speed_up: float | None,
                    dwell: float | None) -> FlightSettings:
    """Pure: the speeds and dwell to fly. `speed_up` scales cruise, climb, descent and landing
    speeds and acceleration, and divides the dwell (not below 1 s, so a 2 Hz sensor still has
    a fresh sample); `speed` and `dwell` set those two directly and win over the factor."""
    f = float(speed_up) if speed_up else 1.0
    if not (0 < f <= 20):
        raise ValueError(f"--speed-up must be within 0..20, got {speed_up}")
    cruise = speed if speed is not None else mission.cruise_speed_m_s * f
    if not 0 < cruise:
        raise ValueError(f"--speed must be positive, got {cruise}")
    cruise = min(cruise, MAX_CRUISE)
    if dwell is None:
        dwell = mission.dwell_s if f == 1 else min(mission.dwell_s, max(mission.dwell_s / f, 1.0))
    if dwell < 0:
        raise ValueError(f"--dwell must not be negative, got {dwell}")
    return FlightSettings(cruise_m_s=round(cruise, 3), dwell_s=round(dwell, 3), climb_m_s=round(3.0 * f, 3),
                          descent_m_s=round(1.5 * f, 3), land_m_s=round(0.7 * f, 3),
                          accel_m_s2=round(max(3.0, 3.0 * f), 3), factor=f)


def mission_timeout(mission: Mission, fs: FlightSettings) -> float:
    """Pure: a generous limit for one strategy's flight (seconds).

    An upper bound on the survey work (every waypoint flown to from home and back, shared by
    the drones), each drone's share of dwells plus slack, take-off and landing, doubled, plus
    a minute for start-up (MAVSDK discovery, allocator convergence).
    """
    n = max(1, len(mission.drones))
    m = len(mission.waypoints)
    legs = sum(2.0 * math.hypot(w.east, w.north) for w in mission.waypoints) / n / fs.cruise_m_s
    dwells = math.ceil(m / n) * (fs.dwell_s + 3.0)
    vertical = mission.altitude_m / fs.climb_m_s + mission.altitude_m / fs.descent_m_s + 15.0
    return round(60.0 + 2.0 * (legs + dwells + vertical), 1)
