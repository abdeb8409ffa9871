"""The companion's process shell in-process: three `Companion`s in one event loop, each on a
`VirtualVehicle` (the simulator's PX4 physics) and all on one `VirtualAirspace` radio, fly the
bundled default mission to the end, every waypoint visited exactly once, also over a lossy radio.

The event loop's clock jumps ahead whenever every companion sleeps (`FastForwardLoop`), so the
flight's minutes of mission time take seconds; everything the companions compute runs at its
real cost, on the same clock. Nothing opens a socket or starts MAVSDK.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import random
import selectors
import time
from pathlib import Path

import pytest

from swarmot.audit import hover_visits, min_visit_s, repeated_waypoints
from swarmot.companion import log_schema
from swarmot.companion.phases import Phase, allowed
from swarmot.companion.process import Companion, CompanionOptions
from swarmot.companion.virtual_vehicle import VirtualVehicle
from swarmot.log_kinds import LogKind
from swarmot.mission import load_mission
from swarmot.runner.bundled import resolve_mission
from swarmot.runner.settings import flight_settings
from swarmot.swarm import NO_READING, FaultConfig
from swarmot.swarm.flight import new_flight_id
from swarmot.swarm.virtual_radio import VirtualAirspace
from swarmot.virtual import scenario_of, simulated_vehicle


class _Skipping(selectors.BaseSelector):
    """A selector that never waits for a timer: it polls, and if nothing is ready moves the
    loop's clock on to the next timer instead of sleeping until it."""

    def __init__(self, loop: FastForwardLoop) -> None:
        self._inner = selectors.DefaultSelector()
        self._loop = loop

    def register(self, fileobj, events, data=None):
        return self._inner.register(fileobj, events, data)

    def unregister(self, fileobj):
        return self._inner.unregister(fileobj)

    def modify(self, fileobj, events, data=None):
        return self._inner.modify(fileobj, events, data)

    def select(self, timeout=None):
        ready = self._inner.select(0)
        if ready or timeout == 0:
            return ready
        if timeout is None:  # no timer at all: only I/O can wake us
            return self._inner.select(None)
        self._loop.skipped_s += timeout
        return []

    def close(self):
        self._inner.close()

    def get_map(self):
        return self._inner.get_map()


class FastForwardLoop(asyncio.SelectorEventLoop):
    """`time()` is the monotonic clock plus every wait skipped."""

    def __init__(self) -> None:
        self.skipped_s = 0.0
        super().__init__(_Skipping(self))

    def time(self) -> float:
        return time.monotonic() + self.skipped_s


def test_both_vehicles_are_vehicles():
    from swarmot.companion.mavsdk_vehicle import MavsdkVehicle
    from swarmot.companion.vehicle import Vehicle

    mission = load_mission(resolve_mission(None))
    fs = flight_settings(mission, None, None, None)
    assert isinstance(MavsdkVehicle("udpin://127.0.0.1:9"), Vehicle)
    assert isinstance(VirtualVehicle(simulated_vehicle(mission, 1, fs), scenario_of(mission)), Vehicle)


def records(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


@pytest.mark.parametrize("radio", [FaultConfig(), FaultConfig(drop=0.3, dup=0.1, delay=0.2, delay_max=0.5)],
                         ids=["clean", "lossy"])
def test_three_in_process_companions_fly_the_default_mission(tmp_path, radio):
    mission = load_mission(resolve_mission(None))
    fs = flight_settings(mission, None, None, None)
    flight = new_flight_id()
    ids = sorted(d.id for d in mission.drones)
    airspace = VirtualAirspace(radio, rng=random.Random(1))
    vehicles = {i: VirtualVehicle(simulated_vehicle(mission, i, fs), scenario_of(mission)) for i in ids}
    companions = {i: Companion(CompanionOptions(
        drone=i, connect="virtual", mission=mission, swarm_address=mission.swarm.address,
        swarm_port=mission.swarm.port, key=mission.swarm.key or bytes(32), log_path=tmp_path / f"drone-{i}.jsonl",
        flight_id=flight, max_mission_s=1800.0), vehicle=vehicles[i], radio=airspace.open, signals=False)
        for i in ids}
    truth: dict[int, list[dict]] = {i: [] for i in ids}

    async def watch() -> None:  # ground truth, as the simulator's truth files record it
        loop = asyncio.get_running_loop()
        while True:
            for i, v in vehicles.items():
                px4 = v.vehicle
                truth[i].append({"t": loop.time(), "east": px4.east, "north": px4.north, "up": px4.up,
                                 "in_air": px4.in_air})
            await asyncio.sleep(0.2)

    async def fly() -> list[int]:
        watcher = asyncio.get_running_loop().create_task(watch())
        try:
            return await asyncio.gather(*(c.run() for c in companions.values()))
        finally:
            watcher.cancel()

    loop = FastForwardLoop()
    started = time.monotonic()
    try:
        codes = loop.run_until_complete(fly())
        skipped = loop.skipped_s
    finally:
        loop.close()
    wall = time.monotonic() - started
    logs = {i: records(tmp_path / f"drone-{i}.jsonl") for i in ids}
    assert codes == [0] * len(ids), {i: [r for r in logs[i] if r["kind"] in (LogKind.EXIT, LogKind.FATAL)] for i in ids}

    sent = {i: log_schema.arrivals(logs[i], i) for i in ids}
    assert sorted(a.waypoint for i in ids for a in sent[i]) == sorted(w.id for w in mission.waypoints)
    assert {i: sent[i][0].waypoint for i in ids} == {1: 1, 2: 2, 3: 3}  # the fixed first hops of §V-A
    assert {a.waypoint for i in ids for a in sent[i] if a.reading} == {5, 7, 8}
    positions = {w.id: (w.east, w.north) for w in mission.waypoints}
    stops = [(i, w) for i in ids for w, _, _ in hover_visits(
        truth[i], positions, radius_m=mission.acceptance_radius_m, min_s=min_visit_s(mission.dwell_s))]
    assert sorted(w for _, w in stops) == sorted(positions) and repeated_waypoints(stops) == {}

    for i in ids:
        kinds = {r["kind"] for r in logs[i]}
        assert kinds <= set(LogKind), kinds - set(LogKind)  # every kind written has its one definition
        assert {LogKind.VEHICLE_CONNECTED, LogKind.FINAL_STATE, LogKind.EXIT} <= kinds
        assert LogKind.COMMAND_REFUSED not in kinds
        phases = [Phase.PREFLIGHT] + [Phase(r["phase"]) for r in logs[i] if r["kind"] == LogKind.STATE]
        assert all(allowed(a, b) for a, b in itertools.pairwise(phases)), phases
        assert phases[-1] is Phase.DONE
        final = [r for r in logs[i] if r["kind"] == LogKind.FINAL_STATE][-1]  # plain JSON, no wire sentinel
        assert all(raw is None or (isinstance(raw, int) and raw != NO_READING)
                   for by in final["arrivals"].values() for raw in by.values()), final["arrivals"]
        assert all(isinstance(m, dict) and m["status"] == "dropped" for m in final["members"].values())
    assert skipped > 60.0 > wall, (skipped, wall)  # minutes of mission time in seconds (~2 s idle here)
