"""The typed reports a swarm exchanges, and how each maps onto exactly three int32s.

Every report is one fact about the mission that fits the paper's "three integers" budget.
This module knows nothing about bytes, keys or sockets: it only says which integers mean what
and which values are legal, so the codec (`packet.py`) and the replicated state (`state.py`)
share one definition.

Readings are fixed point: ``raw = round(value * READING_SCALE)`` (milli-units), so a reading
must lie within ±2,147,483.647. ``NO_READING`` (INT32_MIN) is an explicit sentinel for "the
drone arrived but has no sensor value"; it can never be produced by `reading_to_raw` from a
number, so "no reading" is never a made-up value.

Three kinds are about the exchange, not the mission: HEARTBEAT (a drone's summary of its view),
WANT (a request for a drone's facts) and POSITION (where the sender's vehicle is, how it moves,
for separation); none is ever stored as a fact.

Status reports (JOIN, HEADING, DROPOUT) carry a per-drone ``version``: the drone's own counter,
bumped on every status it issues. Replicas keep, for each drone, only the status with the
highest version, which makes status reports commutative and idempotent (see `state.py`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

INT32_MIN = -(2**31)
INT32_MAX = 2**31 - 1
DRONE_ID_MAX = 0xFFFF  # drone ids share the u16 "sender" header field
READING_SCALE = 1000
NO_READING = INT32_MIN
# A drone bumps its status version once per status (about two per waypoint), so 2**24 is more
# than any mission needs; refusing more keeps `version + 1` from ever overflowing an int32,
# whatever a key holder sends (it could otherwise make a victim's next status unencodable).
VERSION_MAX = 2**24 - 1


class Kind(enum.IntEnum):
    """The packet kind byte. Values are part of the wire format: never renumber."""

    ARRIVED = 1
    HEADING = 2
    DROPOUT = 3
    JOIN = 4
    HEARTBEAT = 5
    WANT = 6
    POSITION = 7
    OPERATOR = 8


class DropCause(enum.IntEnum):
    """Why a drone left. SILENT is issued by peers that stopped hearing it."""

    UNSPECIFIED = 0
    LOW_BATTERY = 1
    OPERATOR = 2
    FAULT = 3
    SILENT = 4
    MISSION_COMPLETE = 5


_CAUSES = frozenset(int(c) for c in DropCause)


def reading_to_raw(value: float | None) -> int:
    """Fixed-point encode a sensor reading; None becomes NO_READING. Raises ValueError."""
    if value is None:
        return NO_READING
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"reading must be a finite number or None, got {value!r}")
    raw = round(value * READING_SCALE)
    if not INT32_MIN < raw <= INT32_MAX:
        raise ValueError(f"reading {value!r} is outside ±{INT32_MAX / READING_SCALE}")
    return raw


def raw_to_reading(raw: int) -> float | None:
    """Inverse of `reading_to_raw`: NO_READING becomes None."""
    return None if raw == NO_READING else raw / READING_SCALE


def _check_drone(drone: int) -> None:
    if not 0 <= drone <= DRONE_ID_MAX:
        raise ValueError(f"drone id {drone} outside 0..{DRONE_ID_MAX}")


def _check_nonneg(name: str, value: int) -> None:
    if not 0 <= value <= INT32_MAX:
        raise ValueError(f"{name} {value} outside 0..{INT32_MAX}")


def _check_version(value: int) -> None:
    if not 0 <= value <= VERSION_MAX:
        raise ValueError(f"version {value} outside 0..{VERSION_MAX}")


@dataclass(frozen=True, order=True)
class Arrived:
    """Drone `drone` reached `waypoint` and read `reading` (raw fixed point, or NO_READING)."""

    drone: int
    waypoint: int
    reading: int = NO_READING

    kind = Kind.ARRIVED

    def __post_init__(self) -> None:
        _check_drone(self.drone)
        _check_nonneg("waypoint", self.waypoint)
        if not INT32_MIN <= self.reading <= INT32_MAX:
            raise ValueError(f"raw reading {self.reading} is not an int32")

    @property
    def value(self) -> float | None:
        return raw_to_reading(self.reading)

    def payload(self) -> tuple[int, int, int]:
        return (self.drone, self.waypoint, self.reading)


@dataclass(frozen=True, order=True)
class Heading:
    """Drone `drone` (status version `version`) is flying to, i.e. has reserved, `waypoint`."""

    drone: int
    waypoint: int
    version: int

    kind = Kind.HEADING

    def __post_init__(self) -> None:
        _check_drone(self.drone)
        _check_nonneg("waypoint", self.waypoint)
        _check_version(self.version)

    def payload(self) -> tuple[int, int, int]:
        return (self.drone, self.waypoint, self.version)


@dataclass(frozen=True, order=True)
class Dropout:
    """Drone `drone` left the mission at status version `version` (its reservation is released)."""

    drone: int
    version: int
    cause: int = DropCause.UNSPECIFIED

    kind = Kind.DROPOUT

    def __post_init__(self) -> None:
        _check_drone(self.drone)
        _check_version(self.version)
        if self.cause not in _CAUSES:
            raise ValueError(f"drop cause {self.cause} is not one of {sorted(_CAUSES)}")

    def payload(self) -> tuple[int, int, int]:
        return (self.drone, self.version, int(self.cause))


@dataclass(frozen=True, order=True)
class Join:
    """Drone `drone` is (again) an active member, at status version `version`, with no reservation."""

    drone: int
    version: int

    kind = Kind.JOIN

    def __post_init__(self) -> None:
        _check_drone(self.drone)
        _check_version(self.version)

    def payload(self) -> tuple[int, int, int]:
        return (self.drone, self.version, 0)


@dataclass(frozen=True, order=True)
class Heartbeat:
    """"I am alive; of my own facts I have issued `version` statuses and `arrivals` arrivals;
    my whole view hashes to `digest`": the anti-entropy summary (see `node.py`).

    A peer that knows less of this drone's own facts than the heartbeat claims has missed some
    and asks for them (WANT); `digest` catches what origin counts cannot (facts of drones that
    are gone). The sender is the packet's header sender.
    """

    version: int
    arrivals: int
    digest: int

    kind = Kind.HEARTBEAT

    def __post_init__(self) -> None:
        _check_version(self.version)
        _check_nonneg("arrivals", self.arrivals)
        if not INT32_MIN <= self.digest <= INT32_MAX:
            raise ValueError(f"digest {self.digest} is not an int32")

    def payload(self) -> tuple[int, int, int]:
        return (self.version, self.arrivals, self.digest)


@dataclass(frozen=True, order=True)
class Want:
    """"Of drone `origin`'s own facts I hold `version` (its status version) and `arrivals`
    arrivals; send me the rest." Answered by `origin` itself, or by anyone if it is gone."""

    origin: int
    version: int
    arrivals: int

    kind = Kind.WANT

    def __post_init__(self) -> None:
        _check_drone(self.origin)
        _check_version(self.version)
        _check_nonneg("arrivals", self.arrivals)

    def payload(self) -> tuple[int, int, int]:
        return (self.origin, self.version, self.arrivals)


class Motion(enum.IntEnum):
    """What a drone's vehicle is doing, as POSITION says it (3 bits on the wire); it sets who
    gives way to whom (`companion/separation.py`)."""

    CRUISE = 0  # flying to its waypoint (or home)
    HOVER = 1  # dwelling at its waypoint: it stays until its reading is taken
    CLIMB = 2  # taking off in its own column
    DESCEND = 3  # landing in its own column
    HOLD = 4  # stopped to give way: it goes on as soon as it is clear
    AUTOPILOT = 5  # flown by its autopilot's own return (its companion cannot steer): gives way to no one


# POSITION bit fields: a = east (18 bits, dm) | v_east (14 bits, cm/s), b = the same for north,
# c = up (16 bits, dm) | v_up (13 bits, cm/s) | motion (3 bits); all signed but motion.
_POS_BITS, _VEL_BITS, _UP_BITS, _VUP_BITS, _MOTION_BITS = 18, 14, 16, 13, 3
POSITION_RANGE_M = (2 ** (_POS_BITS - 1) - 1) / 10  # 13.1 km: the mission's 10 km and a margin
UP_RANGE_M = (2 ** (_UP_BITS - 1) - 1) / 10
SPEED_RANGE_M_S = (2 ** (_VEL_BITS - 1) - 1) / 100
CLIMB_RANGE_M_S = (2 ** (_VUP_BITS - 1) - 1) / 100


def _signed(value: int, bits: int) -> int:
    return value - (1 << bits) if value >= 1 << (bits - 1) else value


def _field(name: str, value: int, bits: int) -> int:
    if not -(1 << (bits - 1)) < value < 1 << (bits - 1):
        raise ValueError(f"{name} {value} does not fit {bits} signed bits")
    return value & ((1 << bits) - 1)


def _int32(unsigned: int) -> int:
    return _signed(unsigned, 32)


@dataclass(frozen=True, order=True)
class Position:
    """The sender's vehicle is at (east, north, up) from the mission home (decimetres), moving
    at (v_east, v_north, v_up) (cm/s), doing `motion`. The sender is the header's sender; it is
    what lets neighbours keep their distance (nothing is stored: the next one supersedes it)."""

    east_dm: int
    north_dm: int
    up_dm: int
    v_east_cm_s: int = 0
    v_north_cm_s: int = 0
    v_up_cm_s: int = 0
    motion: int = Motion.CRUISE

    kind = Kind.POSITION

    def __post_init__(self) -> None:
        self.payload()  # every field must fit its bits
        if self.motion not in _MOTIONS:
            raise ValueError(f"motion {self.motion} is not one of {sorted(_MOTIONS)}")

    @classmethod
    def of(cls, east: float, north: float, up: float, velocity: tuple[float, float, float],
           motion: Motion) -> Position:
        """From metres and m/s, clamped to what the wire carries (a vehicle beyond it is lost anyway)."""
        def clamp(value: float, limit: float, scale: float) -> int:
            return round(max(-limit, min(limit, value)) * scale)
        return cls(clamp(east, POSITION_RANGE_M, 10), clamp(north, POSITION_RANGE_M, 10), clamp(up, UP_RANGE_M, 10),
                   clamp(velocity[0], SPEED_RANGE_M_S, 100), clamp(velocity[1], SPEED_RANGE_M_S, 100),
                   clamp(velocity[2], CLIMB_RANGE_M_S, 100), int(motion))

    @property
    def enu(self) -> tuple[float, float, float]:
        return (self.east_dm / 10, self.north_dm / 10, self.up_dm / 10)

    @property
    def velocity(self) -> tuple[float, float, float]:
        return (self.v_east_cm_s / 100, self.v_north_cm_s / 100, self.v_up_cm_s / 100)

    def payload(self) -> tuple[int, int, int]:
        a = _field("east", self.east_dm, _POS_BITS) << _VEL_BITS | _field("v_east", self.v_east_cm_s, _VEL_BITS)
        b = _field("north", self.north_dm, _POS_BITS) << _VEL_BITS | _field("v_north", self.v_north_cm_s, _VEL_BITS)
        c = (_field("up", self.up_dm, _UP_BITS) << (_VUP_BITS + _MOTION_BITS)
             | _field("v_up", self.v_up_cm_s, _VUP_BITS) << _MOTION_BITS | (self.motion & ((1 << _MOTION_BITS) - 1)))
        return (_int32(a), _int32(b), _int32(c))

    @classmethod
    def from_payload(cls, a: int, b: int, c: int) -> Position:
        a, b, c = a & 0xFFFFFFFF, b & 0xFFFFFFFF, c & 0xFFFFFFFF
        vel, vup = (1 << _VEL_BITS) - 1, (1 << _VUP_BITS) - 1
        return cls(_signed(a >> _VEL_BITS, _POS_BITS), _signed(b >> _VEL_BITS, _POS_BITS),
                   _signed(c >> (_VUP_BITS + _MOTION_BITS), _UP_BITS), _signed(a & vel, _VEL_BITS),
                   _signed(b & vel, _VEL_BITS), _signed((c >> _MOTION_BITS) & vup, _VUP_BITS),
                   c & ((1 << _MOTION_BITS) - 1))


_MOTIONS = frozenset(int(m) for m in Motion)

# The header sender of an operator command: no drone may have this id (the mission loader
# refuses it) and admission accepts it for OPERATOR packets only, and OPERATOR packets from it only.
OPERATOR_SENDER = DRONE_ID_MAX
OPERATOR_TARGET_ALL = 0  # "every drone" (drone ids of a command's target start at 1)


class OperatorCommand(enum.IntEnum):
    """What the operator orders (OPERATOR's first integer). Values are wire format: never renumber."""

    RETURN_ALL = 1  # every drone leaves the swarm and returns to launch (target: OPERATOR_TARGET_ALL)
    LAND = 2  # drone `target` lands where it is


_COMMANDS = frozenset(int(c) for c in OperatorCommand)


@dataclass(frozen=True, order=True)
class Operator:
    """The ground's order: `command` (an `OperatorCommand`) for `target` (a drone id, or
    OPERATOR_TARGET_ALL), `argument` reserved for commands to come (0 now). Sent by the reserved
    sender OPERATOR_SENDER, signed with the flight key (and, on signed missions, the operator's
    Ed25519 key); every order is idempotent, so a copy heard again repeats what was obeyed."""

    command: int
    target: int = OPERATOR_TARGET_ALL
    argument: int = 0

    kind = Kind.OPERATOR

    def __post_init__(self) -> None:
        if self.command not in _COMMANDS:
            raise ValueError(f"operator command {self.command} is not one of {sorted(_COMMANDS)}")
        _check_drone(self.target)
        if self.command == OperatorCommand.RETURN_ALL and self.target != OPERATOR_TARGET_ALL:
            raise ValueError("RETURN_ALL is for every drone: its target must be 0")
        if self.command == OperatorCommand.LAND and self.target == OPERATOR_TARGET_ALL:
            raise ValueError("LAND needs a drone id as its target")
        if self.argument != 0:
            raise ValueError("an operator command's third integer is reserved and must be 0")

    def applies_to(self, drone: int) -> bool:
        return self.target in (OPERATOR_TARGET_ALL, drone)

    def payload(self) -> tuple[int, int, int]:
        return (int(self.command), self.target, self.argument)


Report = Arrived | Heading | Dropout | Join | Heartbeat | Want | Position | Operator
StatusReport = Heading | Dropout | Join


def report_from_payload(kind: Kind, a: int, b: int, c: int) -> Report:
    """Build the typed report for `kind` from its three integers. Raises ValueError if illegal."""
    if kind is Kind.ARRIVED:
        return Arrived(a, b, c)
    if kind is Kind.HEADING:
        return Heading(a, b, c)
    if kind is Kind.DROPOUT:
        return Dropout(a, b, c)
    if kind is Kind.JOIN:
        if c != 0:
            raise ValueError("JOIN's third integer is reserved and must be 0")
        return Join(a, b)
    if kind is Kind.HEARTBEAT:
        return Heartbeat(a, b, c)
    if kind is Kind.WANT:
        return Want(a, b, c)
    if kind is Kind.POSITION:
        return Position.from_payload(a, b, c)
    if kind is Kind.OPERATOR:
        return Operator(a, b, c)
    raise ValueError(f"unknown kind {kind!r}")


def format_report(report: Report) -> str:
    """One report as a text line, e.g. ``ARRIVED 3 7 1500`` (for durable logs and debugging)."""
    a, b, c = report.payload()
    return f"{report.kind.name} {a} {b} {c}"


def parse_report(line: str) -> Report:
    """Inverse of `format_report`. Raises ValueError for anything malformed."""
    parts = line.split()
    if len(parts) != 4 or parts[0] not in Kind.__members__:
        raise ValueError(f"not a report line: {line.strip()!r}")
    a, b, c = (int(p) for p in parts[1:])
    return report_from_payload(Kind[parts[0]], a, b, c)
