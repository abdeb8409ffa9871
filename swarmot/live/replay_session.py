"""A recorded run played into the live page's own model (pure: no sockets, no clock).

The glue between the replay's stream (`replay.timeline`) and `LiveModel`: positions go in as
track records (`on_truth`, the times already unix), log records as themselves (`on_record`),
and every report a companion sent is *re-signed* and fed as a datagram (`on_datagram`), so the
model's own observer admits it exactly as it admitted the live flight's datagrams (sequence
window, members, waypoints, version bounds) and builds the same `MissionState`. The key it is
signed with is a replay key of our own, not the mission's: the companions' logs are the
evidence kept, and a replay needs no secret to show them.

What the live page cannot know while flying, a replay can: whether each reported visit was
flown (`reported_not_flown`, the rule `results.json` applies, `swarmot.audit.flown`), checked
against the tracks up to the time shown.
"""

from __future__ import annotations

import bisect
import copy
import dataclasses
import hashlib
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from swarmot.audit.flown import Claim, flown_verdict
from swarmot.audit.latency import deliveries
from swarmot.live.model import LiveModel
from swarmot.live.replay import LogStep, Player, PositionStep, ReportStep, Step, timeline
from swarmot.live.run_dir import RecordedStrategy
from swarmot.log_kinds import LogKind
from swarmot.runner.observer import SwarmObserver
from swarmot.swarm.flight import flight_started_ms, parse_flight_id
from swarmot.swarm.packet import encode

KEYFRAME_S = 5.0  # run seconds between keyframes: a seek feeds at most this much of the run


def replay_key(strategy: RecordedStrategy) -> bytes:
    """The key the replay re-signs reports with (any key would do: it never leaves the process)."""
    flight = str(strategy.settings.get("flight", ""))
    return hashlib.sha256(b"swarmot-replay-v1" + flight.encode() + strategy.strategy.encode()).digest()


def flight_start_ms(strategy: RecordedStrategy) -> int | None:
    try:
        return flight_started_ms(parse_flight_id(str(strategy.settings.get("flight", ""))))
    except ValueError:  # FlightIdError: a run without a flight id in its settings
        return None


class ReplaySession:
    """One recorded strategy, ready to show at any time: `at(t)` / `snapshot(t)`."""

    def __init__(self, strategy: RecordedStrategy, *, keyframe_s: float = KEYFRAME_S) -> None:
        self.strategy = strategy
        self.mission = strategy.mission
        self.key = replay_key(strategy)
        self._flight_start = flight_start_ms(strategy)
        self.tracks = {d: list(r.track) for d, r in strategy.drones.items()}
        self.steps: list[Step] = timeline({d: (r.track, r.log) for d, r in strategy.drones.items()})
        self._waypoints = {w.id: (w.east, w.north) for w in self.mission.waypoints}
        self._verdicts: dict[tuple[int, int, float | None], dict[str, Any] | None] = {}
        self._next_seq: dict[int, int] = {}
        self._datagrams = [self._datagram(s) if isinstance(s, ReportStep) else b"" for s in self.steps]
        self._index = {id(s): i for i, s in enumerate(self.steps)}
        measured = deliveries({d: r.log for d, r in strategy.drones.items()})
        self._deliveries = sorted(measured, key=lambda d: d.sent_t + d.latency_s)
        self._received_t = [d.sent_t + d.latency_s for d in self._deliveries]
        self.player: Player[LiveModel] = Player(self.steps, self.new_model, self.apply, keyframe_s=keyframe_s,
                                                copy_model=self.copy_model)

    def _datagram(self, step: ReportStep) -> bytes:
        seq = step.seq
        if seq is None or seq <= self._next_seq.get(step.sender, -1):  # a log without sequences (older)
            seq = max(int(step.t * 1000) << 20, self._next_seq.get(step.sender, -1) + 1)
        self._next_seq[step.sender] = seq
        return encode(step.report, key=self.key, mission=self.mission.id, sender=step.sender, seq=seq)

    def new_model(self) -> LiveModel:
        ids = [d.id for d in self.mission.drones]
        observer = SwarmObserver(self.key, self.mission.id, members=ids, waypoints=list(self._waypoints),
                                 flight_start_ms=self._flight_start)
        return LiveModel(self.mission, observer, strategy=self.strategy.strategy, t0=self.strategy.start)

    def copy_model(self, model: LiveModel) -> LiveModel:
        """A deep copy that shares what never changes (the mission and its page document) and
        copies the drones' tracks as deques of immutable points: `copy.deepcopy` of a 50-drone
        model took 0.4 s, this about a tenth of it (tests/live/test_replay.py)."""
        memo: dict[int, Any] = {id(self.mission): self.mission, id(model._mission_doc): model._mission_doc}
        new = copy.copy(model)
        for name, value in vars(model).items():
            if name == "drones":
                setattr(new, name, {i: _copy_view(d, memo) for i, d in value.items()})
            else:
                setattr(new, name, copy.deepcopy(value, memo))
        return new

    def apply(self, model: LiveModel, step: Step) -> None:
        if isinstance(step, PositionStep):
            model.on_truth(step.drone, step.record, 0.0)
        elif isinstance(step, ReportStep):
            model.on_datagram(self._datagrams[self._index[id(step)]], step.t)
        elif isinstance(step, LogStep):
            model.on_record(step.drone, step.record)

    @property
    def start(self) -> float:
        return self.player.start

    @property
    def end(self) -> float:
        return self.player.end

    def at(self, t: float) -> LiveModel:
        return self.player.at(t)

    def snapshot(self, t: float, cursor: dict[str, Any] | None = None) -> dict[str, Any]:
        """The page's snapshot at run time t, with the replay's own fields under "replay"."""
        model = self.at(t)
        model.latency.deliveries = self._deliveries[:bisect.bisect_right(self._received_t, t)]
        doc = model.snapshot(t, cursor)
        doc["replay"] = {"start": self.start, "end": self.end, "reported_not_flown": self.reported_not_flown(model)}
        return doc

    def reported_not_flown(self, model: LiveModel) -> list[dict[str, Any]]:
        """The visits heard so far that the drones' own tracks do not back (results.json's rule).
        A claim's verdict looks at the track only up to the claim's time (+ slack), so it never
        changes as the replay moves on: each is judged once and kept."""
        new = [Claim(a.drone, a.waypoint, a.t) for a in model.observer.arrivals
               if (a.drone, a.waypoint, a.t) not in self._verdicts]
        if new:
            verdict = flown_verdict(new, self.tracks, self._waypoints, radius_m=self.mission.acceptance_radius_m)
            for c in verdict.flown:
                self._verdicts[(c.drone, c.waypoint, c.t)] = None
            for u in verdict.unflown:
                self._verdicts[(u.claim.drone, u.claim.waypoint, u.claim.t)] = {
                    "drone": u.claim.drone, "waypoint": u.claim.waypoint, "why": u.why, "closest_m": u.closest_m}
        out = (self._verdicts[(a.drone, a.waypoint, a.t)] for a in model.observer.arrivals)
        return [u for u in out if u is not None]


def _copy_view(view: Any, memo: dict[int, Any]) -> Any:
    """A drone's view: its fields are numbers and strings, but for the track (a deque of tuples)."""
    new = copy.copy(view)
    for f in dataclasses.fields(view):
        value = getattr(view, f.name)
        if isinstance(value, deque):
            setattr(new, f.name, deque(value, maxlen=value.maxlen))
        elif not isinstance(value, (int, float, str, bool, type(None), tuple, frozenset)):
            setattr(new, f.name, copy.deepcopy(value, memo))
    return new


@dataclass(frozen=True)
class EndState:
    """What a run ended with, in the terms results.json and the page share."""

    visits: frozenset[tuple[int, int, float | None]]  # flown (drone, waypoint, reading)
    unvisited: frozenset[int]
    not_flown: frozenset[tuple[int, int, str]]  # (drone, waypoint, why)
    exits: Mapping[int, int | None]  # drone -> companion exit code
    dropped: frozenset[int]  # drones that left the swarm other than by finishing


def results_end_state(section: Mapping[str, Any], logs: Mapping[int, Sequence[Mapping[str, Any]]]) -> EndState:
    """The end state results.json states (dropouts, which it does not list, from the logs' own
    `dropout` records)."""
    visits = frozenset((int(d), int(v["waypoint"]), v.get("reading"))
                       for d, drone in section["drones"].items() for v in drone["visited"])
    not_flown = frozenset((int(u["drone"]), int(u["waypoint"]), str(u["why"])) for u in section["reported_not_flown"])
    exits = {int(d): drone.get("exit_code") for d, drone in section["drones"].items()}
    dropped = frozenset(d for d, log in logs.items() if any(r.get("kind") == LogKind.DROPOUT for r in log))
    return EndState(visits, frozenset(section["unvisited"]), not_flown, exits, dropped)


def snapshot_end_state(doc: Mapping[str, Any]) -> EndState:
    """The end state a replay's final snapshot shows."""
    unflown = {(u["drone"], u["waypoint"]) for u in doc["replay"]["reported_not_flown"]}
    visits = frozenset((v["drone"], w["id"], v["reading"]) for w in doc["waypoints"] for v in w["visited"]
                       if (v["drone"], w["id"]) not in unflown)
    flown_wps = {w for _, w, _ in visits}
    unvisited = frozenset(w["id"] for w in doc["waypoints"] if w["id"] not in flown_wps)
    not_flown = frozenset((u["drone"], u["waypoint"], u["why"]) for u in doc["replay"]["reported_not_flown"])
    exits: dict[int, int | None] = {d["id"]: None for d in doc["drones"]}
    for e in doc["events"]:
        if e["kind"] == LogKind.EXIT:  # the model's event of a companion's exit
            exits[e["drone"]] = e.get("code")
    dropped = frozenset(e["drone"] for e in doc["events"] if e["kind"] == LogKind.DROPOUT)
    return EndState(visits, unvisited, not_flown, exits, dropped)


__all__ = ["KEYFRAME_S", "EndState", "ReplaySession", "replay_key", "results_end_state", "snapshot_end_state"]
