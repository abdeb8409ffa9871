"""How the swarm holds as it grows: in memory at 10-100 drones, and as real processes.

    python3 benchmarks/swarm_scale.py                       # the whole table (~25 min on 2 cores)
    python3 benchmarks/swarm_scale.py --virtual 10,20 --real ''      # in memory only
    python3 benchmarks/swarm_scale.py --virtual '' --real 10 --json out.json
    python3 benchmarks/swarm_scale.py --separation on,off    # every row with and without separation
    python3 benchmarks/swarm_scale.py --signatures off,on    # every row HMAC-only and with per-drone signatures

Rows:

- **in memory** (`swarmot.virtual`): every drone's real decision core flies the simulator's
  physics in virtual time over the in-memory lossy bus, 4 waypoints per drone, no loss and 30 %
  loss. CPU per companion is the time spent in that drone's core per simulated second (one
  core's share; MAVSDK and the OS are not in it).
- **processes** (`swarmot run --strategy ot` on a generated survey of the same shape): one
  simulator process, one companion process per drone with MAVSDK, real UDP on loopback. CPU
  per companion is the companion's own getrusage (MAVSDK's native threads included) over its
  lifetime; datagrams and bytes are what its swarm socket sent.

Report latency is measured from the companions' logs (`swarmot.audit.latency`): a HEADING or
ARRIVED from its sender's `report_sent` to each peer's `report_received`. "Visited twice"
counts waypoints with more than one ARRIVED (reports) and more than one ground-truth hover
(truth). "Closest" is the closest approach of any two airborne drones and "highest" the highest
any drone flew, both from ground truth (`swarmot.audit.separation`: exact between the
interpolated tracks, in 3-D); a row is complete only if the mission's separation and ceiling held.
"Separation off" flies the same rows without altitude layers, launch-slot discipline and shared
positions (`--no-separation`): what separation costs in distance and mission time, and what
it buys. "Flown" is the horizontal distance of all drones together, from ground truth.
"Signatures on" flies the mission with `[signatures]` (per-drone Ed25519, 102-byte packets;
`swarm/signatures.py`): what signing and verifying every packet costs in CPU and latency.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sitl.truth import flown_distance  # noqa: E402
from swarmot.audit import deliveries, hover_visits, min_visit_s, repeated_waypoints, separation_verdict, summarize  # noqa: E402
from swarmot.audit.fence import fence_verdict  # noqa: E402
from swarmot.audit.flown import Claim, flown_verdict  # noqa: E402
from swarmot.companion.log_schema import arrivals_from_logs, reported_arrivals  # noqa: E402
from swarmot.jsonl import read_jsonl  # noqa: E402
from swarmot.log_kinds import LogKind  # noqa: E402
from swarmot.mission import load_mission  # noqa: E402
from swarmot.mission.synthetic import survey_document, survey_mission  # noqa: E402
from swarmot.mission.writer import toml_document  # noqa: E402
from swarmot.swarm import FaultConfig  # noqa: E402
from swarmot.swarm.keys import generate_drone_keys  # noqa: E402
from swarmot.virtual.fleet import FleetOptions, VirtualFleet  # noqa: E402

WAYPOINTS_PER_DRONE = 4


def virtual_row(drones: int, loss: float, seed: int, separation: bool = True,
                signatures: bool = False) -> dict[str, Any]:
    mission = survey_mission(drones, WAYPOINTS_PER_DRONE * drones, seed=seed)
    radio = FaultConfig(drop=loss, seed=seed) if loss else FaultConfig()
    start = time.perf_counter()
    result = VirtualFleet(mission, options=FleetOptions(radio=radio, seed=seed, max_time_s=1800,
                                                        keep_separation=separation, signatures=signatures)).run()
    row = result.summary()
    row.update(mode="in memory", loss=loss, wall_s=round(time.perf_counter() - start, 1), separation_on=separation,
               signatures_on=signatures,
               flown_km=round(sum(flown_distance(t.truth) for t in result.tracks.values()) / 1000, 2))
    return row


def _real_mission(drones: int, seed: int, folder: Path, signatures: bool = False) -> Path:
    waypoints = WAYPOINTS_PER_DRONE * drones
    side = max((waypoints ** 0.5) * 15.0 * 1.8, 60.0)
    doc = survey_document(name=f"scale{drones}", mission_id=60 + drones % 100, drones=drones, waypoints=waypoints,
                          seed=seed, width_m=round(side * 4 / 3, 1), depth_m=round(side, 1),
                          key_file=str(ROOT / "missions" / "default.key"))
    if signatures:  # the mission's table; `swarmot run` flies with fresh per-flight keys anyway
        public = generate_drone_keys(folder / "mission-keys", list(range(1, drones + 1)))
        doc["signatures"] = {"public_keys": {str(d): k.hex() for d, k in public.items()}}
    path = folder / f"scale{drones}.toml"
    path.write_text(toml_document(doc), encoding="utf-8")
    return path


def real_row(drones: int, seed: int, keep: Path | None, code: Path = ROOT, separation: bool = True,
             signatures: bool = False) -> dict[str, Any]:
    if keep is not None:
        keep.mkdir(parents=True, exist_ok=True)  # --keep names a folder that may not exist yet
    folder = Path(tempfile.mkdtemp(prefix=f"swarm_scale_{drones}_", dir=keep))
    mission_path = _real_mission(drones, seed, folder, signatures)
    out = folder / "run"
    env = dict(os.environ, PYTHONPATH=str(code) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "swarmot", "run", str(mission_path), "--strategy", "ot",
                           "--no-maps", "--out", str(out), *([] if separation else ["--no-separation"])],
                          env=env, cwd=folder,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    wall = time.perf_counter() - start
    (folder / "run.stdout").write_text(proc.stdout, encoding="utf-8")
    return {**real_metrics(out / "ot", load_mission(mission_path)), "mode": "processes", "loss": 0.0,
            "exit_code": proc.returncode, "wall_s": round(wall, 1), "folder": str(folder), "separation_on": separation,
            "signatures_on": signatures}


def real_metrics(flight: Path, mission) -> dict[str, Any]:
    """The row's figures from one strategy folder of `swarmot run` (logs, truth, results)."""
    ids = [d.id for d in mission.drones]
    logs = {d: read_jsonl(flight / "logs" / f"companion_{d}.jsonl") for d in ids}
    positions = {w.id: (w.east, w.north) for w in mission.waypoints}
    hovers = []
    truths = {}
    for d in ids:
        truth = truths[d] = read_jsonl(flight / "truth" / f"vehicle_{d}.jsonl")
        hovers += [(d, w) for w, _, _ in hover_visits(truth, positions, radius_m=mission.acceptance_radius_m,
                                                          min_s=min_visit_s(mission.dwell_s))]
    arrivals = arrivals_from_logs(logs)
    # a visit counts when its reporter's track flew it (where only: the logs' clock is unix time)
    evidence = flown_verdict([Claim(d, w, None) for d, w in sorted(reported_arrivals(logs))], truths, positions,
                             radius_m=mission.acceptance_radius_m)
    separation = separation_verdict(truths, mission.min_separation_m, mission.max_altitude_m)
    fence = fence_verdict(truths, mission.geofence)
    cpu, sent, sent_bytes, lifetime = [], [], [], []
    for records in logs.values():
        final: dict[str, Any] = next((r for r in reversed(records) if r.get("kind") == LogKind.FINAL_STATE), {})
        times = [r["t"] for r in records if isinstance(r.get("t"), (int, float))]
        life = (max(times) - min(times)) if times else 0.0
        lifetime.append(life)
        if "cpu_s" in final and life > 0:
            cpu.append(final["cpu_s"] / life)
        if final.get("transport") and life > 0:
            sent.append(final["transport"].get("sent", 0) / life)
            sent_bytes.append(final["transport"].get("sent_bytes", 0) / life)
    results_path = flight.parent / "results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {}
    strategy = results.get("strategies", {}).get("ot", {})
    if not sent and strategy.get("mission_time_s"):  # an older companion: count what the runner's listener heard
        heard = strategy.get("files", {}).get("observer", {}).get("accepted", 0)
        span = max(lifetime) if lifetime else 0.0
        sent = [heard / len(ids) / span] if span else []
    return {
        "drones": len(ids), "waypoints": len(mission.waypoints),
        "visited": len({c.waypoint for c in evidence.flown}),
        "reported_not_flown": [[u.claim.drone, u.claim.waypoint] for u in evidence.unflown],
        "complete": bool(results.get("complete")),
        "mission_time_s": strategy.get("mission_time_s"),
        "datagrams_per_drone_s": round(sum(sent) / len(sent), 2) if sent else None,
        "bytes_per_drone_s": (round(sum(sent_bytes) / len(sent_bytes), 1) if any(sent_bytes)
                              else round(38 * sum(sent) / len(sent), 1) if sent else None),
        "cpu_per_companion": round(sum(cpu) / len(cpu), 4) if cpu else None,
        "latency": summarize(deliveries(logs)).as_dict(),
        "visited_twice_reports": {str(w): ds for w, ds in repeated_waypoints((d, w) for d, w, _ in arrivals).items()},
        "visited_twice_truth": {str(w): ds for w, ds in repeated_waypoints(hovers).items()},
        "closest_approach_m": None if (c := separation.closest) is None else round(c.distance_m, 2),
        "highest_m": None if (h := separation.highest) is None else round(h.up, 2),
        "separation": separation.as_dict(),
        "fence_breaches": fence.count,
        "flown_km": round(sum(flown_distance(t) for t in truths.values()) / 1000, 2),
    }


def _fmt(value: Any, spec: str = "") -> str:
    return "–" if value is None else format(value, spec)


def print_table(rows: list[dict[str, Any]]) -> None:
    print("| run | drones x waypoints | loss | separation | signatures | datagrams / drone / s | bytes / drone / s "
          "| CPU per companion | latency p50 / p99 | visited twice (reports / truth) | closest | highest "
          "| fence breaches | visited | flown | mission time | complete |")
    print("|---|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in rows:
        lat = r["latency"]
        cpu = r.get("cpu_per_companion")
        print(f"| {r['mode']} | {r['drones']} x {r['waypoints']} | {r['loss']:.0%} "
              f"| {'on' if r.get('separation_on', True) else 'off'} "
              f"| {'Ed25519' if r.get('signatures_on') else 'HMAC'} "
              f"| {_fmt(r.get('datagrams_per_drone_s'), '.1f')} | {_fmt(r.get('bytes_per_drone_s'), '.0f')} "
              f"| {_fmt(None if cpu is None else 100 * cpu, '.1f')} % "
              f"| {_fmt(lat.get('p50_s'), '.3f')} / {_fmt(lat.get('p99_s'), '.3f')} s "
              f"| {len(r['visited_twice_reports'])} / {len(r['visited_twice_truth'])} "
              f"| {_fmt(r.get('closest_approach_m'), '.1f')} m | {_fmt(r.get('highest_m'), '.1f')} m "
              f"| {_fmt(r.get('fence_breaches'))} "
              f"| {r['visited']}/{r['waypoints']} | {_fmt(r.get('flown_km'), '.1f')} km "
              f"| {_fmt(r.get('mission_time_s'), '.0f')} s "
              f"| {'yes' if r['complete'] else 'NO'} |")


def _sizes(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--virtual", default="10,20,50,100", help="in-memory swarm sizes ('' for none)")
    parser.add_argument("--losses", default="0,0.3", help="radio loss rates for the in-memory rows")
    parser.add_argument("--real", default="10,20,50", help="swarm sizes flown as real processes ('' for none)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--separation", default="on", help="'on', 'off' or 'on,off' (every row both ways)")
    parser.add_argument("--signatures", default="off",
                        help="'off', 'on' or 'off,on': fly every row HMAC-only and/or with per-drone signatures")
    parser.add_argument("--keep", type=Path, help="folder for the real runs' files (default: a temp dir)")
    parser.add_argument("--json", type=Path, help="also write the rows as JSON here")
    parser.add_argument("--code", type=Path, default=ROOT,
                        help="fly the real rows with the swarmot in this folder (e.g. a worktree of an older commit)")
    args = parser.parse_args(argv)
    modes = [part.strip() for part in args.separation.split(",") if part.strip()]
    if not modes or set(modes) - {"on", "off"}:
        parser.error("--separation takes on, off or on,off")
    signing = [part.strip() for part in args.signatures.split(",") if part.strip()]
    if not signing or set(signing) - {"on", "off"}:
        parser.error("--signatures takes off, on or off,on")
    rows: list[dict[str, Any]] = []
    for n in _sizes(args.virtual):
        for loss in [float(x) for x in args.losses.split(",") if x.strip()]:
            for mode in modes:
                for sig in signing:
                    rows.append(virtual_row(n, loss, args.seed, mode == "on", sig == "on"))
                    print(f"# in memory {n} drones, loss {loss:.0%}, separation {mode}, signatures {sig}: "
                          f"{rows[-1]['wall_s']} s", file=sys.stderr, flush=True)
    for n in _sizes(args.real):
        for mode in modes:
            for sig in signing:
                rows.append(real_row(n, args.seed, args.keep, args.code.resolve(), mode == "on", sig == "on"))
                print(f"# processes {n} drones, separation {mode}, signatures {sig}: {rows[-1]['wall_s']} s, "
                      f"exit {rows[-1]['exit_code']}, files in {rows[-1]['folder']}", file=sys.stderr, flush=True)
    print_table(rows)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
