"""`swarmot run --live` / `--no-live` as a user types them: a bad address or a taken port is one
line and exit 2 before anything flies."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

from swarmot.exit_codes import ExitCode

REPO = Path(__file__).resolve().parents[2]


def swarmot(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "swarmot", *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=60)


def test_a_malformed_live_address_is_one_line(tmp_path):
    for text, message in (("8080", "HOST:PORT"), ("127.0.0.1:http", "not a number"), ("h:99999", "0..65535")):
        r = swarmot("run", "--live", text, "--out", str(tmp_path / "out"), cwd=tmp_path)
        assert r.returncode == ExitCode.BAD_INPUT, r.stderr
        assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists()


def test_live_and_no_live_exclude_each_other(tmp_path):
    r = swarmot("run", "--live", "127.0.0.1:0", "--no-live", cwd=tmp_path)
    assert r.returncode == ExitCode.BAD_INPUT and "not allowed with" in r.stderr


def test_a_taken_port_stops_the_run_before_anything_flies(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        out = tmp_path / "out"
        r = swarmot("run", "--strategy", "ot", "--live", f"127.0.0.1:{port}", "--out", str(out), cwd=tmp_path)
    assert r.returncode == ExitCode.BAD_INPUT, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"cannot serve the live page on 127.0.0.1:{port}" in lines[0] and "--no-live" in lines[0]
    assert not (out / "ot").exists()  # no simulator, no companion was started
