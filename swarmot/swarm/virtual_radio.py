"""The in-memory twin of the UDP radio: companions in one process share a `VirtualAirspace`.

`await airspace.open(config, on_batch)` has the signature of `SwarmTransport.open` and returns a
radio with its interface (`send`, `close`, `stats`), so a companion's process runs unchanged on
it: every datagram sent reaches every radio opened on the same address and port (its sender's
own too, as a broadcast does), each copy independently subject to the airspace's `FaultConfig`
(loss, duplicates, delays) and to the sender's own `config.faults`, after a small jitter so
deliveries reorder. Datagrams due at the same moment reach a radio as one batch.

It needs an asyncio event loop (deliveries are timers on it) but opens no socket.
"""

from __future__ import annotations

import asyncio
import random
from collections import Counter
from collections.abc import Callable

from .faults import FaultConfig, plan_delivery
from .radio import OnBatch, TransportConfig


class VirtualAirspace:
    """One shared medium. `faults` apply to every copy on every link."""

    def __init__(self, faults: FaultConfig = FaultConfig(), *, jitter_s: float = 0.001,
                 rng: random.Random | None = None) -> None:
        self.faults = faults
        self.jitter_s = jitter_s
        self.rng = rng if rng is not None else random.Random(faults.seed)
        self._radios: list[VirtualRadio] = []
        self.stats: Counter[str] = Counter()

    async def open(self, config: TransportConfig, on_batch: OnBatch) -> VirtualRadio:
        radio = VirtualRadio(self, config, on_batch, asyncio.get_running_loop())
        self._radios.append(radio)
        return radio

    def _carry(self, sender: VirtualRadio, data: bytes) -> None:
        channel = (sender.config.address, sender.config.port)
        for radio in self._radios:
            if radio.closed or (radio.config.address, radio.config.port) != channel:
                continue
            for delay in plan_delivery(self.faults, self.rng):
                self.stats["copies"] += 1
                radio._arrive_later(data, delay + self.rng.uniform(0.0, self.jitter_s))

    def _forget(self, radio: VirtualRadio) -> None:
        if radio in self._radios:
            self._radios.remove(radio)


class VirtualRadio:
    """One companion's radio on a `VirtualAirspace` (same interface as `SwarmTransport`)."""

    def __init__(self, airspace: VirtualAirspace, config: TransportConfig, on_batch: OnBatch,
                 loop: asyncio.AbstractEventLoop) -> None:
        self.config = config
        self._airspace = airspace
        self._on_batch = on_batch
        self._loop = loop
        self._rng = config.faults.rng()
        self._inbox: list[bytes] = []
        self._timers: set[asyncio.TimerHandle] = set()
        self.closed = False
        self.stats: Counter[str] = Counter()

    def send(self, data: bytes) -> None:
        if self.closed:
            return
        delays = plan_delivery(self.config.faults, self._rng) if self.config.faults.active else [0.0]
        if not delays:
            self.stats["dropped"] += 1
        for delay in delays:
            self.stats["sent"] += 1
            self.stats["sent_bytes"] += len(data)
            if delay > 0:
                self._later(delay, self._airspace._carry, self, data)
            else:
                self._airspace._carry(self, data)

    def close(self) -> None:
        self.closed = True
        for timer in self._timers:
            timer.cancel()
        self._timers.clear()
        self._airspace._forget(self)

    def _arrive_later(self, data: bytes, delay: float) -> None:
        self._later(delay, self._arrive, data)

    def _later(self, delay: float, callback: Callable[..., object], *args: object) -> None:
        def fire() -> None:
            self._timers.discard(handle)
            callback(*args)

        handle = self._loop.call_later(delay, fire)
        self._timers.add(handle)

    def _arrive(self, data: bytes) -> None:
        if self.closed:
            return
        if not self._inbox:
            self._loop.call_soon(self._hand_over)
        self._inbox.append(data)

    def _hand_over(self) -> None:
        batch, self._inbox = self._inbox, []
        if batch and not self.closed:
            self.stats["received"] += len(batch)
            self.stats["batches"] += 1
            self._on_batch(batch)
