"""What a vehicle is to a companion: the calls `process.Companion` makes on its autopilot link.

Two vehicles implement it: `mavsdk_vehicle.MavsdkVehicle` (MAVSDK over MAVLink, the real one)
and `virtual_vehicle.VirtualVehicle` (the simulator's PX4 in this process, for tests), so the
companion's process runs unchanged on either, as it does on either radio (`swarm/radio.py`).
Pure: no MAVSDK, no event loop.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from typing import Any, Protocol, runtime_checkable

from swarmot.companion.events import CommandDone, Telemetry, VehicleCommand


class VehicleUnreachable(RuntimeError):
    """No autopilot answered on the connection in time."""


@runtime_checkable
class Vehicle(Protocol):
    """One autopilot, connected once, commanded one command at a time."""

    autopilot: str  # `autopilots.PX4`, `.ARDUPILOT` or `.GENERIC`, known once connected
    setup: dict[str, Any]  # what `connect` asked for and got, for the log

    async def connect(self, timeout_s: float) -> dict[str, Any]:
        """Reach the autopilot and start its telemetry; raise `VehicleUnreachable` if it
        does not answer within `timeout_s`. Returns `setup`."""
        ...

    def snapshot(self) -> tuple[Telemetry, float] | None:
        """The latest telemetry and the event loop's time it changed, once a position came."""
        ...

    async def execute(self, command: VehicleCommand) -> CommandDone:
        """Carry out one command; never raises and never hangs (a bounded wait)."""
        ...

    def sensor(self, name: str) -> AsyncIterator[float]:
        """The payload sensor's readings called `name`, as they arrive."""
        ...

    def status_texts(self) -> AsyncIterator[tuple[int, str]]:
        """The autopilot's STATUSTEXT as (MAV_SEVERITY, text), as they arrive."""
        ...

    async def close(self) -> None:
        ...


__all__ = ["Vehicle", "VehicleUnreachable"]
