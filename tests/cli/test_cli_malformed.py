"""Hundreds of malformed `swarmot` invocations: every one a one-line error, no traceback, no hang.

Issue #13 found 13 tracebacks and 3 hangs in 336 malformed invocations. Each invocation here
(`hostile_inputs.py`) is wrong in exactly one place and is run in-process through
`swarmot.cli.main` under a watchdog. The parts that would fly, drill or contact a vehicle are
replaced by tripwires, so an input that slipped through validation fails the test at once
instead of starting processes; everything up to them (every check) runs for real.
"""

from __future__ import annotations

import contextlib
import io
import signal
import subprocess
import sys

import pytest

from swarmot.cli import main
from swarmot.exit_codes import ExitCode

from .hostile_inputs import REPO, invocations, write_files

WATCHDOG_S = 10


class Tripwire(Exception):
    """Validation let an invocation through to the point of flying (or connecting)."""


class Hang(Exception):
    pass


def _trip(*_a, **_k):
    raise Tripwire("reached the point of flying: this input was not rejected")


@pytest.fixture
def tripwires(monkeypatch):
    from swarmot.companion import process
    from swarmot.drill import netns
    from swarmot.runner import mission_run

    monkeypatch.setattr(process.Companion, "run", _trip)
    monkeypatch.setattr(mission_run.StrategyFlight, "execute", _trip)
    monkeypatch.setattr(netns, "preflight", _trip)


def _run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()

    def on_alarm(signum, frame):
        raise Hang(f"no answer within {WATCHDOG_S} s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(WATCHDOG_S)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse's usage errors
                code = exc.code if isinstance(exc.code, int) else 2
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return code, err.getvalue()


def test_every_malformed_invocation_is_one_clear_line(tmp_path, tripwires):
    cases = invocations(write_files(tmp_path))
    assert len(cases) >= 300
    problems = []
    for argv, mention in cases:
        try:
            code, err = _run(argv)
        except (Tripwire, Hang) as exc:
            problems.append((argv, f"{type(exc).__name__}: {exc}"))
            continue
        except Exception as exc:  # noqa: BLE001 - a traceback: what this test is for
            problems.append((argv, f"traceback: {type(exc).__name__}: {str(exc)[:200]}"))
            continue
        errors = [line for line in err.splitlines() if ": error: " in line]
        if code != 2 or len(errors) != 1 or "Traceback" in err or mention not in err:
            problems.append((argv, f"exit {code}, stderr {err[-400:]!r} (should mention {mention!r})"))
    shown = "\n".join(f"  {[a[-60:] for a in argv]}: {why}" for argv, why in problems[:15])
    assert not problems, f"{len(problems)} of {len(cases)} invocations misbehaved:\n{shown}"


def test_file_errors_are_one_line_naming_the_file_and_field(tmp_path, tripwires):
    files = write_files(tmp_path)
    expected = {
        "huge_altitude.toml": "mission.altitude_m: expected a number greater than 0 and at most 500, "
                              "got an integer of 400 digits",
        "huge_home_lat.toml": "home.lat:", "huge_east.toml": "waypoints[1].east:",
        "importance_1e308.toml": "waypoints[2].importance: expected a number between 0 and 1000",
        "ipv6.toml": "swarm.address: expected an IPv4 address", "deep.toml": "nested too deeply",
        "huge_lat.plan": "mission.items[0].params[4] (latitude)", "huge_home.plan": "mission.plannedHomePosition",
        "deep.plan": "nested too deeply", "deep_items.plan": "nested too deeply",
        "nested_items.plan": "mission.items[0].TransectStyleComplexItem.Items[0].type: a complex item inside",
        "frame_list.plan": "mission.items[0].frame: unsupported coordinate frame [3]",
        "no_version.plan": "version: expected plan file version 1 (QGroundControl's), missing",
        "version_2.plan": "version: expected plan file version 1 (QGroundControl's), got 2",
        "below_home.plan": "mission.items[0]: waypoint is 35 m below home",
        "binary.plan": "not UTF-8 text", "binary.toml": "not UTF-8 text",
    }
    for name, text in expected.items():
        code, err = _run(["mission", "check", str(files[name])])
        assert code == 2 and err == f"swarmot: error: {files[name]}: {err.split(': ', 3)[-1]}", err
        assert text in err and err.count("\n") == 1, (name, err)
    code, err = _run(["solve", str(files["huge.json"]), "--method", "auction"])
    assert "huge.json: gamma[0][0]: expected a finite number within ±1e+100, got an integer of 400 digits" in err
    code, err = _run(["solve", str(files["binary.json"])])
    assert code == 2 and "binary.json: not UTF-8 text" in err


def test_real_entry_point_prints_one_line(tmp_path):
    """The same through `python -m swarmot`: the process prints no traceback either."""
    files = write_files(tmp_path)
    for argv in (["mission", "check", str(files["deep_items.plan"])],
                 ["solve", str(files["near_max.json"]), "--method", "auction"],
                 ["companion", "--id", "1", "--connect", "udpin://127.0.0.1:9", "--mission", str(files["good.toml"]),
                  "--flight", "00" * 16, "--connect-timeout", "nan"]):
        r = subprocess.run([sys.executable, "-m", "swarmot", *argv], cwd=REPO, capture_output=True, text=True,
                           timeout=60)
        assert r.returncode == 2 and "Traceback" not in r.stderr and r.stderr.count("error:") == 1, r.stderr


def test_output_into_a_pipe_nobody_reads_stops_quietly():
    """`swarmot mission check f | head -1` once ended in "swarmot: error: Broken pipe": a
    reader that went away is no error. A pipe whose read end is closed before the command
    starts makes every write fail, so this does not depend on timing."""
    import os

    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        r = subprocess.run([sys.executable, "-m", "swarmot", "mission", "check", "missions/swarm50.toml"],
                           cwd=REPO, stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=60)
    finally:
        os.close(write_end)
    assert r.returncode == ExitCode.READER_GONE and r.stderr == ""


def test_a_bug_is_not_disguised_as_a_user_error(monkeypatch, capsys):
    """Only swarmot's own errors and OSError become `swarmot: error:` lines (issue #13, item 10):
    a ValueError from a bug keeps its traceback instead of looking like bad input."""
    from swarmot.cli import flight_id
    from swarmot.errors import MissionError, SwarmotError

    def buggy(args):
        raise ValueError("a bug")

    monkeypatch.setattr(flight_id, "run", buggy)
    with pytest.raises(ValueError, match="a bug"):
        main(["flight-id"])
    for error, code in ((MissionError("m.toml: x: bad"), 2), (OSError(13, "Permission denied", "f"), 2)):
        def user_error(args, error=error):
            raise error
        monkeypatch.setattr(flight_id, "run", user_error)
        assert main(["flight-id"]) == code
        assert capsys.readouterr().err.count("swarmot: error: ") == 1
    assert issubclass(MissionError, SwarmotError) and issubclass(MissionError, ValueError)
