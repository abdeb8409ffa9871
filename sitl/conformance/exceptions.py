"""THE list of recorded answers the simulator is allowed not to match, each with its reason.

Keep it short and honest: an entry is for an answer that depends on timing or on the real
vehicle's physics in a way the scripts cannot pin down, or on a build detail the simulator
deliberately does not model. A difference the simulator should fix does not belong here: it
stays a mismatch until it is fixed.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Allowed:
    autopilot: str  # "px4", "ardupilot" or "*"
    script: str
    step: str
    reason: str

    def covers(self, autopilot: str, script: str, step: str) -> bool:
        return self.autopilot in ("*", autopilot) and self.script == script and self.step == step


EXCEPTIONS: tuple[Allowed, ...] = (
    Allowed("ardupilot", "mission_protocol", "mission: request item 0",
            "measurement noise: ArduCopter answers seq 0 with home as its EKF set it (x, y off by 1e-7 deg, z by "
            "centimetres from the --home it was started at); the simulator must answer home too, but not to the "
            "centimetre"),
    Allowed("*", "climbing", "state in climbing",
            "timing-dependent: the landed state a few metres up the climb (TAKEOFF or IN_AIR) depends on the "
            "instant of the sample and on the real vehicle's take-off detector"),
)


def allowed(autopilot: str, script: str, step: str) -> Allowed | None:
    """The exception covering this exchange, if any."""
    for entry in EXCEPTIONS:
        if entry.covers(autopilot, script, step):
            return entry
    return None
