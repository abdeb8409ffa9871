"""`swarmot companion`: the process that runs on one drone's companion computer.

Every drone of one flight is started with the same --flight id (32 hex digits, from
`swarmot flight-id`), and every new flight with a new one: packets are signed with a key
derived from the mission key and the flight id, so no capture of another flight is accepted.

The same companion flies PX4 and ArduPilot (told apart by the vehicle's HEARTBEAT; no flag):
it asks for the telemetry it uses, says on stderr what the vehicle still lacks before it can
fly (with the autopilot's own pre-arm messages), and what the autopilot refuses.

Every option is checked before the autopilot is contacted.
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

from swarmot import files
from swarmot.cli import CliError, add_command
from swarmot.cli.checks import bounded_float, bounded_int, swarm_endpoint, warn_about_key
from swarmot.companion.connection_url import parse_connection_url
from swarmot.errors import FlightIdError, SwarmotError
from swarmot.exit_codes import COMPANION, describe
from swarmot.mission import load_mission
from swarmot.mission.model import STRATEGIES
from swarmot.swarm import FaultConfig, load_key
from swarmot.swarm.flight import HOW_TO_GET_ONE, launch_problem, parse_flight_id

MAX_CONNECT_TIMEOUT_S = 3600.0
MAX_MISSION_TIME_S = 7 * 24 * 3600.0
MAX_SPEED_M_S = 30.0  # the mission schema's cruise limit
FLIGHT_HELP = ("flight id, 32 hex digits: the same for every drone of one flight, new for every flight "
               f"({HOW_TO_GET_ONE}); with no --log of that flight, a companion starts it only within an hour "
               "of the id being made")


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "companion", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                    epilog="exit codes (the reason is the last line on stderr and the log's \"exit\" record):\n"
                           + describe(COMPANION))
    p.add_argument("--id", type=bounded_int(1, 255), required=True,
                   help="this drone's id in the mission (its autopilot's MAVLink system id may differ)")
    p.add_argument("--connect", required=True,
                   help="MAVSDK connection URL of the autopilot, e.g. udpin://0.0.0.0:14540 (PX4 SITL "
                        "instance 0, system id 1), tcpout://127.0.0.1:5760 (ArduPilot SITL), serial:///dev/ttyAMA0:921600")
    p.add_argument("--mission", type=Path, required=True, help="mission file (.toml, .plan, .waypoints)")
    p.add_argument("--flight", metavar="HEX", help=FLIGHT_HELP + " (required)")
    p.add_argument("--swarm", metavar="ADDR:PORT",
                   help="swarm broadcast address or multicast group and port (default: the mission's)")
    p.add_argument("--key", type=Path, help="mission key file (default: the mission's key_file, else $SWARMOT_KEY)")
    p.add_argument("--drone-key", type=Path, metavar="FILE",
                   help="missions with [signatures]: this drone's own Ed25519 private key (hex, mode 0600; "
                        "`swarmot mission keys` writes drone-ID.key); required there, refused elsewhere")
    p.add_argument("--log", type=Path, help="durable log (default: swarmot-drone-ID.jsonl)")
    p.add_argument("--strategy", choices=STRATEGIES, default=None)
    p.add_argument("--speed", type=bounded_float(0.0, MAX_SPEED_M_S),
                   help="cruise speed override, m/s (as flown by the simulator)")
    p.add_argument("--bind", default="0.0.0.0", help="local IPv4 address for the swarm socket")
    p.add_argument("--interface", help="multicast: IPv4 address of the interface to use")
    p.add_argument("--faults", default="", help="inject swarm faults, e.g. drop=0.3,dup=0.1,delay=0.05:0.2")
    p.add_argument("--connect-timeout", type=bounded_float(0.0, MAX_CONNECT_TIMEOUT_S), default=30.0,
                   help="seconds to wait for the autopilot (default 30)")
    p.add_argument("--max-mission-time", type=bounded_float(0.0, MAX_MISSION_TIME_S),
                   help="give up (RTL) after this many seconds")
    p.add_argument("--preflight-timeout", type=bounded_float(0.0, MAX_CONNECT_TIMEOUT_S), default=180.0,
                   metavar="S", help="seconds to wait for the vehicle to be ready to arm (default 180; exit 7)")
    p.add_argument("--no-separation", action="store_true",
                   help="fly without altitude layers, launch slots and shared positions (only to measure what "
                        "separation costs: drones may then collide)")
    p.add_argument("--sim-speed-up", type=bounded_float(1.0, 20.0), default=1.0, metavar="X",
                   help="the simulator flies X times faster than life (what `swarmot run --speed-up` passes): "
                        "separation predicts braking, climbs and descents X times faster (default 1)")
    p.add_argument("--stray-waypoint", metavar="WP:EAST:NORTH",
                   help="rehearsal: this companion's copy of waypoint WP lies at EAST, NORTH metres from home "
                        "(a corrupt import or a bug after the mission check); its fence guard must refuse it")
    p.add_argument("--tlog", type=Path, metavar="FILE",
                   help="record the vehicle's telemetry (position, state, battery, messages) as a .tlog")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import asyncio

    from swarmot.companion.process import Companion, CompanionOptions
    from swarmot.swarm.transport import TransportConfig, open_socket

    if args.flight is None:
        raise CliError(f"--flight is required: every drone of one flight must be started with the same "
                       f"flight id and every new flight with a new one ({HOW_TO_GET_ONE})")
    try:
        flight_id = parse_flight_id(args.flight)
    except FlightIdError as exc:
        raise CliError(f"--flight: {exc}") from None
    try:
        parse_connection_url(args.connect)  # MAVSDK would refuse it only after start-up, on its own stderr
    except ValueError as exc:
        raise CliError(f"--connect: {exc}") from None
    mission = load_mission(args.mission)
    if args.id not in {d.id for d in mission.drones}:
        ids = ", ".join(str(d.id) for d in mission.drones)
        raise CliError(f"drone {args.id} is not in mission {mission.name!r} (drones: {ids})")
    drone_key = _drone_key(args, mission, flight_id)
    address, port = swarm_endpoint(args.swarm, (mission.swarm.address, mission.swarm.port))
    try:
        faults = FaultConfig.parse(args.faults) if args.faults else FaultConfig()
    except ValueError as exc:
        raise CliError(f"--faults: {exc}") from None
    try:
        transport = TransportConfig(address=address, port=port, bind=args.bind, interface=args.interface,
                                    faults=faults)
    except ValueError as exc:
        raise CliError(f"--swarm / --bind / --interface: {exc}") from None
    try:  # before the autopilot is contacted: a socket that cannot be opened fails now, not later
        open_socket(transport).close()
    except OSError as exc:
        raise CliError(f"cannot open the swarm socket on {args.bind}:{port} for {address}: "
                       f"{exc.strerror or exc}") from None
    log_path = args.log or Path(f"swarmot-drone-{args.id}.jsonl")
    _check_launch(flight_id, log_path)  # before the log is touched: a refused launch leaves no file
    for option, path in (("--log", log_path), ("--tlog", args.tlog)):
        if path is None:
            continue
        try:  # before the autopilot is contacted, like the socket: a FIFO, /dev/zero, a folder is refused now
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise CliError(f"{option}: cannot write {path}: {exc.strerror or exc}") from None
        files.check_output(path, functools.partial(_option_error, option))
    key_file = args.key if args.key else mission.swarm.key_file
    key = load_key(args.key) if args.key else (mission.swarm.key or load_key(None))
    warn_about_key(mission, key, key_file, prefix=f"swarmot companion {args.id}")
    opts = CompanionOptions(
        drone=args.id, connect=args.connect, mission=mission, swarm_address=address,
        swarm_port=port, key=key, flight_id=flight_id,
        log_path=log_path,
        strategy=args.strategy or mission.strategy, speed_m_s=args.speed, faults=faults,
        connect_timeout_s=args.connect_timeout, max_mission_s=args.max_mission_time,
        bind=args.bind, interface=args.interface, preflight_timeout_s=args.preflight_timeout,
        tlog_path=args.tlog, separation=not args.no_separation, sim_speed_up=args.sim_speed_up,
        stray_waypoint=_stray(args.stray_waypoint, mission), drone_key=drone_key,
    )
    return asyncio.run(Companion(opts).run())


def _drone_key(args: argparse.Namespace, mission, flight_id: bytes) -> bytes | None:
    """`--drone-key`: required for a mission with [signatures], its key for this drone; refused otherwise."""
    from swarmot.companion.build import flight_signatures
    from swarmot.swarm.keys import load_drone_key

    if mission.signatures is None:
        if args.drone_key is not None:
            raise CliError(f"--drone-key: mission {mission.name!r} has no [signatures] (HMAC only)")
        return None
    if args.drone_key is None:
        raise CliError(f"mission {mission.name!r} has per-drone signatures: give this drone its own key with "
                       "--drone-key FILE (`swarmot mission keys MISSION -o DIR` writes DIR/drone-ID.key)")
    raw = load_drone_key(args.drone_key)
    try:
        flight_signatures(mission, args.id, flight_id, raw)
    except ValueError as exc:
        raise CliError(f"--drone-key {str(args.drone_key)!r}: {exc}") from None
    return raw


def _check_launch(flight_id: bytes, log_path: Path) -> None:
    """A companion with no log of this flight starts it only while its id is fresh (`swarm/flight.py`):
    a flight id flown twice would let the first flight's captures apply to the second."""
    import time

    from swarmot.companion.journal import read_log
    from swarmot.swarm.flight import format_flight_id
    from swarmot.swarm.node import FIELD_CLOCK_SKEW_S

    try:
        ours = format_flight_id(flight_id)
        if log_path.is_file() and any(i is not None and i.flight == ours for i in read_log(log_path).identities):
            return  # a restart in flight: it rejoins whatever the id's age
    except (OSError, ValueError, SwarmotError):
        pass  # unreadable: the companion's own log handling names the problem
    problem = launch_problem(flight_id, int(time.time() * 1000), skew_s=FIELD_CLOCK_SKEW_S)
    if problem is not None:
        raise CliError(f"--flight: {problem}")


def _stray(spec: str | None, mission) -> tuple[int, float, float] | None:
    """`--stray-waypoint WP:EAST:NORTH`: a waypoint of the mission and a finite point within 10 km."""
    if spec is None:
        return None
    parts = spec.split(":")
    try:
        waypoint, east, north = int(parts[0]), float(parts[1]), float(parts[2])
        if len(parts) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise CliError(f"--stray-waypoint: expected WP:EAST:NORTH (e.g. 4:0:300), got {spec!r}") from None
    if waypoint not in {w.id for w in mission.waypoints}:
        raise CliError(f"--stray-waypoint: no waypoint {waypoint} in mission {mission.name!r} "
                       f"(waypoints 1..{len(mission.waypoints)})")
    if not all(abs(v) <= 10_000.0 for v in (east, north)):  # also refuses nan and inf
        raise CliError(f"--stray-waypoint: {spec!r} is not within 10 km of home")
    return waypoint, east, north


def _option_error(option: str, problem: str) -> CliError:
    return CliError(f"{option}: {problem}")
