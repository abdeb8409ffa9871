"""The companion and the geofence (pure): the fence on board before arming, no goto outside, a
vehicle found outside leaves the swarm and returns; waypoints outside are never flown."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.companion.build import build_core
from swarmot.companion.core import (
    UNANSWERED_FACTOR,
    Arm,
    CommandDone,
    CompanionCore,
    Exit,
    Goto,
    Land,
    Phase,
    Record,
    ReturnToLaunch,
    SetReturnAltitude,
    Takeoff,
)
from swarmot.companion.events import UploadFence
from swarmot.companion.fence_guard import UPLOAD_RETRY_S, FenceGuard, read_back_problem, upload_command
from swarmot.companion.planner import Planner
from swarmot.companion.settings import CoreSettings
from swarmot.exit_codes import ExitCode
from swarmot.geo import GeoPoint
from swarmot.log_kinds import LogKind
from swarmot.mission import load_mission
from swarmot.mission.fence import FenceZone, Geofence
from swarmot.swarm import SequenceSource, SwarmNode

from .test_core import FRAME, KEY, WAYPOINTS, at, commands, ok

SQUARE = Geofence((FenceZone(True, ((-100.0, 120.0), (100.0, 120.0), (100.0, -20.0), (-100.0, -20.0))),), 60.0)
MISSIONS = Path(__file__).resolve().parents[2] / "missions"
NO_FLY = FenceZone(False, center=(0.0, 25.0), radius_m=10.0)


def records(actions, kind) -> list[Record]:
    return [a for a in actions if isinstance(a, Record) and a.kind == kind]


def fenced_core(fence: Geofence = SQUARE, waypoints=None, first_hop=1, **settings) -> CompanionCore:
    node = SwarmNode(1, mission=7, key=KEY, sequence=SequenceSource(boot_ms=1))
    planner = Planner(waypoints or WAYPOINTS, {}, home=(0.0, 0.0))
    base = dict(altitude_m=10.0, dwell_s=1.0, reading_timeout_s=1.0, decide_timeout_s=0.5, fence=fence)
    return CompanionCore(1, node, planner, FRAME, first_hop, CoreSettings(**{**base, **settings}))


def to_the_upload(core):
    core.on_start(0.0)
    ground = at(0, 0, alt=0, in_air=False, armed=False)
    a = core.on_telemetry(ground, 0.05)
    assert commands(a) == [SetReturnAltitude(10.0)]
    a = ok(core, a, 0.06) + core.on_telemetry(ground, 0.1)
    (upload,) = commands(a)
    assert isinstance(upload, UploadFence)
    return upload, ground


def airborne(core):
    upload, ground = to_the_upload(core)
    a = core.on_command_done(CommandDone(upload, True, "1 polygon(s) read back; GF_ACTION 3"), 0.2)
    assert records(a, LogKind.FENCE_HELD)[0].fields["detail"].startswith("1 polygon")
    a += core.on_telemetry(ground, 0.25)
    assert commands(a) == [Arm()]  # only once the fence is on board
    a = ok(core, a, 0.3) + core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=True), 0.35)
    assert Takeoff(10.0) in commands(a)
    ok(core, a, 0.4)
    return core.on_telemetry(at(0, 0, alt=9.5), 1.0)


# --- the guard ---------------------------------------------------------------------------------


def test_the_guard_refuses_points_outside_and_legs_through_a_no_fly_zone():
    guard = FenceGuard(SQUARE)
    assert guard.refusal((0.0, 0.0), (50.0, 50.0), 20.0) is None
    r = guard.refusal((0.0, 0.0), (0.0, 150.0), 20.0)
    assert r is not None and math.isclose(r.outside_m, 30.0) and "30.0 m outside" in r.describe()
    r = guard.refusal((0.0, 0.0), (0.0, 50.0), 61.0)
    assert r is not None and math.isclose(r.beyond_altitude_m, 1.0)
    holed = FenceGuard(Geofence((*SQUARE.zones, NO_FLY), 60.0))
    r = holed.refusal((0.0, 0.0), (0.0, 50.0), 20.0)  # straight through the circle
    assert r is not None and r.outside_m > 9.0
    assert holed.refusal((30.0, 0.0), (30.0, 50.0), 20.0) is None  # beside it
    assert guard.refusal((0.0, 140.0), (0.0, 50.0), 20.0) is None  # pushed out: always allowed back in


@settings(max_examples=60, deadline=None)
@given(st.floats(-99, 99), st.floats(-19, 119), st.floats(-99, 99), st.floats(-19, 119))
def test_inside_a_convex_fence_every_leg_is_allowed(e1, n1, e2, n2):
    assert FenceGuard(SQUARE).refusal((e1, n1), (e2, n2), 20.0) is None


def test_the_fence_read_back_must_match_what_was_sent():
    sent = upload_command(Geofence((*SQUARE.zones, NO_FLY), 60.0), FRAME)
    polygons = [(inc, list(v)) for inc, v in sent.polygons]
    circles = list(sent.circles)
    assert read_back_problem(sent, polygons, circles) is None
    assert "read back 0" in read_back_problem(sent, [], circles)
    moved = [(True, [(v[0] + 1e-5, v[1]) for v in polygons[0][1]])]
    assert "vertex 1" in read_back_problem(sent, moved, circles)
    assert "circle 1" in read_back_problem(sent, polygons, [(True, *circles[0][1:])])


# --- the core ----------------------------------------------------------------------------------


def test_no_arming_until_the_fence_is_on_board_and_no_take_off_without_it():
    core = fenced_core()
    upload, ground = to_the_upload(core)
    assert upload.ceiling_m == 60.0 and len(upload.polygons[0][1]) == 4
    out = []
    now = 0.2
    for _ in range(3):
        out += core.on_command_done(CommandDone(upload, False, "fence upload: Protocol error", refused=True), now)
        if core.phase is Phase.PREFLIGHT:  # not again before the autopilot dropped the broken transfer
            assert not commands(core.on_telemetry(ground, now + UPLOAD_RETRY_S - 0.5))
        now += UPLOAD_RETRY_S + 0.1
        out += core.on_telemetry(ground, now)
        assert Arm() not in commands(out)
        sent = commands(out)
        if core.phase is Phase.PREFLIGHT:
            assert sent[-1] == upload  # retried
    (x,) = [a for a in out if isinstance(a, Exit)]
    assert x.code == ExitCode.FENCE
    assert "refused the fence (fence upload: Protocol error)" in x.reason and "not taking off" in x.reason
    assert core.phase is Phase.DONE


def test_a_goto_outside_is_never_sent_and_the_drone_chooses_another_waypoint():
    waypoints = {**WAYPOINTS, 2: (50.0, 200.0)}  # a corrupt copy: waypoint 2 lies 80 m outside
    core = fenced_core(waypoints=waypoints, first_hop=2)
    a = airborne(core)
    (refused,) = records(a, LogKind.FENCE_REFUSED)
    assert refused.fields["target"] == 2 and math.isclose(refused.fields["outside_m"], 80.0)
    assert "refusing to fly to waypoint 2: 80.0 m outside the fence" in refused.say
    assert not [c for c in commands(a) if isinstance(c, Goto)]
    now, sent = 1.0, []
    while now < 4.0 and not sent:
        now += 0.1
        sent = [c for c in commands(core.on_telemetry(at(0, 0, alt=10.0), now)) if isinstance(c, Goto)]
    assert sent and sent[0].waypoint != 2
    for goto in sent:
        east, north, _ = FRAME.to_enu(GeoPoint(goto.lat, goto.lon, goto.alt_amsl))
        assert SQUARE.outside_m(east, north) == 0.0


def test_a_vehicle_found_outside_leaves_the_swarm_returns_and_stays_down():
    core = fenced_core()
    airborne(core)
    a = core.on_telemetry(at(0.0, 124.0, alt=10.0), 2.0)  # wind: 4 m beyond the north edge
    (breach,) = records(a, LogKind.FENCE_BREACH)
    assert math.isclose(breach.fields["outside_m"], 4.0, abs_tol=0.01)
    assert records(a, LogKind.DROPOUT) and ReturnToLaunch() in commands(a)
    assert core.phase is Phase.RETURNING
    ok(core, a, 2.1)
    assert not records(core.on_telemetry(at(0.0, 126.0, alt=10.0), 2.5), LogKind.FENCE_BREACH)  # once
    out = core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), 30.0)
    out += core.on_telemetry(at(0, 0, alt=0, in_air=False, armed=False), 30.5)
    (x,) = [a for a in out if isinstance(a, Exit)]
    assert x.code == ExitCode.FENCE and "stays down" in x.reason


def test_the_way_home_outside_the_fence_is_replaced_by_a_landing():
    core = fenced_core(fence=Geofence((FenceZone(True, ((-100.0, 120.0), (100.0, 120.0), (100.0, 10.0),
                                                        (-100.0, 10.0))),), 60.0))
    core.on_start(0.0)
    core.telemetry = at(0, 50, alt=10.0)
    a = core._fence_refused(0, (0.0, 0.0, 10.0), FenceGuard(core.settings.fence).refusal(
        (0.0, 50.0), (0.0, 0.0), 10.0), 1.0)
    assert commands(a) == [Land()] and "landing where it is" in records(a, LogKind.FENCE_REFUSED)[0].say


def test_waypoints_outside_the_mission_fence_are_left_out_of_every_plan(tmp_path):
    text = (MISSIONS / "default.toml").read_text(encoding="utf-8")
    text = text.replace('name = "WP2"\neast = 5.0\nnorth = 35.0', 'name = "WP2"\neast = 5.0\nnorth = -60.0')
    path = tmp_path / "m.toml"
    path.write_text(text.replace('key_file = "default.key"', f'key_file = "{MISSIONS / "default.key"}"'),
                    encoding="utf-8")
    mission = load_mission(path)
    node = SwarmNode(2, mission=mission.id, key=mission.swarm.key, sequence=SequenceSource(boot_ms=0))
    core = build_core(mission, 2, node)
    assert 2 not in core.planner.waypoint_ids and core.first_hop is None and core.outside_fence == (2,)
    start = core.on_start(0.0)
    assert "waypoint(s) 2 lie outside the fence" in records(start, LogKind.FENCE_OUTSIDE)[0].say
    assert build_core(mission, 1, SwarmNode(1, mission=mission.id, key=mission.swarm.key,
                                            sequence=SequenceSource(boot_ms=0))).first_hop == 1


@pytest.mark.parametrize("name", ["default", "swarm50"])
def test_bundled_cores_carry_their_mission_fence(name):
    mission = load_mission(MISSIONS / f"{name}.toml")
    node = SwarmNode(1, mission=mission.id, key=mission.swarm.key, sequence=SequenceSource(boot_ms=0))
    core = build_core(mission, 1, node)
    assert core.settings.fence == mission.geofence and core.outside_fence == ()


def test_a_vehicle_homed_outside_the_fence_does_not_fly():
    core = fenced_core()
    core.on_start(0.0)
    away = at(0, -30, alt=0, in_air=False, armed=False)  # the fence's south edge is at -20 m
    away = replace(away, home=FRAME.to_geo(0.0, -30.0, 0.0))
    a = core.on_telemetry(away, 0.1)
    (x,) = [e for e in a if isinstance(e, Exit)]
    assert x.code == ExitCode.FENCE and "10.0 m outside the fence" in x.reason
    assert not commands(a)


def test_a_fence_upload_without_an_answer_is_retried_as_silence_not_refused():
    """MAVSDK's TIMEOUT is no answer (an autopilot too busy to serve the transfer: 12 of 50
    companions on one simulator gave up after 3 and stayed on the ground): it gets the unanswered
    allowance, every retry after the autopilot dropped the broken transfer, then the same exit."""
    core = fenced_core()
    upload, ground = to_the_upload(core)
    out, now, uploads = [], 0.2, 1
    limit = core.settings.command_attempts * UNANSWERED_FACTOR
    for _ in range(limit):
        out += core.on_command_done(CommandDone(upload, False, "fence upload: TIMEOUT"), now)
        now += UPLOAD_RETRY_S + 0.1
        out += core.on_telemetry(ground, now)
        uploads = sum(1 for c in commands(out) if isinstance(c, UploadFence)) + 1
        assert Arm() not in commands(out)
    assert uploads == limit  # the first upload and limit - 1 retries
    (x,) = [a for a in out if isinstance(a, Exit)]
    assert x.code == ExitCode.FENCE and "did not carry out" in x.reason and f"{limit} attempts" in x.reason


@pytest.mark.parametrize(("result", "unanswered"), [("TIMEOUT", True), ("BUSY", True), ("NO_SYSTEM", True),
                                                     ("ERROR", False), ("TOO_MANY_GEOFENCE_ITEMS", False)])
def test_mavsdk_geofence_results_are_sorted_into_answers_and_silence(result, unanswered):
    from mavsdk.plugins.geofence import GeofenceError, GeofenceResult

    from swarmot.companion.mavsdk_vehicle import CommandRefused, CommandUnanswered, _transfer_failed

    error = _transfer_failed("fence upload", GeofenceError(GeofenceResult[result], "upload_geofence()"))
    assert isinstance(error, CommandUnanswered if unanswered else CommandRefused)
    assert str(error) == f"fence upload: {result}"
