"""The vehicle link: MAVSDK 4 (native, asyncio API) around the decision core's commands (the
real `vehicle.Vehicle`; `virtual_vehicle.py` is its in-memory twin).

MAVSDK's standard calls are used wherever they work on PX4 and ArduPilot (arm, take-off with
its altitude, return to launch and its altitude, land, telemetry rates and subscriptions,
STATUSTEXT); MAVLink through MAVSDK's MavlinkDirect plugin where they do not (DO_REPOSITION in
MAV_FRAME_GLOBAL_INT, ArduCopter's GUIDED before arming, REQUEST_DATA_STREAM, the payload
sensor's NAMED_VALUE_FLOAT, the vehicle's own tlog). Which autopilot it is comes from its
HEARTBEAT (MAVSDK's `autopilot_type`); what differs per autopilot, and why, is in
`autopilots.py`. The companion asks for the telemetry it uses at the rates it needs, so it
also flies an autopilot that streams nothing until asked (ArduCopter).

Commands are executed one at a time (MAVSDK wants that per vehicle) and bounded in time:
MAVSDK gives up after its own retries (about 4 x `MAVLINK_TIMEOUT_S`); `asyncio.wait_for` is the
backstop so a vehicle that never answers yields a failed `CommandDone`, never a hang. A `CommandDone` says
whether the autopilot refused (answered no) or did not answer; the core decides what next.
"""

from __future__ import annotations

import asyncio
import json
import math
import time
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarmot.companion import autopilots as ap
from swarmot.companion.events import (
    Arm,
    CommandDone,
    Goto,
    Land,
    ReturnToLaunch,
    SetReturnAltitude,
    Takeoff,
    Telemetry,
    UploadFence,
    VehicleCommand,
)
from swarmot.companion.fence_guard import read_back_problem
from swarmot.companion.vehicle import VehicleUnreachable
from swarmot.geo import GeoPoint

if TYPE_CHECKING:  # pymavlink's dialect loads only with --tlog
    from swarmot.companion.tlog import TlogWriter

STREAM_CHECK_S = 3.0  # after asking for rates: if data is still missing, ask the ArduPilot way
AUTOPILOT_DETECT_S = 3.0


class CommandRefused(RuntimeError):
    """The autopilot answered a command with something other than ACCEPTED."""


class CommandUnanswered(RuntimeError):
    """The exchange ended without the autopilot's answer (MAVSDK's TIMEOUT, BUSY, NO_SYSTEM): a
    busy autopilot or link explains it, so it is retried as silence, not counted as a "no"."""


# The mission protocol's results that are no answer: at 50 companions on one simulator, 12 fence
# uploads timed out three times and their drones stayed on the ground, "refused" (benchmarks/live_viewer.py).
_NO_ANSWER = frozenset({"TIMEOUT", "BUSY", "NO_SYSTEM"})


def _transfer_failed(what: str, exc: Exception) -> RuntimeError:
    """A geofence transfer's failure as a refusal, or as silence when MAVSDK got no answer."""
    result = getattr(getattr(exc, "result", None), "name", "")
    kind = CommandUnanswered if str(result).upper() in _NO_ANSWER else CommandRefused
    return kind(f"{what}: {_short(exc)}")


@dataclass
class _Latest:
    lat: float = math.nan
    lon: float = math.nan
    alt_amsl: float = math.nan
    relative_alt: float = math.nan
    in_air: bool = False
    armed: bool = False
    battery: float | None = None
    position_ok: bool = False
    home_ok: bool = False
    armable: bool = False
    home: GeoPoint | None = None
    ground_speed: float | None = None
    velocity_enu: tuple[float, float, float] | None = None
    updated: float = -math.inf
    seen: set[str] = field(default_factory=set)  # telemetry kinds that arrived at least once


# How long MAVSDK waits for a command's ACK before it sends the command again (it gives up after
# its retries, about four times this). MAVSDK's default is 0.5 s, "generally"; its core API says
# that "over links with high latency it might need to be increased to prevent timeouts"
# (MAVSDK-Proto core.proto, SetMavlinkTimeout). A companion on a busy computer is such a link: 50
# companions and the simulator on one 2-core host saw 13 % of the gotos go unanswered within
# 0.5 s x 4, and with a compiler beside them drones left the swarm for a vehicle that was
# answering, only late. A real telemetry radio's round trip is well inside 1 s.
MAVLINK_TIMEOUT_S = 1.0


def _set_mavlink_timeout(mavsdk, timeout_s: float) -> float | None:
    """MAVSDK's transfer timeout (`mavsdk_set_timeout_s` of its C API, which the Python wrapper
    does not expose yet); None where this MAVSDK has no such call (its own default holds)."""
    import ctypes

    inner = getattr(mavsdk, "_mavsdk", None)
    lib, handle = getattr(inner, "_lib", None), getattr(inner, "_handle", None)
    setter = getattr(lib, "mavsdk_set_timeout_s", None)
    if setter is None or handle is None:
        return None
    setter.argtypes = [ctypes.c_void_p, ctypes.c_double]
    setter.restype = None
    setter(handle, ctypes.c_double(timeout_s))
    return timeout_s


PARAM_ATTEMPTS = 3  # a parameter set is tried this often before the fence upload fails

class MavsdkVehicle:
    """One autopilot over one MAVSDK instance (one per companion process, as on a real drone)."""

    def __init__(self, url: str, *, command_timeout_s: float = 8.0, tlog_path: Path | None = None,
                 mavlink_timeout_s: float = MAVLINK_TIMEOUT_S) -> None:
        self.url = url
        self.command_timeout_s = command_timeout_s
        self.mavlink_timeout_s = mavlink_timeout_s
        self.tlog_path = tlog_path
        self.autopilot = ap.GENERIC
        self.battery_floor: float | None = None
        self.system_id = 1
        # MAVSDK's objects (its Python wrapper ships no type information: Any)
        self._mavsdk: Any = None
        self._system: Any = None
        self._action: Any = None
        self._telemetry: Any = None
        self._param: Any = None
        self._geofence: Any = None
        self._direct: Any = None
        self._latest = _Latest()
        self._tasks: list[asyncio.Task] = []
        self._takeoff_alt: float | None = None
        self._tlog: TlogWriter | None = None  # with --tlog
        self.setup: dict[str, Any] = {}  # what connect() asked for and got, for the log

    async def connect(self, timeout_s: float) -> dict[str, Any]:
        """Find the autopilot, learn which it is, ask for telemetry; returns what was set up."""
        from mavsdk import log_subscribe
        from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
        from mavsdk.asyncio.plugins.param import ParamAsync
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
        self._param = ParamAsync(system)
        self._direct = MavlinkDirectAsync(system)
        self.system_id = int(await system.get_system_id())
        self.autopilot = await self._detect_autopilot()
        loop = asyncio.get_running_loop()
        if self.tlog_path is not None:
            from swarmot.companion.tlog import TlogWriter  # pymavlink's dialect: only when asked

            self._tlog = TlogWriter(self.tlog_path)
            for name in ap.TLOG_MESSAGES:
                self._tasks.append(loop.create_task(self._forever(lambda n=name: self._pump_tlog(n))))
        for pump in (self._pump_position, self._pump_in_air, self._pump_armed, self._pump_battery,
                     self._pump_health, self._pump_home, self._pump_velocity):
            self._tasks.append(loop.create_task(self._forever(pump)))
        self.battery_floor = await self._battery_floor()
        rates, stopped = await self._request_rates(), await self._stop_unused_streams()
        # set up with MAVSDK's own timeout (what is asked above is optional, and a companion
        # restarted in flight must be back before its peers call it silent), then the longer one
        mavlink_timeout = _set_mavlink_timeout(self._mavsdk, self.mavlink_timeout_s)
        self.setup = {"autopilot": self.autopilot, "system_id": self.system_id,
                      "battery_floor_percent": self.battery_floor, "mavlink_timeout_s": mavlink_timeout,
                      "rates": rates, "stopped_streams": stopped}
        self._tasks.append(loop.create_task(self._check_streams()))
        return self.setup

    async def _detect_autopilot(self) -> str:
        """From the HEARTBEAT's autopilot field (MAV_AUTOPILOT_PX4 12, _ARDUPILOTMEGA 3)."""
        deadline = asyncio.get_running_loop().time() + AUTOPILOT_DETECT_S
        while True:
            name = ap.autopilot_name(await self._system.autopilot_type())
            if name != ap.GENERIC or asyncio.get_running_loop().time() >= deadline:
                return name
            await asyncio.sleep(0.1)

    async def _battery_floor(self) -> float | None:
        """A simulated battery's floor, if the autopilot has one (`ap.BATTERY_FLOOR_PARAMS`)."""
        name = ap.BATTERY_FLOOR_PARAMS.get(self.autopilot)
        if name is None:
            return None
        try:
            value = await asyncio.wait_for(self._param.get_param_float(name), timeout=5.0)
        except Exception:  # noqa: BLE001 - no such parameter: a real battery
            return None
        return float(value) if math.isfinite(value) and 0.0 <= value <= 100.0 else None

    async def _request_rates(self) -> dict[str, str]:
        """SET_MESSAGE_INTERVAL for what the core reads; each answer is kept for the log."""
        results = {}
        for name, rate in ap.TELEMETRY_RATES_HZ:
            try:
                await asyncio.wait_for(getattr(self._telemetry, f"set_rate_{name}")(rate), self.command_timeout_s)
                results[name] = f"{rate:g} Hz"
            except Exception as exc:  # noqa: BLE001 - a refusal is logged; the data may come anyway
                results[name] = f"{rate:g} Hz refused: {_short(exc)}"
        return results

    async def _stop_unused_streams(self) -> list[int]:
        """What PX4 streams unasked and the core never reads costs MAVSDK CPU: stop it."""
        stopped = []
        for message_id in ap.unused_streams(self.autopilot):
            try:
                await asyncio.wait_for(self._command(
                    "COMMAND_LONG", ap.stop_stream_fields(self.system_id, message_id), "stop stream"), 2.0)
                stopped.append(message_id)
            except Exception:  # noqa: BLE001 - not streamed (UNSUPPORTED) or refused: it costs only CPU
                pass
        return stopped

    async def _check_streams(self) -> None:
        """ArduPilot before SET_MESSAGE_INTERVAL (or with it refused): ask for stream groups."""
        from mavsdk.plugins.mavlink_direct import MavlinkMessage

        await asyncio.sleep(STREAM_CHECK_S)

        streams = ap.missing_data_streams(self.autopilot, self._latest.seen)
        for stream_id, rate in streams:
            fields = ap.request_data_stream_fields(self.system_id, stream_id, rate)
            try:
                await self._direct.send_message(MavlinkMessage(
                    "REQUEST_DATA_STREAM", 0, 0, self.system_id, ap.MAV_COMP_ID_AUTOPILOT1, json.dumps(fields)))
            except Exception:  # noqa: BLE001 - the preflight report will say what is missing
                pass
        if streams:
            self.setup["data_streams"] = [f"{sid}@{rate}Hz" for sid, rate in streams]

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        if self._tlog is not None:
            self._tlog.close()
        if self._mavsdk is not None:
            await self._mavsdk.__aexit__(None, None, None)

    def snapshot(self) -> tuple[Telemetry, float] | None:
        """The merged latest telemetry and its monotonic time, once a position has arrived."""
        s = self._latest
        if not math.isfinite(s.lat):
            return None
        healthy = s.position_ok and s.home_ok and s.armable
        return Telemetry(s.lat, s.lon, s.alt_amsl, s.relative_alt, s.in_air, s.armed, s.battery,
                         healthy, s.home, s.ground_speed, s.position_ok, s.home_ok, s.armable,
                         self.battery_floor, s.velocity_enu), s.updated

    async def execute(self, command: VehicleCommand) -> CommandDone:
        try:
            detail = await asyncio.wait_for(self._run(command), self.command_timeout_s)
        except TimeoutError:
            return CommandDone(command, False, f"no answer within {self.command_timeout_s:g} s")
        except CommandRefused as exc:
            return CommandDone(command, False, str(exc), refused=True)
        except CommandUnanswered as exc:
            return CommandDone(command, False, str(exc))
        except Exception as exc:  # noqa: BLE001 - ActionError and friends carry the reason
            result = getattr(getattr(exc, "result", None), "name", "")
            return CommandDone(command, False, _short(exc), refused=ap.action_refused(result))
        return CommandDone(command, True, detail or "")

    async def sensor(self, name: str) -> AsyncIterator[float]:
        """NAMED_VALUE_FLOAT readings called `name`, as they arrive (MavlinkDirect)."""
        async for msg in self._direct.subscribe_message("NAMED_VALUE_FLOAT"):
            try:
                fields = json.loads(msg.fields_json)
            except ValueError:
                continue
            if fields.get("name") == name and isinstance(fields.get("value"), (int, float)):
                yield float(fields["value"])

    async def status_texts(self) -> AsyncIterator[tuple[int, str]]:
        """The autopilot's STATUSTEXT as (MAV_SEVERITY, text)."""
        async for st in self._telemetry.subscribe_status_text():
            yield ap.severity_from_mavsdk(int(st.type)), st.text

    # --- commands ----------------------------------------------------------------------------

    async def _run(self, command: VehicleCommand) -> str | None:
        act = self._action
        if isinstance(command, Arm):
            guided = ap.guided_mode_fields(self.autopilot, self.system_id)
            if guided is not None:
                await self._command("COMMAND_LONG", guided, "GUIDED mode")
            await act.arm()
        elif isinstance(command, Takeoff):
            if self._takeoff_alt != command.altitude_m:
                await act.set_takeoff_altitude(command.altitude_m)
                self._takeoff_alt = command.altitude_m
            await act.takeoff()
        elif isinstance(command, Goto):
            fields = ap.reposition_fields(self.autopilot, self.system_id, command.lat, command.lon,
                                          command.alt_amsl, command.speed_m_s)
            await self._command("COMMAND_INT", fields, "reposition")
            if ap.needs_change_speed(self.autopilot, command.speed_m_s):
                try:
                    await act.set_current_speed(command.speed_m_s)
                except Exception as exc:  # noqa: BLE001 - it flies, at its own speed
                    return f"speed {command.speed_m_s:g} m/s refused: {_short(exc)}"
        elif isinstance(command, ReturnToLaunch):
            await act.return_to_launch()
        elif isinstance(command, Land):
            await act.land()
        elif isinstance(command, SetReturnAltitude):
            return await self._set_return_altitude(command.altitude_m)
        elif isinstance(command, UploadFence):
            return await self._upload_fence(command)
        else:  # pragma: no cover - the core only issues the commands above
            raise TypeError(f"unknown command {command!r}")
        return None

    async def _set_return_altitude(self, altitude_m: float) -> str | None:
        try:
            await self._action.set_return_to_launch_altitude(altitude_m)
            return None
        except Exception:  # noqa: BLE001 - try the older ArduCopter name before giving up
            legacy = ap.legacy_return_altitude(self.autopilot, altitude_m)
            if legacy is None:
                raise
        name, value = legacy
        await self._param.set_param_int(name, value)
        return f"{name} = {value}"

    async def _upload_fence(self, command: UploadFence) -> str:
        """The fence through MAVSDK's geofence plugin (the mission protocol, MAV_MISSION_TYPE_FENCE),
        read back and compared; then the breach action and ceiling (`ap.fence_params`), each read
        back. Any difference is a refusal naming what the autopilot answered."""
        from mavsdk.asyncio.plugins.geofence import GeofenceAsync
        from mavsdk.plugins.geofence import Circle, FenceType, GeofenceData, Point, Polygon

        if self._geofence is None:
            self._geofence = GeofenceAsync(self._system)

        def kind(inclusion: bool) -> Any:
            return FenceType.INCLUSION if inclusion else FenceType.EXCLUSION

        data = GeofenceData([Polygon([Point(lat, lon) for lat, lon in vertices], kind(inclusion))
                             for inclusion, vertices in command.polygons],
                            [Circle(Point(lat, lon), radius, kind(inclusion))
                             for inclusion, lat, lon, radius in command.circles])
        try:
            await self._geofence.upload_geofence(data)
        except Exception as exc:  # noqa: BLE001 - GeofenceError carries the autopilot's answer
            raise _transfer_failed("fence upload", exc) from None
        try:
            back = await self._geofence.download_geofence()
        except Exception as exc:  # noqa: BLE001
            raise _transfer_failed("fence read-back", exc) from None
        polygons = [(p.fence_type == FenceType.INCLUSION, [(v.latitude_deg, v.longitude_deg) for v in p.points])
                    for p in back.polygons]
        circles = [(c.fence_type == FenceType.INCLUSION, c.point.latitude_deg, c.point.longitude_deg, c.radius)
                   for c in back.circles]
        problem = read_back_problem(command, polygons, circles)
        if problem is not None:
            raise CommandRefused(f"fence read back differs: {problem}")
        set_values = []
        for name, value, integer in ap.fence_params(self.autopilot, command.ceiling_m):
            got = await self._set_and_read(name, value, integer)
            if abs(got - value) > 1e-3 * max(1.0, abs(value)):
                raise CommandRefused(f"fence parameter {name} reads back {got:g} after setting {value:g}")
            set_values.append(f"{name} {value:g}")
        vertices = sum(len(v) for _, v in command.polygons)
        return (f"{len(command.polygons)} polygon(s) of {vertices} vertices and {len(command.circles)} circle(s) "
                f"read back" + (f"; {', '.join(set_values)}" if set_values else
                                f"; no fence parameters known for {self.autopilot}: its own breach action applies"))

    async def _set_and_read(self, name: str, value: float, integer: bool) -> float:
        """Set a parameter and read it back (three tries). A parameter that already holds the
        value counts as set: stock ArduCopter SITL (4.7.0-dev) answers a set of FENCE_ACTION to
        its default 1, on a fresh boot, so that MAVSDK 4.1 reports WRONG_TYPE ("Comparison type
        mismatch between int8_t and float") every time, while a read gives 1."""
        for attempt in range(PARAM_ATTEMPTS):
            try:
                if integer:
                    await self._param.set_param_int(name, int(value))
                    return float(await self._param.get_param_int(name))
                await self._param.set_param_float(name, float(value))
                return float(await self._param.get_param_float(name))
            except Exception as exc:  # noqa: BLE001 - ParamError names the answer (e.g. WRONG_TYPE)
                try:
                    held = float(await (self._param.get_param_int(name) if integer
                                        else self._param.get_param_float(name)))
                except Exception:  # noqa: BLE001 - the set's own error is the one to report
                    held = math.nan
                if abs(held - value) <= 1e-3 * max(1.0, abs(value)):
                    return held
                if attempt == PARAM_ATTEMPTS - 1:
                    raise CommandRefused(f"fence parameter {name} = {value:g}: {_short(exc)}") from None
                await asyncio.sleep(0.5)
        raise AssertionError("unreachable")

    async def _command(self, kind: str, fields: dict[str, Any], what: str) -> None:
        """COMMAND_LONG / COMMAND_INT through MavlinkDirect; MAVSDK retries and waits for the ACK."""
        from mavsdk.plugins.mavlink_direct import MavlinkMessage

        message = MavlinkMessage(kind, 0, 0, self.system_id, ap.MAV_COMP_ID_AUTOPILOT1, json.dumps(fields))
        ack = await self._direct.send_command(message)
        result = int(json.loads(ack.fields_json).get("result", -1))
        if ap.ack_refused(result):
            raise CommandRefused(f"{what}: {ap.describe_ack(result)}")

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

    async def _pump_tlog(self, name: str) -> None:
        async for msg in self._direct.subscribe_message(name):
            if self._tlog is not None:
                self._tlog.write(msg.message_name, msg.system_id, msg.component_id, msg.fields_json, time.time())

    async def _pump_position(self) -> None:
        async for p in self._telemetry.subscribe_position():
            s = self._latest
            s.lat, s.lon, s.alt_amsl, s.relative_alt = (
                p.latitude_deg, p.longitude_deg, p.absolute_altitude_m, p.relative_altitude_m)
            s.seen.add("position")
            self._touch()

    async def _pump_velocity(self) -> None:
        async for v in self._telemetry.subscribe_velocity_ned():
            speed = math.hypot(v.north_m_s, v.east_m_s)
            finite = math.isfinite(speed) and math.isfinite(v.down_m_s)
            self._latest.ground_speed = speed if math.isfinite(speed) else None
            self._latest.velocity_enu = (v.east_m_s, v.north_m_s, -v.down_m_s) if finite else None

    async def _pump_in_air(self) -> None:
        async for v in self._telemetry.subscribe_in_air():
            self._latest.in_air = bool(v)
            self._latest.seen.add("in_air")

    async def _pump_armed(self) -> None:
        async for v in self._telemetry.subscribe_armed():
            self._latest.armed = bool(v)

    async def _pump_battery(self) -> None:
        async for b in self._telemetry.subscribe_battery():
            pct = b.remaining_percent
            self._latest.battery = float(pct) if pct is not None and math.isfinite(pct) else None
            self._latest.seen.add("battery")

    async def _pump_health(self) -> None:
        async for h in self._telemetry.subscribe_health():
            s = self._latest
            s.position_ok, s.home_ok, s.armable = (
                bool(h.is_global_position_ok), bool(h.is_home_position_ok), bool(h.is_armable))
            s.seen.add("health")

    async def _pump_home(self) -> None:
        """Subscriptions do not replay the last value, and ArduPilot sends HOME_POSITION only
        when home is set or asked for: one that came before we subscribed (a companion started
        next to a vehicle that has its home) is read from MAVSDK's cache until we have one."""
        async def poll() -> None:
            while self._latest.home is None:
                self._set_home(await self._telemetry.home())
                await asyncio.sleep(1.0)

        poller = asyncio.ensure_future(poll())
        try:
            async for h in self._telemetry.subscribe_home():
                self._set_home(h)
        finally:
            poller.cancel()

    def _set_home(self, h) -> None:
        if math.isfinite(h.latitude_deg) and math.isfinite(h.longitude_deg):
            self._latest.home = GeoPoint(h.latitude_deg, h.longitude_deg, h.absolute_altitude_m)


def _short(exc: BaseException) -> str:
    """MAVSDK errors read 'COMMAND_DENIED; origin: takeoff(); params: ()': keep the answer."""
    text = str(exc) or type(exc).__name__
    return text.split(";")[0].strip()
