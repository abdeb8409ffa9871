"""The in-memory twin of the MAVSDK vehicle: the simulator's PX4 (`sitl.px4.vehicle`) in this
process, behind the `vehicle.Vehicle` protocol, so `process.Companion` flies it unchanged.

No MAVLink and no MAVSDK: commands go straight to the simulator's own command rules (what
`swarmot-sitl` answers over MAVLink), telemetry is read off the simulated body, and the body
is stepped by a task on the event loop's clock, so a loop with a fast clock flies faster.
The mapping itself (`sim_commands.py`, pure) is shared with the in-memory fleet
(`swarmot.virtual`).
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import AsyncIterator
from typing import Any

from sitl.px4.vehicle import Px4Vehicle
from sitl.scenario import Scenario
from swarmot.companion import autopilots as ap
from swarmot.companion.events import CommandDone, Telemetry, VehicleCommand
from swarmot.companion.sim_commands import execute_on, telemetry_of

STEP_S = 0.05  # physics step, as the in-memory fleet steps
COMMAND_DELAY_S = 0.05  # an autopilot's COMMAND_ACK round trip


class VirtualVehicle:
    """One simulated PX4 for one companion. `scenario` gives its payload sensor (None: none)."""

    def __init__(self, vehicle: Px4Vehicle, scenario: Scenario | None = None, *, step_s: float = STEP_S,
                 command_delay_s: float = COMMAND_DELAY_S) -> None:
        self.vehicle = vehicle
        self.scenario = scenario
        self.step_s = step_s
        self.command_delay_s = command_delay_s
        self.autopilot = ap.GENERIC  # until connected, as MAVSDK's
        self.setup: dict[str, Any] = {}
        self._updated = -math.inf
        self._task: asyncio.Task | None = None
        self._texts: asyncio.Queue[tuple[int, str]] = asyncio.Queue()
        self._commands = asyncio.Lock()  # one at a time, as MAVSDK wants per vehicle

    async def connect(self, timeout_s: float) -> dict[str, Any]:
        self.autopilot = ap.PX4
        self._updated = asyncio.get_running_loop().time()
        self._task = asyncio.get_running_loop().create_task(self._fly())
        self.setup = {"autopilot": self.autopilot, "system_id": self.vehicle.system_id, "virtual": True}
        return self.setup

    async def _fly(self) -> None:
        loop = asyncio.get_running_loop()
        last = loop.time()
        while True:
            await asyncio.sleep(self.step_s)
            now = loop.time()
            self.vehicle.step(now - last)
            last = self._updated = now
            while self.vehicle.statustexts:
                self._texts.put_nowait(self.vehicle.statustexts.popleft())

    def snapshot(self) -> tuple[Telemetry, float] | None:
        if self._task is None:
            return None
        return telemetry_of(self.vehicle), self._updated

    async def execute(self, command: VehicleCommand) -> CommandDone:
        async with self._commands:
            await asyncio.sleep(self.command_delay_s)
            return execute_on(self.vehicle, command)

    async def sensor(self, name: str) -> AsyncIterator[float]:
        """Readings at the scenario's rate, where the vehicle is (as the simulator sends them)."""
        scenario = self.scenario
        if scenario is None or scenario.sensor.name != name or scenario.sensor.rate_hz <= 0:
            await asyncio.Event().wait()  # no such sensor: nothing, ever (not an ended stream)
            return
        period = 1.0 / scenario.sensor.rate_hz
        while True:
            await asyncio.sleep(period)
            yield scenario.sample(self.vehicle.east, self.vehicle.north)

    async def status_texts(self) -> AsyncIterator[tuple[int, str]]:
        while True:
            yield await self._texts.get()

    async def close(self) -> None:
        if self._task is not None:
            self._task.cancel()
            await asyncio.gather(self._task, return_exceptions=True)
            self._task = None


__all__ = ["VirtualVehicle", "execute_on", "telemetry_of"]
