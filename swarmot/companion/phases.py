"""The companion's flight phases and the transitions between them, as a table (pure data).

Like h11's `_state.py`: the machine is data a reader (and a test) can check, while the
decisions of *when* a transition fires stay in `core.py`. Every phase change in the core goes
through one `Trigger`, and a trigger always leads to the same phase; `TRANSITIONS` also names
the phases it fires from, which the tests hold every flight to.

    preflight -> arming -> takeoff -> deciding -> flying -> dwelling -> deciding -> ...
        ... -> returning -> landed -> done        (landed -> preflight: rejoin)
"""

from __future__ import annotations

import enum
from collections.abc import Iterable
from dataclasses import dataclass


class Phase(enum.Enum):
    PREFLIGHT = "preflight"  # waiting for a ready vehicle (position, home, armable, battery)
    ARMING = "arming"
    TAKEOFF = "takeoff"
    DECIDING = "deciding"  # choosing the next waypoint (fixed first hop, then the allocator)
    FLYING = "flying"  # to the reserved waypoint
    DWELLING = "dwelling"  # hovering at it for the reading
    RETURNING = "returning"  # out of the swarm or finished: home and land
    LANDED = "landed"  # on the ground, disarmed; may rejoin
    DONE = "done"  # an Exit was decided


class Trigger(enum.Enum):
    READY = "the vehicle is ready"
    ARMED = "the vehicle armed"
    DISARMED = "the vehicle disarmed before taking off"
    AT_ALTITUDE = "the take-off reached cruise altitude"
    HEADING = "a waypoint was chosen and reserved"
    SETTLED = "settled inside the acceptance radius"
    REPORTED = "the arrival was reported"
    TARGET_LOST = "the target was claimed or visited by another drone"
    LEAVE = "leaving the swarm: finished, dropped out, stopped or unable to go on"
    ON_GROUND = "landed and disarmed"
    REJOIN = "back in the swarm (battery swapped, or waypoints released)"
    RESUMED_RETURNING = "restarted in the air, out of the swarm"
    RESUMED_FLYING = "restarted in the air, heading to a reserved waypoint"
    RESUMED_DECIDING = "restarted in the air, in the swarm"
    COMPLETE = "every waypoint visited"
    END = "an exit was decided (not ready, homed elsewhere, a refused landing, fatal)"


@dataclass(frozen=True)
class Transition:
    sources: frozenset[Phase]
    target: Phase
    logged: bool = True  # a "state" record; END is said by its Exit


class PhaseError(RuntimeError):
    """A trigger fired in a phase that is not among its sources: a bug in the core, raised
    (as h11 raises LocalProtocolError) rather than followed into a phase the table forbids."""


# Groups of phases the core decides by, named once.
AIRBORNE = frozenset({Phase.TAKEOFF, Phase.DECIDING, Phase.FLYING, Phase.DWELLING})  # in the swarm, in the air
BEFORE_CRUISE = frozenset({Phase.PREFLIGHT, Phase.ARMING, Phase.TAKEOFF})  # no drain estimate from these
CHOOSING = frozenset({Phase.DECIDING, Phase.DWELLING})  # the allocator's answer is needed now or soon
ON_A_TARGET = frozenset({Phase.FLYING, Phase.DWELLING})  # flying to or dwelling at a reserved waypoint
EXIT_ON_THE_GROUND = frozenset({Phase.LANDED, Phase.PREFLIGHT, Phase.ARMING})  # a decided exit may end it here
# an operator stop has nothing to do in these
NOTHING_TO_STOP = frozenset({Phase.DONE, Phase.LANDED, Phase.PREFLIGHT, Phase.RETURNING})
# The phases, as the state file names them, in which the vehicle is off the ground (the
# runner's "in the air" for the progress line and for waiting on returning drones).
IN_FLIGHT_PHASES = frozenset(p.value for p in AIRBORNE | {Phase.RETURNING})


def _t(sources: Iterable[Phase], target: Phase, logged: bool = True) -> Transition:
    return Transition(frozenset(sources), target, logged)


TRANSITIONS: dict[Trigger, Transition] = {
    Trigger.READY: _t({Phase.PREFLIGHT}, Phase.ARMING),
    Trigger.ARMED: _t({Phase.ARMING}, Phase.TAKEOFF),
    Trigger.DISARMED: _t({Phase.TAKEOFF}, Phase.ARMING),
    Trigger.AT_ALTITUDE: _t({Phase.TAKEOFF}, Phase.DECIDING),
    Trigger.HEADING: _t({Phase.DECIDING}, Phase.FLYING),
    Trigger.SETTLED: _t({Phase.FLYING}, Phase.DWELLING),
    Trigger.REPORTED: _t({Phase.DWELLING}, Phase.DECIDING),
    Trigger.TARGET_LOST: _t({Phase.FLYING, Phase.DWELLING}, Phase.DECIDING),
    # an operator stop also while arming; already returning: no change
    Trigger.LEAVE: _t(AIRBORNE | {Phase.ARMING, Phase.RETURNING}, Phase.RETURNING),
    Trigger.ON_GROUND: _t({Phase.RETURNING}, Phase.LANDED),
    Trigger.REJOIN: _t({Phase.LANDED}, Phase.PREFLIGHT),
    Trigger.RESUMED_RETURNING: _t({Phase.PREFLIGHT}, Phase.RETURNING),
    Trigger.RESUMED_FLYING: _t({Phase.PREFLIGHT}, Phase.FLYING),
    Trigger.RESUMED_DECIDING: _t({Phase.PREFLIGHT}, Phase.DECIDING),
    Trigger.COMPLETE: _t({Phase.PREFLIGHT, Phase.LANDED}, Phase.DONE),
    Trigger.END: _t(set(Phase) - {Phase.DONE}, Phase.DONE, logged=False),
}


def allowed(before: Phase, after: Phase) -> bool:
    """Does some trigger lead from `before` to `after`? (For checking a flight's phases.)"""
    return before == after or any(before in t.sources and t.target is after for t in TRANSITIONS.values())


__all__ = ["AIRBORNE", "BEFORE_CRUISE", "CHOOSING", "EXIT_ON_THE_GROUND", "NOTHING_TO_STOP", "ON_A_TARGET",
           "TRANSITIONS", "Phase", "PhaseError", "Transition", "Trigger", "allowed"]
