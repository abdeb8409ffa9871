"""Keeping drones apart in flight: who gives way to whom, and how (pure: no clock, no I/O).

Layers (`mission/airspace.py`) keep most pairs vertically apart for the whole flight. What
remains is a drone of the same layer, and a drone taking off or landing through the others'
layers. Every companion shares where its vehicle is and how it moves (POSITION, ~2 Hz); from
those tracks each drone predicts the next `horizon_s` and, before every command and on every
telemetry, chooses the first manoeuvre of its list that keeps clear of every drone it must
give way to:

1. fly on in its own layer;
2. fly on in its passing band (half a layer spacing up: `min_separation + margin` from every
   layer), i.e. over the neighbour;
3. hold where it is (brake to a stop; it is then a hovering obstacle the others avoid).

Right of way, highest first: a drone climbing or descending in its own launch column; a
drone dwelling at its waypoint; a cruising or holding drone, the lower id first. A drone gives
way only to those above it, so the rule is a strict order and cannot make two drones wait for
each other (a drone holding to give way keeps its id's place for that reason). Two more rules
cover what the order alone does not: a drone setting off (from a dwell, a hold or its take-off)
keeps clear of *everyone* for the first `REACTION_S`, since the others planned around it
standing still; and a drone already too close to a neighbour may always take a manoeuvre that
only moves it away. Back down from the passing band only once the layer is clear of everyone,
so two drones do not swap bands back and forth.

A neighbour cruising to a waypoint it announced (HEADING) is predicted flying there as we fly,
accelerating from a standstill too; a hovering or holding one stays; one climbing or
descending stays in its column; anything else keeps its velocity.

Two drones are in conflict when a predicted pair of positions is closer than
`separation + horizontal buffer` horizontally *and* `separation + vertical buffer` vertically
(a cylinder: outside it the 3-D distance is at least the separation). The horizontal buffer
grows with a track's age, so a peer heard late (radio loss) is given more room.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from swarmot.swarm.reports import Motion, Position

Vec = tuple[float, float, float]


@dataclass(frozen=True)
class SeparationRules:
    """How much room to keep and how far ahead to look (the mission gives `separation_m`)."""

    separation_m: float = 5.0
    horizontal_buffer_m: float = 3.0
    vertical_buffer_m: float = 0.5  # below `airspace.VERTICAL_MARGIN_M`: a layer and a band never conflict
    age_buffer_m_per_s: float = 2.0  # extra horizontal room per second a track is old
    horizon_s: float = 8.0
    step_s: float = 0.25
    accel_m_s2: float = 3.0
    climb_m_s: float = 3.0
    descent_m_s: float = 1.5
    forget_s: float = 15.0  # a track not heard for this long is dropped (its drone landed or died)

    def sped_up(self, factor: float) -> SeparationRules:
        """The rules for a simulator flying `factor` times faster than life (`swarmot run
        --speed-up`: speeds and accelerations times `factor`): braking, climbs and descents as it
        flies them, and the horizon (and its steps) shortened by `factor` so that it reaches as
        far ahead as in life. Unscaled, a drone at 24 m/s predicted braking at 3 m/s2 over 96 m
        (the simulator stops in 24), found no option clear and flew on over a neighbour's
        landing column."""
        if factor <= 1.0:
            return self
        return dataclasses.replace(
            self, age_buffer_m_per_s=self.age_buffer_m_per_s * factor, horizon_s=self.horizon_s / factor,
            step_s=self.step_s / factor, accel_m_s2=self.accel_m_s2 * factor, climb_m_s=self.climb_m_s * factor,
            descent_m_s=self.descent_m_s * factor)

    @property
    def times(self) -> list[float]:
        steps = int(round(self.horizon_s / self.step_s))
        return [k * self.step_s for k in range(steps + 1)]


@dataclass(frozen=True)
class Track:
    """A peer's last POSITION, where it heads (its reserved waypoint, if known) and its layer."""

    drone: int
    position: Vec
    velocity: Vec
    motion: Motion
    heard_at: float
    cruise_m: float
    goal: tuple[float, float] | None = None

    def path(self, age: float, rules: SeparationRules, speed_m_s: float) -> list[Vec]:
        """Where it will probably be at each of `rules.times`, `age` seconds after it was heard.

        Cruising toward a known waypoint it flies there as we would (accelerating from a
        standstill too: a drone setting off from its dwell is seen coming); hovering or holding
        it stays; climbing or descending it stays in its column, up to its layer or down to the
        ground; flown by its autopilot, or cruising to an unknown goal, it keeps its velocity."""
        e, n, u = self.position
        ve, vn, vu = self.velocity
        if self.motion is Motion.CRUISE and self.goal is not None:
            steps = int(round(age / rules.step_s))
            full = predict_own(OwnState(self.drone, self.position, self.velocity, speed_m_s),
                               Manoeuvre(True, u), self.goal, rules, steps + len(rules.times) - 1)
            return full[steps:]
        out = []
        for t in rules.times:
            dt = age + t
            if self.motion is Motion.CLIMB:
                out.append((e, n, min(u + max(vu, 0.0) * dt, max(self.cruise_m, u))))
            elif self.motion is Motion.DESCEND:
                out.append((e, n, max(u + min(vu, 0.0) * dt, 0.0)))
            elif self.motion in (Motion.HOVER, Motion.HOLD):
                out.append((e, n, u + vu * min(dt, 2.0)))
            else:
                out.append((e + ve * dt, n + vn * dt, u + vu * min(dt, 2.0)))
        return out


class Traffic:
    """The peers' latest tracks (one per drone, the newest wins)."""

    def __init__(self, rules: SeparationRules) -> None:
        self.rules = rules
        self._tracks: dict[int, Track] = {}

    def note(self, drone: int, report: Position, now: float, cruise_m: float,
             goal: tuple[float, float] | None = None) -> None:
        self._tracks[drone] = Track(drone, report.enu, report.velocity, Motion(report.motion), now, cruise_m, goal)

    def forget(self, drone: int) -> None:
        self._tracks.pop(drone, None)

    def tracks(self, now: float) -> list[Track]:
        for drone in [d for d, t in self._tracks.items() if now - t.heard_at > self.rules.forget_s]:
            del self._tracks[drone]
        return list(self._tracks.values())

    def __len__(self) -> int:
        return len(self._tracks)


@dataclass
class Keeping:
    """What one drone is doing about its neighbours now: the core's separation state."""

    manoeuvre: Manoeuvre | None = None  # what the vehicle was last told (None: to be chosen)
    manoeuvre_at: float = -math.inf  # when it was told
    cleared_at: float = -math.inf  # when the manoeuvre was last chosen
    position_at: float = -math.inf  # when this drone's POSITION was last shared
    homing: bool = False  # returning by our own gotos to the slot, then landing in the column
    landing: bool = False  # the landing in the column was commanded
    column_wait: int | None = None  # the drone we wait for before climbing or descending


@dataclass(frozen=True)
class Manoeuvre:
    """What to command: fly on toward the goal (`go`) or brake and hover, at `altitude_m` above home."""

    go: bool
    altitude_m: float
    reason: str = ""  # the drone given way to, for the log

    @property
    def motion(self) -> Motion:
        return Motion.CRUISE if self.go else Motion.HOLD


@dataclass(frozen=True)
class OwnState:
    drone: int
    position: Vec
    velocity: Vec
    speed_m_s: float  # cruise speed toward the goal


def outranks(track: Track, motion: Motion, drone: int) -> bool:
    """Does `track` have the right of way over this drone doing `motion`?"""
    return _rank(track.motion, track.drone) > _rank(motion, drone)


# Drones that do not give way: in their own column, or flown by their autopilot's own return.
UNSTEERED = (Motion.CLIMB, Motion.DESCEND, Motion.AUTOPILOT)


def _rank(motion: Motion, drone: int) -> tuple[int, int]:
    """Climbing or descending in its column or flown by its autopilot, then dwelling, then
    cruising or holding by id: a drone holding to give way keeps its id's place (were holding a
    right of way, two drones holding for each other would wait for ever)."""
    level = 3 if motion in UNSTEERED else 2 if motion is Motion.HOVER else 1
    return (level, -drone)


def predict_own(own: OwnState, manoeuvre: Manoeuvre, goal: tuple[float, float], rules: SeparationRules,
                steps: int | None = None) -> list[Vec]:
    """Our own path under `manoeuvre`: accelerate toward the goal (or brake), climb or descend to
    its altitude; a point mass, as the autopilot flies a reposition. One point per
    `rules.step_s`, `steps` of them after now (default: the horizon)."""
    e, n, u = own.position
    ve, vn, _ = own.velocity
    out: list[Vec] = [(e, n, u)]
    dt, a = rules.step_s, rules.accel_m_s2
    for _ in range(len(rules.times) - 1 if steps is None else steps):
        if manoeuvre.go:
            dx, dy = goal[0] - e, goal[1] - n
            dist = math.hypot(dx, dy)
            want = min(own.speed_m_s, math.sqrt(2 * a * dist)) if dist > 1e-6 else 0.0
            wx, wy = (dx / dist * want, dy / dist * want) if dist > 1e-6 else (0.0, 0.0)
        else:
            wx = wy = 0.0
        dvx, dvy = wx - ve, wy - vn
        dv = math.hypot(dvx, dvy)
        if dv > a * dt:
            dvx, dvy = dvx * a * dt / dv, dvy * a * dt / dv
        ve, vn = ve + dvx, vn + dvy
        e, n = e + ve * dt, n + vn * dt
        dz = manoeuvre.altitude_m - u
        rate = rules.climb_m_s if dz > 0 else rules.descent_m_s
        u += max(-rate * dt, min(rate * dt, dz))
        out.append((e, n, u))
    return out


def clearances(path: list[Vec], other: list[Vec], age: float, rules: SeparationRules) -> list[float]:
    """At each predicted moment, how far outside the conflict cylinder the two are (>= 1: clear)."""
    radius_h = rules.separation_m + rules.horizontal_buffer_m + rules.age_buffer_m_per_s * min(age, 5.0)
    radius_v = rules.separation_m + rules.vertical_buffer_m
    return [max(math.hypot(e - pe, n - pn) / radius_h, abs(u - pu) / radius_v)
            for (e, n, u), (pe, pn, pu) in zip(path, other, strict=False)]


def acceptable(c: list[float], upto: int | None = None) -> bool:
    """Clear all along (the first `upto` moments), or already too close and only moving apart:
    never closer than now, and clearer at the end (an escape is always allowed)."""
    c = c if upto is None else c[:upto]
    if min(c) >= 1.0:
        return True
    return c[0] < 1.0 and min(c) >= c[0] - 1e-3 and c[-1] > c[0] + 1e-3


def nearby(own: OwnState, tracks: list[Track], rules: SeparationRules, climb_m: float = 0.0) -> list[Track]:
    """The tracks that could come within reach over the horizon (the rest cost nothing): near
    enough horizontally, and, unless they climb or descend, near our altitude (`climb_m`: how
    far our own options may take us up or down)."""
    reach = rules.separation_m + rules.horizontal_buffer_m + 5 * rules.age_buffer_m_per_s
    reach_v = rules.separation_m + rules.vertical_buffer_m + climb_m
    out = []
    for tr in tracks:
        if tr.motion not in UNSTEERED \
                and abs(tr.position[2] - own.position[2]) > reach_v + 2.0 * abs(tr.velocity[2]) + 1.0:
            continue
        closing = 2 * own.speed_m_s + math.hypot(tr.velocity[0], tr.velocity[1])
        d = math.hypot(own.position[0] - tr.position[0], own.position[1] - tr.position[1])
        if d <= reach + closing * (rules.horizon_s + 1.0):
            out.append(tr)
    return out


STARTING_SPEED_M_S = 1.0  # slower than this a drone is setting off, not flying on
REACTION_S = 4.0  # what a neighbour needs to see a drone set off and get out of its way


def choose(own: OwnState, goal: tuple[float, float], options: list[Manoeuvre], tracks: list[Track], now: float,
           rules: SeparationRules, *, settle_from: float | None = None) -> Manoeuvre:
    """The first of `options` that keeps clear of every track with the right of way over it.

    Setting off (slower than `STARTING_SPEED_M_S`) also keeps clear of everyone over the first
    `REACTION_S`: the others planned around a drone standing still. `settle_from`: the altitude
    we fly at now when it is a passing band; going back down to `options[0]` (the layer) then
    needs the layer clear of every track, not only of those with the right of way.
    """
    climb = max(abs(o.altitude_m - own.position[2]) for o in options)
    near = nearby(own, tracks, rules, climb)
    if not near:
        return options[0]
    starting = math.hypot(own.velocity[0], own.velocity[1]) < STARTING_SPEED_M_S
    react = int(round(REACTION_S / rules.step_s)) + 1
    predicted = {}
    for tr in near:
        age = max(0.0, now - tr.heard_at)
        predicted[tr.drone] = (age, tr.path(age, rules, own.speed_m_s))
    best, best_clear = options[-1], -math.inf
    first_blocker: int | None = None
    for option in options:
        path = predict_own(own, option, goal, rules)
        descending = settle_from is not None and option.altitude_m < settle_from - 1e-6
        worst, blocker = math.inf, None
        for tr in near:
            if descending or outranks(tr, option.motion, own.drone):
                upto = None
            elif option.go and starting:
                upto = react
            else:
                continue
            age, other = predicted[tr.drone]
            c = clearances(path, other, age, rules)
            if not acceptable(c, upto) and min(c) < worst:
                worst, blocker = min(c), tr.drone
        if first_blocker is None:
            first_blocker = blocker
        if blocker is None:
            return Manoeuvre(option.go, option.altitude_m, f"drone {first_blocker}" if first_blocker else "")
        if worst > best_clear:
            best, best_clear = Manoeuvre(option.go, option.altitude_m, f"drone {blocker} (no clear option)"), worst
    return best


def column_clear(own: OwnState, top_m: float, tracks: list[Track], now: float, rules: SeparationRules) -> int | None:
    """Before climbing or descending in our own column up to (from) `top_m`: the drone that would
    come too close over the horizon (None: the column is clear). Everyone else gives way to a
    drone in its column; this check is for those already too close to stop."""
    e, n, _ = own.position
    radius_h = rules.separation_m + rules.horizontal_buffer_m
    for tr in nearby(own, tracks, rules, climb_m=max(top_m, own.position[2])):
        above = tr.position[2] > top_m + rules.separation_m + rules.vertical_buffer_m
        if above and tr.motion not in (Motion.DESCEND, Motion.AUTOPILOT):
            continue  # above the whole column, and not coming down
        # the whole column counts: any altitude we pass through is occupied at some point
        for pe, pn, pu in tr.path(max(0.0, now - tr.heard_at), rules, own.speed_m_s):
            if math.hypot(pe - e, pn - n) < radius_h and pu < top_m + rules.separation_m:
                return tr.drone
    return None


__all__ = [
    "UNSTEERED",
    "Keeping",
    "Manoeuvre",
    "OwnState",
    "SeparationRules",
    "Track",
    "Traffic",
    "acceptable",
    "choose",
    "clearances",
    "column_clear",
    "outranks",
    "predict_own",
]
