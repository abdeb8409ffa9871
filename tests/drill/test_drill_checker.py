"""The drill checker, pure: synthetic logs, ground truth and counters in, verdict out."""

from __future__ import annotations

import dataclasses

import pytest

from swarmot.audit import hover_visits
from swarmot.drill.attack import FORGED_READING_MIN, FORGED_VERSION_MIN, INSIDER_KINDS, INSIDER_OUTSIDERS
from swarmot.drill.checker import check, final_state, loss_tolerance
from swarmot.drill.drill_scenarios import Expect
from swarmot.drill.nft import attack_comment
from swarmot.exit_codes import ExitCode
from swarmot.log_kinds import LogKind

from .drill_fakes import DRONES, T0, WAYPOINTS, final, good_run, scenario


def failed(verdict) -> set[str]:
    return {c.name for c in verdict.failures()}


def test_clean_run_passes_every_check():
    v = check(good_run())
    assert v.ok, v.failures()
    m = v.metrics
    assert (m["waypoints"], m["visited_once"], m["readings_lost"], m["readings"]) == (4, 4, 0, 4)
    assert m["unvisited"] == [] and m["forged_applied"] == 0
    assert m["mission_time_s"] == pytest.approx(33.0, abs=0.1)
    assert m["arrivals_by_drone"] == {"1": [1], "2": [2, 4], "3": [3]}


def test_waypoint_reported_twice_fails_visited_once():
    run = good_run()
    run.logs[1].insert(3, {"t": T0 + 9, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 1, "waypoint": 4,
                           "reading": 0, "sequence": 99})
    v = check(run)
    assert "visited exactly once" in failed(v)
    assert v.metrics["visited_more_than_once"] == {"4": [1, 2]}


def test_duplicate_log_line_of_one_report_is_not_a_second_visit():
    run = good_run()
    dup = next(r for r in run.logs[3] if r["kind"] == LogKind.REPORT_SENT and r["report"] == "Arrived")
    run.logs[3].insert(5, dict(dup))
    assert check(run).ok


def test_unvisited_waypoint_fails():
    run = good_run()
    run.logs[2] = [r for r in run.logs[2] if not (r.get("report") == "Arrived" and r.get("waypoint") == 4)]
    for d in DRONES:
        f = final(run, d)
        f["visited"].remove(4)
        del f["arrivals"]["4"]
    v = check(run)
    assert {"none unvisited", "final states agree"} <= failed(v)
    assert v.metrics["unvisited"] == [4]


def test_reading_missing_from_one_survivor_is_counted_lost():
    run = good_run()
    del final(run, 3)["arrivals"]["2"]
    v = check(run)
    assert "no reading lost" in failed(v)
    assert v.metrics["readings_lost"] == 1


def test_reading_changed_in_a_final_state_is_lost():
    run = good_run()
    final(run, 1)["arrivals"]["2"]["2"] = 999
    v = check(run)
    assert v.metrics["readings_lost"] == 1


def test_recorded_reading_without_arrival_report_is_lost():
    """A `reading` record whose ARRIVED never made it anywhere (killed in between)."""
    run = good_run()
    run.logs[1].insert(4, {"t": T0 + 20, "kind": LogKind.READING, "waypoint": 4, "value": 0.5, "no_reading": False})
    v = check(run)
    assert v.metrics["readings_lost"] == 3  # missing from all three final states


def test_dead_companion_without_final_state_fails():
    run = good_run()
    run.logs[2] = [r for r in run.logs[2] if r["kind"] not in (LogKind.FINAL_STATE, LogKind.EXIT)]
    run.exit_codes[2] = -9
    v = check(run)
    assert {"mission complete", "final states agree"} <= failed(v)


def test_final_state_of_an_earlier_boot_does_not_count():
    run = good_run()
    run.logs[2].append({"t": T0 + 40, "kind": LogKind.BOOT, "drone": 2, "recovered_reports": 5})
    assert final_state(run.logs[2]) is None
    assert "final states agree" in failed(check(run))


def test_nonzero_exit_fails():
    run = good_run()
    run.exit_codes[3] = ExitCode.TIME_LIMIT
    assert failed(check(run)) == {"mission complete"}


def test_process_timeout_fails():
    run = good_run()
    run.exit_codes[1] = None
    assert "mission complete" in failed(check(run))


def test_arrival_without_a_hover_in_ground_truth_fails():
    run = good_run()
    for rec in run.truth[3]:
        if abs(rec["east"] - 40.0) < 1e-6 and abs(rec["north"] - 30.0) < 1e-6:
            rec["east"] += 5.0  # vehicle 3 never actually stopped at waypoint 3
    v = check(run)
    assert "ground truth" in failed(v)
    assert "(3, 3)" in next(c.detail for c in v.checks if c.name == "ground truth")


def test_second_vehicle_stopping_at_a_visited_waypoint_fails_ground_truth():
    run = good_run()
    t = run.truth[1][-1]["t"]
    for k in range(10):  # vehicle 1 later hovers at waypoint 3 too
        run.truth[1].append({"t": t + 0.1 * (k + 1), "east": 40.0, "north": 30.0, "up": 8.0, "in_air": True,
                             "armed": True})
    assert "ground truth" in failed(check(run))


def test_no_ground_truth_fails():
    run = good_run()
    run.truth = {}
    assert "ground truth" in failed(check(run))


def test_hover_visits_ignores_flying_over_a_waypoint():
    recs = [{"t": 0.1 * k, "east": -10.0 + 2.0 * k, "north": 0.0, "in_air": True} for k in range(11)]
    assert hover_visits(recs, {1: (0.0, 0.0)}, radius_m=1.5, min_s=0.4) == []
    stop = [{"t": 1.1 + 0.1 * k, "east": 10.0, "north": 0.0, "in_air": True} for k in range(8)]
    visits = hover_visits(recs + stop, {1: (0.0, 0.0), 2: (10.0, 0.0)}, radius_m=1.5, min_s=0.4)
    # from the first sample within radius + slack
    assert [(w, round(a, 1), round(b, 1)) for w, a, b in visits] == [(2, 0.9, 1.8)]


def test_hover_on_the_ground_is_not_a_visit():
    recs = [{"t": 0.1 * k, "east": 0.0, "north": 0.0, "in_air": False} for k in range(20)]
    assert hover_visits(recs, {1: (0.0, 0.0)}, radius_m=1.5, min_s=0.4) == []


@pytest.mark.parametrize("record", [
    {"kind": LogKind.REPORT_RECEIVED, "sender": 2, "report": "Arrived", "drone": 2, "waypoint": 1,
     "reading": FORGED_READING_MIN + 5},
    {"kind": LogKind.REPORT_RECEIVED, "sender": 1, "report": "Dropout", "drone": 1, "version": FORGED_VERSION_MIN,
     "cause": 1},
    {"kind": LogKind.REPORT_RECEIVED, "sender": 3, "report": "Heading", "drone": 3, "waypoint": 2,
     "version": FORGED_VERSION_MIN + 7},
])
def test_applied_forged_content_fails(record):
    run = good_run()
    run.logs[1].insert(5, {"t": T0 + 6, **record})
    v = check(run)
    assert "no forged report applied" in failed(v)
    assert v.metrics["forged_applied"] == 1


def test_forged_reading_in_a_final_state_fails():
    run = good_run()
    final(run, 2)["arrivals"]["1"]["1"] = FORGED_READING_MIN
    assert "no forged report applied" in failed(check(run))


def test_loss_within_binomial_tolerance_passes_and_far_off_fails():
    sc = scenario(loss_percent=30)
    run = good_run(sc)
    run.counters = {d: {"swarm-in": 200, "swarm-loss": 58} for d in DRONES}
    v = check(run)
    assert v.ok and v.metrics["loss_measured"] == pytest.approx(0.29)
    run.counters = {d: {"swarm-in": 200, "swarm-loss": 10} for d in DRONES}
    assert failed(check(run)) == {"measured loss"}
    run.counters = {}
    assert failed(check(run)) == {"measured loss"}


def test_loss_tolerance_shrinks_with_more_packets():
    assert loss_tolerance(0.3, 100) > loss_tolerance(0.3, 10_000) > 0.01
    assert loss_tolerance(0.3, 0) == 1.0


def test_timed_out_step_fails():
    run = good_run()
    run.events = [{"t": T0 + 50, "step": 0, "act": "battery", "status": "timeout", "ok": False,
                   "detail": "Arrivals(drone=2, count=1) not seen within 90 s"}]
    assert failed(check(run)) == {"drill steps carried out"}


# --- scenario-specific evidence ------------------------------------------------------------------


def _battery_run(*, rejoin_arrival: bool, swap_at: float):
    run = good_run(scenario(name="battery", expect=Expect(dropout_rejoin=2)))
    log = run.logs[2]
    log.insert(4, {"t": T0 + 6, "kind": LogKind.DROPOUT, "cause": "LOW_BATTERY", "battery_percent": 15.0})
    log.insert(5, {"t": T0 + 7, "kind": LogKind.REPORT_SENT, "report": "Join", "drone": 2, "version": 5,
                   "sequence": 40})
    if not rejoin_arrival:  # move drone 2's second arrival to drone 1, before the dropout
        arr = next(r for r in log if r.get("report") == "Arrived" and r.get("waypoint") == 4)
        log.remove(arr)
        log[:] = [r for r in log if not (r["kind"] == LogKind.READING and r["waypoint"] == 4)]
        run.logs[1].insert(3, {**arr, "drone": 1, "t": T0 + 5.5, "sequence": 77})
        for d in DRONES:
            final(run, d)["arrivals"]["4"] = {"1": arr["reading"]}
            for r in run.logs[d]:  # and what the others heard of it
                if r["kind"] == LogKind.REPORT_RECEIVED and r.get("waypoint") == 4:
                    r.update(drone=1, sender=1)
        for rec in run.truth[2]:  # and the hover with it
            if rec["east"] == 0.0 and rec["north"] == 90.0:
                rec["east"] = 3.0
        run.truth[1][-1:] = [{"t": 50 + 0.1 * k, "east": 0.0, "north": 90.0, "in_air": True} for k in range(10)]
    run.events = [{"t": T0 + 5, "step": 0, "act": "battery", "status": "done", "ok": True},
                  {"t": swap_at, "step": 1, "act": "battery_swap", "status": "done", "ok": True}]
    return run


def test_battery_dropout_then_rejoin_with_arrivals_passes():
    v = check(_battery_run(rejoin_arrival=True, swap_at=T0 + 6.5))
    assert v.ok, v.failures()
    assert "rejoined and visited [4]" in next(c.detail for c in v.checks if c.name == "battery dropout and rejoin")


def test_battery_rejoin_without_work_passes_with_a_note_if_the_others_had_taken_everything():
    v = check(_battery_run(rejoin_arrival=False, swap_at=T0 + 6.5))
    assert v.ok, v.failures()
    assert v.notes and "others had taken every waypoint" in v.notes[0]


def test_battery_rejoin_without_work_fails_while_waypoints_remained():
    run = _battery_run(rejoin_arrival=False, swap_at=T0 + 6.5)
    run.logs[3].append({"t": T0 + 25, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 3, "waypoint": 3,
                        "reading": 0, "sequence": 500})  # someone was still visiting long after the swap
    assert "battery dropout and rejoin" in failed(check(run))


def test_battery_without_dropout_fails():
    run = good_run(scenario(expect=Expect(dropout_rejoin=2)))
    assert failed(check(run)) == {"battery dropout and rejoin"}


def test_restart_needs_two_boots_recovered_reports_and_a_resume():
    run = good_run(scenario(expect=Expect(restarted=2)))
    assert failed(check(run)) == {"restart after SIGKILL"}
    log = run.logs[2]
    log.insert(3, {"t": T0 + 5.5, "kind": LogKind.BOOT, "drone": 2, "recovered_reports": 4})
    log.insert(4, {"t": T0 + 6.5, "kind": LogKind.RESUME, "in_air": True})
    assert check(run).ok
    log[3]["recovered_reports"] = 0
    assert failed(check(run)) == {"restart after SIGKILL"}


def test_link_cut_needs_lost_then_restored():
    run = good_run(scenario(expect=Expect(link_cut=1)))
    assert failed(check(run)) == {"vehicle link lost and restored"}
    run.logs[1][3:3] = [{"t": T0 + 4, "kind": LogKind.VEHICLE_LINK, "state": "restored"},
                        {"t": T0 + 5, "kind": LogKind.VEHICLE_LINK, "state": "lost"}]
    assert failed(check(run)) == {"vehicle link lost and restored"}  # restored must follow lost
    run.logs[1].insert(5, {"t": T0 + 5.5, "kind": LogKind.VEHICLE_LINK, "state": "restored"})
    assert check(run).ok


def _attack_run(*, rejected_replay: int | None = None, rejected_other: int | None = None, udp_errors: int = 0,
                rejected_tag: int | None = None, insider_rejected: dict | None = None):
    run = good_run(scenario(name="attack", expect=Expect(attacker=True)))
    run.attacker = {"forged_total": 30, "replay_total": 12, "garbage_total": 50, "crossflight_total": 18,
                    "insider_total": 40}
    for d in DRONES:
        c = {"swarm-in": 100, attack_comment("garbage", 0): 50}
        for s in DRONES:
            c[attack_comment("forged", s)] = 10
            c[attack_comment("replay", s)] = 4
            c[attack_comment("crossflight", s)] = 6
        for kind in INSIDER_KINDS:  # 2 per claimed sender: 4 of each sub-kind reach each drone
            for s in (INSIDER_OUTSIDERS if kind == "insider-sender" else DRONES):
                c[attack_comment(kind, s)] = 2
        run.counters[d] = c
        run.udp_errors[d] = udp_errors
        # own-sender forged / replayed packets are dropped by the companion as echoes
        other = 50 + 20 + 12 if rejected_other is None else rejected_other
        tag = other - 30 if rejected_tag is None else rejected_tag
        insider = {reason: 4 for reason in INSIDER_KINDS.values()} | (insider_rejected or {})
        final(run, d)["rejections"] = {"tag": tag, "short": 20, "long": other - 20 - tag,
                                       "replay": 5 if rejected_replay is None else rejected_replay, "stale": 3,
                                       **insider}
    return run


def test_every_hostile_packet_rejected_passes():
    v = check(_attack_run())
    assert v.ok, v.failures()
    accounting = v.metrics["attack_accounting"]["1"]
    assert {k: accounting[k] for k in ("forged_in", "replay_in", "garbage_in", "crossflight_in", "rejected_replay",
                                       "rejected_tag", "rejected_other", "udp_errors")} == {
        "forged_in": 20, "replay_in": 8, "garbage_in": 50, "crossflight_in": 12, "rejected_replay": 8,
        "rejected_tag": 52, "rejected_other": 82 + 4 * len(INSIDER_KINDS), "udp_errors": 0}
    assert accounting["insider_in"] == {kind: 4 for kind in INSIDER_KINDS}
    assert v.metrics["forged_sent"] == 30 and v.metrics["replayed_sent"] == 12
    assert v.metrics["crossflight_sent"] == 18 and v.metrics["insider_sent"] == 40


@pytest.mark.parametrize("kind", list(INSIDER_KINDS))
def test_an_insider_packet_not_refused_for_its_own_reason_fails(kind):
    """3 of 4 refused as what they aim at is one too few, whatever else was refused."""
    reason = INSIDER_KINDS[kind]
    v = check(_attack_run(insider_rejected={reason: 3}))
    assert failed(v) == {"hostile packets rejected"}
    assert f"4 {kind} packets arrived, only 3 rejected as {reason!r}" in v.failures()[0].detail


def test_a_drone_grounded_by_a_forged_version_fails():
    """The version-cap insider (issue #23): refused as "jump" is not enough if a drone still
    logged that its versions were used up."""
    run = _attack_run()
    run.logs[2].append({"t": 9.0, "kind": LogKind.CANNOT_REPORT,
                        "reason": "status version of drone 2 is at its limit 16777215"})
    v = check(run)
    assert "hostile packets rejected" in failed(v)
    detail = next(c.detail for c in v.failures() if c.name == "hostile packets rejected")
    assert "drone 2: grounded by a forged status version (status version of drone 2 is at its limit" in detail


def test_a_replay_not_rejected_fails():
    v = check(_attack_run(rejected_replay=4))  # 7 of 8 rejected: one was accepted
    assert failed(v) == {"hostile packets rejected"}


def test_a_forgery_not_rejected_fails():
    assert failed(check(_attack_run(rejected_other=69))) == {"hostile packets rejected"}


def test_an_earlier_flights_packet_that_passed_the_tag_check_fails():
    """Every earlier-flight packet must fail the tag check: rejected for another reason (say,
    as stale, after it was applied) is not good enough."""
    v = check(_attack_run(rejected_tag=31))  # 20 forged + 12 earlier-flight arrived, 31 failed the tag
    assert failed(v) == {"hostile packets rejected"}
    assert "12 earlier-flight packets arrived, only 31 failed the tag check" in v.failures()[0].detail


def test_kernel_receive_drops_are_allowed_for():
    assert check(_attack_run(rejected_replay=4, udp_errors=1)).ok


def test_attacker_that_sent_nothing_fails():
    run = _attack_run()
    run.attacker["replay_total"] = 0
    assert failed(check(run)) == {"hostile packets rejected"}
    run = _attack_run()
    del run.attacker["insider_total"]
    assert "the attacker sent no insider packets" in check(run).failures()[0].detail
    run.attacker = None
    assert failed(check(run)) == {"hostile packets rejected"}


def test_verdict_serialises():
    d = check(good_run()).to_dict()
    assert d["ok"] is True and d["scenario"] == "plain"
    assert {c["name"] for c in d["checks"]} >= {"visited exactly once", "no reading lost", "ground truth"}
    assert set(WAYPOINTS) == {1, 2, 3, 4}


def test_a_report_applied_twice_in_one_boot_fails_but_not_across_a_restart():
    run = good_run()
    again = next(r for r in run.logs[1] if r["kind"] == LogKind.REPORT_RECEIVED)
    run.logs[1].insert(-2, {**again, "t": T0 + 25, "sender": 3})
    assert failed(check(run)) == {"no report applied twice"}
    run.logs[1].insert(-3, {"t": T0 + 24, "kind": LogKind.BOOT, "drone": 1, "recovered_reports": 3})
    assert check(run).ok


# --- the fence ----------------------------------------------------------------------------------

def _fenced(run, pushed: int | None = None, returned: bool = True, lands_at: tuple[float, float] = (0.0, 0.0)):
    """The run inside a fence 100 m north; `pushed`'s track goes out to 120 m north after its route."""
    from dataclasses import replace as dc_replace

    from swarmot.mission.fence import FenceZone, Geofence

    fence = Geofence((FenceZone(True, ((-100.0, 100.0), (100.0, 100.0), (100.0, -20.0), (-100.0, -20.0))),), 60.0)
    run.mission = dc_replace(run.mission, fence=fence)
    if pushed is not None:
        truth = run.truth[pushed]
        landed = [r for r in truth if not r["in_air"]][-5:]
        flying = [r for r in truth if r not in landed]
        t = flying[-1]["t"]
        out = []
        for k in range(1, 31):  # 3 s out to 120 m north, then home in RTL
            north = 30 + 3 * k if k <= 30 else 120
            out.append({**flying[-1], "t": round(t + 0.1 * k, 3), "east": 0.0, "north": float(north),
                        "mode": "RTL" if returned and north > 104 else "HOLD"})
        for k in range(1, 13):
            out.append({**flying[-1], "t": round(t + 3.0 + 0.1 * k, 3), "east": lands_at[0],
                        "north": 120.0 - 10 * k if 120 - 10 * k > lands_at[1] else lands_at[1],
                        "mode": "RTL" if returned else "HOLD"})
        end = out[-1]["t"]
        run.truth[pushed] = flying + out + [{**r, "t": round(end + 0.1 * (i + 1), 3), "east": lands_at[0],
                                             "north": lands_at[1]} for i, r in enumerate(landed)]
    return run


def test_every_scenario_checks_that_nobody_left_the_fence():
    v = check(_fenced(good_run()))
    assert v.ok and any(c.name == "fence held" and c.ok for c in v.checks)
    v = check(_fenced(good_run(), pushed=2))
    assert "fence held" in failed(v)


def test_a_pushed_drone_must_be_returned_by_its_autopilot_and_land_at_its_launch_point():
    sc = scenario(expect=Expect(fence_return=2, companion_dead=2))
    run = _fenced(good_run(sc), pushed=2)
    run.exit_codes[2] = -9  # killed
    run.logs[2] = [r for r in run.logs[2] if r["kind"] not in (LogKind.FINAL_STATE, LogKind.EXIT)]
    v = check(run)
    chk = next(c for c in v.checks if c.name.startswith("fence: the autopilot"))
    assert chk.ok and "autopilot RTL" in chk.detail, chk
    assert v.ok, v.failures()
    stays = _fenced(good_run(sc), pushed=2, returned=False)
    stays.exit_codes[2] = -9
    assert "fence: the autopilot returned the vehicle" in failed(check(stays))
    far = _fenced(good_run(sc), pushed=2, lands_at=(0.0, 40.0))
    far.exit_codes[2] = -9
    assert "fence: the autopilot returned the vehicle" in failed(check(far))
    never = _fenced(good_run(sc))
    never.exit_codes[2] = -9
    assert "fence: the autopilot returned the vehicle" in failed(check(never))


def test_a_pushed_drone_whose_companion_lives_must_exit_fence():
    sc = scenario(expect=Expect(fence_return=2))
    run = _fenced(good_run(sc), pushed=2)
    assert "mission complete" in failed(check(run))  # it exited 0: it did not notice
    run.exit_codes[2] = int(ExitCode.FENCE)
    run.logs[2][-1] = {**run.logs[2][-1], "code": int(ExitCode.FENCE), "reason": "the vehicle is 20 m outside"}
    v = check(run)
    assert v.ok, v.failures()


# --- an insider's ARRIVED forgery (#23) --------------------------------------------------------


def _forged_arrival_run(*, in_manifest: bool = True, heard: bool = True):
    """Drone 3 'arrives' at WP5 (150 m north), which nobody flew to: a key holder's signed
    forgery that drones 1 and 2 accepted, so nobody visited WP5 and every final state has it."""
    run = good_run()
    run.mission = dataclasses.replace(run.mission, waypoints={**run.mission.waypoints, 5: (0.0, 150.0)})
    if heard:
        for d in (1, 2):
            run.logs[d].insert(3, {"t": T0 + 4.0, "kind": LogKind.REPORT_RECEIVED, "sender": 3, "report": "Arrived",
                                   "drone": 3, "waypoint": 5, "reading": 0})
    for d in DRONES:
        f = final(run, d)
        f["visited"] = sorted([*f["visited"], 5])
        f["arrivals"]["5"] = {"3": 0}
    run.attacker = {"forged_arrivals": [{"drone": 3, "waypoint": 5, "t": T0 + 3.9}] if in_manifest else []}
    return run


def test_a_forged_arrival_is_reported_not_flown_and_the_run_not_complete_and_that_is_honest():
    v = check(_forged_arrival_run())
    assert v.ok, v.failures()
    assert [(u["drone"], u["waypoint"], u["why"]) for u in v.metrics["reported_not_flown"]] == [(3, 5, "not flown")]
    assert v.metrics["unvisited"] == [5] and v.metrics["complete_by_evidence"] is False
    flown = next(c for c in v.checks if c.name == "reported visits flown")
    assert "reported, not flown: WP5 by drone 3" in flown.detail and "not complete: unvisited [5]" in flown.detail
    assert "only where the insider forged" in next(c.detail for c in v.checks if c.name == "none unvisited")


def test_an_arrival_nobody_flew_that_the_attacker_did_not_forge_fails():
    assert failed(check(_forged_arrival_run(in_manifest=False))) == {"none unvisited", "reported visits flown"}


def test_a_forgery_that_never_reached_a_companion_fails():
    v = check(_forged_arrival_run(heard=False))
    assert "reported visits flown" in failed(v)
    assert "reached a companion" in next(c.detail for c in v.checks if c.name == "reported visits flown")


def test_an_honest_run_has_every_reported_visit_flown():
    v = check(good_run())
    assert v.metrics["reported_not_flown"] == [] and v.metrics["complete_by_evidence"] is True
    run = good_run()
    for rec in run.truth[3]:  # drone 3 never really got to WP3 (40, 30): its ARRIVED is unbacked
        if rec["east"] > 30.0:
            rec["east"] = 30.0
    assert "reported visits flown" in failed(check(run))
