"""`swarmot drill`: the fault drill — a whole swarm, one network namespace per drone, under faults.

Each drone (its simulated vehicle and its companion) runs in its own Linux network namespace,
connected by a veth pair to a bridge in a private "hub" namespace; swarm traffic is broadcast on
10.231.S.0/24, which exists only inside those namespaces. Scenarios: loss (30 %% nft packet loss
plus delay, duplication, reordering), battery (failure mid-mission, swap, rejoin), crash
(companion SIGKILLed and restarted in flight), link (autopilot link cut 5 s), attack (forged,
replayed, earlier-flight, insider and garbage packets from an attacker namespace). Every scenario is checked from the
companions' logs and the simulator's ground truth. Needs root, iproute2 and nftables
(scripts/install-drill-deps.sh).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from swarmot.cli import CliError, add_command

MAX_JOBS = 16  # scenarios at once: each is a whole swarm of simulators and companions


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "drill", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="all",
                   help="loss, battery, crash, link, attack, a comma list, or all (default); crash-late: a reproducer")
    p.add_argument("--mission", help="mission file or bundled mission name (default: the bundled default)")
    p.add_argument("--out", type=Path, default=Path("drill-results"), help="output directory (default: drill-results)")
    p.add_argument("--jobs", type=int, default=5, help="scenarios run at the same time (default 5)")
    p.add_argument("--speed", type=float, default=20.0, help="simulated cruise speed, m/s (default 20)")
    p.add_argument("--cleanup", action="store_true",
                   help="only remove namespaces left behind by drills that are no longer running")
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.set_defaults(func=run)


def _on_sigterm(signum, frame) -> None:  # noqa: ARG001
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    from swarmot.drill import netns
    from swarmot.drill.drill_report import failure_lines, rejection_lines, table
    from swarmot.drill.drill_scenarios import extra_scenarios, scenarios, select

    if args.list:
        for sc in scenarios().values():
            print(f"{sc.name:8s} {sc.title}")
        for sc in extra_scenarios().values():
            print(f"{sc.name:8s} {sc.title} [not in all]")
        return 0
    if args.cleanup:
        if not netns.is_root():
            raise CliError("--cleanup needs root (it deletes network namespaces)")
        try:
            deleted, kept = netns.cleanup_leftovers()
        except netns.DrillEnvError as exc:
            raise CliError(str(exc)) from None
        print(f"swarmot drill: removed {len(deleted)} leftover namespace(s)"
              + (f"; kept {len(kept)} of drills still running" if kept else ""))
        return 0
    if not 1 <= args.jobs <= MAX_JOBS:
        raise CliError(f"--jobs must be between 1 and {MAX_JOBS}")
    if not 1.0 <= args.speed <= 50.0:
        raise CliError("--speed must be within 1..50 m/s")

    from swarmot.drill.drill_run import DrillSettings
    from swarmot.drill.suite import run_suite
    from swarmot.mission import load_mission
    from swarmot.runner.bundled import resolve_mission

    mission_path = resolve_mission(args.mission)
    mission = load_mission(mission_path)
    if len(mission.drones) < 3:
        raise CliError(f"the drill needs a mission with at least 3 drones ({mission_path} has {len(mission.drones)})")
    if mission.swarm.key is not None:
        from swarmot.cli.checks import warn_about_key

        warn_about_key(mission, mission.swarm.key, mission.swarm.key_file)
    try:
        chosen = select(args.scenario, min(d.dropout_percent for d in mission.drones))
        for scenario in chosen:
            scenario.resolve([d.id for d in mission.drones])
    except ValueError as exc:  # an unknown scenario name, or one this mission's drones cannot fly
        raise CliError(str(exc)) from None
    try:
        netns.preflight()
    except netns.DrillEnvError as exc:
        raise CliError(str(exc)) from None
    netns.cleanup_leftovers()
    signal.signal(signal.SIGTERM, _on_sigterm)
    started = time.monotonic()
    print(f"swarmot drill: {len(chosen)} scenario(s) on mission {mission.name!r} "
          f"({len(mission.drones)} drones, {len(mission.waypoints)} waypoints), "
          f"{min(args.jobs, len(chosen))} at a time",
          flush=True)
    verdicts, doc = run_suite(chosen, mission, args.out.resolve(), jobs=args.jobs,
                              settings=DrillSettings(speed_m_s=args.speed), repo=Path.cwd(),
                              progress=lambda msg: print(f"  {msg}", flush=True))
    print()
    print(table(verdicts))
    for line in rejection_lines(verdicts) + failure_lines(verdicts):
        print(f"  {line}")
    print(f"\ndrill time {time.monotonic() - started:.0f} s; results: {args.out / 'results.json'}")
    if not doc["ok"]:
        print("swarmot drill: FAILED", file=sys.stderr)
        return 1
    return 0
