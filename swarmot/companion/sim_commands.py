"""How the companion's commands and telemetry map onto the simulator's PX4 body (pure: no
MAVLink, no event loop). The vehicle twin (`virtual_vehicle.py`) and the in-memory fleet
(`swarmot.virtual`) both fly through it, so they answer exactly what `swarmot-sitl` answers
over MAVLink.
"""

from __future__ import annotations

from sitl.px4.vehicle import Px4Vehicle
from swarmot.companion.autopilots import PX4, fence_params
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
from swarmot.geo import GeoPoint


def execute_on(vehicle: Px4Vehicle, command: VehicleCommand) -> CommandDone:
    """What the simulated PX4 answers, through the simulator's own command rules."""
    if isinstance(command, Arm):
        result = vehicle.arm()
    elif isinstance(command, Takeoff):
        vehicle.params.set("MIS_TAKEOFF_ALT", command.altitude_m)
        result = vehicle.takeoff(None)
    elif isinstance(command, Goto):
        result = vehicle.goto(command.lat, command.lon, command.alt_amsl)
    elif isinstance(command, ReturnToLaunch):
        result = vehicle.return_to_launch()
    elif isinstance(command, Land):
        result = vehicle.land()
    elif isinstance(command, SetReturnAltitude):
        ok = vehicle.params.set("RTL_RETURN_ALT", command.altitude_m)
        return CommandDone(command, bool(ok), "" if ok else "parameter refused")
    elif isinstance(command, UploadFence):
        return _upload_fence(vehicle, command)
    else:  # pragma: no cover - the core only issues the commands above
        return CommandDone(command, False, f"unsupported {command!r}")
    return CommandDone(command, int(result) == 0, "" if int(result) == 0 else f"result {int(result)}")


def _upload_fence(vehicle: Px4Vehicle, command: UploadFence) -> CommandDone:
    """What the MAVLink shell does through MAVSDK: the fence stored (as the mission protocol would
    store it), then the breach action and the ceiling (`autopilots.fence_params`), all at once."""
    from sitl.fence import Circle, Fence, LatLon, Polygon

    vehicle.fence = Fence(
        tuple(Polygon(tuple(LatLon(lat, lon) for lat, lon in vertices), inclusion)
              for inclusion, vertices in command.polygons),
        tuple(Circle(LatLon(lat, lon), radius, inclusion) for inclusion, lat, lon, radius in command.circles))
    for name, value, _ in fence_params(PX4, command.ceiling_m):
        if not vehicle.params.set(name, value):
            return CommandDone(command, False, f"parameter {name} refused", refused=True)
    return CommandDone(command, True, "")


def telemetry_of(vehicle: Px4Vehicle) -> Telemetry:
    """The simulated body as the link would merge it (always healthy: no GPS or EKF to wait for)."""
    p = vehicle.position
    floor = vehicle.params.get("SIM_BAT_MIN_PCT")  # only with PX4's SITL battery (px4-sih)
    home = vehicle.home  # the simulator's own GeoPoint (`sitl` imports nothing of swarmot): ours
    return Telemetry(p.lat, p.lon, p.alt, vehicle.relative_alt, vehicle.in_air, vehicle.armed,
                     vehicle.battery.percent, True, None if home is None else GeoPoint(home.lat, home.lon, home.alt),
                     vehicle.horizontal_speed,
                     battery_floor_percent=None if floor is None else floor.value,
                     velocity_enu=(vehicle.v_east, vehicle.v_north, vehicle.v_up))
