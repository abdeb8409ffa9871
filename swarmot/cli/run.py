"""`swarmot run`: fly a mission in the simulator with OT and/or greedy allocation and print the
paper's Table I for it.

With no MISSION the bundled `missions/default.toml` (the paper's §V world: 3 drones, 12
waypoints) is flown with both strategies. For each strategy one `swarmot-sitl` process hosts
all drones and one `swarmot companion` process flies each drone; progress comes from the
simulator's control port and from listening (never sending) on the swarm channel.

With --vehicles the mission is flown by vehicles you already run (PX4 multi-vehicle SITL,
ArduPilot SITL, real drones), one MAVSDK URL per drone in drone-id order, e.g. PX4 SITL:
  swarmot run --vehicles udpin://0.0.0.0:14540,udpin://0.0.0.0:14541,udpin://0.0.0.0:14542
ArduPilot SITL (sim_vehicle.py -n 3 --auto-sysid):
  swarmot run --vehicles tcpout://127.0.0.1:5760,tcpout://127.0.0.1:5770,tcpout://127.0.0.1:5780
Their homes must be the mission's home (within 1 km). Table I and the maps then come from
the vehicles' own telemetry (each companion records a tlog), not from simulator ground truth.

With --gcs every simulated drone also talks to a ground station, as PX4 SITL does: a second
MAVLink link per drone from UDP 18570 + id (another free block if those are taken) to UDP
14550 on this host, where QGroundControl listens by default, so it shows every drone (told apart
by system id) while the companions fly them; MAVProxy: mavproxy.py --master=udpin:0.0.0.0:14550.
--gcs PORT picks another port. See docs/ground-stations.md.
"""

from __future__ import annotations

import argparse
import ipaddress
from pathlib import Path

from swarmot.cli import CliError, add_command
from swarmot.cli.checks import bounded_float, bounded_int
from swarmot.exit_codes import RUN, describe
from swarmot.mission.model import STRATEGIES

EPILOG = """output (in --out DIR, default runs/<timestamp>/):
  results.json           per strategy and drone: distance (ground truth), waypoints visited in
                         order with readings and times, mission time, complete flag, chemical finds
  table1.txt             the printed Table I
  maps.png               waypoint map and one panel of flown paths per strategy (like Fig. 4)
  <strategy>/mission.toml, scenario.toml   exactly what was flown
  <strategy>/truth/vehicle_N.jsonl          simulator ground truth (not with --vehicles)
  <strategy>/tlog/vehicle_N.tlog            MAVLink telemetry log per vehicle (with --vehicles: what
                                            the companion received; the tracks come from it)
  <strategy>/logs/companion_N.jsonl         each companion's log (+ .stderr/.stdout, sitl.*)

MISSION may be a file or the name of a bundled mission (default, case_study, large); put it
before a bare --speed-up or --gcs (which would otherwise read it as X or PORT).
Ctrl-C: companions are told to land, drones land, everything stops, partial results are
written; a second Ctrl-C stops without waiting.

exit codes:
""" + describe(RUN)


GCS_PORT = 14550  # QGroundControl's, MAVProxy's and Mission Planner's default UDP port
MAX_SPEED_M_S = 30.0  # the mission schema's cruise limit
MAX_SPEED_UP = 20.0
MAX_DWELL_S = 600.0
MAX_TIMEOUT_S = 7 * 24 * 3600.0


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "run", description=__doc__, epilog=EPILOG,
                    formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mission", nargs="?", help="mission file or bundled mission name (default: the bundled default)")
    p.add_argument("--strategy", choices=[*STRATEGIES, "both"], default="both",
                   help="allocation to fly (default both: OT, then greedy)")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--speed", type=bounded_float(0.0, MAX_SPEED_M_S), metavar="M/S",
                       help="cruise speed (default: the mission's)")
    speed.add_argument("--speed-up", type=bounded_float(0.0, MAX_SPEED_UP), nargs="?", const=4.0, metavar="X",
                       help="fly X times faster (default X=4): cruise, climb and descent rates scaled "
                            "(cruise capped at 30 m/s), dwell divided by X (not below 1 s)")
    p.add_argument("--dwell", type=bounded_float(0.0, MAX_DWELL_S, lo_open=False), metavar="S",
                   help="hover time at each waypoint (default: the mission's)")
    p.add_argument("--out", type=Path, metavar="DIR", help="output directory (default runs/<timestamp>/)")
    p.add_argument("--timeout", type=bounded_float(0.0, MAX_TIMEOUT_S), metavar="S",
                   help="limit per strategy (default: derived from the mission's size and speed)")
    p.add_argument("--key", type=Path, metavar="FILE", help="swarm key file (default: the mission's swarm.key_file)")
    p.add_argument("--swarm-address", metavar="ADDR",
                   help="swarm broadcast address / multicast group (default: the mission's if on this host, "
                        "else 127.255.255.255); the port is always a free one per run")
    p.add_argument("--companion-command", metavar="CMD",
                   help="command that starts one companion (default: this Python with -m swarmot companion); "
                        "the contract arguments --id ... --speed --flight are appended")
    p.add_argument("--no-maps", action="store_true", help="skip drawing maps.png")
    p.add_argument("--no-separation", action="store_true",
                   help="companions fly without altitude layers and shared positions (to measure what separation "
                        "costs; the results then report every pair that came too close)")
    p.add_argument("--swarm-faults", metavar="SPEC",
                   help="radio faults for every companion, e.g. drop=0.3,dup=0.1,delay=0.05:0.2")
    p.add_argument("--vehicles", metavar="URL[,URL...]",
                   help="fly your own vehicles instead of our simulator: one MAVSDK connection URL per "
                        "drone, in drone-id order (udpin://, tcpout://, serial://)")
    p.add_argument("--gcs", type=bounded_int(1, 65535), nargs="?", const=GCS_PORT, default=None, metavar="PORT",
                   help=f"also stream every simulated drone to a ground station on UDP PORT of this host (default "
                        f"{GCS_PORT}: QGroundControl, MAVProxy, Mission Planner), a GCS link per drone as PX4 SITL's")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC",
                   help="inject a fault (repeatable): battery:DRONE:PERCENT@T, swap:DRONE, "
                        "link:DRONE:SECONDS@T, kill:DRONE@T, stray:DRONE; the operator's commands on the swarm "
                        "channel: return@T (RETURN_ALL), land:DRONE@T (T: seconds after the companions start)")
    live = p.add_mutually_exclusive_group()
    live.add_argument("--live", metavar="HOST:PORT", default="127.0.0.1:0",
                      help="serve the live page (map, status grid, channel, timeline) here; port 0: any free port "
                           "(default 127.0.0.1:0; the URL is printed at the start)")
    live.add_argument("--no-live", action="store_true", help="do not serve the live page")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: every `swarmot` command builds all subcommand parsers
    # (companions too, once per drone), and the runner pulls in matplotlib.
    from swarmot.runner.bundled import resolve_mission
    from swarmot.runner.mission_run import run_all
    from swarmot.runner.options import RunOptions, default_out_dir, parse_command, parse_vehicles

    mission_path = resolve_mission(args.mission)
    command = None
    if args.companion_command is not None:
        try:
            command = parse_command(args.companion_command)
        except ValueError as exc:  # empty, or unbalanced quotes (shlex)
            raise CliError(f"--companion-command: {exc}") from None
    vehicles: tuple[str, ...] = ()
    if args.vehicles is not None:
        try:
            vehicles = parse_vehicles(args.vehicles)
        except ValueError as exc:
            raise CliError(str(exc)) from None
    if args.swarm_address is not None:
        try:
            ipaddress.IPv4Address(args.swarm_address)
        except ValueError:
            raise CliError(f"--swarm-address must be an IPv4 address, got {args.swarm_address!r}") from None
    live = None
    if not args.no_live:
        from swarmot.live.server import parse_live

        try:
            live = parse_live(args.live)
        except ValueError as exc:
            raise CliError(str(exc)) from None
    options = RunOptions(
        mission_path=mission_path,
        strategies=STRATEGIES if args.strategy == "both" else (args.strategy,),
        speed=args.speed, speed_up=args.speed_up, dwell=args.dwell,
        out_dir=args.out if args.out is not None else default_out_dir(),
        timeout_s=args.timeout, key_file=args.key, companion_command=command,
        swarm_address=args.swarm_address, maps=not args.no_maps, separation=not args.no_separation,
        swarm_faults=_swarm_faults(args.swarm_faults), faults=_faults(args.fault, mission_path),
        vehicles=vehicles, gcs_port=args.gcs, live=live,
    )
    _warn_about_key(mission_path, args.key)
    return run_all(options)


def _warn_about_key(mission_path, key_file) -> None:
    """Say once, before anything flies, what is wrong with the key (the run goes on)."""
    from swarmot.cli.checks import warn_about_key
    from swarmot.mission import load_mission
    from swarmot.swarm.keys import load_key

    mission = load_mission(mission_path)
    path = key_file or mission.swarm.key_file
    if path is not None:
        warn_about_key(mission, load_key(path), path)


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
    from swarmot.runner.vehicle_faults import parse_fault

    drones = {d.id for d in load_mission(mission_path).drones}
    try:
        return tuple(parse_fault(s, drones) for s in specs)
    except ValueError as exc:
        raise CliError(str(exc)) from None
