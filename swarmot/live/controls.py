"""What the page's two buttons call: "return all" and "land" one drone.

The runner's operator module implements `Controls` (a signed swarm message every companion
obeys); the server only calls it and shows the text it returns. A build or a run without it
passes None, and the buttons answer `NOT_AVAILABLE` with an error status: never a fake success.
The server calls these from a worker thread (never its event loop), so an implementation may
block briefly (a send) but must be thread-safe with respect to the runner.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

NOT_AVAILABLE = "not available in this build"


class ControlRefused(Exception):
    """A command that could not be sent (the text says why; the page shows it as a failure)."""


@runtime_checkable
class Controls(Protocol):
    def return_all(self) -> str:
        """Every drone returns to launch and lands; returns what was done, for the page."""
        ...

    def land(self, drone: int) -> str:
        """Drone `drone` lands where it is; returns what was done, for the page."""
        ...


__all__ = ["NOT_AVAILABLE", "ControlRefused", "Controls"]
