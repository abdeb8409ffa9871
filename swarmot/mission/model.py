"""The validated, immutable mission: what every other part of swarmot reads.

Nothing here parses or checks anything; `swarmot.mission.loader` builds these objects only
from input it has validated, so code that receives a `Mission` can trust every field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from swarmot.errors import MissionError  # noqa: F401 - defined there, imported from here too
from swarmot.geo import GeoPoint, LocalFrame
from swarmot.swarm.node import DEFAULT_HEARTBEAT_S, DEFAULT_SILENCE_TIMEOUT_S

# The allocation strategies, listed here only (the mission schema, `swarmot run`, `swarmot
# companion`, the results): the paper's OT allocator, then its greedy baseline (§V-A).
STRATEGIES = ("ot", "greedy")
SENSOR_MODELS = ("binary", "concentration")


class _Placed:
    """East and north of anything placed in the mission's local frame (an `enu` field)."""

    enu: tuple[float, float, float]

    @property
    def east(self) -> float:
        return self.enu[0]

    @property
    def north(self) -> float:
        return self.enu[1]


@dataclass(frozen=True)
class Waypoint(_Placed):
    """A place to survey, with both coordinate forms filled in so no caller converts again.

    `id` is the waypoint's number in swarm packets: its 1-based position in the mission file.
    `geo.alt` is AMSL (home altitude + mission altitude); `enu` is (east, north, up) from home.
    """

    id: int
    name: str
    geo: GeoPoint
    enu: tuple[float, float, float]
    importance: float = 1.0


@dataclass(frozen=True)
class Drone:
    """One vehicle of the swarm and its battery policy (percent of full charge)."""

    id: int
    start_percent: float = 100.0
    dropout_percent: float = 25.0
    reserve_percent: float | None = None


@dataclass(frozen=True)
class ChemicalSource(_Placed):
    """A simulated emitter; only the simulator reads it (real missions ignore `[world]`)."""

    geo: GeoPoint
    enu: tuple[float, float, float]
    radius_m: float
    strength: float = 1.0


@dataclass(frozen=True)
class Sensor:
    """The simulated payload sensor; `name` is a MAVLink NAMED_VALUE_FLOAT name (≤ 10 chars)."""

    name: str = "CHEM"
    rate_hz: float = 2.0
    model: str = "binary"


@dataclass(frozen=True)
class World:
    """The simulated environment: a sensor model and the chemical sources it reads."""

    sensor: Sensor = field(default_factory=Sensor)
    sources: tuple[ChemicalSource, ...] = ()


@dataclass(frozen=True)
class SwarmSettings:
    """How companions reach each other. `key` is None only for missions without a key file."""

    address: str = "127.255.255.255"
    port: int = 14900
    key_file: Path | None = None
    key: bytes | None = field(default=None, repr=False)
    heartbeat_s: float = DEFAULT_HEARTBEAT_S
    silence_timeout_s: float = DEFAULT_SILENCE_TIMEOUT_S


@dataclass(frozen=True)
class Mission:
    """A complete, validated mission. `source` is the file it came from (for messages)."""

    name: str
    id: int
    home: GeoPoint
    drones: tuple[Drone, ...]
    waypoints: tuple[Waypoint, ...]
    altitude_m: float = 20.0
    altitude_step_m: float = 0.0  # drone of rank k (by id) cruises k steps higher
    cruise_speed_m_s: float = 5.0
    acceptance_radius_m: float = 2.0
    dwell_s: float = 2.0
    strategy: str = "ot"
    world: World = field(default_factory=World)
    swarm: SwarmSettings = field(default_factory=SwarmSettings)
    source: str = "<mission>"
    # SHA-256 (hex) of the file's bytes as loaded ("" if not loaded from a file): the journal
    # records it so a companion never adopts a log written for another mission file.
    source_sha256: str = field(default="", compare=False)

    @property
    def frame(self) -> LocalFrame:
        """The local ENU frame every waypoint's `enu` is expressed in."""
        return LocalFrame(self.home)

    def drone(self, drone_id: int) -> Drone:
        """The drone with id `drone_id` (KeyError if the mission has no such drone)."""
        for drone in self.drones:
            if drone.id == drone_id:
                return drone
        raise KeyError(drone_id)
