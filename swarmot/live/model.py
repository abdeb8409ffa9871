"""What the live page shows, as plain data: the pure model behind `swarmot run`'s page (and
`monitor` / `replay`, which feed it the same way). No sockets, no event loop, no clock: every
input carries its own time (unix seconds), so a replay can feed it at any speed.

Public API (stable; the replay and monitor shells build on it):

    model = LiveModel(mission, observer=None, *, key=None, flight_id=None, strategy="", t0=None)
        `observer`: the `SwarmObserver` whose admitted state is shown (the runner passes its own);
        None: one is made for `flight_id` with `key` (`SwarmObserver.for_flight`), or, without a
        flight id, `SwarmObserver(key, mission.id)`.
    model.on_datagram(data, t) -> Packet | None   # a raw swarm datagram: admitted by the observer
    model.on_packet(packet, t)                    # one the observer already admitted (None: refused)
    model.on_position(drone, t, east, north, up, *, in_air=None, battery_pct=None, mode=None)
    model.on_truth(drone, record, t0_unix)        # a simulator truth / tlog track record (t since t0_unix)
    model.on_record(drone, record)                # a companion log record ({"t", "kind", ...})
    model.on_exit(drone, code, t)                 # the runner saw a companion process end
    model.snapshot(t, cursor=None) -> dict        # plain JSON; pass back snapshot["cursor"] to get
                                                  # only new events and track points next time
    model.events_since(index) -> list[dict]       # the timeline from `index` on

A full snapshot (cursor None) carries `"mission"` (fence, waypoints, launch slots: static) and
every event and retained track point; an incremental one (the cursor of the previous one) the
same dynamic fields but only the events and track points added since, `"full": false`.

Where things come from: positions from the simulator's truth files (5 Hz), a vehicle's tlog or
the swarm's own POSITION packets; claims, arrivals, dropouts and rejoins from the swarm channel
as the observer admits it (the companions' own checks: a refused packet is only counted);
phase, battery, vehicle link, fence events, silences and exits from the companions' logs;
report latency from the logs' sent/received pairs (`swarmot.audit.LatencyTracker`).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from itertools import islice
from typing import Any

from swarmot.audit import LatencyTracker, summarize
from swarmot.log_kinds import LogKind
from swarmot.mission import Mission
from swarmot.runner.observer import SwarmObserver
from swarmot.swarm.packet import Packet
from swarmot.swarm.reports import Arrived, DropCause, Dropout, Heading, Join, Position

TRACK_MAX_POINTS = 600  # per drone: the page fades the oldest; 600 x 2 m covers 1.2 km of flight
TRACK_STEP_M = 2.0  # a track point every 2 m flown (a hovering drone adds none)
# Datagrams per second over this window: long enough that a listener drained in bursts (the
# runner stamps a batch with the time it read it) does not read as a burst of traffic.
RATE_WINDOW_S = 30.0
LATENCY_WINDOW_S = 30.0  # report latency of the reports sent this recently (as the progress line)
# Two fixes further apart in time than this are not compared for the closest approach: at
# 8 m/s, 2 s apart would be 16 m off (the truth files have a fix every 0.2 s). The page's
# closest approach is sampled; results.json's (`swarmot.audit.separation`) is exact.
SAME_TIME_S = 0.25
RADIO_QUIET_S = 5.0  # a drone heard this much less recently than the newest datagram is shown as quiet

Cursor = dict[str, Any]  # {"events": int, "tracks": {drone: int}}: what a client already has


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


@dataclass
class DroneView:
    """Everything the page shows of one drone (latest values; None: not known yet)."""

    id: int
    east: float | None = None
    north: float | None = None
    up: float | None = None
    position_t: float | None = None
    in_air: bool | None = None
    mode: str | None = None
    phase: str | None = None
    battery_pct: float | None = None
    link: str | None = None  # the companion's vehicle link: "ok" / "lost"
    companion: str = "starting"
    track: deque[tuple[float, float]] = field(default_factory=lambda: deque(maxlen=TRACK_MAX_POINTS))
    track_total: int = 0  # points ever added: the global index of the next one
    airborne: bool = False  # a take-off was put on the timeline and no landing since

    def add_track(self, east: float, north: float, step_m: float) -> None:
        if self.track:
            le, ln = self.track[-1]
            if math.hypot(east - le, north - ln) < step_m:
                return
        self.track.append((round(east, 1), round(north, 1)))
        self.track_total += 1

    def track_from(self, index: int) -> tuple[int, list[list[float]]]:
        """Points with global index >= `index` that are still kept, and the first one's index."""
        first = self.track_total - len(self.track)
        start = max(index, first)
        count = self.track_total - start  # the newest `count` points, read from the deque's end
        points = list(islice(reversed(self.track), count))[::-1] if count < len(self.track) else list(self.track)
        return start, [list(p) for p in points]


class LiveModel:
    """The mission as the page shows it, fed event by event (see the module docstring)."""

    def __init__(self, mission: Mission, observer: SwarmObserver | None = None, *, key: bytes | None = None,
                 flight_id: bytes | None = None, strategy: str = "", t0: float | None = None,
                 track_step_m: float = TRACK_STEP_M) -> None:
        ids = [d.id for d in mission.drones]
        wps = [w.id for w in mission.waypoints]
        if observer is None:
            if key is None:
                raise ValueError("LiveModel needs an observer or the swarm key")
            observer = (SwarmObserver.for_flight(key, flight_id, mission.id, members=ids, waypoints=wps)
                        if flight_id is not None else SwarmObserver(key, mission.id, members=ids, waypoints=wps))
        self.mission = mission
        self.observer = observer
        self.strategy = strategy
        self.t0 = t0
        self.track_step_m = track_step_m
        self.drones: dict[int, DroneView] = {i: DroneView(i) for i in ids}
        self.events: list[dict[str, Any]] = []
        self.latency = LatencyTracker()
        self.datagrams = 0
        self._recent: deque[float] = deque()  # receive times of the last RATE_WINDOW_S
        self._first_datagram: float | None = None
        self._targets: dict[int, int] = {}
        self._arrivals_seen = 0
        self._dropped: set[int] = set()
        self._silent_claims: dict[int, set[int]] = {}  # drone -> peers that declared it silent
        self.closest: dict[str, Any] | None = None  # {"distance_m", "t", "drones": [a, b]}
        self._latency_cache: tuple[tuple[int, int], dict[str, Any], dict[str, Any]] | None = None
        self._mission_doc = self._mission_json()

    # -- inputs -----------------------------------------------------------------------------

    def _start(self, t: float) -> None:
        if self.t0 is None:
            self.t0 = t

    def _event(self, t: float, kind: str, text: str, **fields: Any) -> None:
        self._start(t)
        self.events.append({"i": len(self.events), "t": round(t, 3), "kind": kind, "text": text, **fields})

    def _drone(self, drone: int) -> DroneView | None:
        return self.drones.get(drone)

    def on_datagram(self, data: bytes, t: float) -> Packet | None:
        """A raw datagram from the swarm channel: admitted (or refused) by the observer."""
        packet = self.observer.feed(data, t)
        self.on_packet(packet, t)
        return packet

    def on_packet(self, packet: Packet | None, t: float) -> None:
        """A datagram the observer has already admitted (`packet`) or refused (None)."""
        self.datagrams += 1
        if self._first_datagram is None:
            self._first_datagram = t
        self._recent.append(t)
        while self._recent and self._recent[0] < t - RATE_WINDOW_S:
            self._recent.popleft()
        if packet is None:
            return
        report = packet.report
        if isinstance(report, Position):
            east, north, up = report.enu
            self.on_position(packet.sender, t, east, north, up)
            return
        if isinstance(report, (Heading, Dropout, Join, Arrived)):
            self._sync(t)

    def _sync(self, t: float) -> None:
        """Put what the observer learnt since the last call on the timeline: claims, dropouts,
        rejoins, arrivals (also for datagrams fed to the observer directly, not through here)."""
        targets = self.observer.targets()
        for drone in sorted(targets):
            new = targets[drone]
            if new != self._targets.get(drone):
                self._event(t, "claim", f"UAV {drone} claimed WP{new}", drone=drone, waypoint=new)
        self._targets = targets
        for drone, status in sorted(self.observer.state.members().items()):
            if not status.active and drone not in self._dropped:
                self._dropped.add(drone)
                try:
                    cause = DropCause(status.cause).name.lower().replace("_", " ")
                except ValueError:
                    cause = f"cause {status.cause}"
                kind = "finished" if status.cause == DropCause.MISSION_COMPLETE else "dropout"
                self._event(t, kind, f"UAV {drone} left the swarm ({cause})", drone=drone, cause=cause)
            elif status.active and drone in self._dropped:
                self._dropped.discard(drone)
                self._event(t, "rejoin", f"UAV {drone} rejoined the swarm", drone=drone)
        self._new_arrivals()

    def _new_arrivals(self) -> None:
        names = {w.id: w.name for w in self.mission.waypoints}
        while self._arrivals_seen < len(self.observer.arrivals):
            a = self.observer.arrivals[self._arrivals_seen]
            self._arrivals_seen += 1
            reading = "no reading" if a.reading is None else f"reading {a.reading:g}"
            self._event(a.t, "arrival", f"UAV {a.drone} arrived at {names.get(a.waypoint, a.waypoint)}, {reading}",
                        drone=a.drone, waypoint=a.waypoint, reading=a.reading)

    def on_position(self, drone: int, t: float, east: float, north: float, up: float, *,
                    in_air: bool | None = None, battery_pct: float | None = None, mode: str | None = None) -> None:
        """Where `drone` is at unix time `t` (metres from the mission home, ENU)."""
        d = self._drone(drone)
        values = [_number(v) for v in (t, east, north, up)]
        if d is None or any(v is None for v in values):
            return
        self._start(t)
        if d.position_t is not None and t < d.position_t:
            return  # an older fix (the channel and the truth file disagree on order): keep the newest
        d.east, d.north, d.up, d.position_t = east, north, up, t
        if in_air is None:
            in_air = up > 0.5
        d.in_air = bool(in_air)
        if battery_pct is not None and _number(battery_pct) is not None:
            d.battery_pct = float(battery_pct)
        if mode is not None:
            d.mode = str(mode)
        if d.in_air:
            d.add_track(east, north, self.track_step_m)
            if not d.airborne:
                d.airborne = True
                self._event(t, "takeoff", f"UAV {drone} took off", drone=drone)
            self._closest(d, t)
        elif d.airborne and up < 0.3:
            d.airborne = False
            self._event(t, "landed", f"UAV {drone} landed", drone=drone)

    def _closest(self, d: DroneView, t: float) -> None:
        assert d.east is not None and d.north is not None and d.up is not None
        for other in self.drones.values():
            if other is d or not other.in_air or other.position_t is None or abs(t - other.position_t) > SAME_TIME_S:
                continue
            assert other.east is not None and other.north is not None and other.up is not None
            dist = math.dist((d.east, d.north, d.up), (other.east, other.north, other.up))
            if self.closest is None or dist < self.closest["distance_m"]:
                self.closest = {"distance_m": round(dist, 2), "t": round(t, 3), "drones": sorted([d.id, other.id])}

    def on_truth(self, drone: int, record: Mapping[str, Any], t0_unix: float) -> None:
        """One record of the simulator's truth file (or a tlog track, `runner.tracks`)."""
        t = _number(record.get("t"))
        if t is None:
            return
        mode = record.get("mode_name") or record.get("mode")
        self.on_position(drone, t0_unix + t, record.get("east"), record.get("north"), record.get("up"),  # type: ignore[arg-type]
                         in_air=record.get("in_air") if isinstance(record.get("in_air"), bool) else None,
                         battery_pct=record.get("battery_pct"), mode=None if mode is None else str(mode))

    def on_record(self, drone: int, record: Mapping[str, Any]) -> None:
        """One companion log record of `drone` (`swarmot/log_kinds.py`)."""
        d = self._drone(drone)
        t = _number(record.get("t"))
        if d is None or t is None:
            return
        kind = record.get("kind")
        self.latency.feed(drone, [record])
        if kind in (LogKind.STATE, LogKind.START):
            phase = record.get("phase")
            if isinstance(phase, str):
                d.phase = phase
            battery = _number(record.get("battery_percent"))
            if battery is not None:
                d.battery_pct = battery
            if d.companion == "starting":
                d.companion = "running"
        elif kind == LogKind.VEHICLE_CONNECTED:
            d.link = "ok"
            d.companion = "running"
        elif kind == LogKind.VEHICLE_LINK:
            state = record.get("state")
            d.link = "lost" if state == "lost" else "ok"
            self._event(t, "link", f"UAV {drone}: vehicle link {state}", drone=drone, state=state)
        elif kind == LogKind.VEHICLE_UNREACHABLE:
            d.link = "lost"
        elif kind in (LogKind.FENCE_BREACH, LogKind.FENCE_REFUSED):
            breach = kind == LogKind.FENCE_BREACH
            what = "outside the fence: returning" if breach else "a goto outside the fence refused"
            self._event(t, "fence", f"UAV {drone}: {what}", drone=drone, detail=str(kind))
        elif kind == LogKind.PEER_SILENT:
            peer = record.get("drone")
            if isinstance(peer, int) and not isinstance(peer, bool) and peer in self.drones:
                first = not self._silent_claims.get(peer)
                self._silent_claims.setdefault(peer, set()).add(drone)
                if first:
                    self._event(t, "silent", f"UAV {peer} declared silent (by UAV {drone})", drone=peer, by=drone)
        elif kind == LogKind.SILENCE_REFUTED:
            peer = record.get("drone")
            if isinstance(peer, int) and peer in self._silent_claims:
                self._silent_claims[peer].discard(drone)
        elif kind == LogKind.EXIT:
            code = record.get("code")
            reason = record.get("reason")
            d.companion = f"exit {code}" + (f" ({reason})" if reason else "")
            self._event(t, "exit", f"UAV {drone}: companion exited ({reason or code})", drone=drone, code=code)

    def on_exit(self, drone: int, code: int, t: float) -> None:
        """The companion process of `drone` ended with `code` (a crash leaves no EXIT record)."""
        d = self._drone(drone)
        if d is None or d.companion.startswith("exit"):
            return
        d.companion = f"exit {code}"
        self._event(t, "exit", f"UAV {drone}: companion exited with code {code}", drone=drone, code=code)

    # -- views ------------------------------------------------------------------------------

    def events_since(self, index: int) -> list[dict[str, Any]]:
        return self.events[max(0, index):]

    def silent(self) -> list[int]:
        """Drones some peer declared silent and no one has heard since, or dropped as silent."""
        out = {d for d, by in self._silent_claims.items() if by}
        out |= {d for d, s in self.observer.state.members().items() if not s.active and s.cause == DropCause.SILENT}
        return sorted(out)

    def _mission_json(self) -> dict[str, Any]:
        m = self.mission
        fence = m.geofence
        zones = []
        for z in fence.zones:
            zone: dict[str, Any] = {"inclusion": z.inclusion}
            if z.center is not None:
                zone.update(center=list(z.center), radius_m=z.radius_m)
            else:
                zone["points"] = [list(p) for p in z.points]
            zones.append(zone)
        return {"name": m.name, "id": m.id, "strategy": self.strategy, "altitude_m": m.altitude_m,
                "acceptance_radius_m": m.acceptance_radius_m,
                "fence": {"zones": zones, "ceiling_m": fence.ceiling_m, "floor_m": fence.floor_m,
                          "derived": fence.derived},
                "waypoints": [{"id": w.id, "name": w.name, "east": round(w.east, 2), "north": round(w.north, 2),
                               "importance": w.importance} for w in m.waypoints],
                "launch": [{"drone": d.id, "east": round(m.slot(d.id)[0], 2), "north": round(m.slot(d.id)[1], 2)}
                           for d in m.drones]}

    def _waypoints(self) -> list[dict[str, Any]]:
        claimed: dict[int, list[int]] = {}
        for drone, wp in self.observer.targets().items():
            claimed.setdefault(wp, []).append(drone)
        visits: dict[int, list[dict[str, Any]]] = {}
        for a in self.observer.arrivals:
            visits.setdefault(a.waypoint, []).append({"drone": a.drone, "t": round(a.t, 3), "reading": a.reading})
        readings = self.observer.state.readings()
        out = []
        for w in self.mission.waypoints:
            v = visits.get(w.id, [])
            state = "visited" if v or self.observer.state.is_visited(w.id) else "claimed" if w.id in claimed else "free"
            out.append({"id": w.id, "state": state, "claimed_by": sorted(claimed.get(w.id, [])), "visited": v,
                        "reading": readings.get(w.id), "importance": w.importance})
        return out

    def _drone_json(self, d: DroneView, t: float, track_index: int) -> dict[str, Any]:
        start, points = d.track_from(track_index)
        heard = self.observer.last_heard.get(d.id)
        newest = self._recent[-1] if self._recent else None
        status = self.observer.state.status(d.id)
        return {"id": d.id, "east": d.east, "north": d.north, "up": None if d.up is None else round(d.up, 1),
                "position_age_s": None if d.position_t is None else round(max(0.0, t - d.position_t), 1),
                "in_air": d.in_air, "mode": d.mode, "phase": d.phase, "battery_pct": d.battery_pct,
                "target": self._targets.get(d.id),
                "link": d.link, "radio_age_s": None if heard is None else round(max(0.0, t - heard), 1),
                # against the newest datagram, not the clock: a listener that is behind (a busy
                # runner) makes every drone equally old, and that is not one drone's silence
                "radio_quiet": heard is not None and newest is not None and newest - heard > RADIO_QUIET_S,
                "in_swarm": None if status is None else status.active,
                "companion": d.companion, "visited": self.observer.visited_count(d.id),
                "track_start": start, "track": points, "track_end": d.track_total}

    def _latency(self, t: float) -> tuple[dict[str, Any], dict[str, Any]]:
        """Report latency over the window and over the whole flight, recomputed at most once a
        second or when new deliveries came (tens of thousands at 50 drones: several viewers
        must not sort them each at 2 Hz)."""
        key = (len(self.latency.deliveries), int(t))
        if self._latency_cache is None or self._latency_cache[0] != key:
            window = summarize(self.latency.deliveries, since=t - LATENCY_WINDOW_S).as_dict()
            whole = summarize(self.latency.deliveries).as_dict()
            self._latency_cache = (key, window, whole)
        return self._latency_cache[1], self._latency_cache[2]

    def channel(self, t: float) -> dict[str, Any]:
        """The swarm channel. The rate is over the last RATE_WINDOW_S (or since the first
        datagram, if later); `heard_age_s` says how old the newest datagram is (a listener that
        is behind shows here, not as a silent swarm)."""
        newest = self._recent[-1] if self._recent else None
        recent = sum(1 for x in self._recent if x > t - RATE_WINDOW_S)
        span = RATE_WINDOW_S if self._first_datagram is None else min(RATE_WINDOW_S, t - self._first_datagram)
        lat, whole = self._latency(t)

        return {"datagrams": self.datagrams, "accepted": self.observer.accepted,
                "datagrams_per_s": round(recent / span, 1) if span >= 1.0 else None,
                "heard_age_s": None if newest is None else round(max(0.0, t - newest), 1),
                "rejected": {str(k): v for k, v in sorted(self.observer.rejected.items(), key=lambda kv: str(kv[0]))},
                "latency": {"window_s": LATENCY_WINDOW_S, **lat}, "latency_all": whole,
                "silent": self.silent(), "closest": self.closest}

    def snapshot(self, t: float, cursor: Cursor | None = None) -> dict[str, Any]:
        """The page's state at unix time `t`; with the previous snapshot's `cursor`, only the
        events and track points added since (everything else is always whole)."""
        self._sync(t)  # packets fed to the observer directly count too
        full = cursor is None
        events_from = 0 if cursor is None else int(cursor.get("events", 0))
        tracks = {} if cursor is None else cursor.get("tracks", {})
        drones = [self._drone_json(d, t, int(tracks.get(str(d.id), tracks.get(d.id, 0))))
                  for d in sorted(self.drones.values(), key=lambda d: d.id)]
        visited = sum(1 for w in self.mission.waypoints if self.observer.state.is_visited(w.id))
        doc: dict[str, Any] = {
            "full": full, "t": round(t, 3), "elapsed_s": None if self.t0 is None else round(t - self.t0, 1),
            "strategy": self.strategy, "visited": visited, "total": len(self.mission.waypoints),
            "drones": drones, "waypoints": self._waypoints(), "channel": self.channel(t),
            "events": self.events_since(events_from),
            "cursor": {"events": len(self.events), "tracks": {str(d.id): d.track_total for d in self.drones.values()}},
        }
        if full:
            doc["mission"] = self._mission_doc
        return doc


__all__ = ["Cursor", "DroneView", "LiveModel"]
