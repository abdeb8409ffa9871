"""What goes in and out of the companion's decision core (`core.CompanionCore`): plain values.

Inputs are what the shell observed (`Telemetry`, `CommandDone`; swarm datagrams, sensor
readings and the time are plain bytes and floats). Outputs are `Action`s the shell carries
out in order: a vehicle `Command`, a `Broadcast` datagram, a log `Record`, an `Exit`. Like
h11's `_events.py`: the vocabulary alone, so shells, twins and tests can speak it without
importing the decisions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from swarmot.geo import GeoPoint

# --- inputs ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Telemetry:
    """One snapshot of the vehicle, as the link merged it."""

    lat: float
    lon: float
    alt_amsl: float
    relative_alt: float
    in_air: bool
    armed: bool
    battery_percent: float | None
    healthy: bool
    home: GeoPoint | None
    ground_speed_m_s: float | None = None  # None: the autopilot sends no velocity
    # What `healthy` is made of, so preflight can say what is missing (MAVSDK Health).
    position_ok: bool = True
    home_ok: bool = True
    armable: bool = True
    # A simulated battery that never falls below this (PX4 SITL's SIM_BAT_MIN_PCT); None: real.
    battery_floor_percent: float | None = None
    # (east, north, up) m/s, for the POSITION the neighbours keep their distance by; None: unknown
    velocity_enu: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class CommandDone:
    command: VehicleCommand
    ok: bool
    detail: str = ""
    refused: bool = False  # the autopilot answered no (not: no answer in time)


# --- outputs --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Arm:
    pass


@dataclass(frozen=True)
class Takeoff:
    altitude_m: float


@dataclass(frozen=True)
class Goto:
    waypoint: int
    lat: float
    lon: float
    alt_amsl: float
    speed_m_s: float | None = None  # ground speed to fly at (None: the autopilot's own)


@dataclass(frozen=True)
class ReturnToLaunch:
    pass


@dataclass(frozen=True)
class SetReturnAltitude:
    """The autopilot's return altitude (PX4 RTL_RETURN_ALT): this drone's own cruise altitude,
    so drones stay altitude-separated on the way home too."""

    altitude_m: float


@dataclass(frozen=True)
class UploadFence:
    """Before arming: the mission's fence and ceiling on board, breach action "return", read back
    to confirm (so the vehicle holds the line itself if its companion dies). `polygons` are
    (inclusion, ((lat, lon), ...)); `circles` (inclusion, lat, lon, radius_m); `ceiling_m` above home."""

    polygons: tuple[tuple[bool, tuple[tuple[float, float], ...]], ...]
    circles: tuple[tuple[bool, float, float, float], ...]
    ceiling_m: float


@dataclass(frozen=True)
class Land:
    """Land where the vehicle is (when it refuses to take off or to return)."""


VehicleCommand = Arm | Takeoff | Goto | ReturnToLaunch | SetReturnAltitude | UploadFence | Land


@dataclass(frozen=True)
class Command:
    """Execute this on the vehicle, then feed back a `CommandDone`."""

    command: VehicleCommand


@dataclass(frozen=True)
class Broadcast:
    datagram: bytes


@dataclass(frozen=True)
class Record:
    """Append to the durable log; `say`, if any, is also one line for the operator (stderr)."""

    kind: str
    fields: dict[str, Any]
    say: str = ""


@dataclass(frozen=True)
class Exit:
    code: int
    reason: str


Action = Command | Broadcast | Record | Exit

__all__ = [
    "Action",
    "Arm",
    "Broadcast",
    "Command",
    "CommandDone",
    "Exit",
    "Goto",
    "Land",
    "Record",
    "ReturnToLaunch",
    "SetReturnAltitude",
    "Takeoff",
    "Telemetry",
    "VehicleCommand",
]
