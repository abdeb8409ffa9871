"""Waypoints held back from this drone's choices for a while (pure).

When a peer's claim on X is superseded (it heads elsewhere, drops out, or this node declared it
silent) with no ARRIVED for X, either it visited X and that report was lost, or it gave X up;
the three integers cannot say which. X is held back for `grace_s` (a few heartbeats: long
enough for the ARRIVED's repeats and anti-entropy to arrive) before it counts as free. Under
loss this is what keeps a waypoint from being visited twice.
"""

from __future__ import annotations

from collections.abc import Callable


class HeldWaypoints:
    """The peers' current claims as this drone heard them, and what their changes hold back."""

    def __init__(self, grace_s: float) -> None:
        self.grace_s = grace_s
        self._claims: dict[int, int] = {}  # peer -> the waypoint it heads for
        self._until: dict[int, float] = {}  # waypoint -> until when it is held back

    def claim_of(self, drone: int) -> int | None:
        """The waypoint `drone` last said it heads for (None: none known)."""
        return self._claims.get(drone)

    def moved_on(self, drone: int, target: int | None, now: float, visited: Callable[[int], bool]) -> None:
        """`drone` now claims `target` (None: nothing); the waypoint it claimed before, unless
        known visited, is held back."""
        before = self._claims.pop(drone, None)
        if target is not None:
            self._claims[drone] = target
        if before is not None and before != target and not visited(before):
            self._until[before] = now + self.grace_s

    def at(self, now: float, visited: Callable[[int], bool]) -> frozenset[int]:
        """The waypoints held back at `now` (a visited one, or one whose grace ran out, is released)."""
        for waypoint in [w for w, until in self._until.items() if until <= now or visited(w)]:
            del self._until[waypoint]
        return frozenset(self._until)


__all__ = ["HeldWaypoints"]
