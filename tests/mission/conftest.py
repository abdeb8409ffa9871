"""Shared helpers: a minimal valid mission and a writer for variants of it."""

from __future__ import annotations

from pathlib import Path

import pytest

KEY_HEX = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff"

VALID = """\
[mission]
name = "t"
id = 7

[home]
lat = 41.39
lon = -73.95
alt = 50.0

[drones]
count = 2

[[waypoints]]
east = 10.0
north = 20.0

[[waypoints]]
lat = 41.3905
lon = -73.9505
name = "corner"
importance = 2.5

[[waypoints]]
east = -30.0
north = 40.0

[world.sensor]
name = "CHEM"

[[world.sources]]
east = 10.0
north = 22.0
radius_m = 5.0

[swarm]
key_file = "k.key"
"""


@pytest.fixture
def write_mission(tmp_path: Path):
    """Write `text` as tmp/m.toml next to a valid key file and return its path."""
    (tmp_path / "k.key").write_text(KEY_HEX + "\n")

    def write(text: str, name: str = "m.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write
