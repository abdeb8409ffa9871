"""`swarmot run` as a user runs it: errors in one line, and no child outlives the runner
(finished, timed out, crashed companion, Ctrl-C, Ctrl-C twice, SIGKILL). Uses the real
simulator and the fake companion (`fake_companion.py`) so these tests do not depend on the
companion's flying."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarmot.exit_codes import ExitCode
from swarmot.mission import load_mission
from swarmot.runner.bundled import MissionNotFound, missions_dir, resolve_mission
from swarmot.runner.settings import flight_settings, mission_timeout

from .runner_support import REPO, fake_companion_command, processes_mentioning, run_env


def swarmot(*args, env=None, timeout=60):
    return subprocess.run([sys.executable, "-m", "swarmot", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, env=env or run_env(), timeout=timeout)


def start_run(*args, mode="sleep", **env):
    return subprocess.Popen([sys.executable, "-m", "swarmot", "run", *map(str, args),
                             "--companion-command", fake_companion_command()],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                            env=run_env(FAKE_COMPANION_MODE=mode, **env))


def wait_for_pids(out: Path, count: int, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len(list(out.glob("*/logs/companion_*.jsonl.pid"))) >= count:
            return
        time.sleep(0.05)
    raise AssertionError(f"companions did not start: {list(out.rglob('*'))}")


def assert_nothing_left(out: Path) -> None:
    deadline = time.monotonic() + 3
    while processes_mentioning(str(out)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert processes_mentioning(str(out)) == []


# --------------------------------------------------------------------------- pure helpers


def test_bundled_default_is_found_and_names_resolve():
    assert resolve_mission(None) == missions_dir() / "default.toml"
    assert resolve_mission("large") == missions_dir() / "large.toml"
    with pytest.raises(MissionNotFound, match="bundled missions: case_study, default, large"):
        resolve_mission("nope")


def test_bundled_lookup_honours_the_environment(tmp_path, monkeypatch):
    (tmp_path / "default.toml").write_text("")
    monkeypatch.setenv("SWARMOT_MISSIONS", str(tmp_path))
    assert resolve_mission(None) == tmp_path / "default.toml"


def test_flight_settings_and_timeout():
    mission = load_mission(REPO / "missions" / "default.toml")
    plain = flight_settings(mission, None, None, None)
    assert (plain.cruise_m_s, plain.dwell_s, plain.climb_m_s, plain.factor) == (5.0, 3.0, 3.0, 1.0)
    fast = flight_settings(mission, None, 4.0, None)
    assert (fast.cruise_m_s, fast.dwell_s, fast.climb_m_s, fast.descent_m_s) == (20.0, 1.0, 12.0, 6.0)
    assert flight_settings(mission, None, 10.0, None).cruise_m_s == 30.0  # schema limit
    assert flight_settings(mission, 12.0, None, 0.5).dwell_s == 0.5
    assert mission_timeout(mission, fast) < mission_timeout(mission, plain)
    assert 60 < mission_timeout(mission, fast) < 600
    with pytest.raises(ValueError):
        flight_settings(mission, None, 50.0, None)


# --------------------------------------------------------------------------- errors


def test_missing_mission_is_one_line():
    r = swarmot("run", "no/such/mission.toml")
    assert r.returncode == 2
    assert r.stderr.strip().startswith("swarmot: error: mission file not found: no/such/mission.toml")
    assert len(r.stderr.strip().splitlines()) == 1


def test_invalid_mission_and_missing_key(tmp_path, small_mission):
    bad = tmp_path / "bad.toml"
    bad.write_text("[mission\nname = 1\n")
    r = swarmot("run", bad)
    assert r.returncode == 2 and "invalid TOML" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    nokey = tmp_path / "nokey.toml"
    nokey.write_text(small_mission.read_text().replace('key_file = "small.key"', ""))
    r = swarmot("run", nokey, "--out", tmp_path / "o")
    assert r.returncode == 2 and "swarm.key_file is not set; give --key FILE" in r.stderr
    assert "Traceback" not in r.stderr
    r = swarmot("run", nokey, "--key", tmp_path / "absent.key", "--out", tmp_path / "o")
    assert r.returncode == 2 and "absent.key" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_simulator_failing_to_start_is_one_line(tmp_path, small_mission):
    # drone ids 1 and 255 would need one simulator hosting 255 vehicles: sitl refuses (max 250)
    text = small_mission.read_text().replace("count = 2", "ids = [1, 255]")
    mission = tmp_path / "wide.toml"
    mission.write_text(text)
    out = tmp_path / "out"
    r = swarmot("run", mission, "--strategy", "ot", "--out", out, "--companion-command", fake_companion_command())
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().startswith("swarmot: error: simulator failed to start: swarmot-sitl: error: ")
    assert "--vehicles" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert (out / "results.json").exists()
    assert_nothing_left(out)


# --------------------------------------------------------------------------- processes


@pytest.mark.realtime
def test_crashed_companion_is_reported_with_its_stderr(tmp_path, small_mission):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "swarmot", "run", small_mission, "--strategy", "greedy", "--out", out,
                        "--companion-command", fake_companion_command()], capture_output=True, text=True,
                       cwd=REPO, env=run_env(FAKE_COMPANION_MODE="crash"), timeout=60)
    assert r.returncode == 1, r.stderr
    assert "companion 1 exited with code 1: fake companion 1: error: vehicle unreachable" in r.stdout
    assert "Traceback" not in r.stdout + r.stderr
    doc = json.loads((out / "results.json").read_text())
    g = doc["strategies"]["greedy"]
    assert not g["complete"] and g["crashed_drones"] == [1, 2]
    assert "vehicle unreachable" in g["drones"]["1"]["stderr_tail"]
    assert (out / "greedy" / "truth" / "vehicle_1.jsonl").exists()  # the simulator ran and flushed
    assert (out / "greedy" / "tlog" / "vehicle_2.tlog").exists()
    assert (out / "maps.png").stat().st_size > 0
    assert "Table I" in r.stdout
    assert_nothing_left(out)


@pytest.mark.realtime
def test_timeout_marks_the_run_incomplete(tmp_path, small_mission):
    out = tmp_path / "out"
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "swarmot", "run", small_mission, "--strategy", "ot", "--timeout", "3",
                        "--out", out, "--no-maps", "--companion-command", fake_companion_command()],
                       capture_output=True, text=True, cwd=REPO, env=run_env(FAKE_COMPANION_MODE="sleep"), timeout=60)
    assert r.returncode == 1, r.stderr
    assert time.monotonic() - t0 < 30
    assert "timeout after 3 s; waypoints not visited: 1, 2, 3" in r.stdout
    doc = json.loads((out / "results.json").read_text())
    assert doc["strategies"]["ot"]["timed_out"] and doc["strategies"]["ot"]["unvisited"] == [1, 2, 3]
    # stopped by the runner, not crashed
    assert doc["strategies"]["ot"]["crashed_drones"] == [] and "exited with code" not in r.stdout
    assert doc["strategies"]["ot"]["drones"]["1"]["stopped_by_runner"]
    assert not doc["complete"] and not (out / "maps.png").exists()
    # the companions were stopped with SIGINT, as the contract says
    for d in (1, 2):
        log = (out / "ot" / "logs" / f"companion_{d}.jsonl").read_text()
        assert '"signal": "SIGINT"' in log
    assert_nothing_left(out)


@pytest.mark.realtime
def test_ctrl_c_stops_everything_and_writes_partial_results(tmp_path, small_mission):
    out = tmp_path / "out"
    proc = start_run(small_mission, "--out", out, mode="sleep")
    wait_for_pids(out, 2)
    assert len(processes_mentioning(str(out))) >= 3  # simulator and two companions
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == ExitCode.INTERRUPTED, stderr
    assert "interrupted" in stdout and "Table I" in stdout
    assert_nothing_left(out)
    doc = json.loads((out / "results.json").read_text())
    assert list(doc["strategies"]) == ["ot"]  # greedy never started
    assert doc["strategies"]["ot"]["interrupted"] and not doc["complete"]
    assert doc["strategies"]["ot"]["crashed_drones"] == []
    for d in (1, 2):
        assert '"signal": "SIGINT"' in (out / "ot" / "logs" / f"companion_{d}.jsonl").read_text()
    assert (out / "ot" / "truth" / "vehicle_2.jsonl").read_text().strip()  # flushed by the simulator


@pytest.mark.realtime
def test_second_ctrl_c_does_not_wait_for_stubborn_companions(tmp_path, small_mission):
    out = tmp_path / "out"
    proc = start_run(small_mission, "--out", out, "--strategy", "greedy", mode="ignore")
    wait_for_pids(out, 2)
    proc.send_signal(signal.SIGINT)
    time.sleep(1.0)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=60)
    assert time.monotonic() - t0 < 15
    assert proc.returncode == ExitCode.INTERRUPTED, stderr
    assert_nothing_left(out)
    assert json.loads((out / "results.json").read_text())["strategies"]["greedy"]["interrupted"]


@pytest.mark.realtime
def test_sigkill_of_the_runner_leaves_no_orphans(tmp_path, small_mission):
    out = tmp_path / "out"
    proc = start_run(small_mission, "--out", out, mode="sleep")
    wait_for_pids(out, 2)
    proc.kill()
    proc.communicate(timeout=10)
    deadline = time.monotonic() + 10
    while processes_mentioning(str(out)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert processes_mentioning(str(out)) == []


@pytest.mark.realtime
def test_companion_contract_arguments(tmp_path, small_mission):
    out = tmp_path / "out"
    text = small_mission.read_text().replace(
        "count = 2", "count = 2\n\n[[drones.overrides]]\nid = 2\nstart_percent = 60.0")
    small_mission.write_text(text)
    r = subprocess.run([sys.executable, "-m", "swarmot", "run", small_mission, "--strategy", "greedy", "--speed", "7",
                        "--dwell", "0.5", "--out", out, "--no-maps", "--companion-command", fake_companion_command()],
                       capture_output=True, text=True, cwd=REPO,
                       env=run_env(FAKE_COMPANION_MODE="done", FAKE_COMPANION_SECONDS="0.5"), timeout=60)
    # the fake companions "finish" without flying: every companion exit 0, but nothing visited
    assert r.returncode == 1, r.stderr
    doc = json.loads((out / "results.json").read_text())
    settings = doc["strategies"]["greedy"]["settings"]
    flown = load_mission(out / "greedy" / "mission.toml")
    assert flown.cruise_speed_m_s == 7.0 and flown.dwell_s == 0.5 and flown.strategy == "greedy"
    assert flown.swarm.port == int(settings["swarm"].rsplit(":", 1)[1]) and flown.swarm.key is not None
    assert settings["swarm"].startswith("127.255.255.255:")
    logs = out / "greedy" / "logs"
    assert (logs / "companion_1.jsonl").exists() and (logs / "companion_2.jsonl.pid").exists()
    # per-drone start charge, set through the simulator's control port
    from sitl.truth import load

    assert load(out / "greedy" / "truth" / "vehicle_2.jsonl")[-1]["battery_pct"] == pytest.approx(60.0, abs=0.5)
    assert load(out / "greedy" / "truth" / "vehicle_1.jsonl")[-1]["battery_pct"] == pytest.approx(100.0, abs=0.5)
    logs_dir = (out / "greedy" / "logs").resolve()
    for d in (1, 2):  # the companion contract's arguments, exactly
        start = json.loads((logs / f"companion_{d}.jsonl").read_text().splitlines()[0])
        assert start["argv"] == [
            "--id", str(d), "--connect", f"udpin://127.0.0.1:{settings['base_port'] + d}",
            "--mission", str((out / "greedy" / "mission.toml").resolve()), "--swarm", settings["swarm"],
            "--key", str((tmp_path / "small.key").resolve()), "--log", str(logs_dir / f"companion_{d}.jsonl"),
            "--strategy", "greedy", "--speed", "7.0", "--flight", settings["flight"]]
    assert len(bytes.fromhex(settings["flight"])) == 16  # a fresh flight id, the same for every drone
    scenario = (out / "greedy" / "scenario.toml").read_text()
    assert "[[sources]]" in scenario
    assert_nothing_left(out)


def test_bundled_lookup_in_an_installed_prefix(tmp_path, monkeypatch):
    """A non-editable install has no missions/ next to the package: <prefix>/share is used."""
    import swarmot

    share = tmp_path / "prefix" / "share" / "swarmot" / "missions"
    share.mkdir(parents=True)
    (share / "default.toml").write_text("")
    (share / "large.toml").write_text("")
    monkeypatch.delenv("SWARMOT_MISSIONS", raising=False)
    monkeypatch.setattr(swarmot, "__file__", str(tmp_path / "site-packages" / "swarmot" / "__init__.py"))
    monkeypatch.setattr(sys, "prefix", str(tmp_path / "prefix"))
    assert resolve_mission(None) == share / "default.toml"
    assert resolve_mission("large") == share / "large.toml"
    monkeypatch.setattr(sys, "prefix", str(tmp_path / "elsewhere"))
    monkeypatch.setattr(sys, "base_prefix", str(tmp_path / "elsewhere"))
    import site

    monkeypatch.setattr(site, "getuserbase", lambda: str(tmp_path / "elsewhere"))
    with pytest.raises(MissionNotFound, match="bundled default mission not found"):
        resolve_mission(None)


def test_an_used_output_directory_is_refused(tmp_path, small_mission):
    out = tmp_path / "out"
    (out / "ot").mkdir(parents=True)
    r = swarmot("run", small_mission, "--out", out, "--companion-command", fake_companion_command())
    assert r.returncode == 2 and "already holds a run" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.realtime
def test_a_drone_left_in_the_air_by_a_crashed_companion_is_sent_home(tmp_path, small_mission):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "swarmot", "run", small_mission, "--strategy", "ot", "--speed-up", "4",
                        "--out", out, "--no-maps", "--companion-command", fake_companion_command()],
                       capture_output=True, text=True, cwd=REPO,
                       env=run_env(FAKE_COMPANION_MODE="done", FAKE_COMPANION_MODE_1="takeoff-crash"), timeout=90)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "UAV 1: companion exited with code 1: fake companion 1: error: crashed in the air" in r.stdout
    assert "UAV 1: left in the air; runner commanded RTL (accepted)" in r.stdout
    from sitl.truth import load

    truth = load(out / "ot" / "truth" / "vehicle_1.jsonl")
    assert any(rec["in_air"] for rec in truth) and not truth[-1]["in_air"]  # flew, then landed
    assert any(rec["mode"] == "RTL" for rec in truth)
    doc = json.loads((out / "results.json").read_text())
    assert doc["strategies"]["ot"]["crashed_drones"] == [1] and doc["strategies"]["ot"]["drones"]["1"]["landed"]
    assert_nothing_left(out)


def test_vehicle_ports_from_simulator_lines():
    from swarmot.runner.rescue import vehicle_ports

    text = ("swarmot-sitl: vehicle 1: sysid 1, sends to 127.0.0.1:30001 from udp 127.0.0.1:45678\n"
            "swarmot-sitl: vehicle 12: sysid 12, sends to 127.0.0.1:30012 from udp 127.0.0.1:45679\n"
            "swarmot-sitl: ready\n")
    assert vehicle_ports(text) == {1: ("127.0.0.1", 45678), 12: ("127.0.0.1", 45679)}
