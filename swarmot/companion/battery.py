"""The battery as the core sees it: how fast it drains in flight, and when repeated low-battery
dropouts mean this battery cannot fly the mission (pure: samples and dropouts in, verdicts out).

The core's battery rules (drop out at the threshold, or when the next hop and the way home
would end below it at this rate; rejoin after a swap) live in `core.py`; these are the estimate
and the memory they use.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field


@dataclass
class BatteryDrain:
    """Drain rate observed in flight after take-off, in percent per second.

    A least-squares slope over the last `window_s` of samples, and only once they span
    `min_span_s`: a climb (or PX4 SIH's linear drain in its first seconds) alone says little
    about a cruise, and integer percentages need time to show a slope. Landing ends the
    flight's estimate; a battery cannot be swapped in the air.
    """

    window_s: float  # CoreSettings.drain_window_s
    min_span_s: float  # CoreSettings.drain_min_span_s
    samples: deque[tuple[float, float]] = field(default_factory=deque)

    def note(self, now: float, percent: float, flying: bool) -> None:
        if not flying:
            self.samples.clear()
            return
        self.samples.append((now, percent))
        while self.samples and now - self.samples[0][0] > self.window_s:
            self.samples.popleft()

    def rate(self) -> float | None:
        s = self.samples
        if len(s) < 2 or s[-1][0] - s[0][0] < self.min_span_s:
            return None
        n = len(s)
        mt = sum(t for t, _ in s) / n
        mp = sum(p for _, p in s) / n
        var = sum((t - mt) ** 2 for t, _ in s)
        slope = sum((t - mt) * (p - mp) for t, p in s) / var
        return max(-slope, 0.0)


@dataclass
class BatteryDropouts:
    """Low-battery dropouts within `window_s`: at `limit` of them the drone stays landed.

    PX4's simulated battery resets to full on every disarm, which would otherwise look like a
    swap forever (drop out, land, "fresh" battery, rejoin, drop out ...).
    """

    window_s: float  # CoreSettings.battery_dropout_window_s
    limit: int  # CoreSettings.battery_dropout_limit
    times: list[float] = field(default_factory=list)
    grounded: str | None = None  # why this drone stays landed
    swap_noted: bool = False  # the swap after the last dropout was logged

    def note(self, now: float, battery: float | None, rate: float | None) -> str | None:
        """One more low-battery dropout; the reason to stay landed if this one grounds the drone."""
        self.times = [t for t in self.times if now - t <= self.window_s] + [now]
        if len(self.times) < self.limit or self.grounded is not None:
            return None
        span = now - self.times[0]
        drain = f", draining {rate:.2f} %/s in flight" if rate else ""
        level = f" at {battery:.0f} %" if battery is not None else ""
        self.grounded = (f"left the swarm for low battery {len(self.times)} times in {span:.0f} s "
                         f"(last{level}{drain}): the battery cannot fly this mission, or its reading resets on "
                         "the ground (PX4 SITL: SIM_BAT_DRAIN); staying landed")
        return self.grounded

    @property
    def span_s(self) -> float:
        return self.times[-1] - self.times[0] if self.times else 0.0


__all__ = ["BatteryDrain", "BatteryDropouts"]
