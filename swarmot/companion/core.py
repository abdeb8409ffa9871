"""The companion's decision core: events in, actions out (pure: no clock, no sockets, no MAVSDK).

The shell feeds it vehicle telemetry, command results, sensor readings, swarm datagrams and
the time; it answers with actions (`events.py`): vehicle commands, datagrams to broadcast, log
records and, at the end, an exit. It owns the sans-IO `SwarmNode` (replicated state) and the `Planner`
(warm allocator), so every decision is reproducible from its inputs.

Flight, for one drone (paper Alg. 2 and §V-A, as docs/companion.md reads
them; the phases and their transitions are the table in `phases.py`):

    preflight -> arming -> takeoff -> deciding -> flying -> dwelling -> deciding -> ...
        ... -> returning -> landed (mission complete: done)

- deciding: the first hop is fixed (the k-th drone by id flies to the k-th waypoint); later
  hops are the allocator's choice for this drone once certified (or after `decide_timeout_s`,
  the best rounding so far). Nothing left for this drone: return to launch.
- flying: a lost reservation (a lower id claimed the same waypoint, or it got visited) sends
  the drone back to deciding.
- arriving: inside the acceptance radius, the dwell starts once the vehicle has slowed to
  `settle_speed_m_s` (a reading taken while still braking through the waypoint is not a
  reading at it), or after `settle_timeout_s` inside the radius if it never does (wind).
- dwelling: hover `dwell_s`, then report ARRIVED with the last sensor reading taken during the
  dwell, or explicitly no reading if none came within `reading_timeout_s`.
- preflight: wait until the vehicle reports a position, a home and "armable" and the battery
  may fly, at most `preflight_timeout_s`; say what is still missing (with the autopilot's own
  STATUSTEXT, e.g. ArduPilot's "PreArm: ..." lines) every `readiness_report_s`, and exit 7 with
  that list if the bound passes (arming refusals count as not ready).
- refusals: a command the autopilot refuses is retried until it was refused `command_attempts`
  times in a row (left unanswered while its telemetry flows: three times as many), then decided:
  take-off -> land; goto -> leave the swarm
  and return; return -> land; land -> nothing left to command. Each exits 8 once on the ground
  (or at once for land), naming the command, the answer and the autopilot's own words.
- vehicle link: without telemetry for `link_dropout_s` while flying, leave the swarm (peers
  take over the reserved waypoint) and keep asking the vehicle to return.
- battery: at or below the dropout threshold, or when the next hop plus the way home would end
  below it at the drain rate observed in flight (a least-squares slope over the last
  `drain_window_s` after take-off, trusted once it spans `drain_min_span_s`: never the climb
  alone), report DROPOUT, return and land. Landed, disarmed, with a fresh battery (a swap,
  noted once), JOIN again and carry on; after `battery_dropout_limit` low-battery dropouts
  within `battery_dropout_window_s` stay landed and exit 9 saying why (PX4's simulated battery
  resets to full on every disarm, which would otherwise look like a swap forever). A drone
  that landed because nothing was left for it rejoins the same way if waypoints are released
  later (e.g. by a peer's dropout).
- restart: all of the above is derived from the replicated state plus the vehicle's telemetry,
  so a companion restarted from its log resumes where the swarm and its vehicle are.
- the fence (`fence_guard.py`): before arming the fence goes on board (uploaded, read back,
  breach action "return"; no take-off without it: exit 10, nor with the vehicle homed outside
  it); no goto whose point or straight leg lies outside is ever sent (the waypoint is given up,
  another chosen; a way home outside becomes a landing); a vehicle found outside leaves the swarm,
  returns with the autopilot's own return and exits 10 once landed. Waypoints of the mission
  outside the fence are not in the planner at all (`build.py`).
- held waypoints: when a peer's claim on X is superseded (it heads elsewhere, drops out) with
  no ARRIVED for X, either it visited X and that report was lost, or it gave X up; the three
  integers cannot say which. X is held back from this drone's choices for `release_grace_s`
  (a few heartbeats, long enough for the ARRIVED's repeats and anti-entropy to arrive) before
  it counts as free. Under loss this is what keeps a waypoint from being visited twice.
- catching up: a companion restarted from its log decides nothing and reports no arrival until
  every active peer's latest heartbeat matches its view (or `catch_up_timeout_s` passes), so it
  never acts on a state that is missing what happened while it was down.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable
from typing import Any, ClassVar

from swarmot.companion.battery import BatteryDrain, BatteryDropouts
from swarmot.companion.commands import CommandRetries
from swarmot.companion.events import (
    Action,
    Arm,
    Broadcast,
    Command,
    CommandDone,
    Exit,
    Goto,
    Land,
    Record,
    ReturnToLaunch,
    SetReturnAltitude,
    Takeoff,
    Telemetry,
    UploadFence,
    VehicleCommand,
)
from swarmot.companion.fence_guard import COMMAND_TOLERANCE_M, UPLOAD_RETRY_S, FenceGuard, Refusal, upload_command
from swarmot.companion.held import HeldWaypoints
from swarmot.companion.link import LinkWatch
from swarmot.companion.phases import (
    AIRBORNE,
    BEFORE_CRUISE,
    CHOOSING,
    EXIT_ON_THE_GROUND,
    NOTHING_TO_STOP,
    ON_A_TARGET,
    TRANSITIONS,
    Phase,
    PhaseError,
    Trigger,
)
from swarmot.companion.planner import Planner
from swarmot.companion.readiness import WARNING_SEVERITY, AutopilotWords, PreflightWait
from swarmot.companion.separation import Keeping, Manoeuvre, OwnState, Traffic, choose, column_clear
from swarmot.companion.settings import CoreSettings
from swarmot.companion.view import ViewGate
from swarmot.exit_codes import ExitCode
from swarmot.geo import GeoPoint, LocalFrame
from swarmot.log_kinds import LogKind
from swarmot.swarm import (
    Arrived,
    CannotReport,
    DropCause,
    Heading,
    Motion,
    Operator,
    OperatorCommand,
    OperatorOrdered,
    PeerSilent,
    Position,
    PositionHeard,
    Report,
    ReportApplied,
    ReservationLost,
    SilenceRefuted,
    SwarmNode,
)
from swarmot.swarm.events import Event as SwarmEvent
from swarmot.swarm.reports import OPERATOR_SENDER
from swarmot.swarm.state import StatusKind

UNANSWERED_FACTOR = 3  # a command left unanswered (telemetry flowing) gets this many times the attempts


class CompanionCore:
    """One drone's decisions. Feed it with the `on_*` methods; each returns actions."""

    def __init__(
        self,
        drone: int,
        node: SwarmNode,
        planner: Planner,
        frame: LocalFrame,
        first_hop: int | None,
        settings: CoreSettings = CoreSettings(),
        outside_fence: tuple[int, ...] = (),
    ) -> None:
        self.drone = drone
        self.node = node
        self.planner = planner
        self.frame = frame
        self.first_hop = first_hop
        self.settings = settings
        self.phase = Phase.PREFLIGHT
        self.target: int | None = None
        self.telemetry: Telemetry | None = None
        # the six concerns with a state of their own, each a small pure helper with its tests
        self.commands = CommandRetries(settings.command_retry_s)  # one command at a time, retries
        self.link = LinkWatch(settings.link_timeout_s, settings.link_dropout_s)
        self.words = AutopilotWords()  # the autopilot's STATUSTEXT, to explain refusals
        self.preflight = PreflightWait(settings.preflight_timeout_s, settings.readiness_report_s)
        self.dropouts = BatteryDropouts(settings.battery_dropout_window_s, settings.battery_dropout_limit)
        self.held = HeldWaypoints(settings.release_grace_s)
        self.view = ViewGate(settings.catch_up_timeout_s, settings.stale_wait_s)
        self._dwell_start: float | None = None
        self._inside_since: float | None = None  # when the vehicle entered the target's radius
        self._dwell_reading: float | None = None
        self._deciding_since: float | None = None
        self._battery = BatteryDrain(settings.drain_window_s, settings.drain_min_span_s)
        self.autopilot = "the autopilot"  # its name once the vehicle's HEARTBEAT told us
        self._flown_first_hop = False
        self._resumed = False
        self._return_altitude_set = False
        self._decision_note: Record | None = None  # the last choice's record, logged with the step
        self._fatal: Exit | None = None  # leave once on the ground (swarm or vehicle cannot go on)
        self._synced_key: tuple[int, frozenset[int]] | None = None
        # separation (`separation.py`): the neighbours' tracks, what we fly now, how we go home
        self.traffic = Traffic(settings.separation) if settings.separation is not None else None
        self.keeping = Keeping()
        # The AMSL altitude our layers are measured from: the vehicle's home as it was on the
        # ground. PX4 re-estimates its home altitude for two minutes after take-off (baro vs
        # GPS, HomePosition.cpp) and reports relative altitude against the moving home: a real
        # SIH flight saw 53.7-57.3 m, layers 2.5 m off and hovers split by 1-2 m jumps.
        self._ground_amsl: float | None = None
        # the geofence (`fence_guard.py`): checked before every goto, held by the autopilot
        self.guard = FenceGuard(settings.fence) if settings.fence is not None else None
        self.outside_fence = outside_fence  # the mission's waypoints outside it: not in the planner
        self._fence_sent = False
        self._fence_held = False
        self._refused: set[int] = set()  # waypoints a goto was refused for (outside): never chosen again
        self._breached = False
        self.order: Operator | None = None  # the operator's command being obeyed (RETURN_ALL, LAND)
        self._orders_to_obey: list[Operator] = list(node.orders)  # journaled before a restart

    # --- inputs -----------------------------------------------------------------------------

    def on_start(self, now: float) -> list[Action]:
        """Announce ourselves (JOIN) unless the replicated state already knows us as active."""
        out: list[Action] = [Record(LogKind.START, {"drone": self.drone, "phase": self.phase.value})]
        if self.outside_fence:
            out.append(Record(LogKind.FENCE_OUTSIDE, {"waypoints": list(self.outside_fence)},
                              say=f"waypoint(s) {', '.join(map(str, self.outside_fence))} lie outside the fence: "
                                  "no drone flies to them"))
        if self.node.state.fact_count():  # restarted from a log: catch up before deciding
            self.view.catch_up(now)
            out.append(Record(LogKind.CATCHING_UP, {"facts": self.node.state.fact_count()}))
        status = self.node.state.status(self.drone)
        if status is None or not status.active:
            out += self._publish(self.node.join(now), "join", now)
        return out + self._flush(now)

    def on_telemetry(self, t: Telemetry, now: float) -> list[Action]:
        self.telemetry = t
        restored = self.link.heard(now)
        if t.home is not None and (not t.in_air or self._ground_amsl is None):
            self._ground_amsl = t.home.alt  # fixed for the flight: PX4 moves its home in the air
        out: list[Action] = []
        if restored:
            out.append(Record(LogKind.VEHICLE_LINK, {"state": "restored"}))
            if self.phase is Phase.FLYING and self.target is not None:
                self.commands.pending = None
                out += self._goto(self.target, now)  # the command may have been lost
        if t.battery_percent is not None:
            self._battery.note(now, t.battery_percent, t.in_air and self.phase not in BEFORE_CRUISE)
        if self.traffic is not None and t.in_air and now - self.keeping.position_at >= self.settings.position_period_s:
            self.keeping.position_at = now
            self.node.share_position(self._position_report(t), now)
        return out + self._advance(now)

    def on_autopilot(self, name: str, now: float) -> list[Action]:
        """What the vehicle's HEARTBEAT says it is ("PX4", "ArduPilot", ...), for the messages."""
        self.autopilot = name
        return [Record(LogKind.AUTOPILOT, {"name": name})]

    def on_status_text(self, severity: int, text: str, now: float) -> list[Action]:
        """The autopilot's own words (STATUSTEXT; MAV_SEVERITY 0 emergency .. 7 debug): kept
        to explain what it refuses, logged once per text per half minute."""
        text = text.strip()
        if not text:
            return []
        if not self.words.heard(severity, text, now):
            return []
        say = f"{self.autopilot} says: {text}" if severity <= WARNING_SEVERITY else ""
        return [Record(LogKind.AUTOPILOT_TEXT, {"severity": severity, "text": text}, say=say)]

    def on_command_done(self, done: CommandDone, now: float) -> list[Action]:
        out: list[Action] = [Record(LogKind.COMMAND_RESULT, {
            "command": _describe(done.command), "ok": done.ok, "detail": done.detail, "refused": done.refused})]
        answered = self.commands.answered(done, now)
        if answered and not done.ok:
            out += self._command_failed(done, now)
        elif answered and isinstance(done.command, UploadFence):
            self._fence_held = True
            out.append(Record(LogKind.FENCE_HELD, {"detail": done.detail}, say=f"{self.autopilot} holds the fence: "
                              f"{done.detail}" if done.detail else ""))
        return out + self._advance(now)

    def on_reading(self, value: float, now: float) -> list[Action]:
        if self.phase is Phase.DWELLING:
            self._dwell_reading = value
        return []

    def on_datagram(self, data: bytes, now: float) -> list[Action]:
        return self.on_datagrams([data], now)

    def on_datagrams(self, batch: list[bytes], now: float) -> list[Action]:
        """Everything the radio delivered since the last call, in one pass (see SwarmNode)."""
        events = self.node.receive_datagrams(batch, now)
        return self._swarm_events(events, now) + self._advance(now)

    def on_tick(self, now: float) -> list[Action]:
        out = self._swarm_events(self.node.tick(now), now)
        if self.phase is not Phase.DONE and self.link.newly_lost(now):
            out.append(Record(LogKind.VEHICLE_LINK, {"state": "lost", "silent_s": round(self.link.silent_s(now), 2)}))
        if self.phase in AIRBORNE and self.link.newly_dropped(now):  # peers must not wait for our waypoint
            silent = self.link.silent_s(now)
            out.append(Record(LogKind.VEHICLE_UNREACHABLE, {"silent_s": round(silent, 1)},
                              say=f"no telemetry from the vehicle for {silent:.0f} s: left the swarm so "
                                  "the others take over; asking the vehicle to return until it answers"))
            self.commands.pending = None
            out += self._drop_out(now, DropCause.FAULT)
        return out + self._advance(now) + self._flush(now)

    def stop(self, now: float) -> list[Action]:
        """Operator stop: leave the swarm, come home and land (nothing to do on the ground)."""
        if self.phase in NOTHING_TO_STOP:
            return []
        return self._drop_out(now, DropCause.OPERATOR) + self._flush(now)

    @property
    def busy(self) -> bool:
        """A vehicle command is in flight."""
        return self.commands.pending is not None

    def think(self, rounds: int, now: float) -> bool:
        """Run allocator rounds on the current network; True once certified (then idle).

        The allocator follows every change of the replicated state as it happens (Alg. 2),
        so by the time this drone arrives its next hop is usually certified already.
        """
        if self.settings.strategy != "ot" or not self._decision_near(now):
            return True
        key = (self.node.state.digest(), self._held_now(now))
        if key != self._synced_key:
            self._synced_key = key
            self.planner.sync(self.node.state, key[1])
        return self.planner.step(rounds)

    def wants_to_think(self, now: float) -> bool:
        """Would `think` do anything now? (The shell wakes its loop for the allocator only then.)"""
        return self.settings.strategy == "ot" and self._decision_near(now)

    def _decision_near(self, now: float) -> bool:
        """Will this drone choose a waypoint soon? Only then is the allocator worth its CPU.

        Every companion solves the whole swarm's network, so following every change on every
        drone costs the swarm (drones x changes x network size): at 50 drones that alone
        saturates two cores. A drone needs the answer when it decides, i.e. after its dwell,
        so it starts solving when it is `think_ahead_s` from its target (or dwelling, or
        deciding) and stays warm from there; cruising drones idle.
        """
        if self.phase in CHOOSING:
            return True
        if self.phase is not Phase.FLYING or self.target is None or self.telemetry is None:
            return False
        t = self.telemetry
        here = self.frame.to_enu(GeoPoint(t.lat, t.lon, t.alt_amsl))
        there = self.planner.position(self.target)
        remaining = math.hypot(there[0] - here[0], there[1] - here[1])
        return remaining <= self.settings.cruise_speed_m_s * self.settings.think_ahead_s

    def _held_now(self, now: float) -> frozenset[int]:
        return self.held.at(now, self.node.state.is_visited)

    def _note_peer_status(self, report: Report, now: float) -> None:
        """Hold back a waypoint a peer stopped claiming without a known arrival (`held.py`)."""
        drone = getattr(report, "drone", None)
        if drone is None or drone == self.drone or isinstance(report, Arrived):
            return
        self._peer_moved_on(drone, report.waypoint if isinstance(report, Heading) else None, now)

    def _peer_moved_on(self, drone: int, target: int | None, now: float) -> None:
        """`drone` now claims `target` (None: nothing: it dropped out, or this node declared it
        silent)."""
        self.held.moved_on(drone, target, now, self.node.state.is_visited)

    # --- the state machine ------------------------------------------------------------------

    def _advance(self, now: float) -> list[Action]:
        t = self.telemetry
        if t is not None and self.guard is not None and not self._breached and self.phase in AIRBORNE and t.in_air:
            breach = self.guard.breach(*self._here(t))  # before anything waits on a command: it cannot wait
            if breach is not None:
                return self._left_fence(breach, t, now) + self._flush(now)
        if t is None or self.commands.blocked(now) or self.phase is Phase.DONE:
            return self._flush(now) if t is not None else []
        if not self._resumed:
            self._resumed = True
            out = self._resume(t, now)
            if out:
                return out + self._flush(now)
        if self._orders_to_obey:  # heard before a restart: obeyed once the vehicle's state is known
            orders, self._orders_to_obey = self._orders_to_obey, []
            out = [a for order in orders for a in self._obey(order, now)]
            if out:
                return out + self._flush(now)
        retry = self.commands.take_retry()
        if retry is not None and self._still_wanted(retry, t):
            return self._send(retry, now) + self._flush(now)
        out = self._STEPS[self.phase](self, t, now)
        out += self.view.take_notes()
        if self._decision_note is not None:
            out.append(self._decision_note)
            self._decision_note = None
        if self._fatal is not None and self.phase in EXIT_ON_THE_GROUND:
            out.append(self._fatal)
            self._enter(Trigger.END, now)
        return out + self._flush(now)

    # One step per phase: what to do with the latest telemetry (`_STEPS`, after the methods).

    def _preflight(self, t: Telemetry, now: float) -> list[Action]:
        out: list[Action] = []
        offset = self._home_offset(t)
        missing = self._not_ready(t)
        self.preflight.begin(now)
        if self._mission_complete():
            out += [*self._enter(Trigger.COMPLETE, now), Exit(ExitCode.OK, "mission complete")]
        elif offset is not None and offset > self.settings.max_home_offset_m:
            reason = (f"vehicle home is {offset:,.0f} m from the mission home "
                      f"(limit {self.settings.max_home_offset_m:g} m): wrong mission or "
                      "vehicle; refusing to fly")
            out += self._refuse_to_fly(reason, now)
        elif (off_slot := self._off_slot(t)) is not None:
            out += self._refuse_to_fly(off_slot, now)
        elif (outside := self._home_outside_fence(t)) is not None:
            out += self._refuse_to_fly(outside, now, ExitCode.FENCE)
        elif not missing:
            if (ready := self.preflight.ready(now)) is not None:
                out.append(ready)
            if not self._return_altitude_set:
                self._return_altitude_set = True  # best effort: a refusal is logged, not fatal
                out += self._send(SetReturnAltitude(self.settings.altitude_m), now)
            elif self.settings.fence is not None and not self._fence_held:
                if not self._fence_sent:  # on board before arming; a failure is retried, then final
                    self._fence_sent = True
                    out += self._send(upload_command(self.settings.fence, self.frame), now)
            elif (blocker := self._column_blocker(t, now)) is not None:
                out += self._column_record(blocker, "take-off")
            else:
                out += self._column_record(None, "take-off")
                out += self._enter(Trigger.READY, now)
                out += self._send(Arm(), now)
        else:
            out += self._waiting_for_vehicle(missing, now)
        return out

    def _arming(self, t: Telemetry, now: float) -> list[Action]:
        if t.armed:
            self.preflight.since = None
            return self._enter(Trigger.ARMED, now) + self._send(Takeoff(self.settings.altitude_m), now)
        if self.preflight.timed_out(now):
            refusal = self.preflight.arm_refusal or "arming refused"
            return self._waiting_for_vehicle(self._not_ready(t) or [refusal], now)
        if now - self.commands.last_sent_at >= 2 * self.settings.command_retry_s:
            return self._send(Arm(), now)  # refused, or accepted but not armed yet: ask again, not at once
        return []

    def _takeoff(self, t: Telemetry, now: float) -> list[Action]:
        if t.in_air and t.relative_alt >= self._takeoff_done_m():
            return self._enter(Trigger.AT_ALTITUDE, now) + self._decide(now)
        if not t.armed:  # auto-disarmed before the takeoff took: start again
            return self._enter(Trigger.DISARMED, now)
        return []

    def _deciding(self, t: Telemetry, now: float) -> list[Action]:
        return self._decide(now)

    def _flying(self, t: Telemetry, now: float) -> list[Action]:
        out = self._check_battery(now)
        if self.phase is Phase.FLYING and self.target is not None and not out:
            out += self._keep_clear(self.target, now)
        if self.phase is Phase.FLYING and self._settled_at_target(t, now):
            self._dwell_start, self._dwell_reading, self._inside_since = now, None, None
            out += self._enter(Trigger.SETTLED, now)
        return out

    def _dwelling(self, t: Telemetry, now: float) -> list[Action]:
        return self._dwell(now)

    def _returning(self, t: Telemetry, now: float) -> list[Action]:
        if not t.in_air and not t.armed:
            self.dropouts.swap_noted = False
            self.keeping.homing = self.keeping.landing = False
            self.keeping.manoeuvre = None
            return self._enter(Trigger.ON_GROUND, now)
        if not self.keeping.homing or self.keeping.landing or not t.in_air:
            return []
        if not self._over_slot(t):
            return self._keep_clear(HOME_TARGET, now)
        blocker = self._column_blocker(t, now)
        if blocker is not None:
            return self._keep_clear(HOME_TARGET, now) + self._column_record(blocker, "landing")
        self.keeping.landing = True
        return self._column_record(None, "landing") + self._send(Land(), now)


    # --- readiness and refusals -------------------------------------------------------------

    def _not_ready(self, t: Telemetry) -> list[str]:
        """What keeps the vehicle from flying, in the operator's words (empty: ready)."""
        missing = []
        if not t.position_ok:
            missing.append("no position")
        if t.home is None or not t.home_ok:
            missing.append("no home")
        if not t.armable:
            missing.append("not armable")
        if not missing and not t.healthy:
            missing.append("not healthy")
        if not self._may_fly(t):
            missing.append(f"battery {t.battery_percent:.0f} % (needs more than {self._fly_threshold():g} %)")
        return missing

    def _waiting_for_vehicle(self, missing: list[str], now: float) -> list[Action]:
        """Say what is still missing (`readiness.PreflightWait`); give up after
        `preflight_timeout_s` with a distinct exit and a one-line reason."""
        waited = self.preflight.waited_s(now)
        words = self.words.recent(now - 60.0)
        if self.preflight.timed_out(now):
            said = f"; {self.autopilot} says: {' | '.join(words)}" if words else ""
            reason = f"vehicle not ready after {waited:.0f} s: {', '.join(missing)}{said}"
            self._enter(Trigger.END, now)
            out: list[Action] = [Record(LogKind.PREFLIGHT_FAILED, {"reason": reason, "missing": missing,
                                                                   "autopilot_texts": words})]
            return out + self._leave_before_flight(now) + [Exit(ExitCode.NOT_READY, reason)]
        note = self.preflight.waiting(missing, words, self.autopilot, now)
        return [note] if note is not None else []

    def _command_failed(self, done: CommandDone, now: float) -> list[Action]:
        """Count a refused (or unanswered) command; retry it, or decide once it failed
        `command_attempts` times in a row. A command lost with the vehicle link is retried
        uncounted (the link's own rules apply)."""
        cmd = done.command
        name = type(cmd).__name__
        wanted = not isinstance(cmd, (Arm, SetReturnAltitude))  # arming: the preflight bound decides
        if self.link.lost and not done.refused:
            self.commands.retry = cmd if wanted else None
            return []
        refused, unanswered, failing_since = self.commands.count_failure(cmd, done.refused)
        words = self.words.recent(failing_since - 1.0)
        what = _COMMAND_WORDS.get(name, name)
        answer = done.detail or ("refused" if done.refused else "no answer")
        text = (f"{self.autopilot} refused {what} ({answer})" if done.refused
                else f"{self.autopilot} did not carry out {what} ({answer})")
        if words:
            text += f": {' | '.join(words)}"
        # An answer "no" is final sooner than silence, which a busy link or autopilot explains.
        limit = self.settings.command_attempts * (1 if done.refused else UNANSWERED_FACTOR)
        attempt = refused if done.refused else unanswered
        note = {"command": name, "attempt": attempt, "refused": done.refused, "detail": done.detail,
                "autopilot_texts": words}
        if isinstance(cmd, SetReturnAltitude):
            return [Record(LogKind.COMMAND_REFUSED, note, say=f"{text}; flying on with its own return altitude")]
        if isinstance(cmd, Arm):
            self.preflight.arm_refusal = f"arming refused ({answer})"  # the words come with the preflight bound
        if not wanted or attempt < limit:
            self.commands.retry = cmd if wanted else None
            if isinstance(cmd, UploadFence):  # after the autopilot dropped the broken transfer
                self.commands.retry_at = max(self.commands.retry_at, now + UPLOAD_RETRY_S)
            return [Record(LogKind.COMMAND_REFUSED, note, say=f"{text} [attempt {attempt} of {limit}]")]
        return [Record(LogKind.COMMAND_REFUSED, note), *self._give_up(cmd, f"{text}; {attempt} attempts", now)]

    def _give_up(self, cmd: VehicleCommand, text: str, now: float) -> list[Action]:
        """The clear decision after a command keeps failing: never a silent hover."""
        out: list[Action] = []
        if isinstance(cmd, UploadFence):
            decision = "not taking off without the fence on board"
            self._enter(Trigger.END, now)
            return [Record(LogKind.COMMAND_GIVEN_UP, {"command": "UploadFence", "decision": decision, "reason": text},
                           say=f"{text}: {decision}"),
                    Record(LogKind.PREFLIGHT_FAILED, {"reason": f"{text}; {decision}"}),
                    *self._leave_before_flight(now), Exit(ExitCode.FENCE, f"{text}; {decision}")]
        if isinstance(cmd, Land):
            decision = "nothing left to command: the vehicle is under its own control"
            self._enter(Trigger.END, now)
            out.append(Exit(ExitCode.REFUSED, f"{text}; {decision}"))
        elif isinstance(cmd, ReturnToLaunch):
            decision = "landing where it is"
            out += self._send(Land(), now)
        elif isinstance(cmd, Takeoff):
            decision = "landing (disarming) and leaving the swarm"
            self.target = None
            out += self._publish(self.node.drop_out(now, DropCause.FAULT), "dropout", now)
            out += self._enter(Trigger.LEAVE, now) + self._send(Land(), now)
        elif self.phase is Phase.RETURNING:  # a goto home: the autopilot's own return instead
            decision = "returning with the autopilot's own return to launch"
            self.keeping.homing = False
            out += self._send(ReturnToLaunch(), now)
        else:  # a goto
            decision = "leaving the swarm and returning"
            out += self._drop_out(now, DropCause.FAULT)
        if self._fatal is None and not isinstance(cmd, Land):
            self._fatal = Exit(ExitCode.REFUSED, f"{text}; {decision}")
        given_up = {"command": type(cmd).__name__, "decision": decision, "reason": text}
        return [Record(LogKind.COMMAND_GIVEN_UP, given_up, say=f"{text}: {decision}"), *out]

    def _still_wanted(self, cmd: VehicleCommand, t: Telemetry) -> bool:
        """Is a failed command still what the current phase needs (then send it again)?"""
        if isinstance(cmd, Goto):
            if cmd.waypoint == HOME_TARGET:
                return self.phase is Phase.RETURNING and self.keeping.homing and not self.keeping.landing
            return self.phase is Phase.FLYING and self.target == cmd.waypoint
        if isinstance(cmd, Takeoff):
            return self.phase is Phase.TAKEOFF
        if isinstance(cmd, (ReturnToLaunch, Land)):
            return self.phase is Phase.RETURNING and (t.in_air or t.armed)
        if isinstance(cmd, UploadFence):
            return self.phase is Phase.PREFLIGHT and not self._fence_held
        return False

    def _resume(self, t: Telemetry, now: float) -> list[Action]:
        """After a restart, pick up from the replicated state and the vehicle's own state."""
        if not t.in_air:
            return []
        status = self.node.state.status(self.drone)
        out: list[Action] = [Record(LogKind.RESUME, {"in_air": True, "status": repr(status)})]
        if status is None or not status.active:
            out += self._enter(Trigger.RESUMED_RETURNING, now) + self._send(ReturnToLaunch(), now)
        elif status.kind is StatusKind.HEADING and self.node.state.reservations().get(self.drone) == status.waypoint:
            self._flown_first_hop = True
            self.target = status.waypoint
            out += self._enter(Trigger.RESUMED_FLYING, now) + self._goto(status.waypoint, now)
        else:
            self._flown_first_hop = True
            out += self._enter(Trigger.RESUMED_DECIDING, now)
        return out

    def _caught_up(self, now: float) -> bool:
        """After a restart: have all active peers confirmed our view (or has the wait timed out)?"""
        return self.view.caught_up(now, self.node.caught_up)

    def _fresh(self, now: float, before: str) -> bool:
        """Is our view fresh enough to act on (`view.ViewGate.fresh`)?"""
        return self.view.fresh(now, self.node.stale(now), before)

    def _decide(self, now: float) -> list[Action]:
        if not self._caught_up(now) or not self._fresh(now, "choosing"):
            return []
        if self._deciding_since is None:
            self._deciding_since = now
        state = self.node.state
        if self._low_battery_for(None):
            return self._drop_out(now, DropCause.LOW_BATTERY)
        choice = self._next_waypoint(now)
        if choice is WAIT:
            return []
        self._deciding_since = None
        if choice is None:
            return self._finish(now)
        if self._low_battery_for(choice):
            return self._drop_out(now, DropCause.LOW_BATTERY)
        self.target = choice
        out = self._publish(self.node.head_to(choice, now), "heading", now)
        if state.reservations().get(self.drone) != choice:
            self.target = None
            self._deciding_since = now
            return out  # a lower id holds it: decide again on the next input
        return out + self._enter(Trigger.HEADING, now) + self._goto(choice, now)

    def _next_waypoint(self, now: float) -> int | Wait | None:
        """This drone's next waypoint; None: nothing left for it; WAIT: not yet (held back, or
        the allocator not certified and `decide_timeout_s` not over)."""
        state = self.node.state
        held = self._held_now(now) | frozenset(self._refused)
        free = tuple(w for w in state.free_waypoints(self.planner.waypoint_ids) if w not in held)
        if not free:
            if held and not self._mission_complete():
                waited = now - (self._deciding_since or now)
                if waited < self.settings.release_grace_s + 1.0:
                    return WAIT  # what is left is held back: wait for its arrival or release
            return None
        if not self._flown_first_hop:
            self._flown_first_hop = True
            if self.first_hop is not None and self.first_hop in free:
                return self.first_hop
        if self.settings.strategy == "greedy":
            return next((w for w in self.settings.greedy_route if w in free), None)
        self.planner.sync(state, held)
        waited = now - (self._deciding_since or now)
        if not self.planner.converged and waited < self.settings.decide_timeout_s:
            return WAIT
        choice = self.planner.choice(self.drone)
        self._decision_note = Record(LogKind.DECISION, {
            "choice": choice, "certified": self.planner.converged, "rounds": self.planner.rounds_since_change,
            "network": list(self.planner.size), "waited_s": round(waited, 3)})
        return choice if choice in free else None

    def _dwell(self, now: float) -> list[Action]:
        assert self._dwell_start is not None and self.target is not None
        elapsed = now - self._dwell_start
        if elapsed < self.settings.dwell_s:
            return []
        if self._dwell_reading is None and elapsed < self.settings.dwell_s + self.settings.reading_timeout_s:
            return []
        if not self._caught_up(now):
            return []  # it may have been visited while we were down: hear the swarm first
        if not self._fresh(now, "reporting arrival"):
            return []  # a late HEADING or ARRIVED for this waypoint would abort the dwell
        reading = self._dwell_reading
        waypoint, self.target = self.target, None
        out: list[Action] = [Record(LogKind.READING, {"waypoint": waypoint, "value": reading,
                                                "no_reading": reading is None})]
        events = self.node.arrived(waypoint, reading, now)
        raw = self.node.state.arrivals().get(waypoint, {}).get(self.drone)
        out += self._publish(events, "arrived", now, waypoint=waypoint, reading=raw)
        out += self._enter(Trigger.REPORTED, now)
        return out + self._decide(now)

    def _landed(self, t: Telemetry, now: float) -> list[Action]:
        if self._fatal is not None:
            return []  # leaving: the exit follows in `_advance`
        if self._mission_complete():
            return [*self._enter(Trigger.COMPLETE, now), Exit(ExitCode.OK, "mission complete")]
        if self.dropouts.grounded is not None and self._fatal is None:
            self._fatal = Exit(ExitCode.BATTERY, self.dropouts.grounded)
            return [Record(LogKind.GROUNDED, {"reason": self.dropouts.grounded})]
        state = self.node.state
        status = state.status(self.drone)
        free = state.free_waypoints(self.planner.waypoint_ids)
        finished = status is not None and status.cause == DropCause.MISSION_COMPLETE
        others_active = [d for d in state.active_drones() if d != self.drone]
        # A drone that landed because nothing was left rejoins only if nobody else is left
        # to fly the free waypoints; a drone back from a battery swap adds capacity at once.
        needed = free and (not finished or not others_active)
        if needed and self._may_fly(t) and self.settings.strategy == "ot":
            out: list[Action] = []
            if status is not None and status.cause == DropCause.LOW_BATTERY and not self.dropouts.swap_noted:
                self.dropouts.swap_noted = True  # landed, disarmed and a fresh battery: one swap
                out.append(Record(LogKind.BATTERY_SWAP, {"battery_percent": t.battery_percent}))
            out.append(Record(LogKind.REJOIN, {"battery_percent": t.battery_percent, "free": list(free)}))
            if status is None or not status.active:
                out += self._publish(self.node.join(now), "join", now)
            return out + self._enter(Trigger.REJOIN, now)
        return []

    def _finish(self, now: float) -> list[Action]:
        """Nothing left for this drone: home and land, announcing it so peers don't wait."""
        out: list[Action] = [Record(LogKind.FINISHED, {"free": list(self.node.state.free_waypoints(
            self.planner.waypoint_ids))})]
        out += self._publish(self.node.drop_out(now, DropCause.MISSION_COMPLETE), "dropout", now)
        return out + self._enter(Trigger.LEAVE, now) + self._go_home(now, DropCause.MISSION_COMPLETE)

    def _drop_out(self, now: float, cause: DropCause) -> list[Action]:
        battery = self.telemetry.battery_percent if self.telemetry else None
        rate = self._battery.rate()
        out: list[Action] = [Record(LogKind.DROPOUT, {
            "cause": cause.name, "battery_percent": battery, "rate_percent_per_s": rate, "target": self.target})]
        if cause == DropCause.LOW_BATTERY:
            out += self._note_battery_dropout(now, battery, rate)
        self.target = None
        out += self._publish(self.node.drop_out(now, cause), "dropout", now)
        return out + self._enter(Trigger.LEAVE, now) + self._go_home(now, cause)

    def _note_battery_dropout(self, now: float, battery: float | None, rate: float | None) -> list[Action]:
        """Repeated low-battery dropouts in a short time: this battery (or its reading) cannot
        fly the mission, and flying again would only repeat it. Stay landed and say why."""
        grounded = self.dropouts.note(now, battery, rate)
        if grounded is None:
            return []
        return [Record(LogKind.BATTERY_FLAPPING, {"dropouts": len(self.dropouts.times),
                                                  "span_s": round(self.dropouts.span_s, 1)}, say=grounded)]

    def _check_battery(self, now: float) -> list[Action]:
        t = self.telemetry
        if t is not None and t.battery_percent is not None and t.battery_percent <= self.settings.dropout_percent:
            return self._drop_out(now, DropCause.LOW_BATTERY)
        return []

    def _low_battery_for(self, waypoint: int | None) -> bool:
        """At the threshold now, or predicted below it after `waypoint` and the way home."""
        t = self.telemetry
        if t is None or t.battery_percent is None:
            return False
        floor = self.settings.reserve_floor
        if t.battery_percent <= self.settings.dropout_percent:
            return True
        rate = self._battery.rate()
        if waypoint is None or rate is None:
            return False
        here = self.frame.to_enu(GeoPoint(t.lat, t.lon, t.alt_amsl))
        there = self.planner.position(waypoint)
        home_e, home_n, _ = self.frame.to_enu(t.home) if t.home is not None else (0.0, 0.0, 0.0)
        hop = math.hypot(there[0] - here[0], there[1] - here[1])
        home = math.hypot(there[0] - home_e, there[1] - home_n)  # RTL goes to the vehicle's home
        seconds = (hop + home) / self.settings.cruise_speed_m_s + self.settings.dwell_s \
            + self.settings.altitude_m / 1.0  # descent at about 1 m/s
        predicted = t.battery_percent - rate * seconds
        if t.battery_floor_percent is not None:  # a simulated battery cannot go lower (PX4 SITL)
            predicted = max(predicted, t.battery_floor_percent)
        return predicted < floor

    def _may_fly(self, t: Telemetry) -> bool:
        return t.battery_percent is None or t.battery_percent > self._fly_threshold()

    def _fly_threshold(self) -> float:
        status = self.node.state.status(self.drone)
        swapped_needed = status is not None and not status.active and status.cause == DropCause.LOW_BATTERY
        return self.settings.rejoin_percent if swapped_needed else self.settings.dropout_percent

    def _settled_at_target(self, t: Telemetry, now: float) -> bool:
        if not self._at_target(t):
            self._inside_since = None
            return False
        if self._inside_since is None:
            self._inside_since = now
        slow = t.ground_speed_m_s is None or t.ground_speed_m_s <= self.settings.settle_speed_m_s
        level = t.velocity_enu is None or abs(t.velocity_enu[2]) <= SETTLE_CLIMB_M_S
        return (slow and level and self._at_commanded_height(t)) \
            or now - self._inside_since >= self.settings.settle_timeout_s

    def _at_commanded_height(self, t: Telemetry) -> bool:
        """Near the altitude last commanded (the passing band's or the layer's). A vehicle sent up
        to its band and straight back down near its waypoint is still for an instant at the top
        of that bounce: level and slow, 5 m high, and its dwell would be taken on the way down
        (ground truth saw no hover there: the drill, loaded CPU)."""
        wanted = self.keeping.manoeuvre.altitude_m if self.keeping.manoeuvre is not None else self.settings.altitude_m
        return abs(self._here(t)[2] - wanted) <= SETTLE_HEIGHT_M

    def _at_target(self, t: Telemetry) -> bool:
        if self.target is None:
            return False
        here = self.frame.to_enu(GeoPoint(t.lat, t.lon, t.alt_amsl))
        there = self.planner.position(self.target)
        return math.hypot(there[0] - here[0], there[1] - here[1]) <= self.settings.acceptance_radius_m

    def _refuse_to_fly(self, reason: str, now: float, code: ExitCode = ExitCode.HOMED_ELSEWHERE) -> list[Action]:
        self._enter(Trigger.END, now)
        return [Record(LogKind.PREFLIGHT_FAILED, {"reason": reason}), *self._leave_before_flight(now),
                Exit(code, reason)]

    def _home_outside_fence(self, t: Telemetry) -> str | None:
        """Why the vehicle's home makes the fence useless (None: it is inside). PX4 discards every
        fence item that does not contain home (Geofence::checkHomeRequirementsForGeofence:
        "Geofence invalid, doesn't contain Home position"), and a take-off outside is a breach."""
        if self.guard is None or t.home is None:
            return None
        east, north, _ = self.frame.to_enu(t.home)
        outside = self.guard.fence.outside_m(east, north)
        if outside <= COMMAND_TOLERANCE_M:
            return None
        return (f"vehicle home ({east:.0f} m E, {north:.0f} m N of the mission home) is {outside:.1f} m outside "
                "the fence: the autopilot would not hold a fence that leaves out its home; refusing to fly")

    def _leave_before_flight(self, now: float) -> list[Action]:
        """A drone that will not fly says so at once: its peers must not plan with it (they
        would wait for its silence timeout; a real ArduCopter refusal took them 5 s)."""
        status = self.node.state.status(self.drone)
        if status is None or not status.active:
            return []
        return self._publish(self.node.drop_out(now, DropCause.FAULT), "dropout", now)

    def _home_offset(self, t: Telemetry) -> float | None:
        if t.home is None:
            return None
        east, north, _ = self.frame.to_enu(t.home)
        return math.hypot(east, north)

    def _mission_complete(self) -> bool:
        state = self.node.state
        ids = self.planner.waypoint_ids
        return state.visited_count() >= len(ids) and all(state.is_visited(w) for w in ids)

    # --- helpers ----------------------------------------------------------------------------

    def _swarm_events(self, events: list[SwarmEvent], now: float) -> list[Action]:
        out: list[Action] = []
        for ev in events:
            if isinstance(ev, ReportApplied):
                if ev.sender == self.drone:
                    continue  # our own report, already logged as sent
                self._note_peer_status(ev.report, now)
                out.append(Record(LogKind.REPORT_RECEIVED, {"sender": ev.sender, **_report(ev.report)}))
            elif isinstance(ev, ReservationLost):
                out.append(Record(LogKind.RESERVATION_LOST, {"waypoint": ev.waypoint, "winner": ev.winner}))
                if self.phase in ON_A_TARGET and self.target == ev.waypoint:
                    self.target = None  # someone else holds or visited it: never report it twice
                    out += self._enter(Trigger.TARGET_LOST, now)
            elif isinstance(ev, PositionHeard):
                if self.traffic is not None and ev.sender != self.drone:
                    heading = self.held.claim_of(ev.sender)
                    goal = self.planner.position(heading) if heading is not None else self._homeward(ev.sender)
                    cruise = self.settings.peer_cruise_m.get(ev.sender, self.settings.altitude_m)
                    self.traffic.note(ev.sender, ev.position, now, cruise, goal)
            elif isinstance(ev, PeerSilent):
                # The verdict this node reached itself releases the claim like a dropout the
                # peer sent: its vehicle may still be flying there (swarm/README.md, case 4).
                self._peer_moved_on(ev.drone, None, now)
                out.append(Record(LogKind.PEER_SILENT, {"drone": ev.drone}))
            elif isinstance(ev, SilenceRefuted):
                out.append(Record(LogKind.SILENCE_REFUTED, {"version": ev.version}))
            elif isinstance(ev, OperatorOrdered):
                out.append(Record(LogKind.REPORT_RECEIVED, {"sender": OPERATOR_SENDER, **_report(ev.order)}))
                if self._resumed:  # else once the vehicle's state is known (`_advance`)
                    out += self._obey(ev.order, now)
                else:
                    self._orders_to_obey.append(ev.order)
            elif isinstance(ev, CannotReport) and self._fatal is None:
                out.append(Record(LogKind.CANNOT_REPORT, {"reason": ev.reason}))
                self._fatal = Exit(ExitCode.CANNOT_REPORT, f"cannot take part in the swarm any more: {ev.reason}")
                self.target = None
                if self.phase in AIRBORNE:
                    out += self._enter(Trigger.LEAVE, now)
                    self.commands.pending = None
                    out += self._send(ReturnToLaunch(), now)
        return out

    def _obey(self, order: Operator, now: float) -> list[Action]:
        """The operator's command, whatever this drone is doing: a pending goto, a dwell, a
        stale-view wait, a catch-up after a restart, a separation hold are all dropped at once.
        RETURN_ALL: leave the swarm (DROPOUT, cause OPERATOR) and return with the autopilot's own
        RTL; LAND (this drone): leave and land where it is (a LAND supersedes a RETURN_ALL, not
        the other way round; a fence breach's return is not overridden). Then stay down: exit
        OPERATOR once on the ground."""
        if not order.applies_to(self.drone):
            return []
        land = order.command == OperatorCommand.LAND
        if self.order is not None and (self.order.command == OperatorCommand.LAND or not land):
            return []  # already obeying it (or a LAND, which a RETURN_ALL does not undo)
        self.order = order
        what = "land where it is" if land else "return to launch"
        out: list[Action] = [Record(LogKind.OPERATOR_ORDER, {
            "command": OperatorCommand(order.command).name, "target": order.target, "phase": self.phase.value,
            "waypoint": self.target, "pending": _describe(self.commands.pending)
            if self.commands.pending is not None else None},
            say=f"the operator ordered {OperatorCommand(order.command).name}: leaving the swarm to {what}")]
        if self._fatal is None or self._fatal.code == ExitCode.OPERATOR:
            self._fatal = Exit(ExitCode.OPERATOR, f"{'landed' if land else 'returned'} on the operator's command")
        status = self.node.state.status(self.drone)
        if status is not None and status.active:
            battery, rate = self.telemetry.battery_percent if self.telemetry else None, self._battery.rate()
            out.append(Record(LogKind.DROPOUT, {"cause": DropCause.OPERATOR.name, "target": self.target,
                                                "battery_percent": battery, "rate_percent_per_s": rate}))
            out += self._publish(self.node.drop_out(now, DropCause.OPERATOR), "dropout", now)
        self.target = None
        self._dwell_start = self._inside_since = None
        self.keeping.manoeuvre = None
        self.keeping.homing = False
        t = self.telemetry
        if not (self.phase in AIRBORNE or self.phase is Phase.RETURNING or (t is not None and t.in_air)):
            self.commands.pending = None  # an arm in flight is abandoned: the drone exits on the ground
            return out
        if self.phase in TRANSITIONS[Trigger.LEAVE].sources and self.phase is not Phase.RETURNING:
            out += self._enter(Trigger.LEAVE, now)
        if self._breached and not land:
            return out  # already returning from the fence breach
        self.commands.pending = None  # abandon the goto (or anything else) in flight
        self.keeping.landing = land
        return out + self._send(Land() if land else ReturnToLaunch(), now)

    def _publish(self, events: list[SwarmEvent], what: str, now: float, **extra: Any) -> list[Action]:
        """Log the report this drone just issued (its new status, or its arrival)."""
        if what == "arrived":
            fields = {"report": "Arrived", "drone": self.drone, **extra}
        else:
            status = self.node.state.status(self.drone)
            fields = _report(status.to_report(self.drone)) if status is not None else {}
        sequence = self.node.last_sequence
        out: list[Action] = [Record(LogKind.REPORT_SENT, {**fields, "sequence": sequence})]
        return out + self._swarm_events(events, now)

    def _flush(self, now: float) -> list[Action]:
        return [Broadcast(d) for d in self.node.datagrams_to_send(now)]

    def _goto(self, waypoint: int, now: float) -> list[Action]:
        """Fly toward `waypoint` (HOME_TARGET: our own launch slot) as separation allows."""
        if self.traffic is None:
            return self._command_manoeuvre(waypoint, Manoeuvre(True, self.settings.altitude_m), now)
        self.keeping.manoeuvre = None
        return self._keep_clear(waypoint, now)

    def _command_manoeuvre(self, waypoint: int, manoeuvre: Manoeuvre, now: float) -> list[Action]:
        """A reposition to the goal (or, holding, to where we would stop), at the manoeuvre's
        altitude above the vehicle's own home (the mission home's altitude may be a guess;
        MAV_FRAME_GLOBAL_INT, which every autopilot takes, is AMSL)."""
        t = self.telemetry
        east, north = self._goal(waypoint)
        here = self._here(t)[:2] if t is not None else None
        if not manoeuvre.go and t is not None:
            east, north = self._stopping_point(t)
            if self.guard is not None and here is not None and self.guard.refusal(here, (east, north), 0.0):
                east, north = here  # braking would carry it out: hold where it is
        if self.guard is not None:
            refusal = self.guard.refusal(here, (east, north), manoeuvre.altitude_m)
            if refusal is not None:
                return self._fence_refused(waypoint, (east, north, manoeuvre.altitude_m), refusal, now)
        geo = self.frame.to_geo(east, north, manoeuvre.altitude_m)
        alt = self._ground_amsl + manoeuvre.altitude_m if self._ground_amsl is not None else geo.alt
        self.keeping.manoeuvre, self.keeping.manoeuvre_at = manoeuvre, now
        return self._send(Goto(waypoint, geo.lat, geo.lon, alt, self.settings.cruise_speed_m_s), now)

    # --- the geofence -----------------------------------------------------------------------

    def _fence_refused(self, waypoint: int, point: tuple[float, float, float], refusal: Refusal,
                       now: float) -> list[Action]:
        """A goto outside the fence is never sent: the waypoint is given up for good (the next
        one is chosen), the way home is replaced by a landing where the vehicle is."""
        what = "its launch slot" if waypoint == HOME_TARGET else f"waypoint {waypoint}"
        fields = {"target": waypoint, "east": round(point[0], 2), "north": round(point[1], 2),
                  "up": round(point[2], 2), "outside_m": round(refusal.outside_m, 2),
                  "beyond_altitude_m": round(refusal.beyond_altitude_m, 2)}
        if waypoint == HOME_TARGET:
            self.keeping.homing = False
            self.keeping.landing = True
            return [Record(LogKind.FENCE_REFUSED, fields, say=f"refusing to fly to {what}: {refusal.describe()}; "
                                                             "landing where it is"), *self._send(Land(), now)]
        self._refused.add(waypoint)
        out: list[Action] = [Record(LogKind.FENCE_REFUSED, fields, say=f"refusing to fly to {what}: "
                                                                      f"{refusal.describe()}; choosing another")]
        if self.target == waypoint:
            self.target = None
        self._deciding_since = now
        if self.phase is Phase.FLYING:
            out += self._enter(Trigger.TARGET_LOST, now)
        return out

    def _left_fence(self, breach: Refusal, t: Telemetry, now: float) -> list[Action]:
        """The vehicle is outside (wind, or a command it took from elsewhere): it leaves the swarm
        and returns with the autopilot's own return (which the autopilot's fence action starts
        too), then stays down: exit `FENCE` once landed."""
        self._breached = True
        east, north, up = self._here(t)
        text = f"the vehicle is {breach.describe()} at {east:.0f} m E, {north:.0f} m N, {up:.0f} m up"
        out: list[Action] = [Record(LogKind.FENCE_BREACH, {
            "east": round(east, 2), "north": round(north, 2), "up": round(up, 2),
            "outside_m": round(breach.outside_m, 2), "beyond_altitude_m": round(breach.beyond_altitude_m, 2),
            "target": self.target},
            say=f"{text}: leaving the swarm and returning")]
        if self._fatal is None:
            self._fatal = Exit(ExitCode.FENCE, f"{text}; it returned and stays down")
        return out + self._drop_out(now, DropCause.FAULT)

    # --- separation -------------------------------------------------------------------------

    def _goal(self, waypoint: int) -> tuple[float, float]:
        if waypoint != HOME_TARGET:
            return self.planner.position(waypoint)
        t = self.telemetry
        if t is not None and t.home is not None:  # the vehicle lands where it took off
            east, north, _ = self.frame.to_enu(t.home)
            return (east, north)
        return self.settings.launch_slot or (0.0, 0.0)

    def _here(self, t: Telemetry) -> tuple[float, float, float]:
        east, north, _ = self.frame.to_enu(GeoPoint(t.lat, t.lon, t.alt_amsl))
        up = t.alt_amsl - self._ground_amsl if self._ground_amsl is not None else t.relative_alt
        return (east, north, up)

    def _own_state(self, t: Telemetry) -> OwnState:
        return OwnState(self.drone, self._here(t), t.velocity_enu or (0.0, 0.0, 0.0), self.settings.cruise_speed_m_s)

    def _stopping_point(self, t: Telemetry) -> tuple[float, float]:
        east, north, _ = self._here(t)
        ve, vn, _ = t.velocity_enu or (0.0, 0.0, 0.0)
        rules = self.settings.separation
        brake = math.hypot(ve, vn) / (2.0 * rules.accel_m_s2) if rules is not None else 0.0
        return (east + ve * brake, north + vn * brake)

    def _keep_clear(self, waypoint: int, now: float) -> list[Action]:
        """Choose this moment's manoeuvre toward `waypoint` (module docstring of separation.py)
        and command it if it changed; `_manoeuvre` is what the vehicle was last told. Checked
        every `CLEARANCE_PERIOD_S` (every input would be many times a telemetry period)."""
        t, rules = self.telemetry, self.settings.separation
        if t is None or self.traffic is None or rules is None:
            return []
        if self.keeping.manoeuvre is not None and now - self.keeping.cleared_at < CLEARANCE_PERIOD_S:
            return []
        self.keeping.cleared_at = now
        layer = self.settings.altitude_m
        band = self.settings.passing_altitude_m or layer + rules.separation_m + 1.0
        current = self.keeping.manoeuvre
        hold = current.altitude_m if current is not None else self._here(t)[2]
        options = [Manoeuvre(True, layer), Manoeuvre(True, band), Manoeuvre(False, hold), Manoeuvre(False, band)]
        settle = current.altitude_m if current is not None and current.altitude_m > layer + 1e-6 else None
        chosen = choose(self._own_state(t), self._goal(waypoint), options, self.traffic.tracks(now), now, rules,
                        settle_from=settle)
        if current is not None and (chosen.go, chosen.altitude_m) == (current.go, current.altitude_m):
            return []
        if current is not None and not current.go and chosen.go and now - self.keeping.manoeuvre_at < 1.0:
            return []  # a hold lasts a second at least: no flapping between hold and go
        out: list[Action] = []
        if current is not None or not chosen.go or chosen.altitude_m != layer:
            out.append(Record(LogKind.SEPARATION, {"go": chosen.go, "altitude_m": chosen.altitude_m,
                                             "giving_way_to": chosen.reason, "target": waypoint}))
        return out + self._command_manoeuvre(waypoint, chosen, now)

    def _homeward(self, drone: int) -> tuple[float, float] | None:
        """Where a peer that left the swarm is flying: home to its launch slot, which every drone
        knows from the mission (None: it is in the swarm, or its slot is unknown). Predicted
        keeping its velocity instead, a returning drone seemed to fly on past the slot it stops
        over, and a neighbour held 4 m from it (a 10-drone flight with CPU stalls)."""
        status = self.node.state.status(drone)
        if status is None or status.active:
            return None
        return self.settings.peer_slots.get(drone)

    def _position_report(self, t: Telemetry) -> Position:
        if self.phase is Phase.TAKEOFF:
            motion = Motion.CLIMB
        elif self.keeping.landing:
            motion = Motion.DESCEND
        elif self.phase is Phase.RETURNING and not self.keeping.homing:
            motion = Motion.AUTOPILOT  # its own return to launch: we cannot make it give way
        elif self.phase is Phase.DWELLING:
            motion = Motion.HOVER
        elif self.keeping.manoeuvre is not None and not self.keeping.manoeuvre.go:
            motion = Motion.HOLD
        else:
            motion = Motion.CRUISE
        east, north, up = self._here(t)
        return Position.of(east, north, up, t.velocity_enu or (0.0, 0.0, 0.0), motion)

    def _takeoff_done_m(self) -> float:
        """The take-off is over only near the layer (`TAKEOFF_SLACK_M` under it, what an autopilot
        may settle short of its take-off altitude): far below it, a drone setting off would cross
        the layer under its own (the old 90 % left 10 m of a high layer to climb while cruising)."""
        if self.traffic is None:
            return 0.9 * self.settings.altitude_m
        return max(0.9 * self.settings.altitude_m, self.settings.altitude_m - TAKEOFF_SLACK_M)

    def _over_slot(self, t: Telemetry) -> bool:
        east, north, _ = self._here(t)
        goal = self._goal(HOME_TARGET)
        slow = t.ground_speed_m_s is None or t.ground_speed_m_s <= self.settings.settle_speed_m_s
        return math.hypot(goal[0] - east, goal[1] - north) <= self.settings.acceptance_radius_m and slow

    def _column_blocker(self, t: Telemetry, now: float) -> int | None:
        """Who is too close to our launch column to climb or descend in it now (None: nobody)."""
        if self.traffic is None or self.settings.separation is None:
            return None
        top = max(self.settings.passing_altitude_m or self.settings.altitude_m, self._here(t)[2])
        return column_clear(self._own_state(t), top, self.traffic.tracks(now), now, self.settings.separation)

    def _column_record(self, blocker: int | None, what: str) -> list[Action]:
        """Log a wait for the column once, and its end."""
        if blocker == self.keeping.column_wait:
            return []
        before, self.keeping.column_wait = self.keeping.column_wait, blocker
        if blocker is None:
            return [Record(LogKind.COLUMN_CLEAR, {"for": what, "waited_for": before})]
        return [Record(LogKind.COLUMN_WAIT, {"for": what, "drone": blocker})]

    def _off_slot(self, t: Telemetry) -> str | None:
        """Why the vehicle is not on this drone's launch slot (None: it is, or no slot is set)."""
        slot, limit = self.settings.launch_slot, self.settings.max_slot_offset_m
        if t.home is None or slot is None or limit is None:
            return None
        east, north, _ = self.frame.to_enu(t.home)
        off = math.hypot(east - slot[0], north - slot[1])
        if off <= limit:
            return None
        return (f"vehicle home is {off:,.1f} m from drone {self.drone}'s launch slot ({slot[0]:g} m E, "
                f"{slot[1]:g} m N of the mission home; limit {limit:g} m): place it on its slot or fix the "
                "mission's [launch]; refusing to fly")

    def _go_home(self, now: float, cause: DropCause) -> list[Action]:
        """Home by our own gotos at our layer, then land in our column once it is clear; the
        autopilot's own return where we cannot steer (the vehicle link is gone)."""
        self.keeping.landing = False
        t = self.telemetry
        if self.traffic is None or cause == DropCause.FAULT or t is None or not t.in_air:
            self.keeping.homing = False
            return self._send(ReturnToLaunch(), now)
        self.keeping.homing = True
        self.keeping.manoeuvre = None
        if self._over_slot(t):
            return self._returning(t, now)
        return self._keep_clear(HOME_TARGET, now)

    def _send(self, command: VehicleCommand, now: float) -> list[Action]:
        self.commands.sent(command, now)
        return [Record(LogKind.COMMAND, {"command": _describe(command)}), Command(command)]

    def _enter(self, trigger: Trigger, now: float) -> list[Action]:
        """Take `trigger`'s transition (`phases.TRANSITIONS`); a changed phase is logged
        (END excepted: its Exit says why)."""
        move = TRANSITIONS[trigger]
        if move.target is self.phase:
            return []
        if self.phase not in move.sources:  # the table is binding: a bug, never a silent jump
            raise PhaseError(f"{trigger.name} ({trigger.value}) fired in {self.phase.value}; "
                             f"it leads to {move.target.value} only from "
                             f"{', '.join(sorted(p.value for p in move.sources))}")
        self.phase = move.target
        if not move.logged:
            return []
        return [Record(LogKind.STATE, {"phase": self.phase.value, "target": self.target,
                                       "battery_percent": self.telemetry.battery_percent if self.telemetry else None})]

    _STEPS: ClassVar[dict[Phase, Callable[[CompanionCore, Telemetry, float], list[Action]]]] = {
        Phase.PREFLIGHT: _preflight, Phase.ARMING: _arming, Phase.TAKEOFF: _takeoff, Phase.DECIDING: _deciding,
        Phase.FLYING: _flying, Phase.DWELLING: _dwelling, Phase.RETURNING: _returning, Phase.LANDED: _landed,
    }  # DONE has none: `_advance` does nothing once an exit was decided


class Wait(enum.Enum):
    """`_next_waypoint`'s "not yet": a choice is coming, none is made now."""

    WAIT = "wait"


WAIT = Wait.WAIT
HOME_TARGET = 0  # the Goto "waypoint" of the way home (waypoint ids start at 1)
TAKEOFF_SLACK_M = 1.5  # well inside a layer's half spacing (separation + 1 m)
# A dwell (the reading) starts only once the vehicle stops climbing or descending too: a drone
# that reached its waypoint in its passing band takes the reading back in its layer, hovering
# (the audit, from ground truth, counts a hover only below 0.3 m/s vertically).
SETTLE_CLIMB_M_S = 0.2
SETTLE_HEIGHT_M = 1.0  # an autopilot holds a commanded altitude far closer; a bounce's top is metres off
CLEARANCE_PERIOD_S = 0.2  # how often the manoeuvre is chosen again (a drone moves ~2 m meanwhile)
_COMMAND_WORDS = {"Arm": "arming", "Takeoff": "take-off", "Goto": "the goto", "ReturnToLaunch": "return to launch",
                  "Land": "landing", "SetReturnAltitude": "the return altitude", "UploadFence": "the fence"}


def _describe(command: VehicleCommand) -> dict[str, Any]:
    return {"name": type(command).__name__, **dataclasses.asdict(command)}


def _report(report: Report) -> dict[str, Any]:
    return {"report": type(report).__name__,
            **{f.name: int(getattr(report, f.name)) for f in dataclasses.fields(report)}}
