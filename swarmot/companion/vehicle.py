"""The vehicle link: MAVSDK 4 (native, asyncio API) around the decision core's commands.

Only standard MAVSDK actions and standard MAVLink messages are used (arm, takeoff with the
takeoff-altitude parameter, goto_location = DO_REPOSITION, return_to_launch and its altitude
parameter; telemetry from
GLOBAL_POSITION_INT, EXTENDED_SYS_STATE, SYS_STATUS, HOME_POSITION; the payload sensor as
NAMED_VALUE_FLOAT through MavlinkDirect), so the same companion flies PX4 and our simulator.

Commands are executed one at a time (MAVSDK wants that per vehicle) and bounded in time:
MAVSDK gives up after its own retries (about 2 s); `asyncio.wait_for` is the backstop so a
vehicle that never answers yields a failed `CommandDone`, never a hang.
"""

from __future__ import annotations

import asyncio
import json
import math
from collections.abc import AsyncIterator
from dataclasses import dataclass

from swarmot.companion.core import (
    Arm, CommandDone, Goto, ReturnToLaunch, SetReturnAltitude, Takeoff, Telemetry, VehicleCommand,
)
from swarmot.geo import GeoPoint


class VehicleUnreachable(RuntimeError):
    """No autopilot answered on the connection in time."""


@dataclass
class _Latest:
    lat: float = math.nan
    lon: float = math.nan
    alt_amsl: float = math.nan
    relative_alt: float = math.nan
    in_air: bool = False
    armed: bool = False
    battery: float | None = None
    healthy: bool = False
    home: GeoPoint | None = None
    ground_speed: float | None = None
    updated: float = -math.inf


class MavsdkVehicle:
    """One autopilot over one MAVSDK instance (one per companion process, as on a real drone)."""

    def __init__(self, url: str, *, command_timeout_s: float = 6.0) -> None:
        self.url = url
        self.command_timeout_s = command_timeout_s
        self._mavsdk = None
        self._system = None
        self._action = None
        self._telemetry = None
        self._latest = _Latest()
        self._tasks: list[asyncio.Task] = []
        self._takeoff_alt: float | None = None

    async def connect(self, timeout_s: float) -> None:
        from mavsdk import log_subscribe
        from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

        log_subscribe(lambda *args: True)  # MAVSDK would print to our stdout
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        self._mavsdk = Mavsdk(cfg)
        await self._mavsdk.__aenter__()
        try:
            await self._mavsdk.add_any_connection(self.url)
        except Exception as exc:  # noqa: BLE001 - MAVSDK raises its own types for bad URLs
            raise VehicleUnreachable(f"cannot open vehicle connection {self.url!r}: {exc}") from None
        system = await self._mavsdk.first_autopilot(timeout_s=timeout_s)
        if system is None:
            raise VehicleUnreachable(f"no autopilot answered on {self.url} within {timeout_s:g} s")
        self._system = system
        self._action = ActionAsync(system)
        self._telemetry = TelemetryAsync(system)
        loop = asyncio.get_running_loop()
        for pump in (self._pump_position, self._pump_in_air, self._pump_armed, self._pump_battery,
                     self._pump_health, self._pump_home, self._pump_velocity):
            self._tasks.append(loop.create_task(self._forever(pump)))

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        if self._mavsdk is not None:
            await self._mavsdk.__aexit__(None, None, None)

    def snapshot(self) -> tuple[Telemetry, float] | None:
        """The merged latest telemetry and its monotonic time, once a position has arrived."""
        s = self._latest
        if not math.isfinite(s.lat):
            return None
        return Telemetry(s.lat, s.lon, s.alt_amsl, s.relative_alt, s.in_air, s.armed, s.battery,
                         s.healthy, s.home, s.ground_speed), s.updated

    async def execute(self, command: VehicleCommand) -> CommandDone:
        try:
            await asyncio.wait_for(self._run(command), self.command_timeout_s)
        except asyncio.TimeoutError:
            return CommandDone(command, False, f"no answer within {self.command_timeout_s:g} s")
        except Exception as exc:  # noqa: BLE001 - ActionError and friends carry the reason
            return CommandDone(command, False, f"{type(exc).__name__}: {exc}")
        return CommandDone(command, True)

    async def sensor(self, name: str) -> AsyncIterator[float]:
        """NAMED_VALUE_FLOAT readings called `name`, as they arrive (MavlinkDirect)."""
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync

        direct = MavlinkDirectAsync(self._system)
        async for msg in direct.subscribe_message("NAMED_VALUE_FLOAT"):
            try:
                fields = json.loads(msg.fields_json)
            except ValueError:
                continue
            if fields.get("name") == name and isinstance(fields.get("value"), (int, float)):
                yield float(fields["value"])

    async def _run(self, command: VehicleCommand) -> None:
        act = self._action
        if isinstance(command, Arm):
            await act.arm()
        elif isinstance(command, Takeoff):
            if self._takeoff_alt != command.altitude_m:
                await act.set_takeoff_altitude(command.altitude_m)
                self._takeoff_alt = command.altitude_m
            await act.takeoff()
        elif isinstance(command, Goto):
            await act.goto_location(command.lat, command.lon, command.alt_amsl, math.nan)
        elif isinstance(command, ReturnToLaunch):
            await act.return_to_launch()
        elif isinstance(command, SetReturnAltitude):
            await act.set_return_to_launch_altitude(command.altitude_m)
        else:  # pragma: no cover - the core only issues the commands above
            raise TypeError(f"unknown command {command!r}")

    # --- telemetry pumps ---------------------------------------------------------------------

    async def _forever(self, pump) -> None:
        """Resubscribe if a stream ends or fails (e.g. across a link drop)."""
        while True:
            try:
                await pump()
            except asyncio.CancelledError:
                raise
            except Exception:  # noqa: BLE001 - keep the stream alive whatever MAVSDK throws
                pass
            await asyncio.sleep(0.5)

    def _touch(self) -> None:
        self._latest.updated = asyncio.get_running_loop().time()

    async def _pump_position(self) -> None:
        async for p in self._telemetry.subscribe_position():
            s = self._latest
            s.lat, s.lon, s.alt_amsl, s.relative_alt = (
                p.latitude_deg, p.longitude_deg, p.absolute_altitude_m, p.relative_altitude_m)
            self._touch()

    async def _pump_velocity(self) -> None:
        async for v in self._telemetry.subscribe_velocity_ned():
            speed = math.hypot(v.north_m_s, v.east_m_s)
            self._latest.ground_speed = speed if math.isfinite(speed) else None

    async def _pump_in_air(self) -> None:
        async for v in self._telemetry.subscribe_in_air():
            self._latest.in_air = bool(v)

    async def _pump_armed(self) -> None:
        async for v in self._telemetry.subscribe_armed():
            self._latest.armed = bool(v)

    async def _pump_battery(self) -> None:
        async for b in self._telemetry.subscribe_battery():
            pct = b.remaining_percent
            self._latest.battery = float(pct) if pct is not None and math.isfinite(pct) else None

    async def _pump_health(self) -> None:
        async for h in self._telemetry.subscribe_health():
            self._latest.healthy = bool(h.is_global_position_ok and h.is_home_position_ok and h.is_armable)

    async def _pump_home(self) -> None:
        async for h in self._telemetry.subscribe_home():
            if math.isfinite(h.latitude_deg):
                self._latest.home = GeoPoint(h.latitude_deg, h.longitude_deg, h.absolute_altitude_m)
