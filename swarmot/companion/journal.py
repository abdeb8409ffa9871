"""The companion's durable log: one JSON object per line, appended, flushed and fsynced.

Every report sent and received, every reading, every command and its result is written the
moment it happens, so a companion killed at any instant loses at most the line it was writing.
On restart `recover` reads the log back: it rebuilds the swarm reports the companion had seen
(peers re-send the rest by anti-entropy), the highest sequence number it used, so its next
packets are neither replays nor reused, and the highest sequence heard from each peer
(journaled every couple of seconds), so captures of their earlier packets cannot be replayed to
it after the restart.

A log knows its flight. Every boot record carries the flight's identity (`FlightIdentity`:
mission id, SHA-256 of the mission file's bytes, flight id), and `recover` adopts a log only
if it was written by this very flight:

* same flight, same mission file: recovered as above (a restart in flight);
* another flight, or a log from before boot records carried an identity: not adopted. Its
  facts belong to another flight (re-flying a mission in the same folder would otherwise mark
  every waypoint visited before take-off), so it is moved aside, never overwritten or deleted,
  to `<stem>.<flight-prefix>.jsonl` (`.legacy` without an identity, `.mixed` for boots of
  several flights; `.2`, `.3`... if taken), and a new log is started whose boot record names
  where the old one went;
* same flight, another mission file: refused with `JournalMismatch` (companion exit code 6).
  A drone must not change its mission in mid-flight, and guessing which file is right could
  fly the wrong mission.

The record kinds and fields are `log_schema`'s (which also reads the ARRIVED reports back for
the runner, the drill and the audit). Lines that cannot be what a companion wrote are skipped
and counted, never fatal: a torn last line, but also a syntactically valid line with impossible
content (`"waypoint": Infinity`, `"report": [1]`, a sequence number in the top half of the
64-bit space, which no clock reaches before the year 2248 and which would leave no sequence
numbers to send with).
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, TypeGuard

from swarmot import files
from swarmot.companion.log_schema import ARRIVED
from swarmot.errors import JournalError
from swarmot.exit_codes import ExitCode
from swarmot.log_kinds import REPORT_KINDS, LogKind
from swarmot.swarm import Arrived, Dropout, Heading, Join, Report
from swarmot.swarm.reports import Operator

# A log read back on restart (recover, read_log) may be at most this large: a companion writes a
# few hundred bytes a second, about 1 MB an hour; a larger "log" is not one (or a link to /dev/zero).
MAX_LOG_BYTES = 256 * files.MIB

# Operator: an operator command heard (RETURN_ALL, LAND), kept so a restarted companion obeys it still.
_REPORTS = {ARRIVED: Arrived, "Heading": Heading, "Dropout": Dropout, "Join": Join, "Operator": Operator}
# A sequence is (epoch_ms << 20) | counter (`swarm/replay.py`): epochs of 2**43 ms and above
# (the year 2248) are no clock's, and a floor up there would exhaust the sequence space.
MAX_PLAUSIBLE_SEQUENCE = 2**63 - 1


class JournalMismatch(JournalError):
    """The log belongs to this flight but was written for another mission file."""

    exit_code = ExitCode.CANNOT_REPORT


@dataclass(frozen=True)
class FlightIdentity:
    """Which flight wrote a log: what a boot record must match for the log to be recovered."""

    mission_id: int
    mission_sha256: str  # of the mission file's bytes, hex
    flight: str  # flight id, 32 hex digits (`swarmot.swarm.flight`)

    def fields(self) -> dict[str, Any]:
        return {"mission_id": self.mission_id, "mission_sha256": self.mission_sha256, "flight": self.flight}

    @classmethod
    def from_record(cls, record: dict[str, Any]) -> FlightIdentity | None:
        mission_id, digest, flight = record.get("mission_id"), record.get("mission_sha256"), record.get("flight")
        if _is_int(mission_id) and isinstance(digest, str) and isinstance(flight, str):
            return cls(mission_id, digest, flight)
        return None

    def describe(self) -> str:
        return f"flight {self.flight[:8]}, mission id {self.mission_id}, mission file sha256 {self.mission_sha256[:12]}"


class Journal:
    """Append-only JSON-lines file; `write` returns only once the line is on disk."""

    def __init__(self, path: Path, *, fsync: bool = True) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fsync = fsync
        self._file: IO[str] = files.open_output(self.path, "a", JournalError, encoding="utf-8")
        self._unflushed = False  # written to our buffer, not yet handed to the OS
        self._unsynced = False  # handed to the OS, not yet fsynced
        if self._file.tell() > 0:
            self._terminate_torn_line()

    def write(self, kind: str, fields: dict[str, Any], now: float | None = None, *, sync: bool = True) -> None:
        """Append one record; with `sync=False` it is durable only after the next `flush()`
        (survives the process being killed) or `sync()` (survives the machine losing power)."""
        record = {"t": round(time.time() if now is None else now, 4), "kind": kind, **fields}
        self._file.write(json.dumps(record, separators=(",", ":"), default=str) + "\n")
        self._unflushed = True
        if sync:
            self.sync()

    def flush(self) -> None:
        """Hand what was written to the OS: a SIGKILL can no longer lose it (no fsync)."""
        if self._unflushed and not self._file.closed:
            self._file.flush()
            self._unflushed = False
            self._unsynced = True

    def sync(self) -> None:
        """Flush and fsync what was written since the last sync (nothing to do: no system call)."""
        self.flush()
        if not self._unsynced or self._file.closed:
            return
        self._unsynced = False
        if self._fsync:
            os.fsync(self._file.fileno())

    def close(self) -> None:
        if not self._file.closed:
            self.sync()
            self._file.close()

    def _terminate_torn_line(self) -> None:
        """A crash mid-line leaves no newline: start our first record on a line of its own."""
        with files.open_input(self.path, MAX_LOG_BYTES, JournalError, "companion log") as fh:
            fh.seek(-1, os.SEEK_END)
            last = fh.read(1)
        if last != b"\n":
            self._file.write("\n")
            self._file.flush()


@dataclass
class Recovered:
    """What a restarted companion takes back from its log."""

    reports: list[Report] = field(default_factory=list)
    last_sequence: int = 0
    records: int = 0
    torn_lines: int = 0  # not JSON objects (a line cut short by a crash, or garbage)
    bad_lines: int = 0  # JSON objects whose content no companion writes; skipped like torn lines
    readings: dict[int, float | None] = field(default_factory=dict)
    peer_sequences: dict[int, int] = field(default_factory=dict)
    identities: list[FlightIdentity | None] = field(default_factory=list)  # one per boot record
    moved_to: Path | None = None  # where a log of another flight was moved (a new log starts)
    moved_identity: FlightIdentity | None = None  # ... and whose it was (None: no identity)


def recover(path: Path, identity: FlightIdentity) -> Recovered:
    """Recover the log at `path` if this flight wrote it (see the module docstring).

    A missing or empty file is an empty log. Raises `JournalMismatch` for a log of this flight
    written for another mission file; moves a log of any other flight aside.
    """
    path = Path(path)
    if not path.exists():
        return Recovered()
    with files.open_input(path, MAX_LOG_BYTES, JournalError, "companion log") as fh:  # a FIFO, a device: refused
        empty = os.fstat(fh.fileno()).st_size == 0
    if empty:
        return Recovered()
    found = read_log(path)
    known = {i for i in found.identities if i is not None}
    if found.identities and None not in found.identities and known == {identity}:
        return found
    edited = [i for i in known if i.flight == identity.flight and i != identity]
    if edited:
        other = edited[0]
        raise JournalMismatch(
            f"{path}: this log is of the same flight ({identity.flight[:8]}) but was written for "
            f"another mission file (mission id {other.mission_id}, sha256 {other.mission_sha256[:12]}; "
            f"now mission id {identity.mission_id}, sha256 {identity.mission_sha256[:12]}). A drone "
            "must not change its mission in flight: restart it with the mission file it started "
            "with, or start a new flight with a new --flight (`swarmot flight-id`)")
    previous = next(iter(known)) if len(known) == 1 and None not in found.identities else None
    moved = _move_aside(path, previous.flight[:8] if previous else "mixed" if known else "legacy")
    return Recovered(moved_to=moved, moved_identity=previous)


def _move_aside(path: Path, label: str) -> Path:
    """Rename `path` to `<stem>.<label>[.N]<suffix>` without ever replacing an existing file."""
    for n in range(1, 10_000):
        name = f"{path.stem}.{label}{'' if n == 1 else f'.{n}'}{path.suffix}"
        target = path.with_name(name)
        try:
            os.link(path, target)  # fails if `target` exists: nothing is overwritten
        except FileExistsError:
            continue
        except OSError:  # a filesystem without hard links
            if target.exists():
                continue
            os.rename(path, target)
            return target
        os.unlink(path)
        return target
    raise JournalError(f"{path}: cannot move this log of another flight aside (too many old logs next to it)")


def read_log(path: Path) -> Recovered:
    """Everything a log holds, whichever flight wrote it (no identity check)."""
    out = Recovered()
    with files.open_input(path, MAX_LOG_BYTES, JournalError, "companion log") as raw:
        for line in io.TextIOWrapper(raw, encoding="utf-8", errors="replace"):
            line = line.strip()
            if not line:
                continue
            try:
                record = json.loads(line)
            except (ValueError, RecursionError):  # JSONDecodeError, 4,300+ digit ints, deep nesting
                out.torn_lines += 1
                continue
            if not isinstance(record, dict):
                out.torn_lines += 1
                continue
            if _take(record, out):
                out.records += 1
            else:
                out.bad_lines += 1
    return out


def _take(record: dict[str, Any], out: Recovered) -> bool:
    """Fold one record into `out`; False (and nothing taken) if its content is impossible."""
    kind = record.get("kind")
    if kind == LogKind.BOOT:
        out.identities.append(FlightIdentity.from_record(record))
    elif kind in REPORT_KINDS:
        report = report_from_record(record)
        if report is None:
            return False
        if kind == LogKind.REPORT_SENT:
            seq = record.get("sequence")
            if not _plausible_sequence(seq):
                return False
            out.last_sequence = max(out.last_sequence, seq)
        out.reports.append(report)
    elif kind == LogKind.PEER_SEQUENCES:
        seqs = record.get("seqs")
        if not isinstance(seqs, dict):
            return False
        parsed = {}
        for sender, seq in seqs.items():
            if not (sender.isascii() and sender.isdigit() and len(sender) <= 5 and _plausible_sequence(seq)):
                return False
            parsed[int(sender)] = seq
        for sender, seq in parsed.items():
            out.peer_sequences[sender] = max(seq, out.peer_sequences.get(sender, 0))
    elif kind == LogKind.READING:
        waypoint, value = record.get("waypoint"), record.get("value")
        if not _is_int(waypoint) or not (value is None or _is_finite(value)):
            return False
        out.readings[waypoint] = value
    return True


def report_from_record(record: dict[str, Any]) -> Report | None:
    """The swarm report a log record carries, or None (not a report, or malformed)."""
    if record.get("kind") not in REPORT_KINDS:
        return None
    name = record.get("report")
    cls = _REPORTS.get(name) if isinstance(name, str) else None
    if cls is None:
        return None
    names = [f.name for f in dataclasses.fields(cls)]
    values = {n: record[n] for n in names if n in record}
    if not all(_is_int(v) for v in values.values()):
        return None
    try:
        return cls(**values)
    except (TypeError, ValueError):  # a field missing, or out of its range
        return None


def _is_int(value: Any) -> TypeGuard[int]:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_finite(value: Any) -> bool:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int too large for a float
        return False


def _plausible_sequence(value: Any) -> TypeGuard[int]:
    return _is_int(value) and 0 <= value <= MAX_PLAUSIBLE_SEQUENCE
