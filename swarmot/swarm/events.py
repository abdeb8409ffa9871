"""What a `SwarmNode` tells its caller (h11-style events: plain frozen values)."""

from __future__ import annotations

from dataclasses import dataclass

from .packet import Reason
from .reports import Operator, Position, Report


@dataclass(frozen=True)
class ReportApplied:
    """A report changed the mission state (re-run the allocator)."""

    report: Report
    sender: int


@dataclass(frozen=True)
class ReservationLost:
    """This drone's reservation of `waypoint` went to `winner` (None: someone visited it)."""

    waypoint: int
    winner: int | None


@dataclass(frozen=True)
class PeerSilent:
    """`drone` was not heard for the silence timeout and was declared dropped."""

    drone: int


@dataclass(frozen=True)
class SilenceRefuted:
    """Peers declared this drone silent; it re-asserted its status at `version`."""

    version: int


@dataclass(frozen=True)
class PacketRejected:
    reason: Reason


@dataclass(frozen=True)
class CannotReport:
    """This drone could not issue a status: its version counter is used up (a forged report
    from a key holder pushed it to the limit). The drone can no longer take part: go home."""

    reason: str


@dataclass(frozen=True)
class PositionHeard:
    """`sender`'s vehicle reported where it is (not a fact: it changes nothing in the state)."""

    sender: int
    position: Position


@dataclass(frozen=True)
class OperatorOrdered:
    """The operator ordered `order` (heard for the first time in this flight; relayed once)."""

    order: Operator


Event = (ReportApplied | ReservationLost | PeerSilent | SilenceRefuted | PacketRejected | CannotReport | PositionHeard
         | OperatorOrdered)
