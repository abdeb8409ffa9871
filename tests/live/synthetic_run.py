"""A run folder as `swarmot run` leaves it, written without flying: for measuring the replay at
50 drones (a real 50-drone flight takes minutes of both cores) and for the reader's bad inputs.

Each drone of the mission takes off from its slot, flies to its share of the waypoints in turn
at `speed` m/s, hovers, reports like a companion (JOIN, HEADING, ARRIVED, a final DROPOUT with
cause MISSION_COMPLETE, each `report_sent` heard by every other drone as `report_received`),
returns and lands; truth records at 5 Hz, like the simulator's. results.json states what the
runner would: every visit, no unflown report, exit code 0.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

from swarmot.log_kinds import LogKind
from swarmot.mission.model import Mission

NO_READING = -(2**31)


def _line(rec: dict[str, Any]) -> str:
    return json.dumps(rec, separators=(",", ":")) + "\n"


def write_run(out: Path, mission_file: Path, mission: Mission, *, start: float = 1.8e9, speed: float = 10.0,
              hz: float = 5.0, strategy: str = "ot") -> Path:
    """Write the run folder `out` for `mission` (loaded from `mission_file`); returns `out`."""
    sdir = out / strategy
    for sub in ("truth", "logs"):
        (sdir / sub).mkdir(parents=True, exist_ok=True)
    shutil.copy(mission_file, sdir / "mission.toml")
    text = (sdir / "mission.toml").read_text()
    (sdir / "mission.toml").write_text("\n".join(line for line in text.splitlines()
                                                 if not line.startswith("key_file")) + "\n")
    ids = [d.id for d in mission.drones]
    share: dict[int, list] = {d: [] for d in ids}
    for i, w in enumerate(mission.waypoints):
        share[ids[i % len(ids)]].append(w)
    alt = mission.altitude_m
    seqs = dict.fromkeys(ids, 0)
    sent: list[tuple[float, int, dict[str, Any]]] = []
    logs: dict[int, list[dict[str, Any]]] = {d: [] for d in ids}
    drones_doc: dict[str, Any] = {}
    visit_order = []
    for d in ids:
        home = mission.slot(d)
        version = 1
        t = start
        truth: list[dict[str, Any]] = []

        def emit(tt: float, east: float, north: float, up: float, in_air: bool,
                 truth: list[dict[str, Any]] = truth) -> None:
            truth.append({"t": round(tt - start, 3), "east": round(east, 2), "north": round(north, 2),
                          "up": round(up, 2), "mode": "OFFBOARD" if in_air else "HOLD", "armed": in_air or up > 0,
                          "in_air": in_air, "battery_pct": 100.0, "killed": False, "fence_breach": False})

        def report(tt: float, name: str, d: int = d, **fields: Any) -> None:
            seqs[d] += 1
            rec = {"t": round(tt, 4), "kind": LogKind.REPORT_SENT, "report": name, "drone": d, **fields,
                   "sequence": (int(tt * 1000) << 20) | seqs[d]}
            logs[d].append(rec)
            sent.append((tt, d, rec))

        logs[d].append({"t": t, "kind": LogKind.STATE, "phase": "takeoff", "target": None, "battery_percent": 100.0})
        report(t, "Join", version=version)
        for k in range(int(alt / 5.0 * hz)):  # climb at 5 m/s
            emit(t, home[0], home[1], 5.0 * k / hz, True)
            t += 1 / hz
        pos = home
        visited = []
        for w in share[d]:
            version += 1
            logs[d].append({"t": t, "kind": LogKind.STATE, "phase": "transit", "target": w.id,
                            "battery_percent": 100.0})
            report(t, "Heading", waypoint=w.id, version=version)
            dist = math.dist(pos, (w.east, w.north))
            steps = max(1, int(dist / speed * hz))
            for k in range(steps):
                f = k / steps
                emit(t, pos[0] + (w.east - pos[0]) * f, pos[1] + (w.north - pos[1]) * f, alt, True)
                t += 1 / hz
            pos = (w.east, w.north)
            for _ in range(int(hz)):  # one second's hover
                emit(t, pos[0], pos[1], alt, True)
                t += 1 / hz
            reading = 1000 if w.id % 7 == 0 else 0
            report(t, "Arrived", waypoint=w.id, reading=reading)
            visited.append({"waypoint": w.id, "name": w.name, "t_s": None, "reading": reading / 1000})
            visit_order.append((t, d, w.id, reading / 1000))
        version += 1
        report(t, "Dropout", version=version, cause=5)
        dist = math.dist(pos, home)
        steps = max(1, int(dist / speed * hz))
        for k in range(steps + 1):
            f = k / steps
            emit(t, pos[0] + (home[0] - pos[0]) * f, pos[1] + (home[1] - pos[1]) * f, alt, True)
            t += 1 / hz
        for k in range(int(alt / 5.0 * hz) + 1):
            emit(t, home[0], home[1], max(0.0, alt - 5.0 * k / hz), True)
            t += 1 / hz
        emit(t, home[0], home[1], 0.0, False)
        logs[d].append({"t": t, "kind": LogKind.EXIT, "code": 0, "reason": "mission complete"})
        (sdir / "truth" / f"vehicle_{d}.jsonl").write_text("".join(_line(r) for r in truth))
        drones_doc[str(d)] = {"visited": visited, "visited_count": len(visited), "exit_code": 0, "landed": True}
    for tt, sender, rec in sent:  # every peer hears every report 2-5 ms later
        for d in ids:
            if d != sender:
                fields = {k: v for k, v in rec.items() if k not in ("t", "kind", "sequence")}
                logs[d].append({"t": round(tt + 0.002 + 0.003 * ((d * 7 + sender) % 10) / 10, 4),
                                "kind": LogKind.REPORT_RECEIVED, "sender": sender, **fields})
    for d in ids:
        records = sorted(logs[d], key=lambda r: r["t"])
        (sdir / "logs" / f"companion_{d}.jsonl").write_text("".join(_line(r) for r in records))
    files = {"mission": f"{strategy}/mission.toml",
             "drones": {str(d): {"truth": f"{strategy}/truth/vehicle_{d}.jsonl",
                                 "log": f"{strategy}/logs/companion_{d}.jsonl"} for d in ids}}
    section = {"strategy": strategy, "started_at": start, "drones": drones_doc, "unvisited": [],
               "reported_not_flown": [],
               "visit_order": [{"drone": d, "waypoint": w, "t_s": round(t - start, 2), "reading": r}
                               for t, d, w, r in sorted(visit_order)],
               "settings": {"flight": "01a2ace777d0408d8fd4b01e045d5b74"}, "files": files}
    (out / "results.json").write_text(json.dumps({"format": 1, "strategies": {strategy: section}}) + "\n")
    return out
