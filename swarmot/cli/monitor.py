"""`swarmot monitor`: the live page beside a real swarm, on a laptop on the drones' network.

Passive: it listens on the swarm channel (`--swarm`, default the mission's) and admits each
datagram with the companions' own checks for the flight `--flight` (the id every companion of
it was started with), takes positions from the swarm's POSITION packets and from MAVLink
endpoints if given (`--vehicle`, read-only: GLOBAL_POSITION_INT, HEARTBEAT, SYS_STATUS of each
system id = drone id), and serves the page (`--live`, URL printed). It never sends: the page's
buttons answer "not available". `--duration` stops it after so many seconds, `--final FILE`
writes the page's last snapshot (JSON) when it stops (docs/replay-monitor.md).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

from swarmot.cli import CliError, add_command
from swarmot.cli.checks import swarm_endpoint
from swarmot.exit_codes import ExitCode


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "monitor", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mission", required=True, help="the mission file the companions fly")
    p.add_argument("--flight", required=True, metavar="HEX", help="the flight id the companions were started with")
    p.add_argument("--key", type=Path, help="mission key file (default: the mission's key_file, else $SWARMOT_KEY)")
    p.add_argument("--swarm", metavar="ADDR:PORT",
                   help="swarm broadcast address or group and port (default: the mission's)")
    p.add_argument("--interface", help="multicast: the local address of the interface to join on")
    p.add_argument("--vehicle", action="append", default=[], metavar="URL",
                   help="a MAVLink stream to read positions from, e.g. udpin://0.0.0.0:14550 (repeatable)")
    p.add_argument("--live", default="127.0.0.1:0", metavar="HOST:PORT",
                   help="where to serve the page (default 127.0.0.1 on a free port)")
    p.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--final", type=Path, metavar="FILE", help="write the last snapshot (JSON) here when stopping")
    p.set_defaults(func=run)


def _stop(signum, frame) -> None:  # noqa: ARG001
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    from swarmot import files
    from swarmot.live.monitor import Monitor
    from swarmot.live.server import LiveError, LiveServer, parse_live
    from swarmot.live.vehicles import pymavlink_address
    from swarmot.mission.loader import load_mission
    from swarmot.swarm.flight import parse_flight_id
    from swarmot.swarm.keys import load_key
    from swarmot.swarm.radio import TransportConfig

    if args.duration is not None and not 0 < args.duration < 1e7:
        raise CliError(f"--duration {args.duration:g}: give a positive number of seconds")
    try:
        host, port = parse_live(args.live)
        flight = parse_flight_id(args.flight)
    except ValueError as exc:
        raise CliError(str(exc) if "--live" in str(exc) else f"--flight: {exc}") from None
    for url in args.vehicle:
        try:
            pymavlink_address(url)
        except ValueError as exc:
            raise CliError(f"--vehicle: {exc}") from None
    mission = load_mission(args.mission)
    key = load_key(args.key) if args.key else (mission.swarm.key or load_key(None))
    address, swarm_port = swarm_endpoint(args.swarm, (mission.swarm.address, mission.swarm.port))
    try:
        transport = TransportConfig(address=address, port=swarm_port, interface=args.interface)
    except ValueError as exc:
        raise CliError(f"--swarm / --interface: {exc}") from None
    if args.final is not None:
        files.check_output(args.final, lambda text: CliError(f"--final: {text}"))
    try:
        monitor = Monitor(mission, key, flight, transport, args.vehicle)
    except OSError as exc:
        raise CliError(f"cannot listen on the swarm port {swarm_port} for {address} or a --vehicle link: "
                       f"{exc.strerror or exc}") from None
    server = LiveServer(monitor.shared, None, host=host, port=port)
    try:
        url = server.start()
    except LiveError as exc:
        monitor.close()
        raise CliError(str(exc)) from None
    print(f"monitor of {mission.name!r} flight {args.flight}: swarm {address}:{swarm_port}, "
          f"{len(args.vehicle)} MAVLink link(s): {url}", flush=True)
    deadline = None if args.duration is None else time.monotonic() + args.duration
    signal.signal(signal.SIGINT, signal.default_int_handler)  # even when started with SIGINT ignored (`cmd &`)
    signal.signal(signal.SIGTERM, _stop)
    code = ExitCode.OK
    try:
        monitor.run(lambda: deadline is not None and time.monotonic() >= deadline)
    except KeyboardInterrupt:
        code = ExitCode.INTERRUPTED
    finally:
        server.stop()
        monitor.poll()
        monitor.close()
        if args.final is not None:
            snap = monitor.shared.snapshot(time.time())
            with files.open_output(args.final, "w", encoding="utf-8") as out:
                json.dump(snap, out)
        stats = monitor.stats
        print(f"monitor stopped: {stats.datagrams} datagrams ({monitor.model.observer.accepted} admitted, "
              f"rejected {dict(monitor.model.observer.rejected) or 'none'}), {stats.mavlink_messages} MAVLink "
              f"messages", file=sys.stderr)
    return code
