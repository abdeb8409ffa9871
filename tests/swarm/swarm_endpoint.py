"""Test glue: one `SwarmNode` on one UDP `SwarmTransport`, ticked on a timer, events on a queue.

Only tests use it (the companion wires `SwarmTransport` itself in `swarmot/companion/process.py`),
so it lives here rather than in the production package. `swarm_companion_child.py` (a script)
imports it by bare name from its own folder.
"""

from __future__ import annotations

import asyncio
import random
import time
from collections.abc import Callable

from swarmot.swarm.node import Event, SwarmNode
from swarmot.swarm.transport import SwarmTransport, TransportConfig

__all__ = ["SwarmEndpoint"]


class SwarmEndpoint:
    """Glue: one `SwarmNode` on one `SwarmTransport`, ticked on a timer. Events go to a queue."""

    def __init__(
        self,
        node: SwarmNode,
        config: TransportConfig,
        *,
        tick_interval: float = 0.1,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.node = node
        self.config = config
        self.tick_interval = tick_interval
        self.clock = clock
        self.events: asyncio.Queue[Event] = asyncio.Queue()
        self.transport: SwarmTransport | None = None
        self._task: asyncio.Task[None] | None = None

    async def start(self) -> None:
        seed = self.config.faults.seed
        rng = random.Random(f"{seed}:{self.node.drone}") if seed is not None else None  # per drone
        self.transport = await SwarmTransport.open(self.config, self._received, rng=rng)
        self._task = asyncio.create_task(self._run(), name=f"swarm-node-{self.node.drone}")

    def flush(self) -> None:
        """Send whatever the node has queued (call after local reports for low latency)."""
        if self.transport is not None:
            for data in self.node.datagrams_to_send(self.clock()):
                self.transport.send(data)

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except asyncio.CancelledError:
                pass
            self._task = None
        if self.transport is not None:
            self.transport.close()
            self.transport = None

    async def __aenter__(self) -> SwarmEndpoint:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    def _received(self, batch: list[bytes]) -> None:
        for event in self.node.receive_datagrams(batch, self.clock()):
            self.events.put_nowait(event)

    async def _run(self) -> None:
        while True:
            for event in self.node.tick(self.clock()):
                self.events.put_nowait(event)
            self.flush()
            await asyncio.sleep(self.tick_interval)
