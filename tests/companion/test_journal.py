"""The durable log knows its flight (issue #13): another flight's log is moved aside, never
adopted; the same flight with another mission file is refused; impossible lines are skipped."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from swarmot.companion.journal import FlightIdentity, Journal, JournalMismatch, read_log, recover
from swarmot.errors import SwarmotError
from swarmot.exit_codes import ExitCode
from swarmot.log_kinds import LogKind
from swarmot.swarm import Arrived, Join, SequenceSource

THIS = FlightIdentity(mission_id=1, mission_sha256="a" * 64, flight="11" * 16)
EARLIER = FlightIdentity(mission_id=1, mission_sha256="a" * 64, flight="22" * 16)


def write_log(path: Path, identity: FlightIdentity | None, *records: dict) -> None:
    j = Journal(path, fsync=False)
    j.write(LogKind.BOOT, {"drone": 1, **(identity.fields() if identity else {})})
    for r in records:
        j.write(r["kind"], {k: v for k, v in r.items() if k != "kind"})
    j.close()


ARRIVALS = [{"kind": LogKind.REPORT_SENT, "report": "Arrived", "drone": 1, "waypoint": w, "reading": 0,
             "sequence": 100 + w} for w in range(1, 13)]


def test_same_flight_same_mission_file_is_recovered(tmp_path):
    log = tmp_path / "d.jsonl"
    write_log(log, THIS, {"kind": LogKind.REPORT_SENT, "report": "Join", "drone": 1, "version": 1, "sequence": 7},
              *ARRIVALS[:3])
    write_log(log, THIS)  # a second boot of the same flight
    rec = recover(log, THIS)
    assert rec.moved_to is None and rec.last_sequence == 103
    assert rec.reports == [Join(1, 1), Arrived(1, 1, 0), Arrived(1, 2, 0), Arrived(1, 3, 0)]


def test_log_of_an_earlier_flight_is_moved_aside_not_adopted(tmp_path):
    log = tmp_path / "swarmot-drone-1.jsonl"
    write_log(log, EARLIER, *ARRIVALS)  # every waypoint visited, in the earlier flight
    before = log.read_bytes()
    rec = recover(log, THIS)
    assert rec.reports == [] and rec.last_sequence == 0 and rec.moved_identity == EARLIER
    assert rec.moved_to == tmp_path / "swarmot-drone-1.22222222.jsonl"
    assert not log.exists() and rec.moved_to.read_bytes() == before
    # a third flight in the same folder: neither old log is overwritten
    write_log(log, THIS, *ARRIVALS[:1])
    third = FlightIdentity(1, "a" * 64, "22" * 8 + "33" * 8)  # same 8-digit prefix as EARLIER
    again = recover(log, third)
    assert again.moved_to == tmp_path / "swarmot-drone-1.11111111.jsonl"
    write_log(log, EARLIER, *ARRIVALS[:2])
    last = recover(log, third)
    assert last.moved_to == tmp_path / "swarmot-drone-1.22222222.2.jsonl"
    assert rec.moved_to.read_bytes() == before  # still the first flight's log, byte for byte


def test_legacy_log_without_identity_is_moved_aside(tmp_path):
    log = tmp_path / "d.jsonl"
    write_log(log, None, *ARRIVALS)
    rec = recover(log, THIS)
    assert rec.reports == [] and rec.moved_to == tmp_path / "d.legacy.jsonl" and rec.moved_identity is None


def test_log_mixing_flights_is_not_adopted(tmp_path):
    log = tmp_path / "d.jsonl"
    write_log(log, EARLIER, *ARRIVALS)
    write_log(log, THIS)
    with pytest.raises(JournalMismatch):  # it names this flight, with another identity: refuse
        recover(log, FlightIdentity(1, "b" * 64, THIS.flight))
    rec = recover(log, THIS)
    assert rec.reports == [] and rec.moved_to is not None


def test_same_flight_other_mission_file_is_refused(tmp_path):
    log = tmp_path / "d.jsonl"
    write_log(log, THIS, *ARRIVALS)
    edited = FlightIdentity(1, "c" * 64, THIS.flight)
    with pytest.raises(JournalMismatch, match=r"same flight .* another mission file") as info:
        recover(log, edited)
    assert isinstance(info.value, SwarmotError) and info.value.exit_code == ExitCode.CANNOT_REPORT
    assert "\n" not in str(info.value) and log.exists()  # untouched


@pytest.mark.parametrize("line", [
    '{"t":1,"kind":"report_received","report":"Arrived","drone":2,"waypoint":Infinity,"reading":0}',
    '{"t":1,"kind":"report_received","report":[1],"drone":2,"waypoint":3,"reading":0}',
    '{"t":1,"kind":"report_received","report":{"a":1},"drone":2,"waypoint":3,"reading":0}',
    '{"t":1,"kind":"report_received","report":"Arrived","drone":2,"waypoint":3.5,"reading":0}',
    '{"t":1,"kind":"report_received","report":"Arrived","drone":2,"waypoint":' + "9" * 400 + ',"reading":0}',
    '{"t":1,"kind":"report_received","report":"Arrived","drone":true,"waypoint":3,"reading":0}',
    '{"t":1,"kind":"report_sent","report":"Join","drone":1,"version":1,"sequence":18446744073709551615}',
    '{"t":1,"kind":"report_sent","report":"Join","drone":1,"version":1,"sequence":-1}',
    '{"t":1,"kind":"report_sent","report":"Join","drone":1,"version":1,"sequence":"7"}',
    '{"t":1,"kind":"peer_sequences","seqs":{"2":18446744073709551615}}',
    '{"t":1,"kind":"peer_sequences","seqs":{"²":5}}',
    '{"t":1,"kind":"peer_sequences","seqs":[1]}',
    '{"t":1,"kind":"reading","waypoint":3,"value":' + "9" * 400 + '}',
    '{"t":1,"kind":"reading","waypoint":NaN,"value":1}',
])
def test_impossible_lines_are_skipped_and_counted(tmp_path, line):
    log = tmp_path / "d.jsonl"
    write_log(log, THIS, {"kind": LogKind.REPORT_SENT, "report": "Join", "drone": 1, "version": 1, "sequence": 42})
    with log.open("a") as fh:
        fh.write(line + "\n")
    write_log(log, THIS, {"kind": LogKind.PEER_SEQUENCES, "seqs": {"3": 9}})
    rec = recover(log, THIS)
    assert rec.bad_lines == 1 and rec.torn_lines == 0
    assert rec.reports == [Join(1, 1)] and rec.last_sequence == 42 and rec.peer_sequences == {3: 9}
    assert SequenceSource(boot_ms=1, floor=rec.last_sequence).next() > 42  # a restart can send


@pytest.mark.parametrize("line", ["[" * 100_000, '{"a": ' + "1" * 5000 + "}", "\x00\x01garbage", '{"t": 1, "ki'])
def test_unparseable_lines_are_torn_lines(tmp_path, line):
    log = tmp_path / "d.jsonl"
    write_log(log, THIS, *ARRIVALS[:2])
    with log.open("a") as fh:
        fh.write(line + "\n")
    rec = read_log(log)
    assert rec.torn_lines == 1 and len(rec.reports) == 2


def test_companion_moves_an_earlier_flights_log_aside_and_says_so(tmp_path, capsys):
    from swarmot.companion.process import Companion, CompanionOptions
    from swarmot.mission import load_mission

    from .companion_harness import fast_mission

    mission = load_mission(fast_mission(tmp_path))
    log = tmp_path / "swarmot-drone-1.jsonl"
    earlier = FlightIdentity(mission.id, mission.source_sha256, "22" * 16)
    write_log(log, earlier, *ARRIVALS)
    opts = CompanionOptions(drone=1, connect="udpin://127.0.0.1:9", mission=mission, swarm_address="127.255.255.255",
                            swarm_port=9, key=bytes(32), log_path=log, flight_id=bytes.fromhex("33" * 16))
    companion = Companion(opts)
    companion.journal.close()
    assert companion.core.node.state.visited() == frozenset()  # nothing adopted: it will fly
    err = capsys.readouterr().err
    assert "is the log of another flight (flight 22222222" in err and "swarmot-drone-1.22222222.jsonl" in err
    boot = json.loads(log.read_text().splitlines()[0])
    assert boot["kind"] == LogKind.BOOT and boot["flight"] == "33" * 16 and boot["mission_id"] == mission.id
    assert boot["mission_sha256"] == mission.source_sha256 and len(mission.source_sha256) == 64
    assert boot["previous_log"].endswith("swarmot-drone-1.22222222.jsonl")


def test_companion_refuses_a_log_of_this_flight_for_another_mission_file(tmp_path, capsys):
    from swarmot.cli import main

    from .companion_harness import fast_mission

    mission = fast_mission(tmp_path)
    log = tmp_path / "d1.jsonl"
    write_log(log, FlightIdentity(1, "f" * 64, "44" * 16), *ARRIVALS)
    code = main(["companion", "--id", "1", "--connect", "udpin://127.0.0.1:9", "--mission", str(mission),
                 "--swarm", "127.255.255.255:39111", "--log", str(log), "--flight", "44" * 16])
    err = capsys.readouterr().err
    assert code == ExitCode.CANNOT_REPORT and "another mission file" in err and err.count("error:") == 1


@pytest.mark.parametrize("kind", ["fifo", "zero"])
def test_a_log_that_is_a_fifo_or_device_is_refused_within_2_s(tmp_path, kind):
    """Issue #23: a FIFO as --log blocked the companion for ever; /dev/zero ended in a bare
    "Invalid argument" (its fsync). Writing, reading back and recovering all refuse, naming it."""
    import os
    import time

    from swarmot.errors import JournalError

    path = tmp_path / "c.jsonl"
    os.mkfifo(path) if kind == "fifo" else path.symlink_to("/dev/zero")
    for attempt in (lambda: Journal(path), lambda: read_log(path), lambda: recover(path, THIS)):
        start = time.monotonic()
        with pytest.raises(JournalError, match="not a regular file") as caught:
            attempt()
        assert str(path) in str(caught.value) and caught.value.exit_code == ExitCode.BAD_INPUT
        assert time.monotonic() - start < 2.0


def test_a_log_over_its_limit_is_refused_not_read(tmp_path):
    from swarmot.companion.journal import MAX_LOG_BYTES
    from swarmot.errors import JournalError

    path = tmp_path / "c.jsonl"
    with open(path, "wb") as f:
        f.truncate(MAX_LOG_BYTES + 1)  # sparse: no disk used
    with pytest.raises(JournalError, match="a companion log may have at most 256 MiB"):
        recover(path, THIS)
