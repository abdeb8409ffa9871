"""Many vehicles in one asyncio loop: the process shell around endpoints and the model.

From Python (tests, benchmarks, the mission runner)::

    from sitl.fleet import Fleet, FleetConfig
    cfg = FleetConfig(vehicles=3, base_port=24540, control_port=24600)
    async with Fleet(cfg) as fleet:      # vehicle i sends to 127.0.0.1:base_port + i
        await fleet.run_until(stop_event)  # or just keep the loop busy with your own work

Vehicle ``first_id + k`` has system id ``first_id + k`` and starts (and has its home) at
``starts[first_id + k]`` (east, north metres from ``home``: the scenario's ``[[vehicles]]``), or
else ``k * spacing`` metres east of ``home``. The simulator does not model collisions, so
vehicles on one spot fly through each other as real ones cannot: the default spacing 0 (all at
home) suits one vehicle, or tests of the MAVLink side only. Over UDP
(PX4's default) it binds an ephemeral port on ``bind_host``, sends to base_port + id and
replies to whoever talks to it; over TCP (ArduPilot's default) system id s listens on
``tcp_base_port + 10 (s - 1)``, SITL's ``-I`` instance numbering.

Ground stations (docs/ground-stations.md): over UDP, ``gcs_port`` gives every vehicle a second
link, as PX4 SITL's GCS link: bound to ``gcs_local_base + id`` (PX4: 18570 + instance), sending
to ``target_host:gcs_port`` (QGroundControl's 14550), its own channel (:class:`sitl.endpoint.Channel`).
One GCS port for all vehicles: QGC tells them apart by system id. Over TCP, ``tcp_serials`` 3
also serves SERIAL1 and SERIAL2 on ``+ 2`` and ``+ 3``, as ArduPilot SITL does.
"""

from __future__ import annotations

import asyncio
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from sitl.config import VehicleConfig
from sitl.control import ControlProtocol
from sitl.defaults import (
    DEFAULT_BASE_PORT,
    DEFAULT_GCS_LOCAL_BASE,
    DEFAULT_HOME,
    DEFAULT_TCP_BASE_PORT,
    TCP_PORT_STRIDE,
    TCP_SERIAL_OFFSETS,
)
from sitl.endpoint import VehicleEndpoint
from sitl.geo import GeoPoint, LocalFrame
from sitl.links import TcpServerLink, UdpLink
from sitl.multicopter import Multicopter
from sitl.personality import personality
from sitl.scenario import Scenario
from sitl.tlog import TlogWriter
from sitl.truth import TruthRecorder


class PortTaken(Exception):
    """A port the fleet must bind is held by someone else (one line for the user)."""


def _built(link: UdpLink) -> Callable[[], UdpLink]:
    """A protocol factory for asyncio that hands over a link already made."""
    return lambda: link


@dataclass
class FleetConfig:
    vehicles: int = 1
    first_id: int = 1
    home: GeoPoint = DEFAULT_HOME
    spacing: float = 0.0
    # system id -> (east, north) start; wins over `spacing`, ids the fleet does not host are ignored
    starts: dict[int, tuple[float, float]] = field(default_factory=dict)
    base_port: int = DEFAULT_BASE_PORT
    tcp_base_port: int = DEFAULT_TCP_BASE_PORT
    transport: str | None = None  # None: the personality's own (PX4 udp, ArduPilot tcp)
    target_host: str = "127.0.0.1"
    bind_host: str = "127.0.0.1"
    gcs_port: int | None = None  # UDP: every vehicle's GCS link sends here (QGroundControl: 14550)
    gcs_local_base: int | None = DEFAULT_GCS_LOCAL_BASE  # vehicle i's GCS link binds base + i (None: any port)
    tcp_serials: int = 1  # TCP: 1 serves SERIAL0 only, 3 also SERIAL1 (+2) and SERIAL2 (+3), as ArduPilot SITL
    control_port: int | None = None
    tick_hz: float = 50.0
    truth_dir: Path | None = None
    truth_rate_hz: float = 5.0
    tlog_dir: Path | None = None
    scenario: Scenario = field(default_factory=Scenario)
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)

    def _check_gcs_ports(self) -> None:
        """The GCS ports must not be anyone else's: a GCS on a companion's port would steal its
        telemetry, a vehicle bound on the GCS port would answer itself."""
        if not self.gcs_port or self.link_transport != "udp":
            return
        ids = range(self.first_id, self.first_id + self.vehicles)
        companion = {self.base_port + i: i for i in ids}
        if self.gcs_port in companion:
            raise ValueError(f"--gcs-port {self.gcs_port} is vehicle {companion[self.gcs_port]}'s companion port "
                             f"(--base-port {self.base_port} + id); pick another")
        if self.gcs_port == self.control_port:
            raise ValueError(f"--gcs-port {self.gcs_port} is also the --control-port")
        if self.gcs_local_base is None:
            return
        local = {self.gcs_local_base + i: i for i in ids}
        if not (1 <= min(local) and max(local) <= 65535):
            raise ValueError(f"--gcs-local-base {self.gcs_local_base} + system id must be a valid UDP port")
        for port, what in ((self.gcs_port, "--gcs-port"), (self.control_port, "--control-port"),
                           *((p, f"vehicle {i}'s companion port") for p, i in companion.items())):
            if port in local:
                raise ValueError(f"--gcs-local-base {self.gcs_local_base}: vehicle {local[port]}'s GCS link would "
                                 f"bind {port}, which is {what}; pick another base")

    def gcs_local_port(self, system_id: int) -> int:
        return 0 if self.gcs_local_base is None else self.gcs_local_base + system_id

    @property
    def link_transport(self) -> str:
        return self.transport or personality(self.vehicle.autopilot).transport

    def tcp_port(self, system_id: int) -> int:
        return self.tcp_base_port + TCP_PORT_STRIDE * (system_id - 1)

    def validate(self) -> None:
        self.vehicle.validate()
        if not 1 <= self.vehicles <= 250 or not 1 <= self.first_id <= 255 - self.vehicles:
            raise ValueError("vehicles and first id must keep system ids within 1..254")
        if self.transport not in (None, "udp", "tcp"):
            raise ValueError(f"transport must be udp or tcp, got {self.transport!r}")
        if self.link_transport == "udp":
            if not (1 <= self.base_port + self.first_id and self.base_port + self.first_id + self.vehicles <= 65535):
                raise ValueError("base port + system id must be a valid UDP port")
        else:
            last = self.first_id + self.vehicles - 1
            if not (1 <= self.tcp_port(self.first_id) and self.tcp_port(last) <= 65535):
                raise ValueError("TCP base port + 10 x (system id - 1) must be a valid TCP port")
            if self.gcs_port:
                raise ValueError("--gcs-port streams over UDP (PX4); over TCP point the GCS at SERIAL1 or "
                                 "SERIAL2 instead (--tcp-serials 3: TCP base + 2 and + 3)")
            if self.tcp_serials not in (1, 3):
                raise ValueError(f"--tcp-serials must be 1 or 3, got {self.tcp_serials}")
            if self.tcp_port(last) + TCP_SERIAL_OFFSETS[self.tcp_serials - 1] > 65535:
                raise ValueError("TCP base port + 10 x (system id - 1) + 3 must be a valid TCP port")
        self._check_gcs_ports()
        for sysid, start in self.starts.items():
            if not (isinstance(start, tuple) and len(start) == 2
                    and all(isinstance(x, (int, float)) and math.isfinite(x) for x in start)):
                raise ValueError(f"start of vehicle {sysid} must be (east, north) finite metres, got {start!r}")
        if not 1.0 <= self.tick_hz <= 1000.0:
            raise ValueError("tick rate must be within 1..1000 Hz")
        if not 0.1 <= self.truth_rate_hz <= 100.0:
            raise ValueError("truth rate must be within 0.1..100 Hz")


@dataclass
class TickStats:
    """Loop health: how late ticks fire compared with their schedule (seconds)."""

    ticks: int = 0
    late_sum: float = 0.0
    late_max: float = 0.0
    lates: list[float] = field(default_factory=list)

    def add(self, late: float) -> None:
        self.ticks += 1
        self.late_sum += late
        self.late_max = max(self.late_max, late)
        if len(self.lates) < 100_000:
            self.lates.append(late)


class Fleet:
    def __init__(self, config: FleetConfig) -> None:
        config.validate()
        self.config = config
        self.frame = LocalFrame(config.home)
        self._endpoints: dict[int, VehicleEndpoint] = {}
        self._truth: dict[int, TruthRecorder] = {}
        self._tlogs: list[TlogWriter] = []
        self._control_transport: asyncio.DatagramTransport | None = None
        self._task: asyncio.Task | None = None
        self.start_time = time.monotonic()
        self.start_unix = time.time()
        self.stats = TickStats()
        self._step_error_reported = False

    @property
    def vehicle_ids(self) -> list[int]:
        return list(self._endpoints)

    def endpoint(self, vehicle_id: int) -> VehicleEndpoint:
        return self._endpoints[vehicle_id]

    def vehicle(self, vehicle_id: int) -> Multicopter:
        return self._endpoints[vehicle_id].vehicle

    def local_port(self, vehicle_id: int) -> int | None:
        return self._endpoints[vehicle_id].local_port

    async def start(self) -> None:
        cfg = self.config
        loop = asyncio.get_running_loop()
        autopilot = personality(cfg.vehicle.autopilot)
        for k in range(cfg.vehicles):
            sysid = cfg.first_id + k
            east, north = cfg.starts.get(sysid, (k * cfg.spacing, 0.0))
            vehicle = autopilot.new_vehicle(sysid, self.frame, cfg.vehicle, east, north)
            tlog = None
            if cfg.tlog_dir is not None:
                tlog = TlogWriter(Path(cfg.tlog_dir) / f"vehicle_{sysid}.tlog")
                self._tlogs.append(tlog)
            endpoint = VehicleEndpoint(vehicle, autopilot, cfg.scenario, tlog)
            self._endpoints[sysid] = endpoint
            if cfg.link_transport == "udp":
                endpoint.booted = True  # no connection to wait for
                udp = UdpLink(endpoint, [(cfg.target_host, cfg.base_port + sysid)], endpoint.clock)
                await loop.create_datagram_endpoint(_built(udp), local_addr=(cfg.bind_host, 0))
                endpoint.add_link(udp)
                if cfg.gcs_port:
                    gcs = UdpLink(endpoint, [(cfg.target_host, cfg.gcs_port)], endpoint.clock)
                    port = cfg.gcs_local_port(sysid)
                    try:
                        await loop.create_datagram_endpoint(_built(gcs), local_addr=(cfg.bind_host, port))
                    except OSError as exc:
                        udp.close()
                        why = exc.strerror or exc
                        raise PortTaken(f"vehicle {sysid}'s GCS link cannot bind udp {cfg.bind_host}:{port} "
                                        f"(--gcs-local-base {cfg.gcs_local_base} + id): {why}") from None
                    endpoint.add_link(gcs, gcs=True)
            else:
                for k, offset in enumerate(TCP_SERIAL_OFFSETS[:cfg.tcp_serials]):
                    tcp = TcpServerLink(endpoint)
                    try:
                        await tcp.start(cfg.bind_host, cfg.tcp_port(sysid) + offset)
                    except OSError as exc:
                        if k == 0:
                            raise
                        raise PortTaken(f"vehicle {sysid}'s SERIAL{k} cannot listen on tcp {cfg.bind_host}:"
                                        f"{cfg.tcp_port(sysid) + offset}: {exc.strerror or exc}") from None
                    endpoint.add_link(tcp, gcs=k > 0)
            if cfg.truth_dir is not None:
                truth_path = Path(cfg.truth_dir) / f"vehicle_{sysid}.jsonl"
                self._truth[sysid] = TruthRecorder(truth_path, 1.0 / cfg.truth_rate_hz)
        if cfg.control_port is not None:
            self._control_transport, _ = await loop.create_datagram_endpoint(
                lambda: ControlProtocol(self), local_addr=("127.0.0.1", cfg.control_port)
            )
        self.start_time = time.monotonic()
        # The truth clock's zero in unix time, printed before "ready": a reader that stamped the
        # ready line itself was 6.8 s late on a loaded host (50 vehicles), and the audit of
        # reported visits, which compares report times with the tracks, read a real visit as not flown.
        self.start_unix = time.time()
        self._task = asyncio.create_task(self._run())

    async def _run(self) -> None:
        period = 1.0 / self.config.tick_hz
        last = time.monotonic()
        next_tick = last + period
        next_flush = last + 1.0
        while True:
            delay = next_tick - time.monotonic()
            if delay > 0:
                await asyncio.sleep(delay)
            now = time.monotonic()
            self.stats.add(max(0.0, now - next_tick))
            self.step(now - last, now)
            last = now
            if now >= next_flush:
                next_flush = now + 1.0
                for tlog in self._tlogs:
                    tlog.flush()
            next_tick += period
            if next_tick < now - 5 * period:  # far behind: drop ticks rather than burst
                next_tick = now + period

    def step(self, dt: float, now: float) -> None:
        """Advance every vehicle by dt (real seconds) and emit due telemetry and truth."""
        t = now - self.start_time
        for sysid, endpoint in self._endpoints.items():
            if not endpoint.booted:
                continue  # ArduPilot SITL: the firmware waits for its first client
            try:
                endpoint.vehicle.step(dt)
                endpoint.tick(now)
                recorder = self._truth.get(sysid)
                if recorder is not None:
                    recorder.maybe_record(endpoint.vehicle, t)
            except Exception as exc:  # a bug in one vehicle must not freeze the others
                if not self._step_error_reported:
                    self._step_error_reported = True
                    print(f"swarmot-sitl: vehicle {sysid} step failed: {exc!r}", file=sys.stderr, flush=True)

    async def run_until(self, stop: asyncio.Event) -> None:
        await stop.wait()

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except asyncio.CancelledError:
                pass
            self._task = None
        t = time.monotonic() - self.start_time
        for sysid, recorder in self._truth.items():
            recorder.maybe_record(self._endpoints[sysid].vehicle, t, force=True)
            recorder.close()
        for endpoint in self._endpoints.values():
            for link in endpoint.links:
                link.close()
        for tlog in self._tlogs:
            tlog.close()
        if self._control_transport is not None:
            self._control_transport.close()

    async def __aenter__(self) -> Fleet:
        await self.start()
        return self

    async def __aexit__(self, *exc) -> None:
        await self.stop()
