"""Defaults shared by the CLI and the fleet (kept import-light on purpose)."""

from swarmot.geo import GeoPoint

DEFAULT_HOME = GeoPoint(47.397742, 8.545594, 488.0)  # PX4 SITL's default home (Zurich)
DEFAULT_BASE_PORT = 14540  # vehicle i sends to base + i, PX4's convention
