"""`swarmot monitor` beside real flights: a second passive listener on a real `swarmot run`'s
loopback swarm port ends with the run's visited set, and `--vehicle` reads a simulator's GCS
stream (`swarmot-sitl --gcs-port`) into positions in the mission's frame. Both real time."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarmot.exit_codes import ExitCode
from swarmot.log_kinds import LogKind
from swarmot.ports import free_block, free_port
from swarmot.swarm.flight import format_flight_id, new_flight_id

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def _swarmot(*args: str, **kwargs) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "swarmot", *args], cwd=ROOT, env=ENV, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kwargs)


def _stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _flight_of(log: Path, deadline: float) -> str:
    while time.monotonic() < deadline:
        if log.exists():
            for line in log.read_text().splitlines():
                rec = json.loads(line)
                if rec.get("kind") == LogKind.BOOT:
                    return str(rec["flight"])
        time.sleep(0.05)
    raise AssertionError(f"no boot record in {log}")


@pytest.mark.realtime
def test_the_monitor_beside_a_run_ends_with_its_visited_set(tmp_path: Path) -> None:
    out = tmp_path / "run"
    run = _swarmot("run", "--speed-up", "6", "--strategy", "ot", "--no-maps", "--out", str(out))
    monitor = None
    try:
        flight = _flight_of(out / "ot" / "logs" / "companion_1.jsonl", time.monotonic() + 60)
        mission = out / "ot" / "mission.toml"
        port = next(int(line.split("=")[1]) for line in mission.read_text().splitlines() if line.startswith("port"))
        final = tmp_path / "final.json"
        monitor = _swarmot("monitor", "--mission", str(mission), "--flight", flight,
                           "--swarm", f"127.255.255.255:{port}", "--final", str(final))
        run.wait(300)
        assert run.returncode == 0, run.stderr.read() if run.stderr else ""
        time.sleep(0.5)
        _stop(monitor)
        _, err = monitor.communicate()
        assert monitor.returncode == ExitCode.INTERRUPTED, err
        snap = json.loads(final.read_text())
    finally:
        _stop(run)
        if monitor is not None:
            _stop(monitor)
    results = json.loads((out / "results.json").read_text())["strategies"]["ot"]
    want = {(v["drone"], v["waypoint"], v["reading"]) for v in results["visit_order"]}
    got = {(v["drone"], w["id"], v["reading"]) for w in snap["waypoints"] for v in w["visited"]}
    assert got == want and len(got) == 12
    assert all(w["state"] == "visited" for w in snap["waypoints"])
    assert snap["channel"]["accepted"] > 0 and not snap["channel"]["rejected"]
    assert all(d["east"] is not None for d in snap["drones"])  # the swarm's POSITION packets


@pytest.mark.realtime
def test_the_monitor_reads_positions_from_a_simulator_gcs_stream(tmp_path: Path) -> None:
    gcs = free_port()
    sim = subprocess.Popen([sys.executable, "-m", "sitl", "--vehicles", "3", "--home", "41.3905,-73.957,55",
                            "--spacing", "5", "--base-port", str(free_block(4)), "--gcs-port", str(gcs)],
                           cwd=ROOT, env=ENV, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        final = tmp_path / "final.json"
        mon = _swarmot("monitor", "--mission", "missions/default.toml", "--flight", format_flight_id(new_flight_id()),
                       "--swarm", f"127.255.255.255:{free_port()}", "--vehicle", f"udpin://127.0.0.1:{gcs}",
                       "--duration", "4", "--final", str(final))
        _, err = mon.communicate(timeout=60)
        assert mon.returncode == 0, err
    finally:
        _stop(sim)
    drones = {d["id"]: d for d in json.loads(final.read_text())["drones"]}
    # the simulator puts vehicle k at home + 5 m east per k; the mission's home is the same point
    for k, drone in enumerate((1, 2, 3)):
        d = drones[drone]
        assert abs(d["east"] - 5.0 * k) < 0.1 and abs(d["north"]) < 0.1 and abs(d["up"]) < 0.1, d
        assert d["in_air"] is False and d["battery_pct"] == 100.0 and d["mode"]
