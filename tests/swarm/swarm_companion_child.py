"""A minimal companion process for the SIGKILL test: `python swarm_companion_child.py PORT LOG WAYPOINT`.

It restores its state from LOG (one report per line) if present, joins if it is not active,
heads to WAYPOINT, rewrites LOG after every tick, and keeps running until killed.
"""

from __future__ import annotations

import asyncio
import os
import sys
import time
from pathlib import Path

from swarm_endpoint import SwarmEndpoint  # this script's folder is on sys.path[0]

from swarmot.swarm import NodeConfig, SequenceSource, SwarmNode, format_report, parse_report
from swarmot.swarm.transport import TransportConfig

KEY = bytes(range(32))
MISSION = 42
DRONE = 2


async def main(port: int, log: Path, waypoint: int) -> None:
    reports = [parse_report(line) for line in log.read_text().splitlines()] if log.exists() else []
    node = SwarmNode(
        DRONE, mission=MISSION, key=KEY, sequence=SequenceSource(time.time_ns() // 1_000_000),
        config=NodeConfig(heartbeat_interval=0.1, orphan_push_interval=0.2, silence_timeout=None), reports=reports,
    )
    endpoint = SwarmEndpoint(node, TransportConfig.loopback_broadcast(port), tick_interval=0.02)
    await endpoint.start()
    loop = asyncio.get_running_loop()
    if DRONE not in node.state.active_drones():
        node.join(loop.time())
    node.head_to(waypoint, loop.time())
    endpoint.flush()
    print("ready", flush=True)
    while True:
        tmp = log.with_suffix(".tmp")
        tmp.write_text("".join(format_report(r) + "\n" for r in node.export_reports()))
        os.replace(tmp, log)  # atomic: a SIGKILL never leaves a torn log
        await asyncio.sleep(0.05)


if __name__ == "__main__":
    asyncio.run(main(int(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])))
