"""A reused flight id (issue #23, item 4): a companion with no log of a flight starts it only while
its id is fresh; one restarted with its log of the flight rejoins whatever the id's age."""

from __future__ import annotations

import time

from swarmot.cli import CliError
from swarmot.cli.companion import _check_launch
from swarmot.companion.journal import FlightIdentity, Journal
from swarmot.exit_codes import ExitCode
from swarmot.log_kinds import LogKind
from swarmot.swarm.flight import LAUNCH_WINDOW_S, format_flight_id, new_flight_id

from .companion_harness import fast_mission


def _boot_log(path, flight_id: bytes) -> None:
    j = Journal(path, fsync=False)
    j.write(LogKind.BOOT, {"drone": 1, **FlightIdentity(1, "a" * 64, format_flight_id(flight_id)).fields()})
    j.close()


def _aged(seconds: float) -> bytes:
    return new_flight_id(now_ms=int((time.time() - seconds) * 1000))


def test_an_old_flight_id_with_no_log_is_refused_before_anything_starts(tmp_path, capsys):
    from swarmot.cli import main

    mission = fast_mission(tmp_path)
    old = format_flight_id(_aged(LAUNCH_WINDOW_S + 60))
    started = time.monotonic()
    code = main(["companion", "--id", "1", "--connect", "udpin://127.0.0.1:9", "--mission", str(mission),
                 "--swarm", "127.255.255.255:39113", "--log", str(tmp_path / "d1.jsonl"), "--flight", old])
    err = capsys.readouterr().err
    assert code == ExitCode.BAD_INPUT and time.monotonic() - started < 2
    assert "--flight: flight " in err and "61 min ago" in err and err.count("error:") == 1 and "Traceback" not in err
    assert not (tmp_path / "d1.jsonl").exists()  # refused before the log was touched


def test_a_restart_with_its_log_of_the_flight_rejoins_whatever_the_ids_age(tmp_path):
    flight = _aged(10 * 3600)
    log = tmp_path / "d1.jsonl"
    _boot_log(log, flight)
    _check_launch(flight, log)  # a restart in flight: no error
    other = tmp_path / "d2.jsonl"
    _boot_log(other, _aged(60))  # a log of another flight does not count
    for path in (other, tmp_path / "none.jsonl"):
        try:
            _check_launch(flight, path)
        except CliError as exc:
            assert "10 h ago" in str(exc)
        else:
            raise AssertionError(f"an old flight started fresh with {path.name}")
    _check_launch(_aged(5 * 60), tmp_path / "none.jsonl")  # companions started by hand minutes apart
