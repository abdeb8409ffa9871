"""`swarmot run --gcs` under bad input: one line, exit 2, nothing flown (no simulator needed)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from .runner_support import REPO, run_env


def swarmot(*args):
    return subprocess.run([sys.executable, "-m", "swarmot", "run", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, env=run_env(), timeout=60)


@pytest.mark.parametrize("port", ["0", "65536", "-5", "x", "14550.5"])
def test_a_port_out_of_range_is_one_line(port, tmp_path):
    r = swarmot("--gcs", port, "--out", tmp_path / "o")
    assert r.returncode == 2, r.stderr
    errors = [line for line in r.stderr.splitlines() if ": error: " in line]  # argparse adds its usage
    assert len(errors) == 1 and "argument --gcs: expected an integer" in errors[0] and "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()


def test_gcs_with_user_vehicles_is_refused(tmp_path):
    r = swarmot("--gcs", "--vehicles", "udpin://0.0.0.0:14541,udpin://0.0.0.0:14542,udpin://0.0.0.0:14543",
                "--out", tmp_path / "o")
    assert r.returncode == 2, r.stderr
    assert "--gcs exposes our simulator's drones" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_help_documents_the_option():
    r = swarmot("--help")
    assert r.returncode == 0 and "--gcs [PORT]" in r.stdout and "14550" in r.stdout and "18570" in r.stdout
