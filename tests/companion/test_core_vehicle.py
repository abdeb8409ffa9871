"""The core against real autopilots' habits: readiness that explains itself, refused commands
that end in a decision, batteries that drain fast or reset on the ground (pure, no I/O)."""

from __future__ import annotations

from swarmot.companion.core import (
    Arm,
    CommandDone,
    Exit,
    Goto,
    Land,
    Phase,
    Record,
    ReturnToLaunch,
    SetReturnAltitude,
    Takeoff,
    Telemetry,
)
from swarmot.exit_codes import ExitCode
from swarmot.geo import GeoPoint

from .test_core import FRAME, HOME, at, commands, fly_to_first_hop, make_core, ok


def records(actions, kind) -> list[Record]:
    return [a for a in actions if isinstance(a, Record) and a.kind == kind]


def said(actions) -> list[str]:
    return [a.say for a in actions if isinstance(a, Record) and a.say]


def exits(actions) -> list[Exit]:
    return [a for a in actions if isinstance(a, Exit)]


def ground(*, position_ok=True, home_ok=True, armable=True, home=HOME, battery=90.0, armed=False) -> Telemetry:
    g = FRAME.to_geo(0, 0, 0)
    healthy = position_ok and home_ok and armable
    return Telemetry(g.lat, g.lon, g.alt, 0.0, False, armed, battery, healthy, home, None,
                     position_ok, home_ok, armable)


def ack_all(core, actions, now) -> list:
    """Acknowledge commands, and the commands that follows from that, until none is pending."""
    out = list(actions)
    while commands(actions):
        actions = ok(core, actions, now)
        out += actions
    return out


def refuse(core, actions, now, detail="COMMAND_DENIED"):
    out = []
    for c in commands(actions):
        out += core.on_command_done(CommandDone(c, False, detail, refused=True), now)
    return out


# --- readiness ------------------------------------------------------------------------------


def test_preflight_names_what_is_missing_with_the_autopilots_words_then_gives_up():
    core = make_core(preflight_timeout_s=60.0, readiness_report_s=10.0)
    core.on_start(0.0)
    core.on_autopilot("ArduPilot", 0.0)
    t = ground(position_ok=False, home=None, armable=False)
    a = core.on_telemetry(t, 0.1)
    assert records(a, "preflight_waiting")[0].fields["missing"] == ["no position", "no home", "not armable"]
    assert said(a) == []  # a vehicle that is ready within seconds needs no words
    a = core.on_status_text(2, "PreArm: Need Position Estimate", 4.0)
    assert said(a) == ["ArduPilot says: PreArm: Need Position Estimate"]
    a = core.on_telemetry(t, 4.1)
    assert said(a) == ["waiting for the vehicle (4 of 60 s): no position, no home, not armable; "
                       "ArduPilot says: PreArm: Need Position Estimate"]
    assert core.on_telemetry(t, 8.0) == [] or not said(core.on_telemetry(t, 8.1))  # not every telemetry
    a = core.on_telemetry(ground(home=None), 9.0)  # position and armable came: a change is logged
    assert records(a, "preflight_waiting")[0].fields["missing"] == ["no home"]
    a = core.on_telemetry(ground(home=None), 61.0)
    (x,) = exits(a)
    assert x.code == ExitCode.NOT_READY
    assert x.reason == ("vehicle not ready after 61 s: no home; ArduPilot says: PreArm: Need Position Estimate")
    assert commands(a) == [] and core.phase is Phase.DONE
    assert not core.node.state.status(1).active  # peers hear that it left (DROPOUT) and plan without it


def test_a_ready_vehicle_says_so_after_a_wait_and_arms():
    core = make_core()
    core.on_start(0.0)
    core.on_telemetry(ground(position_ok=False), 0.1)
    core.on_telemetry(ground(position_ok=False), 5.0)
    a = core.on_telemetry(ground(), 6.0)
    assert said(a) == ["vehicle ready after 6 s"]
    assert commands(a) == [SetReturnAltitude(10.0)]


def test_low_battery_on_the_ground_is_a_missing_condition():
    core = make_core(dropout_percent=25.0, preflight_timeout_s=5.0)
    core.on_start(0.0)
    core.on_telemetry(ground(battery=20.0), 0.1)
    (x,) = exits(core.on_telemetry(ground(battery=20.0), 6.0))
    assert x.code == ExitCode.NOT_READY and "battery 20 % (needs more than 25 %)" in x.reason


def test_arming_refused_until_the_preflight_bound_exits_with_the_reason():
    core = make_core(preflight_timeout_s=30.0, command_retry_s=1.0)
    core.on_start(0.0)
    a = core.on_telemetry(ground(), 0.1)
    a = ok(core, a, 0.2) + core.on_telemetry(ground(), 0.3)
    assert commands(a) == [Arm()]
    core.on_status_text(2, "Arm: BRAKE mode not armable", 0.35)
    a = refuse(core, a, 0.4, "COMMAND_DENIED")
    assert any("refused arming (COMMAND_DENIED): Arm: BRAKE mode not armable" in s for s in said(a))
    sent = 0
    now = 0.4
    while now < 31.0:
        now += 0.5
        a = core.on_telemetry(ground(), now)
        if Arm() in commands(a):
            sent += 1
            a += refuse(core, a, now + 0.01)
        if exits(a):
            break
    assert 5 <= sent <= 16  # asked again every 2 s, not at once
    (x,) = exits(a)
    assert x.code == ExitCode.NOT_READY and "arming refused (COMMAND_DENIED)" in x.reason
    assert "Arm: BRAKE mode not armable" in x.reason


# --- refused commands -----------------------------------------------------------------------


def test_refused_goto_is_retried_then_the_drone_leaves_the_swarm_returns_and_exits():
    core = make_core(command_attempts=3, command_retry_s=1.0)
    fly_to_first_hop(core)
    core.on_autopilot("PX4", 1.2)
    core.commands.pending = core.commands.retry = None
    a = core._goto(1, 1.3)  # the goto again, this time refused (PX4 main: frame invalid)
    core.on_status_text(2, "frame invalid for command 192", 1.31)
    now = 1.4
    gotos = 0
    for _ in range(10):
        if any(isinstance(c, Goto) for c in commands(a)):
            gotos += 1
            a = refuse(core, a, now, "reposition: MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME")
        if ReturnToLaunch() in commands(a):
            break
        now += 1.1
        a += core.on_telemetry(at(0, 5), now)
    assert gotos == 3
    assert ReturnToLaunch() in commands(a) and core.phase is Phase.RETURNING
    assert not core.node.state.status(1).active and core.node.state.reservations() == {}
    (given,) = records(a, "command_given_up")
    assert given.say == ("PX4 refused the goto (reposition: MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME): "
                         "frame invalid for command 192; 3 attempts: leaving the swarm and returning")
    ok(core, a, now + 0.1)
    assert exits(core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), now + 20)) == [
        Exit(ExitCode.REFUSED, "PX4 refused the goto (reposition: MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME): "
                           "frame invalid for command 192; 3 attempts; leaving the swarm and returning")]


def test_refused_takeoff_lands_leaves_the_swarm_and_exits_once_disarmed():
    core = make_core(command_attempts=2)
    core.on_start(0.0)
    assert Arm() in commands(ack_all(core, core.on_telemetry(ground(), 0.1), 0.2))
    a = core.on_telemetry(ground(armed=True), 0.5)
    assert commands(a) == [Takeoff(10.0)]
    a = refuse(core, a, 0.6)
    a = core.on_telemetry(ground(armed=True), 2.0)
    assert commands(a) == [Takeoff(10.0)]
    a = refuse(core, a, 2.1)
    assert commands(a) == [Land()] and core.phase is Phase.RETURNING
    assert not core.node.state.status(1).active
    ok(core, a, 2.2)
    (x,) = exits(core.on_telemetry(ground(armed=False), 3.0))
    assert x.code == ExitCode.REFUSED and "refused take-off" in x.reason and "landing (disarming)" in x.reason


def test_refused_return_lands_in_place_and_a_refused_landing_ends_the_companion():
    core = make_core(command_attempts=1)
    now = fly_to_first_hop(core)
    a = core.on_telemetry(at(0, 20, battery=20.0), now + 1)  # low battery: dropout, RTL
    assert ReturnToLaunch() in commands(a)
    a = refuse(core, a, now + 1.1)
    assert commands(a) == [Land()]
    a = refuse(core, a, now + 1.2)
    (x,) = exits(a)
    assert x.code == ExitCode.REFUSED and "refused landing" in x.reason and "under its own control" in x.reason


def test_commands_lost_with_the_link_are_not_counted_as_refusals():
    core = make_core(command_attempts=1, link_timeout_s=3.0)
    now = fly_to_first_hop(core)
    core.commands.pending = None
    a = core._goto(1, now)
    core.on_tick(now + 4.0)  # no telemetry for 4 s: link lost
    a = core.on_command_done(CommandDone(commands(a)[0], False, "no answer within 6 s"), now + 6.0)
    assert not records(a, "command_given_up") and core.phase is Phase.FLYING
    a = core.on_telemetry(at(0, 10), now + 7.5)
    assert [c.waypoint for c in commands(a) if isinstance(c, Goto)] == [1]


def test_a_refused_return_altitude_is_said_and_the_flight_goes_on():
    core = make_core()
    core.on_start(0.0)
    a = core.on_telemetry(ground(), 0.1)
    a = refuse(core, a, 0.2, "PARAMETER_ERROR")
    assert said(a) == ["the autopilot refused the return altitude (PARAMETER_ERROR); "
                       "flying on with its own return altitude"]
    assert commands(a) == []  # not at once
    assert commands(core.on_telemetry(ground(), 1.3)) == [Arm()]


# --- the vehicle link ------------------------------------------------------------------------


def test_a_vehicle_silent_for_long_leaves_the_swarm_and_is_asked_to_return():
    core = make_core(link_timeout_s=3.0, link_dropout_s=30.0)
    now = fly_to_first_hop(core)
    core.on_tick(now + 5)
    assert core.node.state.status(1).active  # a short outage: keep the waypoint
    a = core.on_tick(now + 31)
    assert records(a, "vehicle_unreachable") and "left the swarm" in said(a)[0]
    assert not core.node.state.status(1).active and ReturnToLaunch() in commands(a)


# --- goto ------------------------------------------------------------------------------------


def test_goto_altitude_is_above_the_vehicles_own_home_and_carries_the_cruise_speed():
    core = make_core(cruise_speed_m_s=7.0)
    core.on_start(0.0)
    high_home = GeoPoint(HOME.lat, HOME.lon, 488.0)  # the vehicle knows its ground better than the mission
    g = FRAME.to_geo(0, 0, 0)
    t = Telemetry(g.lat, g.lon, 488.0, 0.0, False, False, 90.0, True, high_home)
    ack_all(core, core.on_telemetry(t, 0.1), 0.2)
    armed = Telemetry(g.lat, g.lon, 488.0, 0.0, False, True, 90.0, True, high_home)
    ok(core, core.on_telemetry(armed, 0.5), 0.6)
    up = Telemetry(g.lat, g.lon, 498.0, 9.5, True, True, 90.0, True, high_home)
    (goto,) = commands(core.on_telemetry(up, 1.0))
    assert goto.alt_amsl == 498.0 and goto.speed_m_s == 7.0


# --- battery ---------------------------------------------------------------------------------


def test_the_climb_alone_never_predicts_a_dropout():
    """PX4 SIH drains linearly while armed (~1.7 %/s by default): seconds of it after take-off
    are not an estimate (issue #12: dropouts right after take-off at 73-79 %)."""
    core = make_core(dropout_percent=25.0, drain_min_span_s=20.0)
    now = fly_to_first_hop(core)
    for k in range(10):
        a = core.on_telemetry(at(0, 2 + 4 * k, battery=90.0 - 1.7 * k), now + k)
        assert not records(a, "dropout")
    assert core._battery.rate() is None


def test_drain_comes_from_the_flight_after_take_off_by_least_squares():
    core = make_core(drain_window_s=60.0, drain_min_span_s=20.0)
    fly_to_first_hop(core)
    for k in range(31):  # integer percentages, 0.1 %/s
        core._battery.note(100.0 + k, float(round(80.0 - 0.1 * k)), True)
    assert abs(core._battery.rate() - 0.1) < 0.02
    core._battery.note(200.0, 77.0, False)  # landed: the next flight estimates afresh
    assert core._battery.rate() is None


def test_repeated_battery_dropouts_ground_the_drone_with_a_reason():
    """PX4 SIH: full again on every disarm. A swap is seen once per landing, and the second
    low-battery dropout within the window keeps the drone landed (exit 9) instead of flapping."""
    core = make_core(dropout_percent=25.0, rejoin_percent=90.0, battery_dropout_limit=2,
                     battery_dropout_window_s=300.0)
    now = fly_to_first_hop(core)
    ok(core, core.on_telemetry(at(0, 20, battery=24.0), now + 1), now + 1.1)
    core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False, battery=24.0), now + 20)
    a = core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False, battery=100.0), now + 21)
    assert len(records(a, "battery_swap")) == 1 and core.phase is Phase.PREFLIGHT
    # fly again, and drop out again soon
    a = ok(core, core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False, battery=100.0), now + 22), now + 22.1)
    a = ok(core, core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=True, battery=99.0), now + 23), now + 23.1)
    core.on_telemetry(at(0, 0, alt=9.5, battery=98.0), now + 25)
    a = core.on_telemetry(at(0, 10, battery=24.0), now + 40)
    assert records(a, "battery_flapping")
    assert said(a)[0].startswith("left the swarm for low battery 2 times in 39 s (last at 24 %")
    ok(core, a, now + 40.1)
    core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False, battery=24.0), now + 60)
    a = core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False, battery=100.0), now + 61)
    (x,) = exits(a)
    assert x.code == ExitCode.BATTERY and "staying landed" in x.reason
    assert Arm() not in commands(a) and not records(a, "rejoin")


def test_autopilot_texts_are_logged_once_per_half_minute():
    core = make_core()
    assert records(core.on_status_text(2, "PreArm: Need Position Estimate", 0.0), "autopilot_text")
    assert core.on_status_text(2, "PreArm: Need Position Estimate", 10.0) == []
    assert records(core.on_status_text(2, "PreArm: Need Position Estimate", 31.0), "autopilot_text")
    assert said(core.on_status_text(6, "EKF3 IMU0 is using GPS", 32.0)) == []  # info: logged, not said


def test_silence_is_given_longer_than_a_refusal_before_deciding():
    core = make_core(command_attempts=2, command_retry_s=1.0)
    now = fly_to_first_hop(core)
    core.commands.pending = None
    a = core._goto(1, now)
    answers = 0
    while not records(a, "command_given_up") and answers < 20:
        answers += 1
        a = core.on_command_done(CommandDone(commands(a)[0], False, "TIMEOUT"), now + 0.1)
        assert said(a)[0].startswith("the autopilot did not carry out the goto (TIMEOUT)")
        now += 1.2
        if not records(a, "command_given_up"):
            a = core.on_telemetry(at(0, 5), now)
    assert answers == 6  # 2 attempts x 3 for silence; a refusal would have ended it after 2
    assert ReturnToLaunch() in commands(a)
