"""Record a fixture: run every script against a real autopilot and keep each answer (the shell).

The fixture is JSON: the autopilot, its AUTOPILOT_VERSION, free text naming the build, the
swarmot-sitl options that model that build, the home the scripts were built from, and every
exchange (script, phase, step, request, answer). Answers only: nothing of the autopilot's code.
"""

from __future__ import annotations

import datetime
import json
import tomllib
from pathlib import Path
from typing import Any

from sitl import files
from sitl.conformance.runner import Session
from sitl.conformance.scripts import Context, scripts_for

FORMAT = 1


def home_from(text: str | None, mission: Path = Path("missions/default.toml")) -> tuple[float, float, float]:
    """LAT,LON,ALT from the option, else the mission's [home] (where start_px4.sh / start_sitl.sh put it)."""
    if text:
        lat, lon, alt = (float(v) for v in text.split(","))
        return lat, lon, alt
    home = tomllib.loads(files.read_bytes(mission, 512 * 1024, "mission file").decode("utf-8"))["home"]
    return float(home["lat"]), float(home["lon"]), float(home.get("alt", 0.0))


def record(url: str, autopilot: str, out: Path, recorded_from: str, simulator_options: list[str],
           home: tuple[float, float, float], sysid: int = 1, only: set[str] | None = None) -> dict[str, Any]:
    ctx = Context(autopilot, *home, sysid=sysid)
    session = Session(url, sysid)
    try:
        if not session.wait_heartbeat(120.0):
            raise TimeoutError(f"no HEARTBEAT from system {sysid} on {url} within 120 s")
        version = session.autopilot_version()
        exchanges, aborted = session.run_scripts(scripts_for(ctx), only)
    finally:
        session.close()
    fixture = {
        "format": FORMAT,
        "autopilot": autopilot,
        "version": version,
        "recorded_from": recorded_from,
        "recorded_on": datetime.date.today().isoformat(),
        "simulator_options": simulator_options,
        "home": {"lat": home[0], "lon": home[1], "alt": home[2]},
        "sysid": sysid,
        "aborted": aborted,
        "exchanges": exchanges,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(fixture, indent=1, allow_nan=False) + "\n")
    return fixture
