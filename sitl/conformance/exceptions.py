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
    Allowed("ardupilot", "returning", "state in returning",
            "timing-dependent: ArduCopter flies each leg as a jerk-limited S-curve (AC_WPNav, WPNAV_JERK 1 m/s^3), "
            "so the 20 m reposition back over home is still under way when RTL starts 5 s later and, 2 s in, RTL is "
            "still in RETURN_HOME or LOITER_AT_HOME (IN_AIR; ModeRTL::is_landing is SubMode::LAND only); the "
            "simulator's trapezoidal motion is home sooner and already lands (LANDING). The rule itself (LANDING "
            "only in the LAND stage) is the simulator's too"),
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
