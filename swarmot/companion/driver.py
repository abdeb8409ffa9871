"""The loop that drives a `CompanionCore`, written once for every shell (pure: the time comes in,
the effects go out).

A core only answers inputs with actions. Someone must feed it its periodic inputs (the latest
telemetry every `telemetry_period_s`, a tick every `tick_period_s`), give the allocator its
rounds, and carry the actions out in order, with one rule that makes a log worth having: what
this drone itself said or did (`OWN_RECORDS`) is made durable before the next datagram or
command leaves, so it is on disk before anyone can know of it. The companion process does
this on the event loop with its journal, socket and MAVSDK link (`process.py`); the in-memory
fleet on virtual time with lists and a simulated radio (`swarmot/virtual/fleet.py`). Both hand
a `CoreDriver` their `Effects` and call the same methods, so both run the same dispatch and
the same cadence (as python-can's `BusABC` owns the logic and each bus overrides only its I/O).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from swarmot.companion.core import CompanionCore
from swarmot.companion.events import Action, Broadcast, Command, CommandDone, Exit, Record, Telemetry, VehicleCommand
from swarmot.log_kinds import OWN_RECORDS


@dataclass(frozen=True)
class Cadence:
    """How often a core hears of its vehicle and of time, and how long one allocator call runs."""

    telemetry_period_s: float = 0.1  # the latest telemetry, if new, at most this often
    tick_period_s: float = 0.1  # heartbeats, timeouts, re-sends: the swarm's and the link's clocks
    think_rounds: int = 5  # allocator rounds per `think` call


class Effects(Protocol):
    """What a shell does with a core's actions (its I/O): the only part that differs."""

    def record(self, record: Record) -> None:
        """Write the log record (not necessarily durable yet)."""

    def make_durable(self) -> None:
        """What was recorded so far must survive a crash from now on (an fsync)."""

    def end_of_batch(self, durable: bool) -> None:
        """The actions of one input are carried out (`durable`: `make_durable` was the last step)."""

    def broadcast(self, datagram: bytes) -> None:
        """Send the datagram to the swarm."""

    def command(self, command: VehicleCommand) -> None:
        """Start the vehicle command; its result comes back through `CoreDriver.command_done`."""

    def exit(self, decided: Exit) -> None:
        """The core decided to end (called once: the first exit decided)."""


class CoreDriver:
    """Feeds one core and carries out its actions through `effects`."""

    def __init__(self, core: CompanionCore, effects: Effects, cadence: Cadence = Cadence(),
                 cpu_clock: Callable[[], float] | None = None) -> None:
        self.core = core
        self.effects = effects
        self.cadence = cadence
        self.exit: Exit | None = None  # the first exit the core decided
        # With `cpu_clock` (a fast wall clock, in a single-threaded shell), the time spent in
        # the core's own calls, not in carrying out their actions: what the fleet charges a core.
        self._cpu_clock = cpu_clock
        self.cpu_s = 0.0
        self._next_telemetry = -math.inf
        self._next_tick = -math.inf

    # --- the actions ------------------------------------------------------------------------

    def feed(self, actions: list[Action]) -> None:
        """Carry out actions in order; own records are made durable before anything leaves."""
        own = False
        for action in actions:
            if isinstance(action, Record):
                self.effects.record(action)
                own = own or action.kind in OWN_RECORDS
                continue
            if own:
                self.effects.make_durable()
                own = False
            if isinstance(action, Broadcast):
                self.effects.broadcast(action.datagram)
            elif isinstance(action, Command):
                self.effects.command(action.command)
            elif isinstance(action, Exit) and self.exit is None:
                self.exit = action
                self.effects.exit(action)
        if own:
            self.effects.make_durable()
        self.effects.end_of_batch(own)

    def _input(self, method: Callable[..., list[Action]], *args: object) -> None:
        if self._cpu_clock is None:
            actions = method(*args)
        else:
            start = self._cpu_clock()
            actions = method(*args)
            self.cpu_s += self._cpu_clock() - start
        self.feed(actions)

    # --- the inputs -------------------------------------------------------------------------

    def start(self, now: float) -> None:
        self._input(self.core.on_start, now)

    def autopilot(self, name: str, now: float) -> None:
        self._input(self.core.on_autopilot, name, now)

    def telemetry(self, telemetry: Telemetry, now: float) -> None:
        self._input(self.core.on_telemetry, telemetry, now)

    def tick(self, now: float) -> None:
        self._input(self.core.on_tick, now)

    def datagrams(self, batch: list[bytes], now: float) -> None:
        self._input(self.core.on_datagrams, batch, now)

    def reading(self, value: float, now: float) -> None:
        self._input(self.core.on_reading, value, now)

    def status_text(self, severity: int, text: str, now: float) -> None:
        self._input(self.core.on_status_text, severity, text, now)

    def command_done(self, done: CommandDone, now: float) -> None:
        self._input(self.core.on_command_done, done, now)

    def stop(self, now: float) -> None:
        self._input(self.core.stop, now)

    # --- the cadence ------------------------------------------------------------------------

    def poll(self, now: float, latest: Callable[[], Telemetry | None]) -> bool:
        """The periodic inputs due at `now`: the telemetry `latest()` returns (None: nothing new),
        then a tick. True if a tick was due (the shell's own periodic work goes with it)."""
        if now >= self._next_telemetry:
            self._next_telemetry = now + self.cadence.telemetry_period_s
            telemetry = latest()
            if telemetry is not None:
                self.telemetry(telemetry, now)
        if now < self._next_tick:
            return False
        self._next_tick = now + self.cadence.tick_period_s
        self.tick(now)
        return True

    @property
    def next_due(self) -> float:
        """When `poll` has something to do next."""
        return min(self._next_telemetry, self._next_tick)

    def think(self, now: float) -> bool:
        """One allocator call (`cadence.think_rounds` rounds); True once certified (or idle)."""
        if self._cpu_clock is None:
            return self.core.think(self.cadence.think_rounds, now)
        start = self._cpu_clock()
        done = self.core.think(self.cadence.think_rounds, now)
        self.cpu_s += self._cpu_clock() - start
        return done


__all__ = ["Cadence", "CoreDriver", "Effects"]
