"""`swarmot run`'s live page: one server for the whole run (`swarmot.live.server`), one model
per strategy flight, fed from what the runner already has - the passive listener's packets, the
simulator's truth files (5 Hz) and the companions' logs as they grow, and the companions' exits.

The flight loop calls `LiveFeed.poll` every loop turn; it reads the truth files (and the
runner then the logs) at most every `FEED_EVERY_S` and takes the model's lock only while
feeding it (never during file reads).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from swarmot.jsonl import JsonlTail
from swarmot.live.controls import Controls
from swarmot.live.model import LiveModel
from swarmot.live.server import LiveServer
from swarmot.live.shared import SharedModel
from swarmot.mission import Mission
from swarmot.runner.observer import SwarmListener, SwarmObserver

# The page shows 2 Hz: the truth files (5 Hz) and the companions' logs are read as often, no
# more (50 drones are 100 files: the flight loop must not spend itself on opening them).
FEED_EVERY_S = 0.5


class LivePage:
    """The run's page: started before the first strategy, stopped after the last."""

    def __init__(self, mission: Mission, key: bytes, host: str, port: int) -> None:
        self.mission = mission
        self.shared = SharedModel(LiveModel(mission, key=key))  # the mission, before anything flies
        self.server = LiveServer(self.shared, None, host=host, port=port)

    def start(self) -> str:
        return self.server.start()

    def stop(self) -> None:
        self.server.stop()

    def flight(self, observer: SwarmObserver, strategy: str, truth_dir: Path | None,
               controls: Controls | None) -> LiveFeed:
        """A new strategy flight: a fresh model on the page, and the buttons it obeys."""
        # with the simulator's truth files, POSITION packets (stamped when drained) are not used
        model = LiveModel(self.mission, observer, strategy=strategy, channel_positions=truth_dir is None)
        feed = LiveFeed(self.shared, model, truth_dir)
        self.server.controls = controls
        return feed


class LiveFeed:
    """Feeds one strategy flight into the page's model (the runner's thread)."""

    def __init__(self, shared: SharedModel, model: LiveModel, truth_dir: Path | None) -> None:
        self.shared = shared
        self.model = model
        self.truth_dir = truth_dir
        self._tails: dict[int, JsonlTail] = {}
        self._next = 0.0
        shared.replace(model)

    def listen(self, listener: SwarmListener, now: float) -> int:
        """Drain the listener with the model told of every datagram (under the lock: the
        observer it admits through is the model's)."""
        with self.shared.feeding():
            return listener.poll(now, on_packet=self.model.on_packet)

    def records(self, drone: int, records: Iterable[Mapping[str, Any]]) -> None:
        batch = list(records)
        if not batch:
            return
        with self.shared.feeding():
            for r in batch:
                self.model.on_record(drone, r)

    def exited(self, drone: int, code: int) -> None:
        with self.shared.feeding():
            self.model.on_exit(drone, code, time.time())

    def poll(self, sim_start: float | None) -> bool:
        """Read the truth files' new records, at most every FEED_EVERY_S; True when it was
        time to (the runner then reads the companions' logs too)."""
        now = time.monotonic()
        if now < self._next:
            return False
        self._next = now + FEED_EVERY_S
        if self.truth_dir is None or sim_start is None:
            return True
        new: list[tuple[int, list[dict]]] = []
        for drone in self.model.drones:
            tail = self._tails.get(drone)
            if tail is None:
                tail = self._tails[drone] = JsonlTail(self.truth_dir / f"vehicle_{drone}.jsonl")
            got = tail.read_new()
            if got:
                new.append((drone, got))
        # in time order across drones, not drone by drone: the closest approach compares each fix
        # with the others' fixes of the same moment, and a batch may hold seconds of records
        merged = sorted(((r.get("t") if isinstance(r.get("t"), (int, float)) else 0.0, drone, k, r)
                         for drone, got in new for k, r in enumerate(got)), key=lambda x: (x[0], x[1], x[2]))
        if merged:
            with self.shared.feeding():
                for _, drone, _, r in merged:
                    self.model.on_truth(drone, r, sim_start)
        return True


__all__ = ["FEED_EVERY_S", "LiveFeed", "LivePage"]
