"""The runner's safety net for a simulated drone whose companion died in the air: one MAVLink
RTL command sent straight to the simulated vehicle, as a safety pilot would switch to Return.

The simulator answers whoever talks to a vehicle (`sitl/endpoint.py`), so a plain UDP socket
and pymavlink's encoder are enough; the vehicle's own UDP port is on the simulator's start-up
lines. Only for simulated runs: real vehicles have their own failsafes.
"""

from __future__ import annotations

import re
import socket
import time

from pymavlink.dialects.v20 import common as mavlink

from sitl.control import send_command

RTL_COMMAND = 20  # MAV_CMD_NAV_RETURN_TO_LAUNCH
RUNNER_SYSID = 254  # below QGroundControl's 255, clear of drone ids in practice
_VEHICLE_LINE = re.compile(r"swarmot-sitl: vehicle (\d+): .* from udp ([\d.]+):(\d+)")


def vehicle_ports(sim_stdout: str) -> dict[int, tuple[str, int]]:
    """Pure: vehicle id -> (host, port) of its socket, from the simulator's start-up lines."""
    return {int(m.group(1)): (m.group(2), int(m.group(3))) for m in _VEHICLE_LINE.finditer(sim_stdout)}


def rescue_if_airborne(control_port: int, sim_stdout: str, drone: int) -> tuple[bool, int | None]:
    """If simulated vehicle `drone` is in the air (asked on the simulator's control port), send
    it RTL: (whether it was, the MAV_RESULT of the RTL's ACK or None if none came)."""
    try:
        state = send_command(control_port, drone, "status", timeout=0.5).get("state", {})
    except (TimeoutError, OSError, ValueError):
        return False, None
    if not state.get("in_air"):
        return False, None
    address = vehicle_ports(sim_stdout).get(drone)
    return True, None if address is None else command_rtl(address, drone)


def command_rtl(address: tuple[str, int], sysid: int, timeout: float = 2.0) -> int | None:
    """Send RTL to vehicle `sysid` at `address`; the MAV_RESULT of its ACK, or None if none came."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    link = mavlink.MAVLink(None, srcSystem=RUNNER_SYSID, srcComponent=190)
    try:
        sock.settimeout(0.2)
        msg = link.command_long_encode(sysid, 1, RTL_COMMAND, 0, 0, 0, 0, 0, 0, 0, 0)
        packet = msg.pack(link)
        deadline = time.monotonic() + timeout
        next_send = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() >= next_send:
                sock.sendto(packet, address)
                next_send = time.monotonic() + 0.5
            try:
                data, _ = sock.recvfrom(4096)
            except TimeoutError:
                continue
            try:
                for m in link.parse_buffer(data) or []:
                    if m.get_type() == "COMMAND_ACK" and m.command == RTL_COMMAND:
                        return int(m.result)
            except Exception:  # noqa: BLE001 - a garbled datagram is just skipped
                continue
        return None
    finally:
        sock.close()
