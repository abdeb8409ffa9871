"""Helpers for runner tests: a small mission, the fake companion, and finding leftover processes.

Imported relatively (`from .runner_support import ...`); the `small_mission` fixture is in conftest.py."""

from __future__ import annotations

import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FAKE_COMPANION = Path(__file__).with_name("fake_companion.py")
KEY_HEX = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff"

SMALL_MISSION = """
[mission]
name = "small"
id = 7
altitude_m = 10.0
cruise_speed_m_s = 10.0
acceptance_radius_m = 1.5
dwell_s = 1.0

[home]
lat = 41.3905
lon = -73.957
alt = 55.0

[drones]
count = 2

[[waypoints]]
east = -20.0
north = 20.0

[[waypoints]]
east = 20.0
north = 20.0

[[waypoints]]
east = 0.0
north = 40.0

[[world.sources]]
east = 0.0
north = 40.0
radius_m = 5.0

[swarm]
key_file = "small.key"
"""


def write_small_mission(tmp_path: Path) -> Path:
    """small.toml and its key (mode 0600) in `tmp_path`; the path of the mission."""
    (tmp_path / "small.key").write_text(KEY_HEX + "\n")
    (tmp_path / "small.key").chmod(0o600)  # a key others can read is warned about on stderr
    path = tmp_path / "small.toml"
    path.write_text(SMALL_MISSION)
    return path


def fake_companion_command() -> str:
    return f"{sys.executable} {FAKE_COMPANION}"


def processes_mentioning(marker: str) -> list[int]:
    """Pids of live processes whose command line contains `marker` (a unique temp path)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            status = (entry / "status").read_text().splitlines()
            state = next((line for line in status if line.startswith("State:")), "")
        except OSError:
            continue
        if marker in cmdline and "zombie" not in state:
            pids.append(int(entry.name))
    return pids


def run_env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.update(extra)
    return env
