"""The companion process: one per drone. Moves bytes and MAVSDK calls for the pure core.

Everything that decides lives in `core.py`; this shell only owns the clocks, the sockets, the
MAVSDK link, the log file and the signals. The allocator runs in small bursts between events
while it is not certified and not at all once it is, so an idle companion sleeps.

The vehicle and the radio are protocols (`vehicle.Vehicle`, `swarm.radio.Radio`), so the same
shell also runs in-process on their in-memory twins (`virtual_vehicle.VirtualVehicle`,
`swarm.virtual_radio.VirtualAirspace`).
"""

from __future__ import annotations

import asyncio
import resource
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from swarmot.companion.autopilots import title as autopilot_title
from swarmot.companion.build import build_core, flight_signatures
from swarmot.companion.core import CompanionCore
from swarmot.companion.driver import Cadence, CoreDriver
from swarmot.companion.events import Exit, Record, Telemetry, VehicleCommand
from swarmot.companion.journal import FlightIdentity, Journal, recover
from swarmot.companion.log_schema import final_state_fields
from swarmot.companion.mavsdk_vehicle import MavsdkVehicle
from swarmot.companion.vehicle import Vehicle, VehicleUnreachable
from swarmot.exit_codes import LINGERING, ExitCode
from swarmot.log_kinds import LogKind
from swarmot.mission import Mission
from swarmot.swarm import FaultConfig, NodeConfig, SequenceSource, SwarmNode
from swarmot.swarm.flight import flight_key, flight_started_ms, format_flight_id
from swarmot.swarm.node import FIELD_CLOCK_SKEW_S
from swarmot.swarm.radio import Radio, RadioOpener
from swarmot.swarm.transport import SwarmTransport, TransportConfig

LINGER_S = 3.0
PEER_SEQUENCE_PERIOD_S = 2.0
# Each own report goes out 1 + 3 times, a heartbeat apart: at 30 % loss a peer misses all
# copies with probability 0.3**4 < 1 %, and anti-entropy catches those.
REPORT_REPEATS = 3
# Sequence numbers carry the send time: a packet made further than this from our own clock is
# refused (captures from earlier flights, an insider's far-future sequence). Drones' clocks
# must agree to this (GPS time or NTP on the companion; the preflight log names a peer whose
# packets arrive refused as "future" or "stale").
MAX_CLOCK_SKEW_S = FIELD_CLOCK_SKEW_S
# While the allocator is not certified it gets at most THINK_SLICE_S of every
# THINK_SLICE_S + THINK_PAUSE_S: 50 companions on two cores cannot each spin a core.
THINK_SLICE_S = 0.01
JOURNAL_SYNC_PERIOD_S = 1.0
THINK_PAUSE_S = 0.03


@dataclass(frozen=True)
class CompanionOptions:
    drone: int
    connect: str
    mission: Mission
    swarm_address: str
    swarm_port: int
    key: bytes  # the mission key; packets are signed with the flight's key derived from it
    log_path: Path
    flight_id: bytes  # 16 bytes, the same on every drone of this flight (`swarm/flight.py`)
    strategy: str = "ot"
    speed_m_s: float | None = None
    faults: FaultConfig = FaultConfig()
    connect_timeout_s: float = 30.0
    max_mission_s: float | None = None
    bind: str = "0.0.0.0"
    interface: str | None = None
    preflight_timeout_s: float | None = None  # None: the core's default
    tlog_path: Path | None = None  # record the vehicle's telemetry here (.tlog)
    separation: bool = True  # False: no layers, slots or shared positions (to measure their cost)
    sim_speed_up: float = 1.0  # our simulator flies this many times faster than life (swarmot run --speed-up)
    stray_waypoint: tuple[int, float, float] | None = None  # rehearsal: (waypoint, east, north) of a corrupt copy
    drone_key: bytes | None = None  # missions with [signatures]: this drone's raw Ed25519 private key


def _resolve(waiter: asyncio.Future) -> None:
    if not waiter.done():
        waiter.set_result(None)


def _cpu_seconds() -> float:
    """User + system CPU of this process, MAVSDK's native threads included."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


class Companion:
    """The running process: call `run()`; returns the exit code.

    By default it flies a MAVSDK vehicle (`opts.connect`) over the UDP radio; give it another
    `vehicle` (e.g. `virtual_vehicle.VirtualVehicle`) and `radio` opener (e.g.
    `VirtualAirspace().open`) and it runs in-process, several in one event loop (then without
    `signals`: one process has one set of handlers).
    """

    def __init__(self, opts: CompanionOptions, *, vehicle: Vehicle | None = None, radio: RadioOpener | None = None,
                 signals: bool = True) -> None:
        self.opts = opts
        mission = opts.mission
        identity = FlightIdentity(mission.id, mission.source_sha256, format_flight_id(opts.flight_id))
        recovered = recover(opts.log_path, identity)
        if recovered.moved_to is not None:
            whose = recovered.moved_identity.describe() if recovered.moved_identity else "no flight identity"
            print(f"swarmot companion {opts.drone}: {opts.log_path} is the log of another flight ({whose}); "
                  f"moved it to {recovered.moved_to} and started a new log", file=sys.stderr)
        self.journal = Journal(opts.log_path)
        self.journal.write(LogKind.BOOT, {
            "drone": opts.drone, "strategy": opts.strategy, "mission": mission.name, **identity.fields(),
            "recovered_records": recovered.records, "recovered_reports": len(recovered.reports),
            "torn_lines": recovered.torn_lines, "bad_lines": recovered.bad_lines,
            **({"previous_log": str(recovered.moved_to)} if recovered.moved_to is not None else {})})
        node = SwarmNode(
            opts.drone, mission=mission.id, key=flight_key(opts.key, opts.flight_id, mission_id=mission.id),
            sequence=SequenceSource(boot_ms=int(time.time() * 1000), floor=recovered.last_sequence),
            config=NodeConfig(heartbeat_interval=mission.swarm.heartbeat_s,
                              silence_timeout=mission.swarm.silence_timeout_s,
                              report_repeats=REPORT_REPEATS, max_clock_skew_s=MAX_CLOCK_SKEW_S),
            reports=recovered.reports,
            peer_sequences=recovered.peer_sequences,
            members=[d.id for d in mission.drones],
            waypoints=[w.id for w in mission.waypoints],
            wall_offset_s=time.time() - time.monotonic(),  # the event loop's clock is monotonic
            flight_start_ms=flight_started_ms(opts.flight_id),  # versions bounded by time since (swarm/versions.py)
            signatures=flight_signatures(mission, opts.drone, opts.flight_id, opts.drone_key),
        )
        self.core: CompanionCore = build_core(mission, opts.drone, node, strategy=opts.strategy,
                                              speed_m_s=opts.speed_m_s, preflight_timeout_s=opts.preflight_timeout_s,
                                              separation=opts.separation, sim_speed_up=opts.sim_speed_up)
        if opts.stray_waypoint is not None:  # rehearsal: a corrupt copy, after every check (`Planner.misplace`)
            waypoint, east, north = opts.stray_waypoint
            self.core.planner.misplace(waypoint, (east, north))
            self.journal.write(LogKind.REHEARSAL, {"stray_waypoint": waypoint, "east": east, "north": north})
        self.driver = CoreDriver(self.core, _ProcessEffects(self), Cadence())
        self.vehicle: Vehicle = (vehicle if vehicle is not None
                                 else MavsdkVehicle(opts.connect, tlog_path=opts.tlog_path))
        self._open_radio: RadioOpener = radio if radio is not None else SwarmTransport.open
        self._signals = signals
        self.transport: Radio | None = None
        self._exit: Exit | None = None
        self._waiter: asyncio.Future | None = None
        self._woken = False
        self._command_task: asyncio.Task | None = None
        self._stopping = False
        self._next_seq_record = 0.0
        self._journaled_seqs: dict[int, int] = {}
        self._telemetry_stamp: float | None = None
        self._background: set[asyncio.Task[None]] = set()  # tasks nobody awaits: kept alive until done

    async def run(self) -> int:
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM) if self._signals else ():
            loop.add_signal_handler(sig, self._on_signal, sig)
        try:
            try:
                await self.vehicle.connect(self.opts.connect_timeout_s)
            except VehicleUnreachable as exc:
                self.journal.write(LogKind.FATAL, {"error": str(exc)})
                print(f"swarmot companion {self.opts.drone}: error: {exc}", file=sys.stderr)
                return ExitCode.NO_AUTOPILOT
            self.journal.write(LogKind.VEHICLE_CONNECTED, {"url": self.opts.connect, **self.vehicle.setup})
            self.driver.autopilot(autopilot_title(self.vehicle.autopilot), loop.time())
            cfg = TransportConfig(address=self.opts.swarm_address, port=self.opts.swarm_port,
                                  bind=self.opts.bind, interface=self.opts.interface, faults=self.opts.faults)
            self.transport = await self._open_radio(cfg, self._on_batch)
            self.driver.start(loop.time())
            return await self._main_loop()
        finally:
            await self._shutdown()

    async def _main_loop(self) -> int:
        loop = asyncio.get_running_loop()
        sensor_task = loop.create_task(self._pump_sensor())
        texts_task = loop.create_task(self._pump_status_texts())
        started = next_sync = loop.time()
        try:
            while self._exit is None:
                now = loop.time()
                if self.driver.poll(now, self._new_telemetry):
                    self._journal_peer_sequences(now)
                    if now >= next_sync:
                        self.journal.sync()  # bounds what a power loss could take: one second
                        next_sync = now + JOURNAL_SYNC_PERIOD_S
                    max_s = self.opts.max_mission_s
                    if max_s is not None and now - started > max_s and not self._stopping:
                        self.journal.write(LogKind.TIMEOUT, {"after_s": max_s})
                        self._begin_stop("mission time limit")
                        self._exit_later(ExitCode.TIME_LIMIT, "mission time limit reached", 10.0)
                if not self._think(loop):
                    await asyncio.sleep(THINK_PAUSE_S)  # the allocator's share is spent: let others run
                    continue
                await self._sleep_until(loop, self.driver.next_due)
            await self._linger()
            if self._exit.code == ExitCode.OPERATOR:  # obeyed, not an error
                print(f"swarmot companion {self.opts.drone}: {self._exit.reason}", file=sys.stderr)
            elif self._exit.code not in (ExitCode.OK, ExitCode.INTERRUPTED):
                print(f"swarmot companion {self.opts.drone}: error: {self._exit.reason}", file=sys.stderr)
            return self._exit.code
        finally:
            sensor_task.cancel()
            texts_task.cancel()
            await asyncio.gather(sensor_task, texts_task, return_exceptions=True)

    async def _sleep_until(self, loop: asyncio.AbstractEventLoop, deadline: float) -> None:
        """Until `deadline`, or until `_wake_up` (new work for the allocator, an exit).

        One future and one timer per sleep: `asyncio.wait_for` makes a task per call, and at
        50 drones the loop sleeps and wakes a hundred times a second.
        """
        if self._woken:
            self._woken = False
            return
        waiter = self._waiter = loop.create_future()
        handle = loop.call_at(deadline, _resolve, waiter)
        try:
            await waiter
        finally:
            handle.cancel()
            self._waiter = None
            self._woken = False

    def _wake_up(self) -> None:
        self._woken = True
        if self._waiter is not None:
            _resolve(self._waiter)

    def _think(self, loop: asyncio.AbstractEventLoop) -> bool:
        """Allocator rounds for at most THINK_SLICE_S; True once certified (or nothing to do)."""
        end = loop.time() + THINK_SLICE_S
        while not self.driver.think(loop.time()):
            if loop.time() >= end:
                return False
        return True

    async def _linger(self) -> None:
        """Keep gossiping briefly so peers receive our last reports before we go quiet."""
        loop = asyncio.get_running_loop()
        told = self._exit is not None and self._exit.code in LINGERING
        end = loop.time() + (LINGER_S if told else 0.5)
        while loop.time() < end:
            self.driver.tick(loop.time())
            await asyncio.sleep(self.driver.cadence.tick_period_s)
        state = self.core.node.state
        self.journal.write(LogKind.FINAL_STATE, {
            **final_state_fields(state),
            "rejections": dict(self.core.node.rejections),
            "allocator_iterations": self.core.planner.iterations,
            "cpu_s": round(_cpu_seconds(), 3),
            "transport": dict(self.transport.stats) if self.transport is not None else {},
            "node_stats": dict(self.core.node.stats),
        })
        assert self._exit is not None  # `_linger` runs once an exit is decided
        self.journal.write(LogKind.EXIT, {"code": self._exit.code, "reason": self._exit.reason})

    def _journal_peer_sequences(self, now: float) -> None:
        if now < self._next_seq_record:
            return
        self._next_seq_record = now + PEER_SEQUENCE_PERIOD_S
        seqs = self.core.node.peer_sequences()
        if seqs != self._journaled_seqs:
            self._journaled_seqs = seqs
            self.journal.write(LogKind.PEER_SEQUENCES, {"seqs": {str(s): q for s, q in seqs.items()}})

    def _new_telemetry(self) -> Telemetry | None:
        """The vehicle's latest telemetry if it is newer than what the core has (else None)."""
        snap = self.vehicle.snapshot()
        if snap is None or snap[1] == self._telemetry_stamp:
            return None
        self._telemetry_stamp = snap[1]
        return snap[0]

    async def _execute(self, command: VehicleCommand) -> None:
        done = await self.vehicle.execute(command)
        self.driver.command_done(done, asyncio.get_running_loop().time())

    def _on_batch(self, batch: list[bytes]) -> None:
        self.driver.datagrams(batch, asyncio.get_running_loop().time())

    async def _pump_status_texts(self) -> None:
        while True:
            try:
                async for severity, text in self.vehicle.status_texts():
                    self.driver.status_text(severity, text, asyncio.get_running_loop().time())
            except asyncio.CancelledError:
                raise
            except Exception:  # noqa: BLE001 - resubscribe whatever MAVSDK throws
                await asyncio.sleep(0.5)

    async def _pump_sensor(self) -> None:
        name = self.opts.mission.world.sensor.name
        while True:
            try:
                async for value in self.vehicle.sensor(name):
                    self.driver.reading(value, asyncio.get_running_loop().time())
            except asyncio.CancelledError:
                raise
            except Exception:  # noqa: BLE001 - resubscribe whatever MAVSDK throws
                await asyncio.sleep(0.5)

    # --- stopping ------------------------------------------------------------------------------

    def _on_signal(self, sig: signal.Signals) -> None:
        self.journal.write(LogKind.SIGNAL, {"signal": sig.name})
        if self._stopping:
            self._exit = self._exit or Exit(ExitCode.INTERRUPTED, f"second {sig.name}")
            self._wake_up()
            return
        self._begin_stop(sig.name)
        self._exit_later(ExitCode.INTERRUPTED, f"stopped by {sig.name}", 8.0)

    def _begin_stop(self, why: str) -> None:
        """Tell the drone to come home and land; the swarm hears that we left."""
        self._stopping = True
        self.driver.stop(asyncio.get_running_loop().time())
        self.journal.write(LogKind.STOPPING, {"why": why})

    def _exit_later(self, code: int, reason: str, after_s: float) -> None:
        loop = asyncio.get_running_loop()

        def fire() -> None:
            if self._exit is None:
                self._exit = Exit(code, reason)
                self._wake_up()

        loop.call_later(after_s, fire)
        # Exit sooner once the RTL command has been accepted.
        async def when_commanded() -> None:
            while self._exit is None:
                if not self.core.busy:
                    fire()
                    return
                await asyncio.sleep(0.1)

        self._background.add(task := loop.create_task(when_commanded()))
        task.add_done_callback(self._background.discard)

    async def _shutdown(self) -> None:
        if self.transport is not None:
            self.transport.close()
        if self._command_task is not None and not self._command_task.done():
            self._command_task.cancel()
        try:
            await asyncio.wait_for(self.vehicle.close(), 3.0)
        except (TimeoutError, Exception):  # noqa: BLE001 - closing must not raise
            pass
        self.journal.close()


class _ProcessEffects:
    """The process's I/O for the driver (`driver.Effects`): the journal, stderr, the radio,
    MAVSDK commands as tasks, and waking the main loop.

    Log records are written as they come. What this drone itself said or did is fsynced before
    anything leaves the process (the driver asks for it); everything else (reports heard from
    peers, which peers would re-send, and bookkeeping) is only handed to the OS, which a SIGKILL
    cannot lose, and fsynced at most once a second by the main loop. An fsync costs
    milliseconds here, and one per received report stalled the whole event loop of a 50-drone
    swarm's companions.
    """

    def __init__(self, companion: Companion) -> None:
        self.companion = companion

    def record(self, record: Record) -> None:
        c = self.companion
        c.journal.write(record.kind, record.fields, sync=False)
        if record.say:
            print(f"swarmot companion {c.opts.drone}: {record.say}", file=sys.stderr, flush=True)

    def make_durable(self) -> None:
        self.companion.journal.sync()

    def end_of_batch(self, durable: bool) -> None:
        c = self.companion
        if not durable:
            c.journal.flush()
        if c._exit is not None or c.core.wants_to_think(asyncio.get_running_loop().time()):
            c._wake_up()  # otherwise the main loop's next tick is soon enough

    def broadcast(self, datagram: bytes) -> None:
        if self.companion.transport is not None:
            self.companion.transport.send(datagram)

    def command(self, command: VehicleCommand) -> None:
        c = self.companion
        c._command_task = asyncio.get_running_loop().create_task(c._execute(command))

    def exit(self, decided: Exit) -> None:
        if self.companion._exit is None:
            self.companion._exit = decided
