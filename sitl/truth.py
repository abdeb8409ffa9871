"""Ground truth: each vehicle's true trajectory as JSON lines, and tools to read it.

One file per vehicle (``vehicle_<id>.jsonl`` in ``--truth-dir``), one record per line, flushed
as written so a crashed or killed run still leaves its track::

    {"t": 12.3, "east": .., "north": .., "up": .., "lat": .., "lon": .., "alt": ..,
     "mode": "HOLD", "armed": true, "in_air": true, "battery_pct": 87.5, "killed": false,
     "fence_breach": false}

``t`` is seconds since the simulator started (the unix time of that zero is printed before
"ready": :data:`TRUTH_CLOCK_PREFIX`, :func:`truth_clock_origin`); east/north/up are metres in the fleet's ENU
frame (origin ``--home``). :func:`flown_distance` measures a mission independently of the
companion's own telemetry. ``fence_breach`` is whether the autopilot itself considers its
geofence breached right now (PX4: the Navigator's last geofence_result; ArduCopter: AC_Fence's
breached fences), so the evidence can show what the autopilot saw next to ``mode``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import IO

from sitl import files
from sitl.multicopter import Multicopter

MAX_TRUTH_BYTES = 256 * files.MIB  # a truth file read back whole (5 records a second: ~0.5 MB an hour)
TRUTH_CLOCK_PREFIX = "swarmot-sitl: truth clock t=0 at unix "  # + seconds, on stdout before "ready"


def truth_clock_origin(stdout: str) -> float | None:
    """The unix time of truth t = 0 from the simulator's stdout (None: not printed, or garbled)."""
    for line in stdout.splitlines():
        if line.startswith(TRUTH_CLOCK_PREFIX):
            try:
                value = float(line[len(TRUTH_CLOCK_PREFIX):])
            except ValueError:
                return None
            return value if math.isfinite(value) else None
    return None


def truth_record(vehicle: Multicopter, t: float) -> dict:
    p = vehicle.position
    return {
        "t": round(t, 3),
        "east": round(vehicle.east, 3),
        "north": round(vehicle.north, 3),
        "up": round(vehicle.up, 3),
        "lat": round(p.lat, 8),
        "lon": round(p.lon, 8),
        "alt": round(p.alt, 3),
        "mode": vehicle.mode.name,
        "armed": vehicle.armed,
        "in_air": vehicle.in_air,
        "battery_pct": round(vehicle.battery.percent, 2),
        "killed": vehicle.killed,
        "fence_breach": vehicle.fence_breached,
    }


class TruthRecorder:
    """Appends a vehicle's records to a JSON-lines file at a fixed rate."""

    def __init__(self, path: str | Path, interval_s: float = 0.2) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.interval_s = interval_s
        self._file: IO[str] | None = files.open_output(self.path, "w", encoding="utf-8")
        self._next = -math.inf

    def maybe_record(self, vehicle: Multicopter, t: float, force: bool = False) -> None:
        if self._file is None or (t < self._next and not force):
            return
        self._next = t + self.interval_s
        self._file.write(json.dumps(truth_record(vehicle, t)) + "\n")
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def load(path: str | Path) -> list[dict]:
    """All records of a truth file; a torn last line (run killed mid-write) is skipped."""
    records = []
    text = files.read_bytes(path, MAX_TRUTH_BYTES, "truth file").decode("utf-8", errors="replace")
    for line in text.splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def flown_distance(path_or_records: str | Path | Iterable[dict]) -> float:
    """Horizontal metres flown: the length of the recorded east/north polyline."""
    records = load(path_or_records) if isinstance(path_or_records, (str, Path)) else list(path_or_records)
    total = 0.0
    prev = None
    for r in records:
        point = (float(r["east"]), float(r["north"]))
        if prev is not None:
            total += math.hypot(point[0] - prev[0], point[1] - prev[1])
        prev = point
    return total
