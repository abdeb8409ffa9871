"""The validated, immutable mission: what every other part of swarmot reads.

Nothing here parses or checks anything; `swarmot.mission.loader` builds these objects only
from input it has validated, so code that receives a `Mission` can trust every field.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from swarmot.errors import MissionError as MissionError  # defined there, imported from here too
from swarmot.geo import GeoPoint, LocalFrame
from swarmot.mission.fence import DEFAULT_FENCE_MARGIN_M, Geofence, derive_fence
from swarmot.swarm.node import DEFAULT_HEARTBEAT_S, DEFAULT_SILENCE_TIMEOUT_S

# The allocation strategies, listed here only (the mission schema, `swarmot run`, `swarmot
# companion`, the results): the paper's OT allocator, then its greedy baseline (§V-A).
STRATEGIES = ("ot", "greedy")
# The schema's defaults, in one place: the loader fills them in, the models default to them
# and the companion's `CoreSettings` starts from them.
DEFAULT_ALTITUDE_M = 20.0
DEFAULT_CRUISE_SPEED_M_S = 5.0
DEFAULT_ACCEPTANCE_RADIUS_M = 2.0
DEFAULT_DWELL_S = 2.0
DEFAULT_STRATEGY = "ot"
DEFAULT_START_PERCENT = 100.0
DEFAULT_DROPOUT_PERCENT = 25.0
DEFAULT_MIN_SEPARATION_M = 5.0  # no two airborne drones closer than this (3-D)
DEFAULT_MAX_ALTITUDE_M = 120.0  # the ceiling above home (400 ft, the usual legal limit)
SENSOR_MODELS = ("binary", "concentration")
# The generated launch layouts (`LaunchLayout.kind` is one of these, or "slots": given one by one).
LAUNCH_LAYOUTS = ("grid", "line")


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
class LaunchSlot(_Placed):
    """Where drone `drone` stands before take-off (and returns to): its vehicle's home.

    `geo.alt` is the home altitude (AMSL); `enu` is (east, north, 0.0) from home.
    """

    drone: int
    geo: GeoPoint
    enu: tuple[float, float, float]


@dataclass(frozen=True)
class LaunchLayout:
    """How the launch slots were made, for summaries: `kind` is "grid", "line" or "slots"
    (given one by one). `spacing_m` None: given slots, or (built directly) 2 x min_separation_m."""

    kind: str = "grid"
    spacing_m: float | None = None
    heading_deg: float = 0.0


def layout_positions(drone_ids: Iterable[int], kind: str, spacing_m: float,
                     heading_deg: float = 0.0) -> dict[int, tuple[float, float]]:
    """(east, north) of every drone's slot in a generated layout, centred on home.

    The one definition of the layouts (the loader fills `Mission.launch` with it, and
    `Mission.slot` falls back to it), so a drone's slot never depends on who computed it.
    "grid": ceil(sqrt(n)) columns west to east, drones in id order row by row from the
    northernmost row, neighbours `spacing_m` apart; "line": one row along east. The whole grid
    (the box of all its cells) is centred on home, then turned `heading_deg` clockwise about it.
    """
    ids = sorted(drone_ids)
    if not ids:
        return {}
    columns = len(ids) if kind == "line" else math.isqrt(len(ids) - 1) + 1  # ceil(sqrt(n))
    rows = -(-len(ids) // columns)
    turn = math.radians(heading_deg)
    cos, sin = math.cos(turn), math.sin(turn)
    positions = {}
    for k, drone_id in enumerate(ids):
        row, column = divmod(k, columns)
        east = (column - (columns - 1) / 2.0) * spacing_m
        north = ((rows - 1) / 2.0 - row) * spacing_m
        if heading_deg:  # clockwise seen from above: the layout's north points to heading_deg
            east, north = east * cos + north * sin, north * cos - east * sin
        positions[drone_id] = (round(east, 6) + 0.0, round(north, 6) + 0.0)  # + 0.0: no -0.0
    return positions


@dataclass(frozen=True)
class Drone:
    """One vehicle of the swarm and its battery policy (percent of full charge)."""

    id: int
    start_percent: float = DEFAULT_START_PERCENT
    dropout_percent: float = DEFAULT_DROPOUT_PERCENT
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
class SignatureSettings:
    """Per-drone signatures (`[signatures]`): every drone's raw 32-byte Ed25519 public key."""

    public_keys: tuple[tuple[int, bytes], ...]
    # The operator's public key (`operator = "HEX"`): the only key an operator command
    # (RETURN_ALL, LAND) verifies with; None: this mission's drones refuse every operator command.
    operator_key: bytes | None = None

    def as_dict(self) -> dict[int, bytes]:
        """Signer id -> public key, as `Signatures` takes it: the drones', and the operator's
        under the reserved sender id `OPERATOR_SENDER`."""
        from swarmot.swarm.reports import OPERATOR_SENDER

        table = dict(self.public_keys)
        if self.operator_key is not None:
            table[OPERATOR_SENDER] = self.operator_key
        return table


@dataclass(frozen=True)
class Mission:
    """A complete, validated mission. `source` is the file it came from (for messages)."""

    name: str
    id: int
    home: GeoPoint
    drones: tuple[Drone, ...]
    waypoints: tuple[Waypoint, ...]
    altitude_m: float = DEFAULT_ALTITUDE_M
    altitude_step_m: float = 0.0  # the least spacing of cruise layers (`swarmot.mission.airspace`)
    cruise_speed_m_s: float = DEFAULT_CRUISE_SPEED_M_S
    acceptance_radius_m: float = DEFAULT_ACCEPTANCE_RADIUS_M
    dwell_s: float = DEFAULT_DWELL_S
    strategy: str = DEFAULT_STRATEGY
    min_separation_m: float = DEFAULT_MIN_SEPARATION_M
    max_altitude_m: float = DEFAULT_MAX_ALTITUDE_M
    # One slot per drone, in drone order (the loader always fills it in; empty: see `slot`).
    launch: tuple[LaunchSlot, ...] = ()
    # How `launch` was made: a description for summaries, so not part of equality (a written
    # mission spells a generated grid out slot by slot and still loads back equal).
    launch_layout: LaunchLayout = field(default_factory=LaunchLayout, compare=False)
    world: World = field(default_factory=World)
    # The fence as given ([fence] zones, or a QGC plan's geoFence); None: derived (`geofence`).
    fence: Geofence | None = None
    fence_margin_m: float = DEFAULT_FENCE_MARGIN_M  # the margin of a derived fence
    fence_floor_m: float | None = None  # the floor of a derived fence
    swarm: SwarmSettings = field(default_factory=SwarmSettings)
    # None: the HMAC-only swarm (38-byte packets); else every report is also signed per drone.
    signatures: SignatureSettings | None = None
    source: str = "<mission>"
    # SHA-256 (hex) of the file's bytes as loaded ("" if not loaded from a file): the journal
    # records it so a companion never adopts a log written for another mission file.
    source_sha256: str = field(default="", compare=False)

    @cached_property
    def geofence(self) -> Geofence:
        """Where the drones may fly: the fence given, or one derived from the waypoints and the
        launch slots (`swarmot.mission.fence.derive_fence`); never none."""
        if self.fence is not None:
            return self.fence
        points = [(w.east, w.north) for w in self.waypoints] + [self.slot(d.id) for d in self.drones]
        return derive_fence(points, self.max_altitude_m, self.fence_margin_m, self.fence_floor_m)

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

    def slot(self, drone_id: int) -> tuple[float, float]:
        """(east, north) where drone `drone_id` takes off, metres from home (KeyError if none).

        A mission built directly (tests) without `launch` gets the layout `launch_layout`
        describes (by default the grid at twice `min_separation_m`), as the loader would."""
        for slot in self.launch:
            if slot.drone == drone_id:
                return slot.east, slot.north
        if self.launch:
            raise KeyError(drone_id)
        layout = self.launch_layout
        kind = layout.kind if layout.kind in LAUNCH_LAYOUTS else "grid"
        spacing = layout.spacing_m if layout.spacing_m is not None else 2.0 * self.min_separation_m
        return layout_positions((d.id for d in self.drones), kind, spacing, layout.heading_deg)[drone_id]
