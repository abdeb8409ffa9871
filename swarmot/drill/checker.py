"""The drill's verdict from what the run left behind (pure: records in, verdict out).

Inputs are plain data — the companions' durable logs, the simulator's ground truth, the
processes' exit codes, the nft counters read from each drone namespace, the kernel's UDP
receive-error counters, the attacker's manifest and the drill's own event log — so every
rule here is unit-tested without namespaces or processes.

Mission checks (every scenario):

* every companion ended with "mission complete" (exit record and process code 0);
* every waypoint was reported ARRIVED exactly once, none is left unvisited, and every
  surviving companion's final state has every waypoint visited, each by exactly one drone;
* no reading lost: every reading a drone recorded (its `reading` record and the raw value of
  its ARRIVED report) is in every surviving companion's final state, unchanged;
* ground truth agrees: each ARRIVED is backed by a hover of that very vehicle at that waypoint
  (in the air, within the acceptance radius, nearly still), and no waypoint was hovered at in
  two separate visits;
* no forged content was ever applied (the attacker's marked readings / versions never appear
  in a `report_received` record or a final state);
* reported visits flown (`swarmot.audit.flown`): every ARRIVED the swarm believed is backed by
  the claimed drone's own track, except exactly the insider's ARRIVED forgeries of the attack
  scenario, which must come out "reported, not flown" (the waypoints they took away are the
  only ones allowed to stay unvisited: the honest verdict is "not complete because of them").

Scenario checks (`Expect`): measured loss close to the configured one; battery dropout then a
JOIN and more ARRIVED reports after the swap (or, if the others had already taken every
waypoint, a note saying so); two boots and a resume after a SIGKILL; vehicle link lost then
restored; every hostile packet that nft counted into a drone namespace was rejected by that
drone (replays as "replay" / "stale"; forged packets and an earlier flight's packets, which
carry a valid mission key but another flight's, as "tag"; a key holder's packets each under the
reason its sub-kind aims at: "payload", "future", "sender", "drone", "waypoint" or "jump" (a
status version at the cap), and no drone was grounded by one (no `cannot_report` record).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from swarmot.audit import hover_visits, min_visit_s
from swarmot.audit.fence import fence_verdict
from swarmot.audit.flown import Claim, FlownVerdict, flown_verdict
from swarmot.companion.log_schema import arrivals, reported_arrivals
from swarmot.drill.attack import FORGED_READING_MIN, INSIDER_KINDS, INSIDER_OUTSIDERS, is_forged_content
from swarmot.drill.drill_scenarios import Scenario, resolved
from swarmot.drill.nft import attack_comment, measured_loss
from swarmot.exit_codes import ExitCode
from swarmot.log_kinds import LogKind
from swarmot.swarm import NO_READING, reading_to_raw

REPLAY_REASONS = ("replay", "stale")
TAG_REASON = "tag"
REJOIN_GRACE_S = 8.0  # swap -> JOIN -> arm -> take off -> first arrival, at drill speeds


@dataclass(frozen=True)
class MissionFacts:
    waypoints: dict[int, tuple[float, float]]  # id -> (east, north), metres from home
    drones: tuple[int, ...]
    dwell_s: float = 0.5
    acceptance_radius_m: float = 1.5
    fence: Any = None  # the mission's `Geofence` (None: no fence check)


@dataclass
class RunData:
    scenario: Scenario  # resolved (drone ids, not ranks)
    mission: MissionFacts
    logs: dict[int, list[dict]]
    truth: dict[int, list[dict]] = field(default_factory=dict)
    exit_codes: dict[int, int | None] = field(default_factory=dict)
    counters: dict[int, dict[str, int]] = field(default_factory=dict)
    udp_errors: dict[int, int] = field(default_factory=dict)
    attacker: dict | None = None
    events: list[dict] = field(default_factory=list)


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str = ""


@dataclass
class Verdict:
    scenario: str
    checks: list[Check]
    metrics: dict[str, Any]
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    def failures(self) -> list[Check]:
        return [c for c in self.checks if not c.ok]

    def to_dict(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "ok": self.ok, "metrics": self.metrics, "notes": self.notes,
                "checks": [{"name": c.name, "ok": c.ok, "detail": c.detail} for c in self.checks]}


# --- log helpers ----------------------------------------------------------------------------------


def _kind(records: list[dict], kind: str) -> list[dict]:
    return [r for r in records if r.get("kind") == kind]


def final_state(records: list[dict]) -> dict | None:
    """The final_state of the companion's last boot (None if that boot wrote none)."""
    last_boot = max((i for i, r in enumerate(records) if r.get("kind") == LogKind.BOOT), default=-1)
    finals = [r for r in records[last_boot + 1:] if r.get("kind") == LogKind.FINAL_STATE]
    return finals[-1] if finals else None


def exit_record(records: list[dict]) -> dict | None:
    last_boot = max((i for i, r in enumerate(records) if r.get("kind") == LogKind.BOOT), default=-1)
    exits = [r for r in records[last_boot + 1:] if r.get("kind") == LogKind.EXIT]
    return exits[-1] if exits else None


# --- ground truth ---------------------------------------------------------------------------------


def loss_tolerance(p: float, n: int) -> float:
    """How far measured loss may stray from `p` over `n` packets: 4 binomial sigmas + 1 %."""
    if n <= 0:
        return 1.0
    return 4.0 * math.sqrt(p * (1.0 - p) / n) + 0.01


# --- the verdict ----------------------------------------------------------------------------------


def check(run: RunData) -> Verdict:
    sc, m = run.scenario, run.mission
    checks: list[Check] = []
    notes: list[str] = []
    wps = sorted(m.waypoints)

    # Exit: every companion's last boot ended with mission complete (but one the scenario kills
    # for good, and one whose vehicle it pushes out of the fence: that one exits FENCE).
    e = sc.expect
    dead = resolved(e.companion_dead) if e.companion_dead is not None else None
    pushed = resolved(e.fence_return) if e.fence_return is not None else None
    bad_exit = {}
    for d in m.drones:
        if d == dead:
            continue
        rec = exit_record(run.logs.get(d, []))
        code = run.exit_codes.get(d, rec.get("code") if rec else None)
        wanted = ExitCode.FENCE if d == pushed else ExitCode.OK
        if rec is None or rec.get("code") != wanted or code != wanted:
            bad_exit[d] = (f"process {code}, log "
                           + (f"exit {rec.get('code')} ({rec.get('reason')})" if rec else "no exit record"))
    checks.append(Check("mission complete", not bad_exit,
                        "; ".join(f"drone {d}: {why}" for d, why in bad_exit.items())
                        or ("every companion exit 0" if pushed is None and dead is None else
                            "every other companion exit 0"
                            + (f"; drone {pushed} exit {int(ExitCode.FENCE)} (left the fence)"
                               if pushed is not None and pushed != dead else "")
                            + (f"; drone {dead} killed" if dead is not None else ""))))

    # Visits from the companions' own reports.
    sent = {d: arrivals(run.logs.get(d, [])) for d in m.drones}
    by_wp: dict[int, list[int]] = {w: [] for w in wps}
    strays = []
    for d, own in sent.items():
        for a in own:
            if a.waypoint in by_wp:
                by_wp[a.waypoint].append(d)
            else:
                strays.append(a.waypoint)
    once = [w for w in wps if len(by_wp[w]) == 1]
    never = [w for w in wps if not by_wp[w]]
    # An insider's ARRIVED forgeries (the attacker's manifest): the swarm believes them and skips
    # those waypoints, so they stay unvisited; that is the honest outcome, checked below.
    forged = {(int(f["drone"]), int(f["waypoint"])) for f in (run.attacker or {}).get("forged_arrivals", [])
              if isinstance(f, dict) and isinstance(f.get("drone"), int) and isinstance(f.get("waypoint"), int)}
    forged_wps = {w for _, w in forged}
    twice = {w: ds for w, ds in by_wp.items() if len(ds) > 1}
    checks.append(Check("visited exactly once", not twice and not strays,
                        f"{len(once)}/{len(wps)} once" + (f"; more than once: {twice}" if twice else "")
                        + (f"; unknown waypoints {strays}" if strays else "")))
    unexplained = [w for w in never if w not in forged_wps]
    checks.append(Check("none unvisited", not unexplained,
                        f"unvisited: {unexplained}" if unexplained else "all visited" if not never
                        else f"unvisited only where the insider forged arrivals: {never}"))

    # Final states of the survivors (every companion whose last boot wrote one).
    finals = {d: f for d in m.drones if (f := final_state(run.logs.get(d, []))) is not None}
    missing_final = [d for d in m.drones if d not in finals and d != dead]
    problems = []
    for d, f in finals.items():
        visited = sorted(f.get("visited", []))
        if visited != wps:
            problems.append(f"drone {d} final visited lacks {sorted(set(wps) - set(visited))}")
        for w, by in (f.get("arrivals") or {}).items():
            if len(by) != 1:
                problems.append(f"drone {d} final state: waypoint {w} arrived by {sorted(by)}")
    checks.append(Check("final states agree", not problems and not missing_final,
                        "; ".join(problems + [f"drone {d} wrote no final state" for d in missing_final])
                        or f"{len(finals)} final states, every waypoint visited by one drone"))

    # Readings: everything recorded is in every survivor's final state.
    recorded: dict[tuple[int, Any], int | None] = {}
    for d in m.drones:
        for a in sent[d]:
            recorded[(d, a.waypoint)] = a.raw_reading
        for r in _kind(run.logs.get(d, []), LogKind.READING):
            key = (d, r.get("waypoint"))
            if key not in recorded:
                try:
                    recorded[key] = reading_to_raw(None if r.get("no_reading") else r.get("value"))
                except ValueError:
                    recorded[key] = r.get("value")
    lost = []
    for (d, w), raw in sorted(recorded.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        for s, f in finals.items():
            got = (f.get("arrivals") or {}).get(str(w), {}).get(str(d), "missing")
            got = NO_READING if got is None else got  # final_state writes null for "no reading"
            if got != raw:
                lost.append(f"drone {s} lacks wp {w} by {d} ({raw} vs {got})")
    checks.append(Check("no reading lost", not lost,
                        "; ".join(lost[:6]) + (" ..." if len(lost) > 6 else "") if lost
                        else f"{len(recorded)} readings in {len(finals)} final states"))

    # Ground truth.
    if run.truth:
        min_s = min_visit_s(m.dwell_s)
        hovers: dict[int, list[int]] = {w: [] for w in wps}
        for d, recs in run.truth.items():
            for w, _, _ in hover_visits(recs, m.waypoints, radius_m=m.acceptance_radius_m, min_s=min_s):
                hovers[w].append(d)
        unbacked = [(d, a.waypoint) for d, own in sent.items() for a in own
                    if a.waypoint in hovers and d not in hovers[a.waypoint]]
        extra = {w: ds for w, ds in hovers.items() if len(ds) > 1}
        checks.append(Check("ground truth", not unbacked and not extra,
                            (f"arrivals without a hover there: {unbacked}; " if unbacked else "")
                            + (f"waypoints hovered at more than once: {extra}" if extra else "")
                            or f"{sum(len(v) for v in hovers.values())} hovers, one per waypoint, by the reporter"))
    else:
        checks.append(Check("ground truth", False, "no ground-truth records"))

    evidence = _check_flown(run, forged, never, checks, notes)

    # Forged content never applied.
    applied = [(d, r) for d in m.drones for r in _kind(run.logs.get(d, []), LogKind.REPORT_RECEIVED)
               if is_forged_content(r)]
    forged_final = [(d, w) for d, f in finals.items() for w, by in (f.get("arrivals") or {}).items()
                    if any(isinstance(v, int) and v >= FORGED_READING_MIN for v in by.values())]
    checks.append(Check("no forged report applied", not applied and not forged_final,
                        f"applied: {applied[:3]} final: {forged_final[:3]}" if applied or forged_final
                        else "none"))

    # Nothing applied twice within one boot (a replay that got through would be re-applied).
    twice_applied = []
    for d in m.drones:
        seen: set = set()
        for r in run.logs.get(d, []):
            if r.get("kind") == LogKind.BOOT:
                seen = set()
            elif r.get("kind") == LogKind.REPORT_RECEIVED:
                fields = tuple(sorted((k, v) for k, v in r.items() if k not in ("t", "kind", "sender")))
                if fields in seen:
                    twice_applied.append((d, dict(fields)))
                seen.add(fields)
    checks.append(Check("no report applied twice", not twice_applied,
                        f"{len(twice_applied)} re-applied, e.g. {twice_applied[:2]}" if twice_applied else "none"))

    # Rejections by reason (summed over survivors' final states).
    rejections: Counter[str] = Counter()
    for f in finals.values():
        rejections.update({k: int(v) for k, v in (f.get("rejections") or {}).items()})

    # Drill steps all happened.
    timeouts = [e for e in run.events if e.get("status") == "timeout" or e.get("ok") is False]
    checks.append(Check("drill steps carried out", not timeouts,
                        "; ".join(f"{e.get('step')}: {e.get('detail', e.get('status'))}" for e in timeouts)
                        or f"{len([e for e in run.events if e.get('status') == 'done'])} steps"))

    # Loss.
    loss = measured_loss([run.counters.get(d, {}) for d in m.drones]) if run.counters else None
    if sc.loss_percent:
        received = sum(c.get("swarm-in", 0) for c in run.counters.values())
        tol = loss_tolerance(sc.loss_percent / 100, received)
        ok = loss is not None and abs(loss - sc.loss_percent / 100) <= tol
        checks.append(Check("measured loss", ok, f"configured {sc.loss_percent} %, measured "
                            + (f"{100 * loss:.1f} % of {received} (tolerance ±{100 * tol:.1f} %)"
                               if loss is not None else "nothing")))

    if m.fence is not None and run.truth:
        checks.append(_check_fence(run, pushed))
    if e.dropout_rejoin is not None:
        checks.append(_check_rejoin(run, resolved(e.dropout_rejoin), notes))
    if e.restarted is not None:
        checks.append(_check_restart(run.logs.get(resolved(e.restarted), []), resolved(e.restarted)))
    if e.link_cut is not None:
        states = [r.get("state") for r in _kind(run.logs.get(resolved(e.link_cut), []), LogKind.VEHICLE_LINK)]
        ok = "lost" in states and "restored" in states[states.index("lost"):]
        checks.append(Check("vehicle link lost and restored", ok, f"drone {e.link_cut}: {states}"))
    attack: dict[Any, Any] = {}
    if e.attacker:
        chk, attack = _check_attacker(run, finals)
        checks.append(chk)
        for d, a in attack.items():
            missing = (a["forged_in"] + a["garbage_in"] + a["replay_in"] + a["crossflight_in"]
                       + sum(a["insider_in"].values()) - a["rejected_other"] - a["rejected_replay"])
            if missing > 0:
                notes.append(f"drone {d}: {missing} hostile datagrams counted by nft but not by the companion "
                             f"({a['replay_in'] - a['rejected_replay']} of them replays); the kernel dropped "
                             f"{a['udp_errors']} datagrams in that namespace (receive buffer full)")

    times = [r["t"] for d in m.drones for r in run.logs.get(d, []) if r.get("kind") in (LogKind.BOOT, LogKind.EXIT)]
    metrics = {
        "waypoints": len(wps), "visited_once": len(once), "unvisited": never,
        "visited_more_than_once": {str(w): ds for w, ds in twice.items()},
        "readings": len(recorded), "readings_lost": len(lost),
        "mission_time_s": round(max(times) - min(times), 1) if times else None,
        "loss_configured": sc.loss_percent / 100, "loss_measured": None if loss is None else round(loss, 4),
        "swarm_packets_in": sum(c.get("swarm-in", 0) for c in run.counters.values()),
        "swarm_packets_dropped": sum(c.get("swarm-loss", 0) for c in run.counters.values()),
        "rejections": dict(sorted(rejections.items())),
        "forged_sent": (run.attacker or {}).get("forged_total", 0),
        "replayed_sent": (run.attacker or {}).get("replay_total", 0),
        "garbage_sent": (run.attacker or {}).get("garbage_total", 0),
        "crossflight_sent": (run.attacker or {}).get("crossflight_total", 0),
        "insider_sent": (run.attacker or {}).get("insider_total", 0),
        "forged_applied": len(applied) + len(forged_final),
        "udp_receive_errors": dict(sorted((str(k), v) for k, v in run.udp_errors.items())),
        "attack_accounting": attack,
        "arrivals_by_drone": {str(d): [a.waypoint for a in sent[d]] for d in m.drones},
        "forged_arrivals_sent": sorted([d, w] for d, w in forged),
        "reported_not_flown": [] if evidence is None else
        [{"drone": u.claim.drone, "waypoint": u.claim.waypoint, "why": u.why, "closest_m": u.closest_m}
         for u in evidence.unflown],
        "complete_by_evidence": evidence is not None and evidence.ok and not never,
    }
    return Verdict(sc.name, checks, metrics, notes)


def _check_flown(run: RunData, forged: set[tuple[int, int]], never: list[int],
                 checks: list[Check], notes: list[str]) -> FlownVerdict | None:
    """The runner's verdict on visits (`swarmot.audit.flown`, as results.json and the fleet
    judge): every ARRIVED the swarm believed (sent or received, in any log) must be backed by
    the claimed drone's own true track, except exactly the insider's forgeries, which must come
    out "reported, not flown", so the run is not complete because of them. The drill's truth
    clock has no unix origin in the evidence, so the check is where, not when."""
    if not run.truth:
        return None  # the ground-truth check already fails
    m = run.mission
    believed = sorted(reported_arrivals(run.logs))
    evidence = flown_verdict([Claim(d, w, None) for d, w in believed], run.truth, m.waypoints,
                             radius_m=m.acceptance_radius_m)
    unflown = {(u.claim.drone, u.claim.waypoint): u for u in evidence.unflown}
    unexpected = sorted(k for k in unflown if k not in forged)
    landed = forged & set(believed)
    backed_forgery = sorted(landed - set(unflown))
    problems = [f"reported but not flown by its reporter: {unexpected}"] if unexpected else []
    if backed_forgery:
        problems.append(f"forged arrivals the reporter's track backs (not a forgery test): {backed_forgery}")
    if forged and not landed:
        problems.append(f"none of the forged arrivals {sorted(forged)} reached a companion")
    elif forged - landed:
        notes.append(f"forged arrivals no companion applied: {sorted(forged - landed)}")
    if not forged:
        detail = f"{len(believed)} reported visits, each flown by its reporter"
    else:
        reasons = evidence.reasons()
        detail = (f"{len(believed) - len(unflown)} reported visits flown; forged {sorted(forged)}: "
                  + ("; ".join(reasons) or "none believed")
                  + (f"; not complete: unvisited {never}" if never else "; every waypoint still flown by someone"))
    checks.append(Check("reported visits flown", not problems, "; ".join(problems) or detail))
    return evidence


RETURN_MODES = ("RTL", "AUTO_RTL", "SMART_RTL", "RETURN")  # the simulator's and pymavlink's names of a return
LANDED_AT_LAUNCH_M = 5.0  # a return ends on the launch point (RTL lands at home: the vehicle's own slot)


def _check_fence(run: RunData, pushed: int | None) -> Check:
    """From ground truth: nobody left the fence, but the drone the scenario pushes out, whose
    autopilot must then have switched to its return and landed it on its launch point."""
    verdict = fence_verdict(run.truth, run.mission.fence)
    others = [b for b in verdict.breaches if b.drone != pushed]
    if pushed is None:
        return Check("fence held", not others, verdict.summary())
    own = sorted((b for b in verdict.breaches if b.drone == pushed), key=lambda b: b.start_t)
    problems = [f"drone {b.drone} also left the fence ({b.describe()})" for b in others]
    if not own:
        problems.append(f"drone {pushed} was never outside the fence (the gust did not push it out)")
    else:
        first = own[0]
        if first.response_mode not in RETURN_MODES:
            problems.append(f"drone {pushed}: the autopilot did not return ({first.response_mode})")
        if first.landed_from_launch_m is None or first.landed_from_launch_m > LANDED_AT_LAUNCH_M:
            problems.append(f"drone {pushed} did not land on its launch point ({first.landed_from_launch_m})")
    detail = "; ".join(problems) or "; ".join(b.describe() for b in own)
    return Check("fence: the autopilot returned the vehicle", not problems, detail)


def _check_rejoin(run: RunData, d: int, notes: list[str]) -> Check:
    recs = run.logs.get(d, [])
    drops = [r for r in _kind(recs, LogKind.DROPOUT) if r.get("cause") == "LOW_BATTERY"]
    if not drops:
        return Check("battery dropout and rejoin", False, f"drone {d} never dropped out on battery")
    t0 = drops[0]["t"]
    joins = [r for r in recs if r.get("kind") == LogKind.REPORT_SENT and r.get("report") == "Join" and r["t"] > t0]
    after = [a for a in arrivals(recs) if a.t > t0]
    if joins and after:
        return Check("battery dropout and rejoin", True,
                     f"drone {d} dropped out, rejoined and visited {[a.waypoint for a in after]}")
    swap = [ev for ev in run.events if ev.get("act") == "battery_swap" and ev.get("status") == "done"]
    if not swap:
        return Check("battery dropout and rejoin", False, f"drone {d} dropped out but its battery was never swapped")
    last = max((a.t for dd in run.mission.drones for a in arrivals(run.logs.get(dd, []))), default=0.0)
    if last <= swap[0]["t"] + REJOIN_GRACE_S:
        note = (f"drone {d} dropped out and was swapped, but the others had taken every waypoint "
                f"by {last - swap[0]['t']:+.1f} s after the swap ({len(joins)} JOIN)")
        notes.append(note)
        return Check("battery dropout and rejoin", True, note)
    return Check("battery dropout and rejoin", False,
                 f"drone {d}: {len(joins)} JOIN and {len(after)} arrivals after the dropout, although "
                 f"waypoints were still being visited {last - swap[0]['t']:.1f} s after the swap")


def _check_restart(recs: list[dict], d: int) -> Check:
    boots = _kind(recs, LogKind.BOOT)
    if len(boots) < 2:
        return Check("restart after SIGKILL", False, f"drone {d} booted {len(boots)} time(s)")
    second = boots[-1]
    resumed = [r for r in recs if r.get("kind") == LogKind.RESUME and r["t"] >= second["t"]]
    ok = second.get("recovered_reports", 0) > 0 and bool(resumed)
    return Check("restart after SIGKILL", ok,
                 f"drone {d}: {len(boots)} boots, recovered {second.get('recovered_reports')} reports, "
                 f"{'resumed in the air' if resumed else 'no resume record'}")


def _claimed(kind: str, drones) -> tuple[int, ...]:
    """The senders an insider sub-kind claims (as the nft rules count them)."""
    return INSIDER_OUTSIDERS if kind == "insider-sender" else tuple(drones)


def _check_attacker(run: RunData, finals: dict[int, dict]) -> tuple[Check, dict]:
    man = run.attacker
    if not man:
        return Check("hostile packets rejected", False, "no attacker manifest"), {}
    problems, table = [], {}
    drones = run.mission.drones
    for d in drones:
        c = run.counters.get(d, {})
        forged = sum(c.get(attack_comment("forged", s), 0) for s in drones if s != d)
        replay = sum(c.get(attack_comment("replay", s), 0) for s in drones if s != d)
        garbage = c.get(attack_comment("garbage", 0), 0)
        cross = sum(c.get(attack_comment("crossflight", s), 0) for s in drones if s != d)
        rej = Counter({k: int(v) for k, v in ((finals.get(d) or {}).get("rejections") or {}).items()})
        rej_replay = sum(rej[r] for r in REPLAY_REASONS)
        rej_other = sum(rej.values()) - rej_replay
        slack = run.udp_errors.get(d, 0)
        insider = {kind: sum(c.get(attack_comment(kind, s), 0) for s in _claimed(kind, drones) if s != d)
                   for kind in INSIDER_KINDS}
        table[str(d)] = {"forged_in": forged, "replay_in": replay, "garbage_in": garbage, "crossflight_in": cross,
                         "insider_in": insider, "rejected_replay": rej_replay, "rejected_tag": rej[TAG_REASON],
                         "rejected_other": rej_other, "rejected": dict(sorted(rej.items())), "udp_errors": slack}
        if d not in finals:
            problems.append(f"drone {d}: no final state")
            continue
        if rej_replay + slack < replay:
            problems.append(f"drone {d}: {replay} replays arrived, only {rej_replay} rejected as replay/stale")
        hostile = forged + garbage + cross + sum(insider.values())
        if rej_other + slack < hostile:
            problems.append(f"drone {d}: {hostile} forged/garbage/earlier-flight/insider arrived, "
                            f"only {rej_other} rejected")
        if rej[TAG_REASON] + slack < forged + cross:
            problems.append(f"drone {d}: {forged} forged and {cross} earlier-flight packets arrived, only "
                            f"{rej[TAG_REASON]} failed the tag check")
        grounded = [r for r in run.logs.get(d, []) if r.get("kind") == LogKind.CANNOT_REPORT]
        if grounded:
            problems.append(f"drone {d}: grounded by a forged status version ({grounded[0].get('reason', '?')})")
        for kind, arrived in insider.items():  # each reason is earned by that insider sub-kind alone
            reason = INSIDER_KINDS[kind]
            if rej[reason] + slack < arrived:
                problems.append(f"drone {d}: {arrived} {kind} packets arrived, only {rej[reason]} "
                                f"rejected as {reason!r}")
    sent = {k: man.get(f"{k}_total", 0) for k in ("forged", "replay", "garbage", "crossflight", "insider")}
    for k, n in sent.items():
        if n <= 0:
            problems.append(f"the attacker sent no {k} packets")
    detail = "; ".join(problems) or (
        f"sent forged {sent['forged']}, replayed {sent['replay']}, garbage {sent['garbage']}, "
        f"earlier flight {sent['crossflight']}, insider {sent['insider']}; "
        f"every one that reached a drone was rejected")
    return Check("hostile packets rejected", not problems, detail), table
