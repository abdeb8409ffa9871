"""Vehicle positions from MAVLink telemetry, for `swarmot monitor` (pure: messages in,
positions in the mission's frame out; the shell owns the pymavlink connections).

A monitor is passive: it reads what the autopilots stream (a GCS port such as
`swarmot-sitl --gcs-port`, a telemetry radio, MAVProxy's `--out`) and never sends, so it cannot
take a vehicle's link from its companion or confuse its ground station. Per system id it keeps
HEARTBEAT (armed, flight mode; the autopilot component only), SYS_STATUS (battery remaining)
and turns each GLOBAL_POSITION_INT into east/north/up metres around the mission's home
(`swarmot.geo.LocalFrame`); "up" is the altitude above the vehicle's own home
(`relative_alt`), what the page shows as height. A position of exactly 0, 0 is ArduPilot's "no
fix yet" and is skipped. The system id is the drone id (the convention `swarmot run` and
`swarmot companion --connect` use); other ids are ignored.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from typing import Any

from swarmot.companion.connection_url import parse_connection_url
from swarmot.geo import GeoPoint, LocalFrame

MAV_MODE_FLAG_SAFETY_ARMED = 128
AUTOPILOT_COMPONENT = 1
IN_AIR_RELATIVE_M = 0.5  # armed and this high above home: in the air
TYPES = ("HEARTBEAT", "SYS_STATUS", "GLOBAL_POSITION_INT")


@dataclass(frozen=True)
class VehiclePosition:
    """What the page's model takes (`LiveModel.on_position`)."""

    drone: int
    t: float
    east: float
    north: float
    up: float
    in_air: bool
    battery_pct: float | None
    mode: str | None


@dataclass
class _Vehicle:
    armed: bool = False
    mode: str | None = None
    battery_pct: float | None = None


def mode_name(heartbeat: Any) -> str | None:
    from swarmot.runner.tracks import mode_name as name

    return name(heartbeat)


class VehicleFeed:
    """MAVLink messages of any number of vehicles in, `VehiclePosition`s out."""

    def __init__(self, frame: LocalFrame, drones: Collection[int]) -> None:
        self.frame = frame
        self.drones = frozenset(drones)
        self._vehicles: dict[int, _Vehicle] = {}
        self.ignored = 0  # messages of system ids the mission does not have

    def on_message(self, msg: Any, t: float) -> VehiclePosition | None:
        """One message (pymavlink's object) received at unix time `t`."""
        sysid = int(msg.get_srcSystem())
        if sysid not in self.drones:
            self.ignored += 1
            return None
        v = self._vehicles.setdefault(sysid, _Vehicle())
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.get_srcComponent() == AUTOPILOT_COMPONENT:
                v.armed = bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
                v.mode = mode_name(msg)
        elif kind == "SYS_STATUS":
            if 0 <= msg.battery_remaining <= 100:
                v.battery_pct = float(msg.battery_remaining)
        elif kind == "GLOBAL_POSITION_INT":
            if msg.lat == 0 and msg.lon == 0:
                return None
            east, north, _ = self.frame.to_enu(GeoPoint(msg.lat / 1e7, msg.lon / 1e7, msg.alt / 1000.0))
            up = msg.relative_alt / 1000.0
            return VehiclePosition(sysid, t, round(east, 2), round(north, 2), round(up, 2),
                                   v.armed and up > IN_AIR_RELATIVE_M, v.battery_pct, v.mode)
        return None


def pymavlink_address(url: str) -> tuple[str, int | None]:
    """A `--vehicle` URL (MAVSDK's form, `swarmot.companion.connection_url`) as pymavlink's
    connection string and baud rate; ValueError for a bad URL or one that needs us to send
    first (`udpout://`: the vehicle learns where to stream only from what it hears)."""
    url = parse_connection_url(url)
    scheme, _, rest = url.partition("://")
    if scheme in ("serial", "serial_flowcontrol"):
        device, _, baud = rest.rpartition(":")
        return device, int(baud)
    host, _, port = rest.rpartition(":")
    host = host or "0.0.0.0"
    if scheme in ("udpin", "udp"):
        return f"udpin:{host}:{port}", None
    if scheme in ("tcpout", "tcp"):
        return f"tcp:{host}:{port}", None
    if scheme == "tcpin":
        return f"tcpin:{host}:{port}", None
    raise ValueError(f"{url!r}: a monitor only listens; {scheme}:// would have to send to the vehicle first "
                     "(give the port it streams to as udpin://HOST:PORT)")


__all__ = ["TYPES", "VehicleFeed", "VehiclePosition", "pymavlink_address"]
