"""Replay (pure): a recorded run as a time-ordered stream of the live page's inputs, and a
player that rebuilds the page's model at any time of it.

The live model (`swarmot.live.model.LiveModel`) is fed three kinds of input while a mission
flies: swarm reports as they are heard, vehicle positions, and companion log records. A
finished run (`run_dir.RecordedStrategy`) holds all three after the fact: tracks (truth or
tlog), and the companions' logs, whose `report_sent` records are exactly what each companion
put on the swarm channel. `timeline` turns them into one list of `Step`s sorted by time, and
`Player` feeds them to a fresh model up to any time t, so the page shows the run as it was then.

Seeking must be fast at 50 drones (a slider is dragged): the player keeps *keyframes*, deep
copies of the model every `keyframe_s` seconds of the run, taken on the first pass, and rebuilds
the model at t from the last keyframe before t plus the few steps after it
(`tests/live/test_replay.py` measures it).
"""

from __future__ import annotations

import bisect
import copy
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from swarmot.log_kinds import LogKind
from swarmot.swarm.reports import Arrived, Dropout, Heading, Join, Report

# Log records not fed one by one: the journal's bookkeeping, and what a drone heard from the others
# (N x the reports at N drones: at 50 drones a quarter of all steps, and a keyframe had to copy
# the latency tracker's memory of each). The report latency they measure is computed once for
# the whole run instead (`replay_session`, `swarmot.audit.deliveries`).
SKIPPED_LOG_KINDS = frozenset({LogKind.REPORT_RECEIVED, LogKind.PEER_SEQUENCES, LogKind.AUTOPILOT_TEXT})


@dataclass(frozen=True, slots=True)
class PositionStep:
    """Where `drone` was at unix time `t` (a track record: east/north/up in the mission frame)."""

    t: float
    drone: int
    record: Mapping[str, Any]


@dataclass(frozen=True, slots=True)
class ReportStep:
    """`sender` put `report` on the swarm channel at unix time `t` (its log's `report_sent`)."""

    t: float
    sender: int
    report: Report
    seq: int | None = None  # the sequence number it went out with (the record's "sequence")


@dataclass(frozen=True, slots=True)
class LogStep:
    """A record of `drone`'s companion log (phases, readings, decisions, exit)."""

    t: float
    drone: int
    record: Mapping[str, Any]


Step = PositionStep | ReportStep | LogStep
# Within one time: positions first, then reports, then log records (a report is sent after the
# state record that led to it, a drone is drawn where it is before it says it arrived).
_ORDER = {PositionStep: 0, ReportStep: 1, LogStep: 2}


def _int(value: Any) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def report_of(record: Mapping[str, Any]) -> Report | None:
    """The report a `report_sent` / `report_received` record describes (None: not one)."""
    name = record.get("report")
    drone = _int(record.get("drone"))
    if drone is None:
        return None
    try:
        if name == "Arrived":
            waypoint = _int(record.get("waypoint"))
            reading = _int(record.get("reading"))
            if waypoint is None:
                return None
            return Arrived(drone, waypoint) if reading is None else Arrived(drone, waypoint, reading)
        version = _int(record.get("version"))
        if version is None:
            return None
        if name == "Heading":
            waypoint = _int(record.get("waypoint"))
            return None if waypoint is None else Heading(drone, waypoint, version)
        if name == "Dropout":
            cause = _int(record.get("cause"))
            return Dropout(drone, version) if cause is None else Dropout(drone, version, cause)
        if name == "Join":
            return Join(drone, version)
    except ValueError:  # a field out of the wire format's range: no companion writes it
        return None
    return None


def _time(record: Mapping[str, Any]) -> float | None:
    t = record.get("t")
    return float(t) if isinstance(t, (int, float)) and not isinstance(t, bool) and math.isfinite(t) else None


def drone_steps(drone: int, track: Iterable[Mapping[str, Any]], log: Iterable[Mapping[str, Any]]) -> list[Step]:
    """One drone's steps (unsorted): its track records and its log, the reports it sent as
    `ReportStep`s (and also as log records, for the page's timeline)."""
    out: list[Step] = []
    for rec in track:
        t = _time(rec)
        if t is not None:
            out.append(PositionStep(t, drone, rec))
    for rec in log:
        t = _time(rec)
        kind = rec.get("kind")
        if t is None or kind in SKIPPED_LOG_KINDS:
            continue
        if kind == LogKind.REPORT_SENT:
            report = report_of(rec)
            if report is not None:
                seq = _int(rec.get("sequence"))
                out.append(ReportStep(t, drone, report, seq if seq is not None and seq >= 0 else None))
        out.append(LogStep(t, drone, rec))
    return out


def timeline(drones: Mapping[int, tuple[Iterable[Mapping[str, Any]], Iterable[Mapping[str, Any]]]]) -> list[Step]:
    """Every drone's (track, log) as one list sorted by time (stable: a drone's own order kept)."""
    steps = [s for drone in sorted(drones) for s in drone_steps(drone, *drones[drone])]
    steps.sort(key=lambda s: (s.t, _ORDER[type(s)]))
    return steps


M = TypeVar("M")


class Player(Generic[M]):
    """Rebuilds a model at any time of a recorded timeline (pure: no clock; the shell plays it).

    `new_model()` makes an empty model; `apply(model, step)` feeds it one step. `at(t)` returns
    the model with every step up to and including time t applied; consecutive calls with a
    later t feed only what lies between (playing), an earlier t restarts from the keyframe at
    or before it (seeking back)."""

    def __init__(self, steps: Sequence[Step], new_model: Callable[[], M], apply: Callable[[M, Step], None], *,
                 keyframe_s: float = 10.0, copy_model: Callable[[M], M] = copy.deepcopy) -> None:
        self.steps = steps
        self.copy_model = copy_model
        self.times = [s.t for s in steps]
        self.new_model = new_model
        self.apply = apply
        self.keyframe_s = keyframe_s
        self.start = self.times[0] if self.times else 0.0
        self.end = self.times[-1] if self.times else 0.0
        self._keyframes: list[tuple[int, M]] = []  # (steps applied, deep copy), by index
        self._keyframe_at: list[int] = []
        self._build_keyframes()
        self.model: M = self.new_model()
        self.applied = 0  # steps[:applied] are in self.model

    def _build_keyframes(self) -> None:
        model = self.new_model()
        self._keep(0, model)
        next_t = self.start + self.keyframe_s
        for index, step in enumerate(self.steps):
            if step.t >= next_t:
                self._keep(index, model)
                while next_t <= step.t:
                    next_t += self.keyframe_s
            self.apply(model, step)
        self.final = model  # the run's end state (all steps applied)

    def _keep(self, applied: int, model: M) -> None:
        self._keyframes.append((applied, self.copy_model(model)))
        self._keyframe_at.append(applied)

    @property
    def keyframes(self) -> int:
        return len(self._keyframes)

    def count_until(self, t: float) -> int:
        """How many steps lie at or before time t."""
        return bisect.bisect_right(self.times, t)

    def at(self, t: float) -> M:
        """The model at time t (the run's clock, unix seconds; clamped to the run)."""
        target = self.count_until(t)
        if target < self.applied:
            index = bisect.bisect_right(self._keyframe_at, target) - 1
            applied, frame = self._keyframes[max(index, 0)]
            self.model, self.applied = self.copy_model(frame), applied
        elif target > self.applied:
            index = bisect.bisect_right(self._keyframe_at, target) - 1
            applied, frame = self._keyframes[max(index, 0)]
            if applied > self.applied:  # a jump forward past a keyframe: start from it
                self.model, self.applied = self.copy_model(frame), applied
        for step in self.steps[self.applied:target]:
            self.apply(self.model, step)
        self.applied = target
        return self.model


@dataclass
class PlayClock:
    """The replay's clock (pure: the shell passes wall time in): run time = where it was
    paused or seeked to, plus wall time since then times the speed; clamped to the run."""

    start: float
    end: float
    speed: float = 1.0
    playing: bool = False
    _anchor_run: float = 0.0
    _anchor_wall: float = 0.0

    MIN_SPEED = 0.1
    MAX_SPEED = 20.0

    def __post_init__(self) -> None:
        self._anchor_run = self.start

    def now(self, wall: float) -> float:
        t = self._anchor_run + ((wall - self._anchor_wall) * self.speed if self.playing else 0.0)
        return min(max(t, self.start), self.end)

    def _settle(self, wall: float) -> None:
        """Playing that reached the end has stopped there: a later seek does not resume it."""
        if self.playing and self.now(wall) >= self.end:
            self._anchor_run, self._anchor_wall, self.playing = self.end, wall, False

    def play(self, wall: float) -> None:
        self._settle(wall)
        if not self.playing:
            at = self.now(wall)
            self._anchor_run = self.start if at >= self.end else at  # play at the end: from the start
            self._anchor_wall, self.playing = wall, True

    def pause(self, wall: float) -> None:
        self._anchor_run, self._anchor_wall, self.playing = self.now(wall), wall, False

    def seek(self, t: float, wall: float) -> None:
        self._settle(wall)
        self._anchor_run, self._anchor_wall = min(max(t, self.start), self.end), wall

    def set_speed(self, speed: float, wall: float) -> None:
        if not math.isfinite(speed) or not self.MIN_SPEED <= speed <= self.MAX_SPEED:
            raise ValueError(f"speed {speed}: give {self.MIN_SPEED:g} to {self.MAX_SPEED:g}")
        self._anchor_run, self._anchor_wall, self.speed = self.now(wall), wall, speed

    def state(self, wall: float) -> dict[str, Any]:
        """What the page's slider shows."""
        self._settle(wall)
        return {"t": self.now(wall), "start": self.start, "end": self.end, "speed": self.speed,
                "playing": self.playing}


__all__ = ["SKIPPED_LOG_KINDS", "LogStep", "PlayClock", "Player", "PositionStep", "ReportStep", "Step",
           "drone_steps", "report_of", "timeline"]
