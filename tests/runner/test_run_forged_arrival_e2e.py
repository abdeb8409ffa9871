"""#23 with processes: during `swarmot run` of the default mission, an insider holding the
mission key and the flight id (both on the companions' command lines, which any process on the
host reads) broadcasts signed `Arrived(3, 10|11|12)` over loopback UDP. The companions and the
runner's listener accept them (they are genuine on the wire), but no drone flew there:
results.json is not complete and lists the three as reported, not flown."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarmot.mission import load_mission
from swarmot.swarm import Arrived, encode, reading_to_raw
from swarmot.swarm.flight import flight_key, parse_flight_id
from swarmot.swarm.keys import load_key
from swarmot.swarm.replay import COUNTER_BITS

from .runner_support import REPO, processes_mentioning, run_env

FORGED = (10, 11, 12)


def _companion_args(out: Path, deadline: float) -> dict[str, str]:
    """The first companion's command-line options (what an insider on the host reads)."""
    while time.monotonic() < deadline:
        for pid in processes_mentioning(str(out)):
            try:
                argv = (Path("/proc") / str(pid) / "cmdline").read_bytes().decode().split("\0")
            except OSError:
                continue
            if "--flight" in argv and "--key" in argv:
                return {a: argv[i + 1] for i, a in enumerate(argv[:-1]) if a.startswith("--")}
        time.sleep(0.2)
    raise AssertionError("no companion with --flight appeared")


@pytest.mark.realtime
def test_forged_arrivals_make_the_run_incomplete_and_are_listed(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "swarmot", "run", "--strategy", "ot", "--speed-up", "4", "--no-maps",
           "--out", str(out)]
    run = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=run_env())
    try:
        args = _companion_args(out, time.monotonic() + 60)
        mission = load_mission(Path(args["--mission"]))
        key = flight_key(load_key(Path(args["--key"])), parse_flight_id(args["--flight"]), mission_id=mission.id)
        address, port = args["--swarm"].rsplit(":", 1)
        time.sleep(12.0)  # the survey is under way; WP10-12 (108-135 m north) are still ahead
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            for k, w in enumerate(FORGED):
                seq = (int(time.time() * 1000) << COUNTER_BITS) | (0xFFFFF - k)
                s.sendto(encode(Arrived(3, w, reading_to_raw(0.0)), key=key, mission=mission.id, sender=3, seq=seq),
                         (address, int(port)))
        stdout, stderr = run.communicate(timeout=400)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    doc = json.loads((out / "results.json").read_text())
    ot = doc["strategies"]["ot"]
    listed = sorted((u["drone"], u["waypoint"], u["why"]) for u in ot["reported_not_flown"])
    assert listed == [(3, w, "not flown") for w in FORGED], (listed, stdout[-3000:], stderr[-3000:])
    assert all(u["t_s"] is not None for u in ot["reported_not_flown"])
    assert not ot["complete"] and not doc["complete"]
    assert any(b.startswith("reported, not flown: WP10 by drone 3") for b in ot["incomplete_because"])
    assert all(v["waypoint"] not in FORGED or v["drone"] != 3 for v in ot["visit_order"])
    assert stdout.count("REPORTED, NOT FLOWN") == 3, stdout[-3000:]
    assert processes_mentioning(str(out)) == []
