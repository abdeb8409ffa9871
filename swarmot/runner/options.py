"""What a `swarmot run` is asked to do, and the checks of it that need no simulator (pure).

The command line (`cli/run.py`) parses its options into `RunOptions` with the parsers here;
`mission_run.run_all` flies them. Every check that can fail does so here, before anything
starts, with one line naming the input.
"""

from __future__ import annotations

import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from swarmot.companion.connection_url import SCHEMES, parse_connection_url
from swarmot.errors import SwarmotError
from swarmot.mission import Mission
from swarmot.mission.model import STRATEGIES
from swarmot.runner.vehicle_faults import Fault


class RunError(SwarmotError, RuntimeError):
    """A run cannot go on (simulator failed, ports, files); one line for the user."""


@dataclass
class RunOptions:
    mission_path: Path
    strategies: tuple[str, ...] = STRATEGIES
    speed: float | None = None  # cruise m/s override
    speed_up: float | None = None  # factor for speeds and rates; dwell divided by it
    dwell: float | None = None
    out_dir: Path = Path("runs")
    timeout_s: float | None = None
    key_file: Path | None = None
    companion_command: list[str] | None = None
    swarm_address: str | None = None
    maps: bool = True
    swarm_faults: str | None = None  # every companion's --faults (radio loss, dup, delay)
    faults: tuple[Fault, ...] = ()  # battery / swap / link / kill, see vehicle_faults.py
    land_wait_s: float = 90.0
    vehicles: tuple[str, ...] = ()  # MAVSDK URLs, one per drone in id order: fly these, no simulator
    separation: bool = True  # False: every companion's --no-separation (to measure the cost)
    live: tuple[str, int] | None = None  # serve the live page on (host, port); port 0: any free one
    sim_ready_timeout_s: float = 15.0
    stream: TextIO = field(default_factory=lambda: sys.stdout)
    err: TextIO = field(default_factory=lambda: sys.stderr)
    tty: bool | None = None


def default_out_dir(base: Path = Path("runs")) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = base / stamp
    k = 2
    while out.exists():
        out = base / f"{stamp}-{k}"
        k += 1
    return out


VEHICLE_SCHEMES = SCHEMES


def parse_vehicles(text: str) -> tuple[str, ...]:
    """`URL[,URL...]`: MAVSDK connection URLs, one per drone in drone-id order."""
    urls = tuple(u.strip() for u in text.split(",") if u.strip())
    if not urls:
        raise ValueError("--vehicles needs at least one MAVSDK URL, e.g. udpin://0.0.0.0:14541")
    for url in urls:
        try:
            parse_connection_url(url)  # the companion's own check: a URL it would refuse stops the run now
        except ValueError as exc:
            raise ValueError(f"--vehicles: {exc}") from None
    if len(set(urls)) != len(urls):
        raise ValueError("--vehicles: every drone needs its own vehicle; a URL is listed twice")
    return urls


def check_vehicles(mission: Mission, options: RunOptions) -> None:
    """What cannot go with user vehicles, said before anything starts."""
    ids = sorted(d.id for d in mission.drones)
    if len(options.vehicles) != len(ids):
        raise RunError(f"--vehicles lists {len(options.vehicles)} vehicle(s) but mission {mission.name!r} has "
                       f"{len(ids)} drone(s) (ids {', '.join(map(str, ids))}); give one URL per drone, in id order")
    if options.faults:
        raise RunError("--fault needs our simulator (it injects faults through its control port); "
                       "it cannot be used with --vehicles")
    if options.speed_up:
        raise RunError("--speed-up scales our simulator; with --vehicles use --speed (commanded to the vehicles)")


def parse_command(text: str) -> list[str]:
    argv = shlex.split(text)
    if not argv:
        raise ValueError("--companion-command must not be empty")
    return argv


__all__ = ["VEHICLE_SCHEMES", "RunError", "RunOptions", "check_vehicles", "default_out_dir", "parse_command",
           "parse_vehicles"]
