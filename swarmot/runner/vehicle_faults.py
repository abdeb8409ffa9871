"""Faults to rehearse on one host, without root: what to break, on which drone, and when.

Specs (repeat `--fault` for several), times in seconds after the companions start:

    battery:2:15@40     vehicle 2's battery drops to 15 % at t = 40 s
    swap:2              once vehicle 2 has landed and disarmed after a battery fault, swap it
    link:1:5@30         vehicle 1's MAVLink link is cut for 5 s at t = 30 s
    kill:3@25           companion 3 is SIGKILLed at t = 25 s and restarted from its log
    return@60           the operator's RETURN_ALL at t = 60 s (signed, on the swarm channel: `operator.py`)
    land:2@45           the operator's LAND for drone 2 at t = 45 s
    stray:2             companion 2's copy of its first waypoint lies 30 m outside the fence (a corrupt
                        import or a bug after the mission check): its guard must refuse the goto

Radio faults apply to every companion's swarm transport: `--swarm-faults drop=0.3,dup=0.1,
delay=0.05:0.2` (the companion's own `--faults` option). The simulator side goes through its
control socket (`sitl.control`), exactly as the root-only network drill does per host.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from swarmot.mission.model import Mission

KINDS = ("battery", "swap", "link", "kill", "stray", "return", "land")
OPERATOR_KINDS = ("return", "land")  # sent by the runner's operator (`operator.py`), not the simulator
STRAY_BEYOND_M = 30.0  # how far outside the fence a stray copy of a waypoint lies
_SPEC = re.compile(r"^(?P<kind>[a-z]+)(?::(?P<drone>\d+))?(?::(?P<value>[0-9.]+))?(?:@(?P<at>[0-9.]+))?$")


@dataclass(frozen=True)
class Fault:
    kind: str
    drone: int
    value: float | None = None  # battery percent, link seconds
    at_s: float | None = None  # None for swap: as soon as the drone is on the ground

    def describe(self) -> str:
        if self.kind == "battery":
            return f"UAV {self.drone} battery to {self.value:g} %"
        if self.kind == "link":
            return f"UAV {self.drone} MAVLink link cut for {self.value:g} s"
        if self.kind == "kill":
            return f"companion {self.drone} SIGKILLed and restarted"
        if self.kind == "return":
            return "the operator's RETURN_ALL"
        if self.kind == "land":
            return f"the operator's LAND for UAV {self.drone}"
        if self.kind == "stray":
            return f"companion {self.drone}'s copy of its first waypoint {STRAY_BEYOND_M:g} m outside the fence"
        return f"UAV {self.drone} battery swapped"

    def control_request(self) -> tuple[str, dict[str, Any]] | None:
        """The simulator control socket's action and arguments that inject this fault
        (`sitl.control`); None for `kill`, which the runner does to the companion itself."""
        if self.kind == "battery":
            return "battery", {"percent": float(self.value or 0.0)}
        if self.kind == "link":
            return "link_cut", {"seconds": float(self.value or 0.0)}
        if self.kind == "swap":
            return "battery_swap", {}
        return None


def parse_fault(text: str, drones: set[int] | None = None) -> Fault:
    """One `--fault` spec; ValueError with what is wrong and an example of what is right."""
    m = _SPEC.match(text.strip())
    if m is None or m["kind"] not in KINDS:
        raise ValueError(f"--fault {text!r}: expected battery:DRONE:PERCENT@T, swap:DRONE, "
                         "link:DRONE:SECONDS@T, kill:DRONE@T, stray:DRONE, return@T or land:DRONE@T")
    kind = m["kind"]
    if kind == "return":
        if m["drone"] or m["value"] or not m["at"]:
            raise ValueError(f"--fault {text!r}: return takes only a time (every drone), e.g. return@60")
        return Fault(kind, 0, None, float(m["at"]))
    if m["drone"] is None:
        raise ValueError(f"--fault {text!r}: {kind} needs a drone, e.g. {kind}:2" + ("@40" if kind != "stray" else ""))
    drone = int(m["drone"])
    value = float(m["value"]) if m["value"] else None
    at = float(m["at"]) if m["at"] else None
    if drones is not None and drone not in drones:
        raise ValueError(f"--fault {text!r}: drone {drone} is not in the mission "
                         f"({', '.join(map(str, sorted(drones)))})")
    if kind == "battery" and (value is None or not 0 <= value <= 100 or at is None):
        raise ValueError(f"--fault {text!r}: battery needs a percent 0..100 and a time, e.g. battery:2:15@40")
    if kind == "link" and (value is None or not 0 < value <= 120 or at is None):
        raise ValueError(f"--fault {text!r}: link needs seconds (0..120] and a time, e.g. link:1:5@30")
    if kind == "land" and (value is not None or at is None):
        raise ValueError(f"--fault {text!r}: land takes only a time, e.g. land:2@45")
    if kind == "kill" and (value is not None or at is None):
        raise ValueError(f"--fault {text!r}: kill takes only a time, e.g. kill:3@25")
    if kind == "stray" and (value is not None or at is not None):
        raise ValueError(f"--fault {text!r}: stray takes no value or time (the companion starts with it)")
    if kind == "swap" and (value is not None or at is not None):
        raise ValueError(f"--fault {text!r}: swap takes no value or time (it waits for the landing)")
    return Fault(kind, drone, value, at)


class FaultSchedule:
    """Which faults are due; pure, the flight loop does the doing."""

    def __init__(self, faults: tuple[Fault, ...]) -> None:
        timed = ((f.at_s, f) for f in faults if f.at_s is not None)
        self._timed = sorted(timed, key=lambda t: (t[0], t[1].drone))
        self._swaps = {f.drone for f in faults if f.kind == "swap"}
        self._battery_failed: set[int] = set()

    def due(self, elapsed_s: float) -> list[Fault]:
        out = [f for at_s, f in self._timed if at_s <= elapsed_s]
        self._timed = [(at_s, f) for at_s, f in self._timed if at_s > elapsed_s]
        self._battery_failed |= {f.drone for f in out if f.kind == "battery"}
        return out

    def swap_due(self, drone: int, landed_and_disarmed: bool) -> bool:
        """A swap is due once, for a drone whose battery was failed and that is now on the ground."""
        if drone in self._swaps and drone in self._battery_failed and landed_and_disarmed:
            self._swaps.discard(drone)
            return True
        return False

    @property
    def swaps_pending(self) -> set[int]:
        return set(self._swaps)


def stray_point(mission: Mission, drone: int) -> tuple[int, float, float]:
    """`stray:DRONE`'s waypoint (DRONE's first hop, §V-A: the k-th drone's is waypoint k) and a
    point `STRAY_BEYOND_M` outside the fence on the line from home through it."""
    rank = sorted(d.id for d in mission.drones).index(drone)
    waypoint = mission.waypoints[rank]
    fence = mission.geofence
    length = math.hypot(waypoint.east, waypoint.north) or 1.0
    ue, un = (waypoint.east / length, waypoint.north / length) if length > 1.0 else (0.0, 1.0)
    d = length
    while fence.outside_m(ue * d, un * d) < STRAY_BEYOND_M and d < 20_000.0:
        d += 1.0
    return waypoint.id, round(ue * d, 2), round(un * d, 2)

