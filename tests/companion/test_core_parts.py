"""The core's small pure helpers, each alone: command retries, the link watchdog, the autopilot's
words and the preflight wait, battery dropouts, held waypoints, the view gates, and the binding
phase table."""

from __future__ import annotations

import math

import pytest

from swarmot.companion.battery import BatteryDropouts
from swarmot.companion.commands import CommandRetries
from swarmot.companion.events import Arm, CommandDone, Goto, Land, Record
from swarmot.companion.held import HeldWaypoints
from swarmot.companion.link import LinkWatch
from swarmot.companion.phases import TRANSITIONS, Phase, PhaseError, Trigger
from swarmot.companion.readiness import READINESS_QUIET_S, AutopilotWords, PreflightWait
from swarmot.companion.view import ViewGate
from swarmot.log_kinds import LogKind

from .test_core import make_core

GOTO = Goto(1, 41.0, -73.0, 60.0, 5.0)


# --- command retries --------------------------------------------------------------------------

def test_one_command_at_a_time_and_a_back_off_after_a_failure():
    c = CommandRetries(retry_s=1.0)
    assert not c.blocked(0.0)
    c.sent(Arm(), 0.0)
    assert c.blocked(0.5) and c.pending == Arm()
    assert not c.answered(CommandDone(Land(), True), 0.6)  # another command's answer: not ours
    assert c.answered(CommandDone(Arm(), False, refused=True), 0.7)
    assert c.pending is None and c.blocked(1.6) and not c.blocked(1.7)
    c.retry = Arm()
    c.sent(GOTO, 2.0)  # a newer command supersedes the failed one
    assert c.take_retry() is None and c.last_sent_at == 2.0
    assert c.answered(CommandDone(GOTO, True), 2.1) and not c.blocked(2.1)  # success: no back-off


def test_failures_are_counted_per_command_refusals_apart_and_cleared_by_a_success():
    c = CommandRetries(retry_s=1.0)
    c.sent(GOTO, 5.0)
    assert c.count_failure(GOTO, refused=True) == (1, 0, 5.0)
    c.sent(GOTO, 7.0)
    assert c.count_failure(GOTO, refused=False) == (1, 1, 5.0)  # the run of failures began at 5 s
    assert c.count_failure(Land(), refused=True)[:2] == (1, 0)
    c.sent(GOTO, 9.0)
    c.answered(CommandDone(GOTO, True), 9.1)
    c.sent(GOTO, 10.0)
    assert c.count_failure(GOTO, refused=True) == (1, 0, 10.0)


# --- the link watchdog ------------------------------------------------------------------------

def test_the_link_is_lost_once_dropped_once_and_restored_by_telemetry():
    link = LinkWatch(timeout_s=2.0, dropout_s=5.0)
    assert not link.newly_lost(100.0)  # nothing heard yet: no verdict
    link.heard(0.0)
    assert not link.newly_lost(2.0) and link.newly_lost(2.1) and not link.newly_lost(3.0)
    assert not link.newly_dropped(5.0) and link.newly_dropped(5.1) and not link.newly_dropped(9.0)
    assert link.heard(9.5) is True and not link.lost
    assert link.heard(9.6) is False
    assert link.newly_lost(12.0) and not link.newly_dropped(20.0)  # left the swarm once: stays out


# --- readiness --------------------------------------------------------------------------------

def test_autopilot_texts_are_logged_once_per_half_minute_and_warnings_explain():
    words = AutopilotWords()
    assert words.heard(4, "PreArm: Need Position Estimate", 0.0)
    assert not words.heard(4, "PreArm: Need Position Estimate", 29.0)
    assert words.heard(4, "PreArm: Need Position Estimate", 30.0)
    words.heard(6, "info only", 31.0)
    for i in range(4):
        words.heard(3, f"error {i}", 32.0 + i)
    assert words.recent(31.0) == ["error 1", "error 2", "error 3"]  # warnings and worse, the last three
    assert words.recent(40.0) == []


def test_the_preflight_wait_logs_changes_and_speaks_only_after_a_quiet_start():
    wait = PreflightWait(timeout_s=60.0, report_s=10.0)
    wait.begin(0.0)
    wait.begin(5.0)  # the first begin counts
    first = wait.waiting(["no home"], [], "PX4", 1.0)
    assert first is not None and first.kind == LogKind.PREFLIGHT_WAITING and first.say == ""
    assert wait.waiting(["no home"], [], "PX4", 2.0) is None  # unchanged and quiet
    spoken = wait.waiting(["no home"], ["PreArm: x"], "PX4", READINESS_QUIET_S)
    assert spoken is not None and "PX4 says: PreArm: x" in spoken.say
    assert wait.waiting(["no home"], [], "PX4", 12.0) is None
    assert wait.waiting(["no home"], [], "PX4", 13.0) is not None  # said again every report_s
    ready = wait.ready(20.0)
    assert ready is not None and ready.say == "vehicle ready after 20 s" and wait.ready(21.0) is None
    assert not wait.timed_out(60.0) and wait.timed_out(60.1)


# --- battery dropouts -------------------------------------------------------------------------

def test_repeated_low_battery_dropouts_ground_the_drone_once():
    d = BatteryDropouts(window_s=100.0, limit=3)
    assert d.note(0.0, 30.0, 0.1) is None and d.note(50.0, 30.0, 0.1) is None
    reason = d.note(90.0, 29.0, 0.25)
    assert reason is not None and "3 times in 90 s" in reason and "at 29 %" in reason and "0.25 %/s" in reason
    assert d.grounded == reason and d.note(95.0, 29.0, None) is None and d.span_s == 95.0
    old = BatteryDropouts(window_s=10.0, limit=2)
    assert old.note(0.0, None, None) is None and old.note(11.0, None, None) is None  # outside the window


# --- held waypoints ---------------------------------------------------------------------------

def test_a_superseded_claim_is_held_back_until_its_grace_ends_or_it_is_visited():
    held = HeldWaypoints(grace_s=3.0)
    visited: set[int] = set()
    held.moved_on(2, 7, 0.0, visited.__contains__)
    assert held.claim_of(2) == 7 and held.at(0.0, visited.__contains__) == frozenset()
    held.moved_on(2, 8, 1.0, visited.__contains__)  # 7 given up or visited with the report lost
    assert held.at(3.9, visited.__contains__) == {7} and held.at(4.0, visited.__contains__) == frozenset()
    held.moved_on(2, None, 5.0, visited.__contains__)  # dropped out while heading for 8
    visited.add(8)
    assert held.claim_of(2) is None and held.at(5.1, visited.__contains__) == frozenset()
    held.moved_on(3, 9, 6.0, visited.__contains__)
    visited.add(9)
    held.moved_on(3, 10, 7.0, visited.__contains__)
    assert held.at(7.0, visited.__contains__) == frozenset()  # known visited: nothing to hold


# --- the view gates ---------------------------------------------------------------------------

def test_catching_up_waits_for_the_peers_or_the_timeout():
    gate = ViewGate(catch_up_timeout_s=10.0, stale_wait_s=2.0)
    assert gate.caught_up(0.0, lambda since, now: False)  # never restarted: nothing to catch up
    gate.catch_up(1.0)
    assert not gate.caught_up(5.0, lambda since, now: False)
    assert gate.caught_up(6.0, lambda since, now: since == 1.0)
    assert [(n.kind, n.fields) for n in gate.take_notes()] == [
        (LogKind.CAUGHT_UP, {"after_s": 5.0, "timed_out": False})]
    gate.catch_up(20.0)
    assert gate.caught_up(30.0, lambda since, now: False) and gate.take_notes()[0].fields["timed_out"]


def test_a_stale_view_waits_then_acts_anyway_and_the_last_note_wins():
    gate = ViewGate(catch_up_timeout_s=10.0, stale_wait_s=2.0)
    assert gate.fresh(0.0, None, "choosing") and gate.take_notes() == []
    assert not gate.fresh(1.0, "peer 3's facts missing", "choosing")
    assert not gate.fresh(2.9, "peer 3's facts missing", "choosing")
    assert gate.fresh(3.0, "peer 3's facts missing", "choosing")
    (note,) = gate.take_notes()
    assert note.kind == LogKind.VIEW_STALE and note.fields["acting_anyway"] and note.fields["after_s"] == 2.0
    assert not gate.fresh(4.0, "radio late", "reporting arrival")
    assert gate.fresh(4.5, None, "reporting arrival")
    assert [(n.kind, n.fields) for n in gate.take_notes()] == [
        (LogKind.VIEW_FRESH, {"after_s": 0.5, "before": "reporting arrival"})]


# --- the phase table is binding ---------------------------------------------------------------

def test_a_trigger_from_a_phase_not_among_its_sources_raises():
    core = make_core()
    assert core.phase is Phase.PREFLIGHT and Phase.PREFLIGHT not in TRANSITIONS[Trigger.SETTLED].sources
    with pytest.raises(PhaseError, match=r"SETTLED .* fired in preflight"):
        core._enter(Trigger.SETTLED, 0.0)
    assert core.phase is Phase.PREFLIGHT
    records = core._enter(Trigger.READY, 0.0)
    assert core.phase is Phase.ARMING and isinstance(records[0], Record) and records[0].kind == LogKind.STATE
    assert core._enter(Trigger.READY, 0.1) == []  # already there: no change, no error
    assert math.isinf(core.commands.retry_at)
