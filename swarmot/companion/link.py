"""The vehicle link's watchdog (pure: the times telemetry arrived in, verdicts out).

Telemetry that stops for `timeout_s` means the link is lost (logged; commands sent meanwhile are
retried uncounted); for `dropout_s` while flying, that the drone must leave the swarm so its
peers take over its reserved waypoint. Both verdicts are given once; telemetry again restores
the link (a drone that left stays out).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class LinkWatch:
    timeout_s: float  # CoreSettings.link_timeout_s
    dropout_s: float  # CoreSettings.link_dropout_s
    heard_at: float = -math.inf  # when telemetry last arrived
    lost: bool = False
    dropped: bool = False  # the drone left the swarm for it (once per flight)

    def heard(self, now: float) -> bool:
        """Telemetry arrived; True if that ends a loss."""
        self.heard_at = now
        restored, self.lost = self.lost, False
        return restored

    def silent_s(self, now: float) -> float:
        return now - self.heard_at

    def newly_lost(self, now: float) -> bool:
        """True once, when telemetry has been silent for `timeout_s` (never before the first)."""
        if self.lost or self.heard_at == -math.inf or self.silent_s(now) <= self.timeout_s:
            return False
        self.lost = True
        return True

    def newly_dropped(self, now: float) -> bool:
        """True once, when a lost link has been silent for `dropout_s` (the caller: while flying)."""
        if not self.lost or self.dropped or self.silent_s(now) <= self.dropout_s:
            return False
        self.dropped = True
        return True


__all__ = ["LinkWatch"]
