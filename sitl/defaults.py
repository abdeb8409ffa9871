"""Defaults shared by the CLI and the fleet (kept import-light on purpose)."""

from sitl.geo import GeoPoint

DEFAULT_HOME = GeoPoint(47.397742, 8.545594, 488.0)  # PX4 SITL's default home (Zurich)
DEFAULT_BASE_PORT = 14540  # UDP: vehicle i sends to base + i, PX4's convention
DEFAULT_TCP_BASE_PORT = 5760  # TCP: system id s listens on base + 10 (s - 1), ArduPilot SITL's -I
TCP_PORT_STRIDE = 10
DEFAULT_GCS_PORT = 14550  # where QGroundControl, MAVProxy and Mission Planner listen by default
DEFAULT_GCS_LOCAL_BASE = 18570  # UDP: vehicle i's GCS link binds base + i, PX4 SITL's udp_gcs_port_local
TCP_SERIAL_OFFSETS = (0, 2, 3)  # ArduPilot SITL: SERIAL0 on 5760 + 10 i, SERIAL1 on + 2, SERIAL2 on + 3
