"""`swarmot replay`: the run folder's readers, the timeline, the keyframed player, the end state
against results.json, bad input, and the slider's endpoints.

The recorded fixture `fixtures/run_default` is a real `swarmot run --speed-up 6 --strategy ot
--no-maps` of the bundled default mission (3 drones, 12 waypoints; stdout files dropped, the
mission's key_file made relative to the checkout). The 50-drone measurements use a written run
(`synthetic_run.py`: the same files, no flight).
"""

from __future__ import annotations

import asyncio
import json
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.exit_codes import ExitCode
from swarmot.live.replay import PlayClock, Player, PositionStep, ReportStep, timeline
from swarmot.live.replay_session import ReplaySession, results_end_state, snapshot_end_state
from swarmot.live.run_dir import RunDirError, load_run
from swarmot.log_kinds import LogKind
from swarmot.mission.loader import load_mission
from swarmot.swarm.reports import Arrived

from .synthetic_run import write_run

ROOT = Path(__file__).resolve().parents[2]
FIXTURE = Path(__file__).parent / "fixtures" / "run_default"


def _copy(tmp_path: Path) -> Path:
    out = tmp_path / "run"
    shutil.copytree(FIXTURE, out)
    return out


def _end_states(session: ReplaySession):
    recorded = session.strategy
    got = snapshot_end_state(session.snapshot(session.end))
    want = results_end_state(recorded.results, {d: r.log for d, r in recorded.drones.items()})
    return got, want


@pytest.fixture(scope="module")
def session() -> ReplaySession:
    return ReplaySession(load_run(FIXTURE))


# -- the readers ------------------------------------------------------------------------------


def test_the_truth_clock_is_put_on_unix_time_at_the_first_take_off(session: ReplaySession) -> None:
    recorded = session.strategy
    first = min(next(r["t"] for r in d.track if r["in_air"]) for d in recorded.drones.values())
    assert abs(first - recorded.results["started_at"]) < 0.25  # one truth sample (5 Hz)
    assert {d.track_source for d in recorded.drones.values()} == {"truth"}


def test_the_timeline_is_in_time_order_and_holds_every_report_each_companion_sent(session: ReplaySession) -> None:
    times = [s.t for s in session.steps]
    assert times == sorted(times)
    sent = sum(1 for d in session.strategy.drones.values() for r in d.log if r["kind"] == LogKind.REPORT_SENT)
    reports = [s for s in session.steps if isinstance(s, ReportStep)]
    assert len(reports) == sent > 0
    arrived = {(s.report.drone, s.report.waypoint) for s in reports if isinstance(s.report, Arrived)}
    assert len(arrived) == 12


# -- the end state ----------------------------------------------------------------------------


def test_the_replay_ends_as_results_json_says(session: ReplaySession) -> None:
    got, want = _end_states(session)
    assert got == want
    assert len(got.visits) == 12 and not got.unvisited and set(got.exits.values()) == {0}


def test_the_comparison_sees_a_visit_results_json_does_not_have(tmp_path: Path) -> None:
    run = _copy(tmp_path)
    doc = json.loads((run / "results.json").read_text())
    doc["strategies"]["ot"]["drones"]["1"]["visited"].pop()
    (run / "results.json").write_text(json.dumps(doc))
    got, want = _end_states(ReplaySession(load_run(run)))
    assert got.visits != want.visits and got.visits > want.visits


def test_a_reported_visit_the_track_does_not_back_is_shown_as_not_flown(tmp_path: Path) -> None:
    """A forged `report_sent` Arrived of drone 3 for WP1 (where drone 1 was, never drone 3)."""
    run = _copy(tmp_path)
    log = run / "ot" / "logs" / "companion_3.jsonl"
    records = [json.loads(line) for line in log.read_text().splitlines()]
    heading = next(r for r in records if r["kind"] == LogKind.REPORT_SENT and r["report"] == "Heading")
    forged = {"t": heading["t"] + 0.5, "kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 3, "waypoint": 1,
              "reading": 0, "sequence": heading["sequence"] + 1}
    records.insert(records.index(heading) + 1, forged)
    log.write_text("".join(json.dumps(r) + "\n" for r in records))
    s = ReplaySession(load_run(run))
    doc = s.snapshot(s.end)
    assert [(u["drone"], u["waypoint"], u["why"]) for u in doc["replay"]["reported_not_flown"]] == [(3, 1, "not flown")]
    got = snapshot_end_state(doc)
    assert (1, 1, 0.0) in got.visits and not any(d == 3 and w == 1 for d, w, _ in got.visits)


def test_a_run_with_tlogs_only_replays_from_them(tmp_path: Path) -> None:
    """`swarmot run --vehicles` keeps no truth: the tracks come from the tlogs (unix times)."""
    run = _copy(tmp_path)
    doc = json.loads((run / "results.json").read_text())
    for names in doc["strategies"]["ot"]["files"]["drones"].values():
        names.pop("truth")
    (run / "results.json").write_text(json.dumps(doc))
    s = ReplaySession(load_run(run))
    assert {d.track_source for d in s.strategy.drones.values()} == {"tlog"}
    got, want = _end_states(s)
    assert got == want


# -- seeking ----------------------------------------------------------------------------------


def _fresh(session: ReplaySession, t: float):
    model = session.new_model()
    for step in session.steps[:session.player.count_until(t)]:
        session.apply(model, step)
    return model


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(min_value=0.0, max_value=1.0), min_size=1, max_size=6))
def test_any_sequence_of_seeks_shows_what_feeding_from_the_start_shows(fractions: list[float]) -> None:
    s = _SESSION
    for f in fractions:
        t = s.start + f * (s.end - s.start)
        assert s.at(t).snapshot(t) == _fresh(s, t).snapshot(t)


_SESSION = ReplaySession(load_run(FIXTURE), keyframe_s=3.0)


def test_the_player_keyframes_the_run_and_restores_a_copy() -> None:
    steps = [PositionStep(float(t), 1, {"t": float(t)}) for t in range(100)]
    player = Player(steps, list, lambda m, s: m.append(s.t), keyframe_s=10.0)
    assert player.keyframes == 10
    assert player.at(55.0) == [float(t) for t in range(56)]
    assert player.at(12.0) == [float(t) for t in range(13)]
    player.model.append(-1.0)  # the restored model is a copy: the keyframe is untouched
    assert player.at(11.0) == [float(t) for t in range(12)]
    assert player.at(1e9) == player.final


@pytest.mark.slow
def test_seeking_at_50_drones_is_fast(tmp_path: Path) -> None:
    mission_file = ROOT / "missions" / "swarm50.toml"
    run = write_run(tmp_path / "run50", mission_file, load_mission(mission_file))
    began = time.perf_counter()
    s = ReplaySession(load_run(run))
    built = time.perf_counter() - began
    span = s.end - s.start
    seeks = []
    for k in range(40):  # back and forth over the whole run
        t = s.start + span * ((k * 0.37) % 1.0)
        began = time.perf_counter()
        s.at(t)
        seeks.append(time.perf_counter() - began)
    refeeds = []
    for f in (0.3, 0.6, 0.9):  # what a seek would cost without keyframes: feeding from the start
        began = time.perf_counter()
        _fresh(s, s.start + f * span)
        refeeds.append(time.perf_counter() - began)
    print(f"\n50 drones, {len(s.steps)} inputs over {span:.0f} s: built in {built:.1f} s "
          f"({s.player.keyframes} keyframes); seek median {statistics.median(seeks) * 1000:.0f} ms, "
          f"max {max(seeks) * 1000:.0f} ms; re-feeding from the start"
          f" median {statistics.median(refeeds) * 1000:.0f} ms")
    # relative, so a loaded machine (the suite shares two cores) slows both sides alike
    assert statistics.median(seeks) * 5 < statistics.median(refeeds)
    assert statistics.median(seeks) < 0.5
    got, want = _end_states(s)
    assert got == want and len(got.visits) == 200


# -- the clock --------------------------------------------------------------------------------


def test_the_play_clock_plays_pauses_seeks_and_clamps() -> None:
    c = PlayClock(100.0, 200.0)
    assert c.now(0.0) == 100.0 and not c.playing
    c.play(0.0)
    c.set_speed(10.0, 0.0)
    assert c.now(5.0) == 150.0
    c.pause(5.0)
    assert c.now(50.0) == 150.0
    c.seek(190.0, 50.0)
    c.play(50.0)
    assert c.now(52.0) == 200.0 and not c.state(52.0)["playing"]  # stops at the end
    c.seek(150.0, 53.0)  # the end stopped it: a seek does not resume playing
    assert c.now(60.0) == 150.0 and not c.playing
    c.seek(200.0, 60.0)
    c.play(60.0)  # play at the end: from the start
    assert c.now(60.0) == 100.0 and c.playing
    with pytest.raises(ValueError):
        c.set_speed(21.0, 0.0)


# -- bad input --------------------------------------------------------------------------------


def _replay(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "swarmot", "replay", *args], capture_output=True, text=True,
                          timeout=60, cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


def _one_line(r: subprocess.CompletedProcess[str], *words: str) -> None:
    assert r.returncode == ExitCode.BAD_INPUT, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert all(w in lines[0] for w in words), lines[0]


def test_check_agrees_on_the_fixture() -> None:
    r = _replay(str(FIXTURE), "--check")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "same end state as results.json" in r.stdout


def test_a_folder_that_is_not_a_run(tmp_path: Path) -> None:
    _one_line(_replay(str(tmp_path), "--check"), str(tmp_path), "no results.json")
    _one_line(_replay(str(tmp_path / "nowhere"), "--check"), "not a folder")


def test_a_truncated_log(tmp_path: Path) -> None:
    run = _copy(tmp_path)
    log = run / "ot" / "logs" / "companion_2.jsonl"
    data = log.read_bytes()
    log.write_bytes(data[: data.rindex(b"\n", 0, len(data) - 1) + 40])  # the last record cut after 40 bytes
    _one_line(_replay(str(run), "--check"), "companion_2.jsonl", "truncated")


def test_a_torn_line_a_restart_accounts_for_is_skipped_any_other_refused(tmp_path: Path) -> None:
    """A companion killed mid-line and restarted leaves the torn line; its next boot counts it."""
    run = _copy(tmp_path)
    log = run / "ot" / "logs" / "companion_2.jsonl"
    lines = log.read_text().splitlines(keepends=True)
    boot = json.loads(lines[0])
    torn = lines[5][:30] + "\n"
    restart = json.dumps({**boot, "t": boot["t"] + 1, "torn_lines": 1}) + "\n"
    log.write_text("".join([*lines[:5], torn, restart, *lines[5:]]))
    s = ReplaySession(load_run(run))
    got, want = _end_states(s)
    assert got == want
    log.write_text("".join([*lines[:5], torn, *lines[5:]]))  # no restart counted it
    with pytest.raises(RunDirError, match=r"companion_2.jsonl: line 6 is not a JSON record \(and no restart"):
        load_run(run)


def test_a_missing_truth_file(tmp_path: Path) -> None:
    run = _copy(tmp_path)
    (run / "ot" / "truth" / "vehicle_3.jsonl").unlink()
    _one_line(_replay(str(run), "--check"), "vehicle_3.jsonl", "truth file missing")


def test_a_results_json_that_is_not_json(tmp_path: Path) -> None:
    run = _copy(tmp_path)
    (run / "results.json").write_text('{"strategies": {"ot": ')
    _one_line(_replay(str(run), "--check"), "results.json", "not valid JSON")


def test_a_results_json_naming_a_file_outside_the_run(tmp_path: Path) -> None:
    run = _copy(tmp_path)
    doc = json.loads((run / "results.json").read_text())
    doc["strategies"]["ot"]["files"]["drones"]["1"]["log"] = "../../etc/passwd"
    (run / "results.json").write_text(json.dumps(doc))
    with pytest.raises(RunDirError, match="not a path inside the run folder"):
        load_run(run)


def test_an_unknown_strategy() -> None:
    _one_line(_replay(str(FIXTURE), "--strategy", "greedy", "--check"), "no strategy 'greedy'")


def test_timeline_of_nothing_is_empty() -> None:
    assert timeline({}) == []
    assert timeline({1: ([{"t": "x"}], [{"t": float("nan"), "kind": LogKind.STATE}])}) == []


# -- the slider's endpoints -------------------------------------------------------------------


def test_the_replay_endpoints_play_pause_seek_and_refuse_bad_requests(session: ReplaySession) -> None:
    from aiohttp.test_utils import TestClient, TestServer

    from swarmot.live.replay_server import ReplayServer, ReplayShared
    from swarmot.live.server import TOKEN_HEADER

    wall = [1000.0]
    shared = ReplayShared(session, speed=2.0, playing=False, wall=lambda: wall[0])
    server = ReplayServer(shared, clock=lambda: wall[0])
    ok = {TOKEN_HEADER: server.token}

    async def drive() -> None:
        async with TestClient(TestServer(server.app())) as client:
            page = await (await client.get("/")).text()
            assert '<script src="/replay.js"></script>' in page and server.token in page
            assert "replay-slider" in await (await client.get("/replay.js")).text()
            state = await (await client.get("/replay/state")).json()
            assert state == {"t": session.start, "start": session.start, "end": session.end, "speed": 2.0,
                             "playing": False}
            first = await (await client.get("/state")).json()
            assert first["replay"]["t"] == session.start and first["visited"] == 0
            r = await client.post("/replay/seek", json={"s": 1e6}, headers=ok)
            assert (await r.json())["t"] == session.end
            end = await (await client.get("/state")).json()
            assert end["visited"] == 12 and end["full"]
            r = await client.post("/replay/seek", json={"t": session.start + 10.0}, headers=ok)
            assert r.status == 200
            await client.post("/replay/play", headers=ok)
            wall[0] += 3.0
            state = await (await client.get("/replay/state")).json()
            assert state["playing"] and abs(state["t"] - (session.start + 16.0)) < 1e-6
            assert (await client.post("/replay/speed", json={"speed": 20}, headers=ok)).status == 200
            assert (await client.post("/replay/pause", headers=ok)).status == 200
            refusals = [
                (await client.post("/replay/seek", json={"s": 5}), 403),
                (await client.post("/replay/seek", json={"s": "five"}, headers=ok), 400),
                (await client.post("/replay/seek", data=b"{", headers=ok), 400),
                (await client.post("/replay/seek", json={"s": 1, "t": 2}, headers=ok), 400),
                (await client.post("/replay/speed", json={"speed": 50}, headers=ok), 400),
                (await client.post("/replay/speed", json={"speed": float("nan")}, headers=ok), 400),
                (await client.post("/replay/play", json={"x": 1}, headers=ok), 400),
                (await client.post("/control/return_all", headers=ok), 501),
            ]
            for response, status in refusals:
                assert response.status == status, await response.text()
                assert (await response.json())["ok"] is False

    asyncio.run(drive())


def test_a_seek_makes_the_next_increment_a_full_snapshot(session: ReplaySession) -> None:
    from swarmot.live.replay_server import ReplayShared

    wall = [0.0]
    shared = ReplayShared(session, playing=False, wall=lambda: wall[0])
    shared.seek(session.end)
    first = shared.snapshot(wall[0])
    again = shared.snapshot(wall[0], first["cursor"])
    assert first["full"] and not again["full"] and again["events"] == []
    shared.seek(session.start + 5.0)
    after = shared.snapshot(wall[0], again["cursor"])
    assert after["full"] and after["visited"] == 0
