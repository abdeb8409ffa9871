"""One vehicle command at a time, and what its failures count (pure).

A command is pending until its result comes back; a failed one waits `retry_s` before anything
else is sent, and is sent again if the phase still wants it. Failures are counted per command
(its class name), refusals and unanswered attempts apart: an answer "no" is final sooner than
silence, which a busy link or autopilot explains. A success clears the count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from swarmot.companion.events import CommandDone, VehicleCommand


@dataclass
class CommandRetries:
    retry_s: float  # CoreSettings.command_retry_s
    pending: VehicleCommand | None = None  # sent, its result not back yet
    retry: VehicleCommand | None = None  # failed, to be sent again once due
    retry_at: float = -math.inf  # nothing is sent before this (after a failure)
    last_sent_at: float = -math.inf
    _failures: dict[str, tuple[int, int]] = field(default_factory=dict)  # consecutive (refused, unanswered)
    _failing_since: dict[str, float] = field(default_factory=dict)  # when its first failed attempt was sent

    def sent(self, command: VehicleCommand, now: float) -> None:
        self.pending = command
        self.retry = None  # a newer command supersedes a failed one
        self.last_sent_at = now

    def answered(self, done: CommandDone, now: float) -> bool:
        """Take the result of the pending command; False if `done` answers another one."""
        if self.pending is None or self.pending != done.command:
            return False
        self.pending = None
        if done.ok:
            self._failures.pop(type(done.command).__name__, None)
            self.retry_at = -math.inf  # what follows a success needs no back-off
        else:
            self.retry_at = now + self.retry_s
        return True

    def blocked(self, now: float) -> bool:
        """A command is in flight, or the back-off after a failure still runs."""
        return self.pending is not None or now < self.retry_at

    def take_retry(self) -> VehicleCommand | None:
        retry, self.retry = self.retry, None
        return retry

    def count_failure(self, command: VehicleCommand, refused: bool) -> tuple[int, int, float]:
        """Count one more failed attempt: (refusals, unanswered attempts, when the first of this
        run of failures was sent)."""
        name = type(command).__name__
        refusals, unanswered = self._failures.get(name, (0, 0))
        refusals, unanswered = (refusals + 1, unanswered) if refused else (refusals, unanswered + 1)
        self._failures[name] = (refusals, unanswered)
        if refusals + unanswered == 1:
            self._failing_since[name] = self.last_sent_at
        return refusals, unanswered, self._failing_since.get(name, self.last_sent_at)


__all__ = ["CommandRetries"]
