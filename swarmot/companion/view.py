"""Is this drone's view of the swarm good enough to act on? (pure: the node's verdicts in,
a yes or no and what to log out).

Two gates before a choice or an arrival report:

- catching up: a companion restarted from its log decides nothing and reports no arrival until
  every active peer's latest heartbeat matches its view (or `catch_up_timeout_s` passes), so it
  never acts on a state that is missing what happened while it was down;
- staleness: a view the node knows to be stale (it lacks a live peer's facts, its radio queue
  runs late, it hears nobody) waits up to `stale_wait_s`: the fact it lacks may be a peer's
  claim on, or arrival at, the very waypoint in question.

Each gate keeps the one record that says how it ended (the last wins) until the core takes it.
"""

from __future__ import annotations

from collections.abc import Callable

from swarmot.companion.events import Record
from swarmot.log_kinds import LogKind


class ViewGate:
    def __init__(self, catch_up_timeout_s: float, stale_wait_s: float) -> None:
        self.catch_up_timeout_s = catch_up_timeout_s
        self.stale_wait_s = stale_wait_s
        self._catch_up_since: float | None = None
        self._stale_since: float | None = None
        self._caught_up_note: Record | None = None
        self._stale_note: Record | None = None

    def catch_up(self, now: float) -> None:
        """Restarted from a log: hear the swarm before acting."""
        self._catch_up_since = now

    def caught_up(self, now: float, confirmed: Callable[[float, float], bool]) -> bool:
        """Have all active peers confirmed our view since the restart (`confirmed(since, now)`:
        `SwarmNode.caught_up`), or has the wait timed out? True from then on."""
        since = self._catch_up_since
        if since is None:
            return True
        timed_out = now - since >= self.catch_up_timeout_s
        if timed_out or confirmed(since, now):
            self._catch_up_since = None
            self._caught_up_note = Record(LogKind.CAUGHT_UP, {"after_s": round(now - since, 2), "timed_out": timed_out})
            return True
        return False

    def fresh(self, now: float, stale_because: str | None, before: str) -> bool:
        """Act now? `stale_because` is the node's verdict (`SwarmNode.stale`; None: fresh);
        `before` says what waits (for the log)."""
        if stale_because is None:
            if self._stale_since is not None:
                self._stale_note = Record(LogKind.VIEW_FRESH, {"after_s": round(now - self._stale_since, 2),
                                                               "before": before})
                self._stale_since = None
            return True
        if self._stale_since is None:
            self._stale_since = now
            self._stale_note = Record(LogKind.VIEW_STALE, {"reason": stale_because, "before": before})
        if now - self._stale_since < self.stale_wait_s:
            return False
        self._stale_note = Record(LogKind.VIEW_STALE, {"reason": stale_because, "before": before,
                                                       "acting_anyway": True,
                                                       "after_s": round(now - self._stale_since, 2)})
        self._stale_since = None
        return True

    def take_notes(self) -> list[Record]:
        """The records of how the gates ended since the last call (catch-up first)."""
        notes = [n for n in (self._caught_up_note, self._stale_note) if n is not None]
        self._caught_up_note = self._stale_note = None
        return notes


__all__ = ["ViewGate"]
