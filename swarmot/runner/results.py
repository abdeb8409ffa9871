"""Results of a run (pure): simulator ground truth, swarm reports and companion logs in, the
paper's Table I and a `results.json` document out.

Two distances per drone, both horizontal and both from the simulator's ground truth (never from
the companions' own telemetry):

* **between waypoints** — the paper's Table I measure ("the distances each UAV traveled
  between waypoints"): the truth path from the drone's first arrival at its first waypoint to
  its arrival at its last one. A drone that visited fewer than two waypoints flew 0 m here.
* **flown** — the whole flight, take-off to touch-down, including the legs from and back to
  home (`sitl.truth.flown_distance`).

The track geometry (take-off, touch-down, arrivals along a path) is `swarmot.audit.truth`; this
module assembles the results and prints them.

Separation and ceiling (`swarmot.audit.separation`, from the same tracks): the closest any two
airborne drones came and the highest any drone flew. A strategy whose drones came closer than
the mission's `min_separation_m` or flew above its `max_altitude_m` is not complete, whatever
else it achieved; `incomplete_because` lists every reason a strategy is not complete.

The geofence (`swarmot.audit.fence`, from the same tracks, against `mission.geofence`): each
strategy's `"fence"` holds the fence itself (zones in the mission's ENU metres and in lat/lon,
ceiling, floor, whether it was derived) and every breach with what the autopilot did; a
strategy with any breach is not complete either.

Times: the simulator's truth clock starts when it printed "ready" (`sim_start`, unix seconds,
measured by the runner); mission start is the first take-off of any drone, mission end the last
touch-down. Visit and chemical-find times are seconds since mission start.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from sitl.truth import flown_distance
from swarmot.audit import deliveries, hover_visits, min_visit_s, repeated_waypoints, separation_verdict, summarize
from swarmot.audit.fence import FenceVerdict, fence_verdict
from swarmot.audit.flown import Claim, FlownVerdict, flown_verdict
from swarmot.audit.separation import SeparationVerdict
from swarmot.audit.truth import between_waypoints_distance, landed, takeoff_t, touchdown_t
from swarmot.companion.log_schema import first_arrivals
from swarmot.exit_codes import DECIDED, ExitCode
from swarmot.geo import LocalFrame
from swarmot.log_kinds import LogKind
from swarmot.mission.fence import Geofence
from swarmot.mission.model import STRATEGIES, Mission
from swarmot.mission.summary import waypoints_in_sources

PAPER_TABLE_I = {"greedy": {1: 255.0, 2: 122.0, 3: 49.0, "total": 426.0},
                 "ot": {1: 108.0, 2: 59.0, 3: 179.0, "total": 346.0}}
PAPER_RATIO = PAPER_TABLE_I["ot"]["total"] / PAPER_TABLE_I["greedy"]["total"]
STRATEGY_TITLES = {"ot": "OT", "greedy": "greedy"}
TABLE_ORDER = STRATEGIES[::-1]  # the paper's Table I: greedy, then OT


@dataclass(frozen=True)
class Visit:
    """`drone` reached `waypoint` at unix time `t` and read `reading` (None: no sensor value)."""

    drone: int
    waypoint: int
    t: float
    reading: float | None = None
    source: str = "swarm"  # "swarm" (observer) or "log" (companion log)


@dataclass
class DroneRun:
    drone: int
    truth: list[dict] = field(default_factory=list)
    exit_code: int | None = None
    log_events: list[dict] = field(default_factory=list)
    stderr_tail: str = ""
    stopped: bool = False  # the runner stopped it (timeout, Ctrl-C): its exit code is no crash

    @property
    def crashed(self) -> bool:
        return self.exit_code not in (ExitCode.OK, None, *DECIDED) and not self.stopped


@dataclass
class StrategyRun:
    """Everything the runner collected for one strategy (no file or socket handles)."""

    strategy: str
    drones: dict[int, DroneRun]
    visits: list[Visit] = field(default_factory=list)  # from the swarm observer
    sim_start: float | None = None  # unix time of truth t = 0
    launched_at: float | None = None  # unix time the companions were started
    timeout_s: float | None = None
    timed_out: bool = False
    interrupted: bool = False
    errors: list[str] = field(default_factory=list)
    faults: list[dict[str, Any]] = field(default_factory=list)  # injected with --fault
    operator: list[dict[str, Any]] = field(default_factory=list)  # commands the runner's operator sent
    files: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)


# --------------------------------------------------------------------------- companion logs


def visits_from_log(drone: int, events: Iterable[Mapping[str, Any]]) -> list[Visit]:
    """The drone's own ARRIVED reports from its companion log, first per waypoint
    (`swarmot.companion.log_schema` says what the records hold)."""
    return [Visit(drone, a.waypoint, a.t, a.reading, source="log") for a in first_arrivals(events, drone)]


def merge_visits(swarm: Iterable[Visit], logs: Iterable[Visit]) -> list[Visit]:
    """One visit per (drone, waypoint): the earliest time, a real reading over None."""
    best: dict[tuple[int, int], Visit] = {}
    for v in [*swarm, *logs]:
        key = (v.drone, v.waypoint)
        old = best.get(key)
        if old is None:
            best[key] = v
            continue
        t = min(old.t, v.t)
        reading = old.reading if old.reading is not None else v.reading
        if old.reading is not None and v.reading is not None:
            reading = max(old.reading, v.reading)
        source = old.source if old.t <= v.t else v.source
        best[key] = Visit(v.drone, v.waypoint, t, reading, source)
    return sorted(best.values(), key=lambda v: (v.t, v.drone, v.waypoint))


# --------------------------------------------------------------------------- summaries


def mission_waypoints(mission: Mission) -> list[dict[str, Any]]:
    chemical = {w.id for w in waypoints_in_sources(mission)}
    return [{"id": w.id, "name": w.name, "east": round(w.east, 3), "north": round(w.north, 3),
             "chemical": w.id in chemical} for w in mission.waypoints]


def _round(value: float | None, digits: int = 1) -> float | None:
    return None if value is None else round(value, digits)


def find_threshold(mission: Mission) -> float:
    """The reading above which a waypoint counts as a chemical find.

    Binary sensor (the paper's): any positive reading. Concentration sensor: the reading at the
    edge of the weakest source's radius, strength * exp(-1/2), so "found" means about the same
    as "within a source's radius" (the orange waypoints of the map) rather than "a trace".
    """
    if mission.world.sensor.model == "concentration" and mission.world.sources:
        return min(src.strength for src in mission.world.sources) * math.exp(-0.5)
    return 0.0


def separation_limits(mission: Mission) -> tuple[float, float]:
    """The mission's minimum separation and ceiling, metres."""
    return float(mission.min_separation_m), float(mission.max_altitude_m)


def separation_of(mission: Mission, run: StrategyRun) -> SeparationVerdict:
    """The strategy's separation and ceiling verdict, from its tracks alone."""
    min_separation, ceiling = separation_limits(mission)
    return separation_verdict({d.drone: d.truth for d in run.drones.values()}, min_separation, ceiling)


def flown_of(mission: Mission, run: StrategyRun, reported: Iterable[Visit]) -> FlownVerdict:
    """Which reported visits the reporter's own track backs (`swarmot.audit.flown`): report
    times are unix seconds, tracks count from `sim_start` (unknown: the time is not checked)."""
    def track_t(t: float) -> float | None:
        return None if run.sim_start is None else t - run.sim_start

    claims = [Claim(v.drone, v.waypoint, track_t(v.t)) for v in reported]
    return flown_verdict(claims, {d.drone: d.truth for d in run.drones.values()},
                         {w.id: (w.east, w.north) for w in mission.waypoints},
                         radius_m=mission.acceptance_radius_m)


def fence_of(mission: Mission, run: StrategyRun) -> FenceVerdict:
    """The strategy's geofence verdict: every breach of `mission.geofence`, from its tracks alone."""
    return fence_verdict({d.drone: d.truth for d in run.drones.values()}, mission.geofence)


FENCE_LOG_KINDS = (LogKind.FENCE_HELD, LogKind.FENCE_REFUSED, LogKind.FENCE_BREACH, LogKind.FENCE_OUTSIDE)


def fence_words(run: StrategyRun, since: Callable[[float], float | None]) -> dict[str, list[dict[str, Any]]]:
    """What the companions said of the fence in their logs: who holds it on board (the
    autopilot's read-back), every goto they refused, every breach they noticed (their own
    telemetry; the audit's breaches are ground truth), waypoints they left out."""
    out: dict[str, list[dict[str, Any]]] = {k.value: [] for k in FENCE_LOG_KINDS}
    for d in sorted(run.drones.values(), key=lambda d: d.drone):
        for e in d.log_events:
            if e.get("kind") in out:
                fields = {k: v for k, v in e.items() if k not in ("kind", "t")}
                t = e.get("t")
                out[e["kind"]].append({"drone": d.drone, "t_s": since(t) if isinstance(t, (int, float)) else None,
                                       **fields})
    return out


def _geo(frame: LocalFrame, east: float, north: float) -> list[float]:
    g = frame.to_geo(east, north)
    return [round(g.lat, 8), round(g.lon, 8)]


def fence_document(geofence: Geofence, frame: LocalFrame) -> dict[str, Any]:
    """The fence as results.json holds it: each zone in ENU metres from home and in lat/lon."""
    zones: list[dict[str, Any]] = []
    for z in geofence.zones:
        zone: dict[str, Any] = {"inclusion": z.inclusion}
        if z.center is not None:
            zone |= {"shape": "circle", "center": [round(z.center[0], 3), round(z.center[1], 3)],
                     "center_geo": _geo(frame, *z.center), "radius_m": z.radius_m}
        else:
            zone |= {"shape": "polygon", "points": [[round(e, 3), round(n, 3)] for e, n in z.points],
                     "points_geo": [_geo(frame, e, n) for e, n in z.points]}
        zones.append(zone)
    return {"derived": geofence.derived, "margin_m": geofence.margin_m if geofence.derived else None,
            "ceiling_m": geofence.ceiling_m, "floor_m": geofence.floor_m, "zones": zones,
            "description": geofence.describe()}


def strategy_summary(mission: Mission, run: StrategyRun) -> dict[str, Any]:
    """The results.json section of one strategy."""
    threshold = find_threshold(mission)
    log_visits = [v for d in run.drones.values() for v in visits_from_log(d.drone, d.log_events)]
    reported = merge_visits(run.visits, log_visits)
    evidence = flown_of(mission, run, reported)
    backed = {(c.drone, c.waypoint) for c in evidence.flown}
    visits = [v for v in reported if (v.drone, v.waypoint) in backed]  # a visit counts when it was flown
    by_key = {(v.drone, v.waypoint): v for v in reported}
    positions = {w.id: (w.east, w.north) for w in mission.waypoints}
    names = {w.id: w.name for w in mission.waypoints}
    tolerance = mission.acceptance_radius_m + 0.5

    takeoffs = [t for d in run.drones.values() if (t := takeoff_t(d.truth)) is not None]
    touchdowns = [touchdown_t(d.truth) for d in run.drones.values() if takeoff_t(d.truth) is not None]
    first_takeoff = min(takeoffs) if takeoffs else None
    start_unix: float | None
    if run.sim_start is not None and first_takeoff is not None:
        start_unix = run.sim_start + first_takeoff
    else:
        start_unix = run.launched_at
    mission_time = None
    landed_at = [t for t in touchdowns if t is not None]
    if first_takeoff is not None and touchdowns and len(landed_at) == len(touchdowns):
        mission_time = max(landed_at) - first_takeoff

    def since(t: float) -> float | None:
        return None if start_unix is None else round(t - start_unix, 2)

    drones: dict[str, Any] = {}
    total_flown = 0.0
    total_between = 0.0
    for drone_id in sorted(run.drones):
        d = run.drones[drone_id]
        own = [v for v in visits if v.drone == drone_id]
        points = [positions[v.waypoint] for v in own if v.waypoint in positions]
        flown = flown_distance(d.truth) if d.truth else 0.0
        between = between_waypoints_distance(d.truth, points, tolerance)
        total_flown += flown
        total_between += between
        last = d.truth[-1] if d.truth else {}
        drones[str(drone_id)] = {
            "distance_m": round(flown, 1),
            "between_waypoints_m": round(between, 1),
            "visited": [{"waypoint": v.waypoint, "name": names.get(v.waypoint, f"WP{v.waypoint}"),
                         "t_s": since(v.t), "reading": v.reading} for v in own],
            "visited_count": len(own),
            "exit_code": d.exit_code,
            "landed": landed(d.truth),
            "battery_end_pct": last.get("battery_pct"),
            "takeoff_t_s": _round(None if (t0 := takeoff_t(d.truth)) is None or first_takeoff is None
                                  else t0 - first_takeoff, 2),
            "stopped_by_runner": d.stopped,
            **({"stderr_tail": d.stderr_tail} if d.stderr_tail and d.crashed else {}),
        }
    visited_ids = {v.waypoint for v in visits}
    unvisited = [w.id for w in mission.waypoints if w.id not in visited_ids]
    finds = []
    seen: set[int] = set()
    for v in visits:
        if v.reading is not None and v.reading > threshold and v.waypoint not in seen:
            seen.add(v.waypoint)
            finds.append({"waypoint": v.waypoint, "name": names.get(v.waypoint, f"WP{v.waypoint}"),
                          "drone": v.drone, "t_s": since(v.t), "reading": v.reading})
    survey_time = None
    if visits and start_unix is not None and not unvisited:
        survey_time = round(max(v.t for v in visits) - start_unix, 2)
    crashed = [d.drone for d in sorted(run.drones.values(), key=lambda d: d.drone) if d.crashed]
    repeated = repeated_visits(mission, run, visits)
    separation = separation_of(mission, run)
    fence = fence_of(mission, run)
    unclean = [f"{d.drone}" + (f" (exit {d.exit_code})" if d.exit_code is not None else "")
               for d in sorted(run.drones.values(), key=lambda d: d.drone)
               if d.exit_code not in (0, ExitCode.OPERATOR) and not d.crashed]
    ordered = sorted({o["command"] for o in run.operator})
    obeyed = [d.drone for d in sorted(run.drones.values(), key=lambda d: d.drone) if d.exit_code == ExitCode.OPERATOR]
    because = ([f"waypoints not visited: {', '.join(map(str, unvisited))}"] if unvisited else []) \
        + (["timed out"] if run.timed_out else []) + (["interrupted"] if run.interrupted else []) \
        + ([f"the operator ordered {', '.join(ordered)}: drones {', '.join(map(str, obeyed)) or 'none'} "
            "returned or landed on it"] if ordered else []) \
        + ([f"companions crashed: {', '.join(map(str, crashed))}"] if crashed else []) \
        + ([f"companions did not exit cleanly: {', '.join(map(str, unclean))}"] if unclean else []) \
        + ([f"waypoints visited more than once: {', '.join(str(r['waypoint']) for r in repeated)}"]
           if repeated else []) \
        + evidence.reasons() + [f"error: {e}" for e in run.errors] + separation.reasons() + fence.reasons()
    complete = not because
    not_flown = [{"drone": u.claim.drone, "waypoint": u.claim.waypoint,
                  "name": names.get(u.claim.waypoint, f"WP{u.claim.waypoint}"),
                  "t_s": since(by_key[(u.claim.drone, u.claim.waypoint)].t),
                  "reading": by_key[(u.claim.drone, u.claim.waypoint)].reading,
                  "why": u.why, "closest_m": u.closest_m} for u in evidence.unflown]
    latency = summarize(deliveries({d.drone: d.log_events for d in run.drones.values()}))
    return {
        "strategy": run.strategy,
        "complete": complete,
        "incomplete_because": because,
        "timed_out": run.timed_out,
        "interrupted": run.interrupted,
        "errors": list(run.errors),
        "faults": list(run.faults),
        "operator": {"commands": list(run.operator), "obeyed_by": obeyed},
        "mission_time_s": _round(mission_time, 2),
        "survey_time_s": survey_time,
        "timeout_s": _round(run.timeout_s, 1),
        "started_at": start_unix,
        "total_distance_m": round(total_flown, 1),
        "total_between_waypoints_m": round(total_between, 1),
        "drones": drones,
        "visit_order": [{"drone": v.drone, "waypoint": v.waypoint, "t_s": since(v.t), "reading": v.reading}
                        for v in visits],
        "unvisited": unvisited,
        "reported_not_flown": not_flown,
        "visited_more_than_once": repeated,
        "separation": separation.as_dict(),
        "fence": {**fence_document(mission.geofence, mission.frame), **fence.to_dict(),
                  "companions": fence_words(run, since)},
        "report_latency": latency.as_dict(),
        "chemical_finds": finds,
        "find_threshold": round(threshold, 4),
        "crashed_drones": crashed,
        "settings": dict(run.settings),
        "files": dict(run.files),
    }


def repeated_visits(mission: Mission, run: StrategyRun, visits: Sequence[Visit]) -> list[dict[str, Any]]:
    """Every waypoint visited more than once: by the swarm's ARRIVED reports, or by the
    vehicles' true tracks (a stop there as long as a dwell), whichever saw it."""
    names = {w.id: w.name for w in mission.waypoints}
    positions = {w.id: (w.east, w.north) for w in mission.waypoints}
    by_reports = repeated_waypoints((v.drone, v.waypoint) for v in visits)
    hovers = [(d.drone, w) for d in run.drones.values()
              for w, _, _ in hover_visits(d.truth, positions, radius_m=mission.acceptance_radius_m,
                                          min_s=min_visit_s(mission.dwell_s))]
    by_truth = repeated_waypoints(hovers)
    return [{"waypoint": w, "name": names.get(w, f"WP{w}"), "by_reports": by_reports.get(w, []),
             "by_truth": by_truth.get(w, [])} for w in sorted(set(by_reports) | set(by_truth))]


def comparison(strategies: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {"paper": {"ot_m": PAPER_TABLE_I["ot"]["total"], "greedy_m": PAPER_TABLE_I["greedy"]["total"],
                                     "ratio": round(PAPER_RATIO, 3)}}
    ot, greedy = strategies.get("ot"), strategies.get("greedy")
    if ot and greedy:
        for key, name in (("total_between_waypoints_m", "ratio_between_waypoints"),
                          ("total_distance_m", "ratio_flown")):
            out[name] = round(ot[key] / greedy[key], 3) if greedy[key] else None
        if ot.get("mission_time_s") and greedy.get("mission_time_s"):
            out["ratio_mission_time"] = round(ot["mission_time_s"] / greedy["mission_time_s"], 3)
    return out


def results_document(mission: Mission, runs: Sequence[StrategyRun],
                     extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The whole results.json document."""
    strategies = {run.strategy: strategy_summary(mission, run) for run in runs}
    return {
        "format": "swarmot-run-results/1",
        "mission": {
            "name": mission.name, "id": mission.id, "source": mission.source,
            "home": {"lat": mission.home.lat, "lon": mission.home.lon, "alt": mission.home.alt},
            "drones": [d.id for d in mission.drones],
            "waypoints": mission_waypoints(mission),
            "acceptance_radius_m": mission.acceptance_radius_m,
            **dict(zip(("min_separation_m", "max_altitude_m"), separation_limits(mission), strict=True)),
        },
        **(dict(extra) if extra else {}),
        "strategies": strategies,
        "comparison": comparison(strategies),
        "complete": bool(strategies) and all(s["complete"] for s in strategies.values()),
    }


# --------------------------------------------------------------------------- Table I


def _m(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f} m"


def _s(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f} s"


def _no_find(strategy: Mapping[str, Any], waypoint: int) -> str:
    """Why a waypoint has no chemical find: "no reading" when every visit there took none
    (`reading: null`: no sensor, or none in time), else "not found"."""
    readings = [v.get("reading") for v in strategy.get("visit_order", []) if v.get("waypoint") == waypoint]
    return "no reading" if readings and all(r is None for r in readings) else "not found"


def table_one(results: Mapping[str, Any]) -> str:
    """The paper's Table I for this run's world, plus mission times and chemical finds."""
    strategies: Mapping[str, Any] = results.get("strategies", {})
    order = [s for s in TABLE_ORDER if s in strategies] + [s for s in strategies if s not in TABLE_ORDER]
    if not order:
        return "no strategy was flown"
    drones = sorted({int(d) for s in order for d in strategies[s]["drones"]})
    title = STRATEGY_TITLES
    col = 11
    width = col * len(order)
    head1 = f"{'':<10}" + f"{'between waypoints':^{width}}" + "  " + f"{'flown in total':^{width}}"
    head2 = f"{'UAV':<10}" + "".join(f"{title.get(s, s):>{col}}" for s in order) + "  " + \
            "".join(f"{title.get(s, s):>{col}}" for s in order)
    lines = [f"Table I: distance travelled per UAV ({results.get('mission', {}).get('name', '')}; "
             f"{results.get('tracks', 'simulator ground truth')}, horizontal)", head1, head2, "-" * len(head2)]
    for d in drones:
        cells_b = "".join(f"{_m(strategies[s]['drones'].get(str(d), {}).get('between_waypoints_m')):>{col}}"
                          for s in order)
        cells_f = "".join(f"{_m(strategies[s]['drones'].get(str(d), {}).get('distance_m')):>{col}}" for s in order)
        lines.append(f"{d:<10}{cells_b}  {cells_f}")
    lines.append("-" * len(head2))
    tot_b = "".join(f"{_m(strategies[s]['total_between_waypoints_m']):>{col}}" for s in order)
    tot_f = "".join(f"{_m(strategies[s]['total_distance_m']):>{col}}" for s in order)
    lines.append(f"{'Total':<10}{tot_b}  {tot_f}")
    comp = results.get("comparison", {})
    if "ratio_between_waypoints" in comp:
        rb, rf = comp.get("ratio_between_waypoints"), comp.get("ratio_flown")
        lines.append(f"OT/greedy: {rb if rb is None else f'{rb:.2f}'} between waypoints, "
                     f"{rf if rf is None else f'{rf:.2f}'} flown in total "
                     f"(paper: 346 m / 426 m = {PAPER_RATIO:.2f})")
    lines.append("")
    lines.append("Routes (waypoints in visiting order):")
    for s in order:
        routes = [f"UAV {d}: "
                  + (" > ".join(str(v["waypoint"]) for v in strategies[s]["drones"][str(d)]["visited"]) or "-")
                  for d in drones if str(d) in strategies[s]["drones"]]
        if len(routes) <= 4:
            lines.append(f"  {title.get(s, s):<7}" + ";  ".join(routes))
        else:  # one line per drone for bigger swarms
            lines.extend(f"  {title.get(s, s) if k == 0 else '':<7}{r}" for k, r in enumerate(routes))
    lines.append("Mission time (first take-off to last touch-down): " + ", ".join(
        f"{title.get(s, s)} {_s(strategies[s]['mission_time_s'])}"
        + ("" if strategies[s]["complete"] else " (INCOMPLETE)") for s in order))
    lines.append(f"Separation and ceiling ({results.get('tracks', 'simulator ground truth')}, 3-D while both airborne; "
                 "seconds on the tracks' clock):")
    for s in order:
        sep = strategies[s].get("separation")
        if sep:
            lines.append(f"  {title.get(s, s):<7}{sep['summary']}")
    fences = [(s, strategies[s]["fence"]) for s in order if strategies[s].get("fence")]
    if fences:
        lines.append(f"Geofence ({results.get('tracks', 'simulator ground truth')}; "
                     "seconds on the tracks' clock):")
        lines.extend(f"  {title.get(s, s):<7}{f['summary']}" for s, f in fences)
    lines.append("Chemical found (seconds after first take-off):")
    chem = results.get("mission", {}).get("waypoints", [])
    names = {w["id"]: w["name"] for w in chem}
    expected = [w["id"] for w in chem if w.get("chemical")]
    found_ids = sorted({f["waypoint"] for s in order for f in strategies[s]["chemical_finds"]} | set(expected))
    if not found_ids:
        lines.append("  none")
    for wp in found_ids:
        cells = []
        for s in order:
            find = next((f for f in strategies[s]["chemical_finds"] if f["waypoint"] == wp), None)
            cells.append(f"{title.get(s, s)} " + (_no_find(strategies[s], wp) if find is None
                                                  else f"{_s(find['t_s'])} by UAV {find['drone']}"))
        lines.append(f"  {names.get(wp, f'WP{wp}'):<6} " + ";  ".join(cells))
    for s in order:
        st = strategies[s]
        latency = st.get("report_latency") or {}
        if latency.get("deliveries"):
            lines.append(f"{title.get(s, s)}: report latency p50 {latency['p50_s']:.3f} s, "
                         f"p99 {latency['p99_s']:.3f} s, "
                         f"max {latency['max_s']:.3f} s over {latency['deliveries']} deliveries")
        for u in st.get("reported_not_flown", []):
            closest = "" if u.get("closest_m") is None else f", its track came no closer than {u['closest_m']:g} m"
            lines.append(f"{title.get(s, s)}: REPORTED, NOT FLOWN: {u['name']} by UAV {u['drone']} at "
                         f"{_s(u['t_s'])} ({u['why']}{closest}): not counted as a visit")
        if st["unvisited"]:
            lines.append(f"{title.get(s, s)}: waypoints not visited: {', '.join(map(str, st['unvisited']))}")
        for rep in st.get("visited_more_than_once", []):
            seen = [f"reports by UAV {', '.join(map(str, rep['by_reports']))}" if rep["by_reports"] else "",
                    f"ground truth: stops by UAV {', '.join(map(str, rep['by_truth']))}" if rep["by_truth"] else ""]
            lines.append(f"{title.get(s, s)}: VISITED MORE THAN ONCE: {rep['name']} ("
                         + "; ".join(x for x in seen if x) + ")")
        sep = st.get("separation") or {}
        for pair in sep.get("violations", [])[:10]:
            lines.append(f"{title.get(s, s)}: SEPARATION BROKEN: UAV {pair['drones'][0]} and UAV {pair['drones'][1]} "
                         f"{pair['distance_m']:.1f} m apart at {pair['t']:.1f} s")
        if len(sep.get("violations", [])) > 10:
            more = len(sep["violations"]) - 10
            lines.append(f"{title.get(s, s)}: SEPARATION BROKEN: {more} more pairs (results.json)")
        for peak in sep.get("altitude_breaches", []):
            lines.append(f"{title.get(s, s)}: CEILING BROKEN: UAV {peak['drone']} at {peak['up']:.1f} m "
                         f"(at {peak['t']:.1f} s, ceiling {sep['max_altitude_m']:g} m)")
        for b in (st.get("fence") or {}).get("breaches", [])[:10]:
            lines.append(f"{title.get(s, s)}: FENCE BROKEN: {b['summary']}")
        if len((st.get("fence") or {}).get("breaches", [])) > 10:
            lines.append(f"{title.get(s, s)}: FENCE BROKEN: {len(st['fence']['breaches']) - 10} more breaches "
                         "(results.json)")
        for err in st["errors"]:
            lines.append(f"{title.get(s, s)}: {err}")
    return "\n".join(lines)
