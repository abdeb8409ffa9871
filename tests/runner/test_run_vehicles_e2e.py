"""End to end: `swarmot run --vehicles` flies vehicles the user already runs. Our simulator is
started on its own, as a user starts PX4 SITL (UDP 14540 + i) or ArduPilot SITL (TCP 5760 +
10 i), with stock parameters; the runner starts only companions and a listener. Table I and
the maps come from the tlogs the companions record, not from simulator ground truth."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest

from swarmot.mission import load_mission, world_scenario_toml
from swarmot.runner.settings import STRICT_PX4

from ..companion.companion_harness import free_ports, free_tcp_ports
from .runner_support import REPO, processes_mentioning, run_env


def start_simulator(tmp_path, mission_path, autopilot: str) -> tuple[subprocess.Popen, list[str]]:
    mission = load_mission(mission_path)
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(world_scenario_toml(mission))
    home = mission.home
    ids = sorted(d.id for d in mission.drones)
    argv = [sys.executable, "-m", "sitl", "--autopilot", autopilot, "--vehicles", str(len(ids)),
            "--home", f"{home.lat},{home.lon},{home.alt}", "--scenario", str(scenario), "--speed", "10"]
    if autopilot == "ardupilot":
        tcp = free_tcp_ports(len(ids))
        argv += ["--tcp-base-port", str(tcp), "--gps-fix-s", "2", "--ekf-ready-s", "5"]
        urls = [f"tcpout://127.0.0.1:{tcp + 10 * k}" for k in range(len(ids))]
    else:
        base = free_ports(len(ids) + 2)
        argv += ["--base-port", str(base), *STRICT_PX4]
        urls = [f"udpin://127.0.0.1:{base + i}" for i in ids]
    sim = subprocess.Popen(argv, cwd=REPO, env=run_env(), stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    head = [sim.stdout.readline() for _ in range(len(ids) + 2)]  # a line per vehicle, the truth clock, ready
    assert head[-1].strip() == "swarmot-sitl: ready", head
    return sim, urls


@pytest.mark.realtime
@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_run_flies_the_users_own_vehicles(tmp_path, small_mission, autopilot):
    sim, urls = start_simulator(tmp_path, small_mission, autopilot)
    out = tmp_path / "run"
    # ArduPilot flies both strategies: the second flight's companions meet vehicles that have
    # their home already, which ArduPilot does not send again unasked.
    strategy = "both" if autopilot == "ardupilot" else "ot"
    try:
        r = subprocess.run([sys.executable, "-m", "swarmot", "run", str(small_mission), "--strategy", strategy,
                            "--vehicles", ",".join(urls), "--out", str(out), "--timeout", "150"],
                           capture_output=True, text=True, cwd=REPO, env=run_env(), timeout=420)
    finally:
        sim.send_signal(signal.SIGINT)
        sim.wait(10)
    assert r.returncode == 0, f"stdout:\n{r.stdout[-4000:]}\nstderr:\n{r.stderr[-4000:]}"
    assert "Traceback" not in r.stdout + r.stderr
    doc = json.loads((out / "results.json").read_text())
    assert doc["tracks"].startswith("vehicle telemetry") and doc["complete"]
    if strategy == "both":
        assert doc["strategies"]["greedy"]["complete"]
    s = doc["strategies"]["ot"]
    assert s["complete"] and sorted(v["waypoint"] for v in s["visit_order"]) == [1, 2, 3]
    assert s["settings"]["vehicles"] == {"1": urls[0], "2": urls[1]} and s["settings"]["control_port"] is None
    assert {f["waypoint"] for f in s["chemical_finds"]} == {3}  # the simulator's own sensor, read by MAVSDK
    for d in ("1", "2"):
        drone = s["drones"][d]
        assert drone["exit_code"] == 0 and drone["landed"]  # from the tlog's landed state
        assert drone["distance_m"] > 40  # out to a waypoint 28-40 m away and back, from the vehicle's telemetry
        assert (out / "ot" / "tlog" / f"vehicle_{d}.tlog").stat().st_size > 1000
        assert not (out / "ot" / "truth").exists()
    assert "vehicle telemetry (the companions' tlogs), horizontal" in r.stdout
    assert (out / "maps.png").read_bytes()[:4] == b"\x89PNG"
    assert processes_mentioning(str(out)) == []
