"""`swarmot companion`: the process that runs on one drone's companion computer."""

from __future__ import annotations

import argparse
import asyncio
from pathlib import Path

from swarmot.cli import CliError
from swarmot.mission import load_mission
from swarmot.swarm import FaultConfig, load_key


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("companion", help="run one drone's companion (MAVSDK + allocator + swarm)",
                       description=__doc__)
    p.add_argument("--id", type=int, required=True, help="this drone's id (its MAVLink system id)")
    p.add_argument("--connect", required=True,
                   help="MAVSDK connection URL of the autopilot, e.g. udpin://0.0.0.0:14541")
    p.add_argument("--mission", type=Path, required=True, help="mission file (.toml, .plan, .waypoints)")
    p.add_argument("--swarm", metavar="ADDR:PORT",
                   help="swarm broadcast address or multicast group and port (default: the mission's)")
    p.add_argument("--key", type=Path, help="mission key file (default: the mission's key_file, else $SWARMOT_KEY)")
    p.add_argument("--log", type=Path, help="durable log (default: swarmot-drone-ID.jsonl)")
    p.add_argument("--strategy", choices=("ot", "greedy"), default=None)
    p.add_argument("--speed", type=float, help="cruise speed override, m/s (as flown by the simulator)")
    p.add_argument("--bind", default="0.0.0.0", help="local address for the swarm socket")
    p.add_argument("--interface", help="multicast: address of the interface to use")
    p.add_argument("--faults", default="", help="inject swarm faults, e.g. drop=0.3,dup=0.1,delay=0.05:0.2")
    p.add_argument("--connect-timeout", type=float, default=30.0)
    p.add_argument("--max-mission-time", type=float, help="give up (RTL) after this many seconds")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarmot.companion.process import Companion, CompanionOptions

    mission = load_mission(args.mission)
    if args.id not in {d.id for d in mission.drones}:
        ids = ", ".join(str(d.id) for d in mission.drones)
        raise CliError(f"drone {args.id} is not in mission {mission.name!r} (drones: {ids})")
    address, port = mission.swarm.address, mission.swarm.port
    if args.swarm:
        address, _, port_text = args.swarm.rpartition(":")
        try:
            port = int(port_text)
        except ValueError:
            raise CliError(f"--swarm must be ADDR:PORT, got {args.swarm!r}") from None
    if args.speed is not None and not args.speed > 0:
        raise CliError("--speed must be positive")
    key = load_key(args.key) if args.key else (mission.swarm.key or load_key(None))
    try:
        faults = FaultConfig.parse(args.faults) if args.faults else FaultConfig()
    except ValueError as exc:
        raise CliError(f"--faults: {exc}") from None
    opts = CompanionOptions(
        drone=args.id, connect=args.connect, mission=mission, swarm_address=address,
        swarm_port=port, key=key, log_path=args.log or Path(f"swarmot-drone-{args.id}.jsonl"),
        strategy=args.strategy or mission.strategy, speed_m_s=args.speed, faults=faults,
        connect_timeout_s=args.connect_timeout, max_mission_s=args.max_mission_time,
        bind=args.bind, interface=args.interface,
    )
    return asyncio.run(Companion(opts).run())
