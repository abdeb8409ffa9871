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

from .hostile_inputs import FLIGHT, REPO, invocations, write_files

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
        # issue #23
        "version_99.plan": "version: expected plan file version 1 (QGroundControl's), got 99",
        "mission_version_99.plan": "mission.version: expected mission format version 2 (QGroundControl's), got 99",
        "rally_version_99.plan": "rallyPoints.version: expected rally point format version 2",
        "many_waypoints.toml": "waypoints: 2,612 entries; at most 2,500 are allowed",
        "fifo.toml": "is a named pipe (FIFO), not a regular file", "zero.toml": "is a character device",
        "big.toml": "524,289 bytes; a mission file may have at most 512 KiB",
        "big.plan": "a plan file may have at most 16 MiB",
    }
    for name, text in expected.items():
        code, err = _run(["mission", "check", str(files[name])])
        assert code == 2 and err == f"swarmot: error: {files[name]}: {err.split(': ', 3)[-1]}", err
        assert text in err and err.count("\n") == 1, (name, err)
    code, err = _run(["solve", str(files["huge.json"]), "--method", "auction"])
    assert "huge.json: gamma[0][0]: expected a finite number within ±1e+100, got an integer of 400 digits" in err
    code, err = _run(["solve", str(files["binary.json"])])
    assert code == 2 and "binary.json: not UTF-8 text" in err
    for name in ("subnormal.json", "subnormal.csv"):  # printed numpy RuntimeWarnings (issue #23)
        code, err = _run(["solve", str(files[name])])
        assert code == 2 and "5e-324 is nonzero but nearer 0 than 1e-100" in err and err.count("\n") == 1, err


def test_real_entry_point_prints_one_line(tmp_path):
    """The same through `python -m swarmot`: the process prints no traceback either."""
    files = write_files(tmp_path)
    for argv in (["mission", "check", str(files["deep_items.plan"])],
                 ["solve", str(files["near_max.json"]), "--method", "auction"],
                 ["companion", "--id", "1", "--connect", "udpin://127.0.0.1:9", "--mission", str(files["good.toml"]),
                  "--flight", FLIGHT, "--connect-timeout", "nan"]):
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


# --- issue #23: inputs without bounds -------------------------------------------------------

BOUND_S = 2.0  # every special or oversized file is refused within this, naming the path


def test_special_and_oversized_files_are_refused_within_2_s(tmp_path, tripwires):
    """A FIFO blocked forever and a link to /dev/zero was read without end (2.6 GB in 8 s):
    every file input and output refuses them, and files over their stated size, at once."""
    import time

    from .hostile_inputs import special_invocations

    cases = special_invocations(write_files(tmp_path))
    assert len(cases) >= 35
    problems, slowest = [], 0.0
    for argv, mention in cases:
        start = time.monotonic()
        try:
            code, err = _run(argv)
        except (Tripwire, Hang) as exc:
            problems.append((argv, f"{type(exc).__name__}: {exc}"))
            continue
        took = time.monotonic() - start
        slowest = max(slowest, took)
        if code != 2 or err.count("\n") != 1 or mention not in err or took > BOUND_S:
            problems.append((argv, f"exit {code} after {took:.2f} s, stderr {err[-300:]!r} (should name {mention!r})"))
    shown = "\n".join(f"  {[a[-50:] for a in argv]}: {why}" for argv, why in problems[:15])
    assert not problems, f"{len(problems)} of {len(cases)} misbehaved (slowest {slowest:.2f} s):\n{shown}"


def test_a_mission_of_a_million_waypoints_is_refused_within_2_s(tmp_path):
    """Took 98 s (a pairwise spacing check); now the byte limit refuses it before TOML parsing,
    a smaller file with too many waypoints is refused by count before any is parsed, and the
    slowest TOML tomllib knows (an array of one-digit integers) just under the limit parses in time."""
    import time

    from swarmot.files import size_text
    from swarmot.mission.files import MAX_MISSION_BYTES
    from swarmot.mission.loader import MAX_WAYPOINTS

    from .hostile_inputs import _mission_text

    million = tmp_path / "million.toml"
    million.write_text(_mission_text() + "[[waypoints]]\neast = 0.0\nnorth = 1.0\n" * 1_000_000)
    compact = tmp_path / "compact.toml"  # one north-south line: the old sweep's worst case
    compact.write_text(_mission_text() + "".join(f"[[waypoints]]\neast=0\nnorth={200 + i * 2}\n"
                                                 for i in range(MAX_WAYPOINTS + 1)))
    slow_toml = tmp_path / "slow.toml"
    head = _mission_text() + "x = ["
    slow_toml.write_text(head + "1," * ((MAX_MISSION_BYTES - len(head.encode()) - 3) // 2) + "]\n")
    assert slow_toml.stat().st_size <= MAX_MISSION_BYTES and compact.stat().st_size < MAX_MISSION_BYTES
    for path, text in ((million, f"a mission file may have at most {size_text(MAX_MISSION_BYTES)}"),
                       (compact, f"waypoints: {MAX_WAYPOINTS + 13:,} entries; at most {MAX_WAYPOINTS:,}"),
                       (slow_toml, "unknown key")):
        start = time.process_time()  # the work done (a loaded CI core stretches wall time, not this)
        code, err = _run(["mission", "check", str(path)])
        took = time.process_time() - start
        assert code == 2 and path.name in err and err.count("\n") == 1, err
        assert text in err, err
        assert took < BOUND_S, f"{path.name}: refused after {took:.2f} s"


def test_the_largest_legal_mission_loads_within_2_s(tmp_path):
    """MAX_WAYPOINTS waypoints, named, on one north-south line (the old sweep's quadratic
    case), fit MAX_MISSION_BYTES and are checked in time: the limits leave room for what is legal."""
    import time

    from swarmot.mission import load_mission
    from swarmot.mission.files import MAX_MISSION_BYTES
    from swarmot.mission.loader import MAX_WAYPOINTS

    from .hostile_inputs import DEFAULT, DEMO_KEY

    text = DEFAULT.read_text().replace('key_file = "default.key"', f'key_file = "{DEMO_KEY}"')
    head, tail = text[:text.index("[[waypoints]]")], text[text.index("[world.sensor]"):text.index("[fence]")]
    waypoints = "".join(f'[[waypoints]]\nname = "Survey waypoint {i:05d}"\nlat = {41.3915 + i * 2e-5:.14f}\n'
                        f"lon = -73.95700000000000\nimportance = 1.0\n\n" for i in range(MAX_WAYPOINTS))
    path = tmp_path / "largest.toml"
    path.write_text(head + waypoints + tail)
    assert path.stat().st_size <= MAX_MISSION_BYTES
    start = time.process_time()  # CPU seconds: the claim is the checks' cost, not the host's load
    mission = load_mission(path)
    assert len(mission.waypoints) == MAX_WAYPOINTS and time.process_time() - start < BOUND_S


def test_a_fifo_does_not_block_the_real_process(tmp_path):
    """The same through `python -m swarmot`, no watchdog: a FIFO as mission, key and log."""
    files = write_files(tmp_path)
    for argv in (["mission", "check", str(files["fifo.toml"])],
                 ["companion", "--id", "1", "--connect", "udpin://127.0.0.1:9", "--mission", str(files["good.toml"]),
                  "--flight", FLIGHT, "--key", str(files["fifo.key"]), "--log", str(tmp_path / "c.jsonl")],
                 ["companion", "--id", "1", "--connect", "udpin://127.0.0.1:9", "--mission", str(files["good.toml"]),
                  "--flight", FLIGHT, "--log", str(files["fifo.jsonl"])]):
        r = subprocess.run([sys.executable, "-m", "swarmot", *argv], cwd=REPO, capture_output=True, text=True,
                           timeout=30)
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "fifo" in r.stderr, r.stderr
