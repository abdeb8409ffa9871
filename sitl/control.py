"""Run-time fault injection: a line-JSON control socket on loopback UDP, and its client.

One simulator process opens one control port (``--control-port P``). Each request is one
UDP datagram holding one JSON object; the reply is one JSON object back to the sender.

Client (what the mission runner and the fault drill call)::

    from sitl.control import send_command
    send_command(P, 2, "battery", percent=15)      # vehicle 2 to 15 % charge
    send_command(P, 2, "link_cut", seconds=8)      # vehicle 2 neither sends nor receives 8 s
    send_command(P, 3, "kill")                     # vehicle 3 falls and never talks again
    send_command(P, 2, "battery_swap")             # 100 %; only landed and disarmed
    send_command(P, 2, "drain", multiplier=20)     # battery drains 20x faster
    send_command(P, 2, "wind", east=8, north=0, seconds=20)  # a gust the vehicle cannot hold: pushed
                                                   # 8 m/s east on top of what it flies, 20 s, airborne
    send_command(P, 2, "status")                   # state snapshot, changes nothing
    send_command(P, None, "list")                  # vehicle ids hosted by this process

Every reply has ``"ok"`` (bool); failures add ``"error"`` (str); vehicle actions add
``"state"`` (the same fields as a truth record), ``"link_up"`` and ``"local_port"`` (the UDP
port the vehicle sends from and listens on). ``send_command`` raises ``TimeoutError`` if
the simulator does not answer. CLI form: ``swarmot-sitl ctl --port P --vehicle 2 battery 15``.

Wire format of a request: ``{"vehicle": 2, "action": "battery", "percent": 15}``.
"""

from __future__ import annotations

import asyncio
import json
import math
import socket
from collections.abc import Callable
from typing import Any, cast

ACTIONS = ("status", "battery", "link_cut", "kill", "battery_swap", "drain", "wind", "list", "ping")
MAX_REQUEST_BYTES = 4096


def send_command(port: int, vehicle_id: int | None, action: str, timeout: float = 2.0, host: str = "127.0.0.1",
                 **kwargs: Any) -> dict:
    """Send one control request to a simulator on ``host:port`` and return its reply."""
    request = {"vehicle": vehicle_id, "action": action, **kwargs}
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.settimeout(timeout)
        sock.sendto(json.dumps(request).encode(), (host, port))
        try:
            data, _ = sock.recvfrom(65536)
        except TimeoutError:
            raise TimeoutError(f"no reply from simulator control port {host}:{port}") from None
        return json.loads(data)
    finally:
        sock.close()


def _number(request: dict, key: str) -> float:
    value = request.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"'{key}' must be a finite number")
    return float(value)


def handle_request(raw: bytes, fleet) -> dict:
    """Decode and apply one request against a fleet (anything with ``vehicle_ids`` and
    ``endpoint(id)``). Pure apart from the fleet it is given; never raises."""
    if len(raw) > MAX_REQUEST_BYTES:
        return {"ok": False, "error": "request too large"}
    try:
        request = json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        return {"ok": False, "error": "request is not JSON"}
    if not isinstance(request, dict):
        return {"ok": False, "error": "request must be a JSON object"}
    action = request.get("action")
    if action not in ACTIONS:
        return {"ok": False, "error": f"unknown action {action!r}; expected one of {', '.join(ACTIONS)}"}
    if action in ("list", "ping"):
        return {"ok": True, "vehicles": list(fleet.vehicle_ids)}
    vid = request.get("vehicle")
    if isinstance(vid, bool) or not isinstance(vid, int) or vid not in fleet.vehicle_ids:
        return {"ok": False, "error": f"no vehicle {vid!r} here; vehicles: {list(fleet.vehicle_ids)}"}
    endpoint = fleet.endpoint(vid)
    vehicle = endpoint.vehicle
    try:
        apply: dict[str, Callable[[], str | None]] = {
            "status": lambda: None,
            "battery": lambda: _set_battery(vehicle, _number(request, "percent")),
            "link_cut": lambda: _cut(endpoint, _number(request, "seconds")),
            "kill": lambda: vehicle.kill(),
            "battery_swap": lambda: (None if vehicle.swap_battery()
                                     else "battery swap needs the vehicle landed and disarmed"),
            "drain": lambda: _drain(vehicle, _number(request, "multiplier")),
            "wind": lambda: vehicle.set_wind(_number(request, "east"), _number(request, "north"),
                                             _number(request, "seconds")),
        }
        error = apply[action]()
    except ValueError as exc:
        error = str(exc)
    from sitl.truth import truth_record

    reply: dict[str, Any] = {
        "ok": error is None,
        "vehicle": vid,
        "state": truth_record(vehicle, vehicle.time_s),
        "link_up": endpoint.link_up,
        "local_port": endpoint.local_port,
    }
    if error:
        reply["error"] = error
    return reply


def _set_battery(vehicle, percent: float) -> None:
    if not 0.0 <= percent <= 100.0:
        raise ValueError("'percent' must be in [0, 100]")
    vehicle.battery.set_percent(percent)


def _cut(endpoint, seconds: float) -> None:
    if not 0.0 < seconds <= 3600.0:
        raise ValueError("'seconds' must be in (0, 3600]")
    endpoint.cut_link(seconds)


def _drain(vehicle, multiplier: float) -> None:
    if not 0.0 <= multiplier <= 100_000.0:
        raise ValueError("'multiplier' must be in [0, 100000]")
    vehicle.battery.drain_multiplier = multiplier


class ControlProtocol(asyncio.DatagramProtocol):
    """asyncio datagram protocol serving :func:`handle_request` for a fleet."""

    def __init__(self, fleet) -> None:
        self.fleet = fleet
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)  # create_datagram_endpoint's

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        reply = handle_request(data, self.fleet)
        assert self.transport is not None  # connection_made comes first
        try:
            self.transport.sendto(json.dumps(reply).encode(), addr)
        except OSError:
            pass

    def error_received(self, exc: Exception) -> None:
        pass

    def connection_lost(self, exc: Exception | None) -> None:
        pass
