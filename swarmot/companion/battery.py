"""The battery as the core sees it in flight: how fast it drains (pure: samples in, a rate out).

The core's battery rules (drop out at the threshold, or when the next hop and the way home
would end below it at this rate) live in `core.py`; this is only the estimate they use.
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
    samples: deque = field(default_factory=deque)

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
