"""What keeps the vehicle on the ground, in the operator's words (pure).

`AutopilotWords` keeps the autopilot's own STATUSTEXT lines (MAV_SEVERITY 0 emergency .. 7
debug) to explain what it refuses, e.g. ArduPilot's "PreArm: Need Position Estimate".
`PreflightWait` says what is still missing: logged on every change, said on stderr only after
`READINESS_QUIET_S` (a vehicle ready at once needs no word) and then on change or every
`report_s`; the bound (`preflight_timeout_s`) and what follows it stay with the core.
"""

from __future__ import annotations

import math
from collections import deque

from swarmot.companion.events import Record
from swarmot.log_kinds import LogKind

WARNING_SEVERITY = 4  # MAV_SEVERITY_WARNING: this and more severe texts explain refusals
READINESS_QUIET_S = 3.0  # a vehicle ready within this needs no word on stderr
TEXT_REPEAT_S = 30.0  # the same text is logged again only after this


class AutopilotWords:
    def __init__(self) -> None:
        self._texts: deque[tuple[float, int, str]] = deque(maxlen=32)  # (time, severity, text)
        self._logged: dict[str, float] = {}

    def heard(self, severity: int, text: str, now: float) -> bool:
        """Keep a (stripped, non-empty) text; True if it should be logged now."""
        self._texts.append((now, severity, text))
        if now - self._logged.get(text, -math.inf) < TEXT_REPEAT_S:
            return False
        self._logged[text] = now
        if len(self._logged) > 256:
            self._logged = {k: v for k, v in self._logged.items() if now - v < TEXT_REPEAT_S}
        return True

    def recent(self, since: float) -> list[str]:
        """The last three distinct warnings and errors since `since`."""
        words: list[str] = []
        for t, severity, text in self._texts:
            if t >= since and severity <= WARNING_SEVERITY and text not in words:
                words.append(text)
        return words[-3:]


class PreflightWait:
    def __init__(self, timeout_s: float, report_s: float) -> None:
        self.timeout_s = timeout_s
        self.report_s = report_s
        self.since: float | None = None  # when the wait for a ready vehicle began
        self.arm_refusal: str | None = None  # the last arming refusal, for the bound's reason
        # what was last logged, and what was last said (and when); None: nothing yet
        self._said: tuple[tuple[str, ...], tuple[tuple[str, ...], float] | None] | None = None

    def begin(self, now: float) -> None:
        if self.since is None:
            self.since = now

    def waited_s(self, now: float) -> float:
        return now - self.since if self.since is not None else 0.0

    def timed_out(self, now: float) -> bool:
        return self.since is not None and now - self.since > self.timeout_s

    def ready(self, now: float) -> Record | None:
        """The vehicle is ready: the record that ends a wait that was logged (None: none was)."""
        if self._said is None:
            return None
        spoke = self._said[1] is not None
        self._said = None
        waited = self.waited_s(now)
        return Record(LogKind.PREFLIGHT_READY, {"waited_s": round(waited, 1)},
                      say=f"vehicle ready after {waited:.0f} s" if spoke else "")

    def waiting(self, missing: list[str], words: list[str], autopilot: str, now: float) -> Record | None:
        """The record of what is still missing, if it changed or is due to be said again."""
        waited = self.waited_s(now)
        key = tuple(missing)
        logged, spoken = self._said or ((), None)
        speak = waited >= READINESS_QUIET_S and (
            spoken is None or spoken[0] != key or now - spoken[1] >= self.report_s)
        if key == logged and not speak:
            return None
        if speak:
            spoken = (key, now)
        self._said = (key, spoken)
        said = f"; {autopilot} says: {' | '.join(words)}" if words else ""
        say = (f"waiting for the vehicle ({waited:.0f} of {self.timeout_s:g} s): {', '.join(missing)}{said}"
               if speak else "")
        return Record(LogKind.PREFLIGHT_WAITING, {"missing": missing, "waited_s": round(waited, 1),
                                                  "autopilot_texts": words}, say=say)


__all__ = ["READINESS_QUIET_S", "WARNING_SEVERITY", "AutopilotWords", "PreflightWait"]
