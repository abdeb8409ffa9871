"""A whole swarm in one process and in virtual time: the in-memory twin of `swarmot run`.

Every drone is its real decision core (`CompanionCore`, with its `SwarmNode` and `Planner`,
built by `swarmot.companion.build` exactly as a companion process builds it) flying the
simulator's own physics (`sitl.px4.vehicle.Px4Vehicle`, the model behind `swarmot-sitl`), and the
radio is the in-memory `LossyBus` with the same `FaultConfig` the UDP transport uses. Nothing
here opens a socket or reads a clock, so a run is deterministic for its seed and runs as fast
as the CPU allows: 100 drones fly a survey in a few minutes of CPU.

What it can do that the real processes cannot do on demand:

- **stalls**: a companion gets no CPU for a while (no telemetry, no ticks, no datagrams: they
  queue and are handed over as one backlog afterwards), while its autopilot keeps flying. That is
  what an overloaded host does to a companion, and what turns into a stale view;
- **partitions**: a drone's radio is cut both ways for a while;
- radio loss, duplicates and delays of several seconds on every link;
- **injections**: datagrams an insider puts on the radio at a given time (a forged ARRIVED
  signed with the fleet's `KEY`), heard by every drone.

A waypoint counts as visited only when the reporting drone's own true track flew it
(`swarmot.audit.flown`, as the runner judges a run): the reports are what every core logged,
sent or received, so a forged arrival the swarm believed is `reported_not_flown`, and the run is
not complete.

It measures what the scale benchmark reports: datagrams and bytes each drone sent, CPU spent in
each core, report latency (from the cores' own log records, with `swarmot.audit`), waypoints
visited more than once (from ARRIVED reports and from ground-truth hovers) and mission time.
"""

from __future__ import annotations

import heapq
import itertools
import random
import time
from dataclasses import dataclass, field
from typing import Any

from sitl.config import VehicleConfig
from sitl.geo import GeoPoint as SimPoint
from sitl.geo import LocalFrame as SimFrame
from sitl.px4.vehicle import Px4Vehicle as Vehicle  # sitl/vehicle.py moved with the personalities
from sitl.scenario import Scenario, SensorSpec, Source
from swarmot.audit import (
    SeparationVerdict,
    deliveries,
    hover_visits,
    min_visit_s,
    repeated_waypoints,
    separation_verdict,
    summarize,
)
from swarmot.audit.fence import FenceVerdict, fence_verdict
from swarmot.audit.flown import Claim, Unflown, flown_verdict
from swarmot.companion.build import build_core
from swarmot.companion.core import CompanionCore
from swarmot.companion.driver import Cadence, CoreDriver
from swarmot.companion.events import Exit, Record, VehicleCommand
from swarmot.companion.log_schema import arrivals_from_logs, reported_arrivals
from swarmot.companion.sim_commands import execute_on, telemetry_of
from swarmot.mission import Mission
from swarmot.runner.settings import FlightSettings, flight_settings
from swarmot.swarm import FaultConfig, Kind, NodeConfig, SequenceSource, SwarmNode, plan_delivery
from swarmot.swarm.signatures import Ed25519PrivateKey, Signatures, private_key_from_bytes, public_bytes

KEY = bytes(range(32))


@dataclass(frozen=True)
class Window:
    """`drone` is affected from `start_s` for `duration_s` (virtual seconds)."""

    drone: int
    start_s: float
    duration_s: float

    def covers(self, drone: int, t: float) -> bool:
        return drone == self.drone and self.start_s <= t < self.start_s + self.duration_s


@dataclass(frozen=True)
class Injection:
    """A datagram put on the radio at `t_s` (virtual seconds), heard by every drone: an insider's."""

    t_s: float
    data: bytes


@dataclass(frozen=True)
class FleetOptions:
    radio: FaultConfig = FaultConfig()
    jitter_s: float = 0.002  # every delivery is late by up to this much, so order varies
    step_s: float = 0.05  # physics and decision step
    cadence: Cadence = Cadence()  # telemetry, ticks and allocator rounds, as the process runs them
    think_calls: int = 4  # think() calls per step while not certified
    command_delay_s: float = 0.05  # an autopilot's COMMAND_ACK round trip
    stalls: tuple[Window, ...] = ()
    partitions: tuple[Window, ...] = ()
    max_time_s: float = 3600.0
    speed_up: float | None = None
    battery_model: str = "physics"  # or "px4-sih": PX4 SITL's battery simulator
    report_repeats: int = 3
    keep_separation: bool = True  # False: one altitude, no positions shared (what separation costs)
    truth_period_s: float = 0.2  # ground truth sampling (step_s: every physics step)
    injections: tuple[Injection, ...] = ()
    seed: int = 0
    # Per-drone signatures even if the mission has no [signatures] (what they cost); a mission
    # that has them always flies signed. Keys are made per fleet, as `swarmot run` makes them per flight.
    signatures: bool = False


@dataclass
class DroneTrack:
    """One drone's share of the run: its log records, ground truth and costs."""

    records: list[dict[str, Any]] = field(default_factory=list)
    truth: list[dict[str, Any]] = field(default_factory=list)
    sent_datagrams: int = 0
    sent_bytes: int = 0
    sent_positions: int = 0  # of the datagrams, POSITION reports (separation, ~2 Hz in the air)
    cpu_s: float = 0.0
    exit: Exit | None = None
    exit_t: float | None = None


@dataclass
class FleetResult:
    mission: str
    drones: int
    waypoints: int
    duration_s: float
    tracks: dict[int, DroneTrack]
    visited: set[int]
    repeated_by_reports: dict[int, list[int]]
    repeated_by_truth: dict[int, list[int]]
    latency: dict[str, Any]
    timed_out: bool
    separation: SeparationVerdict  # from the ground truth: closest approach, highest drone, both rules
    fence: FenceVerdict  # from the ground truth: every breach of the mission's fence
    reported_not_flown: tuple[Unflown, ...] = ()  # ARRIVED the swarm believed that no track backs

    @property
    def complete(self) -> bool:
        """Every waypoint visited once (and flown: no report without its track), every core
        exited cleanly, and no two drones closer than the mission's separation or higher than
        its ceiling."""
        return (not self.timed_out and len(self.visited) == self.waypoints and not self.reported_not_flown
                and not self.repeated_by_reports
                and not self.repeated_by_truth and all(t.exit is not None and t.exit.code == 0
                                                       for t in self.tracks.values())
                and self.separation.ok and self.fence.ok)

    def per_drone_rate(self, attr: str) -> float:
        total = sum(getattr(t, attr) for t in self.tracks.values())
        return total / max(len(self.tracks), 1) / max(self.duration_s, 1e-9)

    def summary(self) -> dict[str, Any]:
        return {
            "drones": self.drones, "waypoints": self.waypoints, "visited": len(self.visited),
            "complete": self.complete, "timed_out": self.timed_out,
            "mission_time_s": round(self.duration_s, 1),
            "datagrams_per_drone_s": round(self.per_drone_rate("sent_datagrams"), 2),
            "positions_per_drone_s": round(self.per_drone_rate("sent_positions"), 2),
            "bytes_per_drone_s": round(self.per_drone_rate("sent_bytes"), 1),
            "cpu_per_companion": round(self.per_drone_rate("cpu_s"), 4),
            "latency": self.latency,
            "reported_not_flown": [{"drone": u.claim.drone, "waypoint": u.claim.waypoint, "t_s": u.claim.t,
                                    "why": u.why, "closest_m": u.closest_m} for u in self.reported_not_flown],
            "visited_twice_reports": {str(w): ds for w, ds in self.repeated_by_reports.items()},
            "visited_twice_truth": {str(w): ds for w, ds in self.repeated_by_truth.items()},
            "closest_approach_m": None if (c := self.separation.closest) is None else round(c.distance_m, 2),
            "highest_m": None if (h := self.separation.highest) is None else round(h.up, 2),
            "separation": self.separation.as_dict(),
            "fence_breaches": self.fence.count,
            "fence": self.fence.to_dict(),
        }


def simulated_vehicle(mission: Mission, drone_id: int, fs: FlightSettings, battery_model: str = "physics") -> Vehicle:
    """`drone_id`'s simulated PX4 on its launch slot, flying `fs`'s speeds (as `swarmot run`'s
    simulator does)."""
    east, north = mission.slot(drone_id)
    home = mission.frame.home  # in the simulator's own frame type (`sitl` imports nothing of swarmot)
    frame = SimFrame(SimPoint(home.lat, home.lon, home.alt))
    return Vehicle(drone_id, frame, VehicleConfig(
        cruise_speed=fs.cruise_m_s, climb_rate=fs.climb_m_s, descent_rate=fs.descent_m_s,
        land_speed=fs.land_m_s, accel=fs.accel_m_s2, rtl_return_alt=mission.altitude_m,
        disarm_after_land_s=1.0 if fs.factor > 1 else 2.0,
        battery_start_pct=mission.drone(drone_id).start_percent, battery_model=battery_model),
        start_east=east, start_north=north)


def scenario_of(mission: Mission) -> Scenario:
    """The mission's simulated world: its payload sensor and chemical sources."""
    return Scenario(
        SensorSpec(mission.world.sensor.name, mission.world.sensor.rate_hz, mission.world.sensor.model),
        tuple(Source(s.east, s.north, s.radius_m, s.strength) for s in mission.world.sources))


class _Drone:
    """One drone: its core and the driver that feeds it, its vehicle, and the commands and
    datagrams in flight to it. It is the driver's `Effects`: the fleet's I/O is lists and queues.

    The fleet is single-threaded, so wall time spent in a core is that core's CPU time: the
    driver charges each core's calls with `perf_counter` (~50 ns; `process_time` is a system
    call here, ~40 µs), not the carrying out of their actions.
    """

    def __init__(self, fleet: VirtualFleet, core: CompanionCore, vehicle: Vehicle) -> None:
        self.fleet = fleet
        self.core = core
        self.driver = CoreDriver(core, self, fleet.options.cadence, cpu_clock=time.perf_counter)
        self.vehicle = vehicle
        self.track = DroneTrack()
        self.backlog: list[bytes] = []  # datagrams that arrived while the companion was stalled
        self.command_due: tuple[float, VehicleCommand] | None = None
        self.next_reading = 0.0

    # -- `driver.Effects` --------------------------------------------------------------------

    def record(self, record: Record) -> None:
        self.track.records.append({"t": round(self.fleet.now, 4), "kind": record.kind, **record.fields})

    def make_durable(self) -> None:
        pass  # the records are in memory: nothing to lose

    def end_of_batch(self, durable: bool) -> None:
        pass

    def broadcast(self, datagram: bytes) -> None:
        self.fleet.broadcast(self.core.drone, datagram, self.fleet.now)

    def command(self, command: VehicleCommand) -> None:
        self.command_due = (self.fleet.now + self.fleet.options.command_delay_s, command)

    def exit(self, decided: Exit) -> None:
        self.track.exit, self.track.exit_t = decided, self.fleet.now


FLIGHT_ID = bytes(16)  # one flight per fleet: what signatures are bound to


def _fleet_keys(ids: list[int], rng: random.Random) -> dict[int, Ed25519PrivateKey]:
    """One private key per drone, from the fleet's seed (a run is reproducible)."""
    return {d: private_key_from_bytes(rng.randbytes(32)) for d in ids}


class VirtualFleet:
    """Fly `mission` with every drone in this process. `run()` returns a `FleetResult`."""

    def __init__(self, mission: Mission, *, strategy: str = "ot", options: FleetOptions = FleetOptions()) -> None:
        self.mission = mission
        self.options = options
        self.settings: FlightSettings = flight_settings(mission, None, options.speed_up, None)
        self.rng = random.Random(options.seed)
        self.scenario = scenario_of(mission)
        node_config = NodeConfig(heartbeat_interval=mission.swarm.heartbeat_s,
                                 silence_timeout=mission.swarm.silence_timeout_s,
                                 report_repeats=options.report_repeats)
        self.ids = sorted(d.id for d in mission.drones)
        self.drones: dict[int, _Drone] = {}
        fs = self.settings
        private = _fleet_keys(self.ids, self.rng) if options.signatures or mission.signatures is not None else None
        public = {d: public_bytes(k) for d, k in private.items()} if private is not None else {}
        for drone_id in self.ids:
            signer = (Signatures.for_flight(mission.id, FLIGHT_ID, public, private[drone_id])
                      if private is not None else None)
            node = SwarmNode(drone_id, mission=mission.id, key=KEY, config=node_config,
                             sequence=SequenceSource(boot_ms=0),  # virtual clock: sequences carry virtual ms
                             signatures=signer)
            core = build_core(mission, drone_id, node, strategy=strategy, speed_m_s=fs.cruise_m_s,
                              separation=options.keep_separation)
            vehicle = simulated_vehicle(mission, drone_id, fs, self.options.battery_model)
            self.drones[drone_id] = _Drone(self, core, vehicle)
        self.now = 0.0  # the virtual clock
        self._queue: list[tuple[float, int, int, bytes]] = []  # (due, order, receiver, data)
        self._order = itertools.count()
        for injection in options.injections:
            for receiver in self.ids:
                heapq.heappush(self._queue, (injection.t_s, next(self._order), receiver, injection.data))

    # -- the radio ---------------------------------------------------------------------------

    def _cut(self, drone: int, t: float) -> bool:
        return any(w.covers(drone, t) for w in self.options.partitions)

    def _stalled(self, drone: int, t: float) -> bool:
        return any(w.covers(drone, t) for w in self.options.stalls)

    def broadcast(self, sender: int, data: bytes, now: float) -> None:
        track = self.drones[sender].track
        track.sent_datagrams += 1
        track.sent_bytes += len(data)
        if len(data) > 3 and data[3] == Kind.POSITION:
            track.sent_positions += 1
        if self._cut(sender, now):
            return
        for receiver in self.ids:
            if receiver == sender:
                continue
            for delay in plan_delivery(self.options.radio, self.rng):
                due = now + delay + self.rng.uniform(0.0, self.options.jitter_s)
                heapq.heappush(self._queue, (due, next(self._order), receiver, data))

    # -- the run -----------------------------------------------------------------------------

    def run(self) -> FleetResult:
        opts = self.options
        now = self.now = 0.0
        next_truth = 0.0
        for d in self.drones.values():
            d.driver.start(now)
        timed_out = True
        while now < opts.max_time_s:
            now = self.now = round(now + opts.step_s, 6)
            for d in self.drones.values():
                d.vehicle.step(opts.step_s)
            if now >= next_truth - 1e-9:
                next_truth = now + opts.truth_period_s
                for d in self.drones.values():
                    v = d.vehicle
                    d.track.truth.append({"t": now, "east": v.east, "north": v.north, "up": v.up,
                                          "in_air": v.in_air, "armed": v.armed,
                                          "battery_pct": round(v.battery.percent, 2)})
            while self._queue and self._queue[0][0] <= now:
                _, _, receiver, data = heapq.heappop(self._queue)
                if self._cut(receiver, now):
                    continue
                self.drones[receiver].backlog.append(data)
            for drone_id, d in self.drones.items():
                if d.track.exit is not None or self._stalled(drone_id, now):
                    continue
                self._advance(d, now)
            if all(d.track.exit is not None for d in self.drones.values()) \
                    and all(not d.vehicle.in_air for d in self.drones.values()):
                timed_out = False
                break
        return self._result(now, timed_out)

    def _advance(self, d: _Drone, now: float) -> None:
        """One step of one companion: what arrived for it, then the driver's cadence."""
        backlog, d.backlog = d.backlog, []
        if backlog:
            d.driver.datagrams(backlog, now)
        if d.command_due is not None and d.command_due[0] <= now:
            _, command = d.command_due
            d.command_due = None
            d.driver.command_done(execute_on(d.vehicle, command), now)
        rate = self.scenario.sensor.rate_hz
        if rate > 0 and now >= d.next_reading and d.vehicle.in_air:
            d.next_reading = now + 1.0 / rate
            d.driver.reading(self.scenario.sample(d.vehicle.east, d.vehicle.north), now)
        d.driver.poll(now, lambda: telemetry_of(d.vehicle))
        for _ in range(self.options.think_calls):
            if d.driver.think(now):
                break

    def _result(self, now: float, timed_out: bool) -> FleetResult:
        m = self.mission
        for d in self.drones.values():
            d.track.cpu_s = d.driver.cpu_s
        logs = {i: d.track.records for i, d in self.drones.items()}
        arrivals = arrivals_from_logs(logs)
        positions = {w.id: (w.east, w.north) for w in m.waypoints}
        hovers = []
        for drone_id, d in self.drones.items():
            for w, _, _ in hover_visits(d.track.truth, positions, radius_m=m.acceptance_radius_m,
                                        min_s=min_visit_s(self.settings.dwell_s)):
                hovers.append((drone_id, w))
        takeoff = min((r["t"] for d in self.drones.values() for r in d.track.truth if r["in_air"]), default=0.0)
        landed = max((r["t"] for d in self.drones.values() for r in d.track.truth if r["in_air"]), default=now)
        latency = summarize(deliveries(logs)).as_dict()
        separation = separation_verdict({i: d.track.truth for i, d in self.drones.items()},
                                        m.min_separation_m, m.max_altitude_m)
        fence = fence_verdict({i: d.track.truth for i, d in self.drones.items()}, m.geofence)
        claims = [Claim(d, w, t) for (d, w), t in sorted(reported_arrivals(logs).items())]
        evidence = flown_verdict(claims, {i: d.track.truth for i, d in self.drones.items()}, positions,
                                 radius_m=m.acceptance_radius_m)
        return FleetResult(
            mission=m.name, drones=len(self.ids), waypoints=len(m.waypoints),
            duration_s=max(landed - takeoff, 0.0) if not timed_out else now,
            tracks={i: d.track for i, d in self.drones.items()},
            visited={c.waypoint for c in evidence.flown},
            repeated_by_reports=repeated_waypoints((d, w) for d, w, _ in arrivals),
            repeated_by_truth=repeated_waypoints(hovers),
            latency=latency, timed_out=timed_out, separation=separation, fence=fence,
            reported_not_flown=evidence.unflown)


def fly(mission: Mission, **options: Any) -> FleetResult:
    """Shorthand: `fly(mission, radio=FaultConfig(drop=0.3), seed=2)`."""
    strategy = options.pop("strategy", "ot")
    return VirtualFleet(mission, strategy=strategy, options=FleetOptions(**options)).run()


__all__ = ["DroneTrack", "FleetOptions", "FleetResult", "Injection", "VirtualFleet", "Window", "fly", "scenario_of",
           "simulated_vehicle"]
