"""`swarmot companion` refuses bad input with one clear line and never hangs on a dead vehicle."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from swarmot.exit_codes import ExitCode
from swarmot.swarm.flight import format_flight_id, new_flight_id

from .companion_harness import REPO, fast_mission, free_ports

FLIGHT = format_flight_id(new_flight_id())  # fresh: a companion starts no flight whose id is old


def companion(*args: str, timeout: float = 30) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarmot", "companion", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.realtime
def test_vehicle_that_never_answers_is_a_clear_error_not_a_hang(tmp_path):
    mission = fast_mission(tmp_path)
    port = free_ports(2)
    log = tmp_path / "d1.jsonl"
    started = time.monotonic()
    result = companion("--id", "1", "--connect", f"udpin://127.0.0.1:{port}", "--mission", str(mission),
                       "--swarm", f"127.255.255.255:{port + 1}", "--log", str(log), "--connect-timeout", "2",
                       "--flight", FLIGHT)
    assert time.monotonic() - started < 20
    assert result.returncode == ExitCode.NO_AUTOPILOT
    assert "no autopilot answered" in result.stderr and "Traceback" not in result.stderr
    kinds = [line for line in log.read_text().splitlines()]
    assert any('"kind":"boot"' in k for k in kinds) and any('"kind":"fatal"' in k for k in kinds)


def test_bad_arguments_are_named(tmp_path):
    mission = fast_mission(tmp_path)
    cases = [
        (["--id", "9"], "drone 9 is not in mission"),
        (["--id", "1", "--swarm", "127.0.0.1:abc"], "--swarm must be ADDR:PORT"),
        (["--id", "1", "--speed", "-3"], "argument --speed: expected a number greater than 0"),
        (["--id", "1", "--faults", "drop=7"], "--faults"),
        (["--id", "1", "--key", str(tmp_path / "nokey")], "does not exist"),
        (["--id", "1", "--preflight-timeout", "-1"], "argument --preflight-timeout"),
        (["--id", "1", "--tlog", "/proc/no/such.tlog"], "--tlog: cannot write /proc/no/such.tlog"),
    ]
    for extra, message in cases:
        result = companion("--connect", "udpin://127.0.0.1:1", "--mission", str(mission),
                           "--log", str(tmp_path / "x.jsonl"), "--flight", FLIGHT, *extra)
        assert result.returncode == 2, (extra, result.stderr)
        assert message in result.stderr and "Traceback" not in result.stderr, result.stderr
    broken = tmp_path / "broken.toml"
    broken.write_text("[mission]\nname = 1\n")
    result = companion("--id", "1", "--connect", "udpin://127.0.0.1:1", "--mission", str(broken), "--flight", FLIGHT)
    assert result.returncode == 2 and "broken.toml" in result.stderr
