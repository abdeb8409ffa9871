"""`swarmot monitor`'s shell: the live page beside a real swarm, passive.

It binds the swarm port the way the runner's listener does (`swarm.transport.open_socket`:
SO_REUSEPORT, so it shares the port with a companion or a runner on the same machine) and only
receives: every datagram goes to the page's model, whose observer (`SwarmObserver.for_flight`)
admits it with the companions' own checks (`swarm/admission.py`) and counts what it refuses.
Positions come from the swarm's POSITION packets and, if `--vehicle` endpoints are given, from
the autopilots' own telemetry (`vehicles.VehicleFeed`: pymavlink, read-only). The page is
`server.LiveServer` without operator controls: a monitor commands nothing.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from swarmot.live.model import LiveModel
from swarmot.live.shared import SharedModel
from swarmot.live.vehicles import TYPES, VehicleFeed, pymavlink_address
from swarmot.mission.model import Mission
from swarmot.runner.observer import SwarmObserver
from swarmot.swarm.radio import TransportConfig
from swarmot.swarm.transport import open_socket

MAX_DATAGRAMS = 4096  # read per poll before the MAVLink links get their turn
MAX_MESSAGES = 4096


@dataclass
class MonitorStats:
    datagrams: int = 0
    mavlink_messages: int = 0
    positions: dict[int, int] = field(default_factory=dict)  # drone -> MAVLink positions fed


class Monitor:
    """The swarm socket and the MAVLink links, polled into one shared model."""

    def __init__(self, mission: Mission, key: bytes, flight_id: bytes, swarm: TransportConfig,
                 vehicles: Sequence[str] = (), *, clock: Callable[[], float] = time.time) -> None:
        ids = [d.id for d in mission.drones]
        observer = SwarmObserver.for_flight(key, flight_id, mission.id, members=ids,
                                            waypoints=[w.id for w in mission.waypoints])
        self.model = LiveModel(mission, observer, strategy=mission.strategy)
        self.shared = SharedModel(self.model)
        self.clock = clock
        self.stats = MonitorStats()
        self.feed = VehicleFeed(mission.frame, ids)
        self.sock: socket.socket | None = open_socket(swarm)
        self.links: list[Any] = []
        try:
            for url in vehicles:
                self.links.append(_connect(url))
        except BaseException:
            self.close()
            raise

    def poll(self) -> int:
        """Read what has arrived (swarm datagrams, MAVLink messages); returns how many."""
        now = self.clock()
        datagrams: list[bytes] = []
        while self.sock is not None and len(datagrams) < MAX_DATAGRAMS:
            try:
                data, _ = self.sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                break
            datagrams.append(data)
        positions = []
        messages = 0
        for link in self.links:
            while messages < MAX_MESSAGES:
                try:
                    msg = link.recv_match(type=list(TYPES), blocking=False)
                except (OSError, ValueError):  # a torn frame, a serial hiccup: the link goes on
                    break
                if msg is None:
                    break
                messages += 1
                position = self.feed.on_message(msg, now)
                if position is not None:
                    positions.append(position)
        with self.shared.feeding() as model:
            for data in datagrams:
                model.on_datagram(data, now)
            for p in positions:
                model.on_position(p.drone, p.t, p.east, p.north, p.up, in_air=p.in_air, battery_pct=p.battery_pct,
                                  mode=p.mode)
                self.stats.positions[p.drone] = self.stats.positions.get(p.drone, 0) + 1
        self.stats.datagrams += len(datagrams)
        self.stats.mavlink_messages += messages
        return len(datagrams) + messages

    def run(self, until: Callable[[], bool], period_s: float = 0.05) -> None:
        """Poll until `until()` is true (the CLI: a duration or Ctrl-C)."""
        while not until():
            if not self.poll():
                time.sleep(period_s)

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None
        for link in self.links:
            try:
                link.close()
            except OSError:
                pass
        self.links = []


def _connect(url: str) -> Any:
    """A read-only pymavlink connection for a `--vehicle` URL (ValueError: a bad URL)."""
    from pymavlink import mavutil

    address, baud = pymavlink_address(url)
    try:
        if baud is not None:
            return mavutil.mavlink_connection(address, baud=baud, autoreconnect=True)
        return mavutil.mavlink_connection(address, autoreconnect=True)
    except OSError as exc:
        raise OSError(exc.errno, f"--vehicle {url}: {exc.strerror or exc}") from None


__all__ = ["Monitor", "MonitorStats"]
