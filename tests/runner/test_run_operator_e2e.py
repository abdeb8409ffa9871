"""End to end: the operator brings the swarm home. A `swarmot run` of the default mission gets
the operator's RETURN_ALL on the swarm channel mid-flight (`--fault return@T`, sent by the
runner's `SwarmOperator`): every companion leaves the swarm, its vehicle returns with the
autopilot's RTL and lands at its slot (simulator ground truth), every companion exits OPERATOR,
and results.json says the operator ended the run. And Ctrl-C (SIGINT to `swarmot run`) sends
the same command first: the drones land, their companions exit OPERATOR, not by a signal."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time

import pytest

from sitl.truth import load as load_truth
from swarmot.exit_codes import ExitCode
from swarmot.log_kinds import LogKind
from swarmot.mission.loader import load_mission

from .runner_support import REPO, run_env

pytestmark = pytest.mark.realtime  # `swarmot run` flies in real time

SLOT_TOLERANCE_M = 3.0  # RTL lands over the vehicle's home, its launch slot


def _check_home(out, strategy="ot"):
    mission = load_mission(out / strategy / "mission.toml")
    doc = json.loads((out / "results.json").read_text())["strategies"][strategy]
    for drone in mission.drones:
        truth = load_truth(out / strategy / "truth" / f"vehicle_{drone.id}.jsonl")
        assert max(r["up"] for r in truth) > 5.0, f"drone {drone.id} never flew"
        last = truth[-1]
        assert not last["in_air"], f"drone {drone.id} still in the air: {last}"
        east, north = mission.slot(drone.id)
        off = math.hypot(last["east"] - east, last["north"] - north)
        assert off < SLOT_TOLERANCE_M, f"drone {drone.id} landed {off:.1f} m from its slot"
        assert doc["drones"][str(drone.id)]["exit_code"] == ExitCode.OPERATOR, doc["drones"][str(drone.id)]
        log = [json.loads(x) for x in (out / strategy / "logs" / f"companion_{drone.id}.jsonl").read_text()
               .splitlines() if x.strip()]
        order = [r for r in log if r["kind"] == LogKind.OPERATOR_ORDER]
        assert order and order[0]["command"] == "RETURN_ALL", drone.id
        assert any(r["kind"] == LogKind.DROPOUT and r["cause"] == "OPERATOR" for r in log)
    return doc


def test_return_all_mid_flight_lands_every_drone_at_its_slot(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, "-m", "swarmot", "run", "--strategy", "ot", "--speed-up", "4", "--out", str(out),
         "--fault", "return@14"],
        capture_output=True, text=True, cwd=REPO, env=run_env(), timeout=300)
    assert r.returncode == ExitCode.INCOMPLETE, f"stdout:\n{r.stdout[-4000:]}\nstderr:\n{r.stderr[-4000:]}"
    doc = _check_home(out)
    assert [c["command"] for c in doc["operator"]["commands"]] == ["RETURN_ALL"]
    assert doc["operator"]["commands"][0]["sent"] == doc["operator"]["commands"][0]["copies"] == 3
    assert any("the operator ordered RETURN_ALL" in b for b in doc["incomplete_because"]), doc["incomplete_because"]
    assert doc["unvisited"], "the mission should have been cut short"
    assert not any("did not exit cleanly" in b for b in doc["incomplete_because"])


def test_ctrl_c_sends_return_all_and_the_drones_land(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarmot", "run", "--strategy", "ot", "--speed-up", "4", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO, env=run_env())
    try:
        deadline = time.monotonic() + 120
        assert proc.stdout is not None
        lines = []
        for line in proc.stdout:  # wait until a drone has reported its first arrival
            lines.append(line)
            if "arrived" in line.lower() or time.monotonic() > deadline:
                break
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=200)
    finally:
        if proc.poll() is None:
            proc.kill()
    text = "".join(lines) + rest
    assert proc.returncode == ExitCode.INTERRUPTED, text[-4000:]
    assert "RETURN_ALL sent to every drone" in text, text[-4000:]
    doc = _check_home(out)
    assert doc["interrupted"]
    assert [c["command"] for c in doc["operator"]["commands"]] == ["RETURN_ALL"]


def test_return_all_on_a_signed_mission_is_signed_by_this_flights_operator_key(tmp_path):
    from swarmot.swarm.keys import generate_drone_keys, public_keys_toml

    default = REPO / "missions" / "default.toml"
    public = generate_drone_keys(tmp_path / "mission-keys", [1, 2, 3])
    text = default.read_text(encoding="utf-8").replace(
        'key_file = "default.key"', f'key_file = "{REPO / "missions" / "default.key"}"')
    mission = tmp_path / "signed.toml"
    mission.write_text(text + "\n" + public_keys_toml(public), encoding="utf-8")
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "swarmot", "run", str(mission), "--strategy", "ot", "--speed-up", "4",
                        "--out", str(out), "--fault", "return@14"],
                       capture_output=True, text=True, cwd=REPO, env=run_env(), timeout=300)
    assert r.returncode == ExitCode.INCOMPLETE, f"stdout:\n{r.stdout[-4000:]}\nstderr:\n{r.stderr[-4000:]}"
    flown = load_mission(out / "ot" / "mission.toml")
    assert flown.signatures is not None and flown.signatures.operator_key is not None  # made for this flight
    assert (out / "ot" / "keys" / "operator.key").exists()
    _check_home(out)
    doc = json.loads((out / "results.json").read_text())["strategies"]["ot"]
    assert doc["files"]["observer"]["rejected"].get("signature", 0) == 0
