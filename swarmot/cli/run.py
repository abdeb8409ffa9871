"""`swarmot run`: fly a mission in the simulator with OT and/or greedy allocation and print the
paper's Table I for it.

With no MISSION the bundled `missions/default.toml` (the paper's §V world: 3 drones, 12
waypoints) is flown with both strategies. For each strategy one `swarmot-sitl` process hosts
all drones and one `swarmot companion` process flies each drone; progress comes from the
simulator's control port and from listening (never sending) on the swarm channel.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from swarmot.cli import CliError

EPILOG = """output (in --out DIR, default runs/<timestamp>/):
  results.json           per strategy and drone: distance (ground truth), waypoints visited in
                         order with readings and times, mission time, complete flag, chemical finds
  table1.txt             the printed Table I
  maps.png               waypoint map and one panel of flown paths per strategy (like Fig. 4)
  <strategy>/mission.toml, scenario.toml   exactly what was flown
  <strategy>/truth/vehicle_N.jsonl          simulator ground truth
  <strategy>/tlog/vehicle_N.tlog            MAVLink telemetry log per vehicle
  <strategy>/logs/companion_N.jsonl         each companion's log (+ .stderr/.stdout, sitl.*)

MISSION may be a file or the name of a bundled mission (default, case_study, large); put it
before a bare --speed-up (which would otherwise read it as X).
Exit code: 0 complete, 1 incomplete (timeout, crashed companion), 2 error, 130 interrupted.
Ctrl-C: companions are told to land, drones land, everything stops, partial results are
written; a second Ctrl-C stops without waiting."""


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text}")
    return value


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="fly a mission in the simulator (OT and greedy) and print Table I",
                       description=__doc__, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mission", nargs="?", help="mission file or bundled mission name (default: the bundled default)")
    p.add_argument("--strategy", choices=["ot", "greedy", "both"], default="both",
                   help="allocation to fly (default both: OT, then greedy)")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--speed", type=_positive, metavar="M/S", help="cruise speed (default: the mission's)")
    speed.add_argument("--speed-up", type=_positive, nargs="?", const=4.0, metavar="X",
                       help="fly X times faster (default X=4): cruise, climb and descent rates scaled "
                            "(cruise capped at 30 m/s), dwell divided by X (not below 1 s)")
    p.add_argument("--dwell", type=_non_negative, metavar="S", help="hover time at each waypoint (default: the mission's)")
    p.add_argument("--out", type=Path, metavar="DIR", help="output directory (default runs/<timestamp>/)")
    p.add_argument("--timeout", type=_positive, metavar="S",
                   help="limit per strategy (default: derived from the mission's size and speed)")
    p.add_argument("--key", type=Path, metavar="FILE", help="swarm key file (default: the mission's swarm.key_file)")
    p.add_argument("--swarm-address", metavar="ADDR",
                   help="swarm broadcast address / multicast group (default: the mission's if on this host, "
                        "else 127.255.255.255); the port is always a free one per run")
    p.add_argument("--companion-command", metavar="CMD",
                   help="command that starts one companion (default: this Python with -m swarmot companion); "
                        "the contract arguments --id ... --speed are appended")
    p.add_argument("--no-maps", action="store_true", help="skip drawing maps.png")
    p.add_argument("--swarm-faults", metavar="SPEC",
                   help="radio faults for every companion, e.g. drop=0.3,dup=0.1,delay=0.05:0.2")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC",
                   help="inject a fault (repeatable): battery:DRONE:PERCENT@T, swap:DRONE, "
                        "link:DRONE:SECONDS@T, kill:DRONE@T (T: seconds after the companions start)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: every `swarmot` command builds all subcommand parsers
    # (companions too, once per drone), and the runner pulls in matplotlib.
    from swarmot.runner.bundled import MissionNotFound, resolve_mission
    from swarmot.runner.run import RunError, RunOptions, default_out_dir, parse_command, run_all

    try:
        mission_path = resolve_mission(args.mission)
        options = RunOptions(
            mission_path=mission_path,
            strategies=("ot", "greedy") if args.strategy == "both" else (args.strategy,),
            speed=args.speed, speed_up=args.speed_up, dwell=args.dwell,
            out_dir=args.out if args.out is not None else default_out_dir(),
            timeout_s=args.timeout, key_file=args.key,
            companion_command=parse_command(args.companion_command) if args.companion_command else None,
            swarm_address=args.swarm_address, maps=not args.no_maps,
            swarm_faults=_swarm_faults(args.swarm_faults), faults=_faults(args.fault, mission_path),
        )
        return run_all(options)
    except (MissionNotFound, RunError) as exc:
        raise CliError(str(exc)) from None


def _swarm_faults(spec: str | None) -> str | None:
    if not spec:
        return None
    from swarmot.swarm import FaultConfig

    try:
        FaultConfig.parse(spec)
    except ValueError as exc:
        raise CliError(f"--swarm-faults: {exc}") from None
    return spec


def _faults(specs: list[str], mission_path) -> tuple:
    if not specs:
        return ()
    from swarmot.mission import load_mission
    from swarmot.runner.faults import parse_fault

    drones = {d.id for d in load_mission(mission_path).drones}
    try:
        return tuple(parse_fault(s, drones) for s in specs)
    except ValueError as exc:
        raise CliError(str(exc)) from None
