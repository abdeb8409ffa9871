"""Reading a finished `swarmot run` folder back (file reading; no sockets, no clock).

`swarmot replay` plays a run after the fact from what the runner kept (swarmot/runner/README.md,
"Output"): `results.json` (the strategies flown, their start time and files), per strategy the
mission as flown (`<strategy>/mission.toml`), each drone's track (simulator ground truth
`<strategy>/truth/vehicle_N.jsonl`, or its tlog when the run had no simulator truth) and each
companion's log (`<strategy>/logs/companion_N.jsonl`). The runner records no datagrams of the
swarm channel; what the channel carried is in the companions' logs: every report a companion
sent is its `report_sent` record, written (and fsynced) before the datagram left.

Replay is strict where `swarmot run`'s own report is lenient: a folder that is not a run, a
results.json that does not parse, a truth file results.json names that is missing, or a log
with a line that is not a JSON record (a truncated log) is a `RunDirError`, one line naming the
file, exit code 2; a replay that silently showed less than was flown would be worse than none.
(A torn line a restarted companion's `boot` record counts is the one exception: `read_json_lines`.)

Times are unix seconds throughout: truth records are on the simulator's clock (t = 0 at its
"ready" line), which the runner aligned with wall time; results.json keeps the strategy's
`started_at` (= the ready time + the first take-off on the truth clock), so the truth clock's
zero is `started_at` - that first take-off (`swarmot.audit.truth.takeoff_t`).
"""

from __future__ import annotations

import io
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarmot import files
from swarmot.audit.truth import takeoff_t
from swarmot.errors import SwarmotError
from swarmot.jsonl import MAX_JSONL_BYTES
from swarmot.log_kinds import LogKind
from swarmot.mission.files import MAX_MISSION_BYTES, read_text_and_digest
from swarmot.mission.loader import parse_mission
from swarmot.mission.model import Mission

MAX_RESULTS_BYTES = 64 * files.MIB


class RunDirError(SwarmotError):
    """The folder is not a finished run, or one of its files is unusable (the message names it)."""


@dataclass(frozen=True)
class RecordedDrone:
    """One drone of a recorded strategy: its track (unix times) and its companion's log."""

    drone: int
    track: tuple[dict[str, Any], ...]  # truth-shaped records, "t" in unix seconds
    log: tuple[dict[str, Any], ...]  # the companion log's records, in file order
    track_source: str  # "truth", "tlog" or "none"


@dataclass(frozen=True)
class RecordedStrategy:
    """One strategy's flight as the runner kept it, with its results.json section."""

    strategy: str
    mission: Mission
    drones: Mapping[int, RecordedDrone]
    results: Mapping[str, Any]  # results.json's strategies[strategy]
    settings: Mapping[str, Any] = field(default_factory=dict)

    @property
    def start(self) -> float | None:
        """Unix time of the first take-off (results.json's `started_at`)."""
        value = self.results.get("started_at")
        return float(value) if isinstance(value, (int, float)) and math.isfinite(value) else None


def read_json_lines(path: Path, limit: int = MAX_JSONL_BYTES, *, log: bool = False) -> list[dict[str, Any]]:
    """Every record of a JSON-lines file; a line that is not a JSON object is a `RunDirError`
    naming the file and the line (a truncated or corrupted file), a missing file too.

    `log`: a companion log, where one exception is legitimate: a companion killed mid-line and
    restarted leaves that torn line behind, and its next `boot` record counts it (`torn_lines`,
    `companion/journal.py`). A torn line a later boot accounts for is skipped; any other is refused."""
    out: list[dict[str, Any]] = []
    torn: list[int] = []  # line numbers no boot has accounted for yet
    seen_torn = 0
    with files.open_input(path, limit, RunDirError, what="JSON-lines file") as raw:
        for number, line in enumerate(io.TextIOWrapper(raw, encoding="utf-8", errors="replace"), 1):
            text = line.strip()
            if not text:
                continue
            try:
                obj = json.loads(text)
            except json.JSONDecodeError:
                obj = None
            if not isinstance(obj, dict):
                if not log or not line.endswith("\n"):
                    ended = "" if line.endswith("\n") else " (the file ends mid-record: truncated)"
                    raise RunDirError(f"{path}: line {number} is not a JSON record{ended}")
                torn.append(number)
                seen_torn += 1
                continue
            if log and torn and obj.get("kind") == LogKind.BOOT:
                counted = obj.get("torn_lines")
                if isinstance(counted, int) and counted >= seen_torn:
                    torn = []
            out.append(obj)
    if torn:
        raise RunDirError(f"{path}: line {torn[0]} is not a JSON record (and no restart of the companion accounts "
                          "for it)")
    return out


def read_results(run_dir: Path) -> dict[str, Any]:
    """results.json of `run_dir`, refused with one line if the folder is not a finished run."""
    if not run_dir.is_dir():
        raise RunDirError(f"{run_dir}: not a folder (give the --out folder of a finished swarmot run)")
    path = run_dir / "results.json"
    if not path.exists():
        raise RunDirError(f"{run_dir}: not a swarmot run folder: it has no results.json")
    data = files.read_bytes(path, MAX_RESULTS_BYTES, RunDirError, what="results file")
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirError(f"{path}: not valid JSON ({exc}); truncated?") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("strategies"), dict) or not doc["strategies"]:
        raise RunDirError(f"{path}: not a swarmot results file (no strategies)")
    return doc


def _drone_files(section: Mapping[str, Any], path: Path) -> dict[int, Mapping[str, Any]]:
    raw = (section.get("files") or {}).get("drones")
    if not isinstance(raw, dict) or not raw:
        raise RunDirError(f"{path}: strategy {section.get('strategy')!r} lists no drone files")
    out: dict[int, Mapping[str, Any]] = {}
    for key, value in raw.items():
        try:
            drone = int(key)
        except ValueError:
            raise RunDirError(f"{path}: drone id {key!r} is not an integer") from None
        if not isinstance(value, dict):
            raise RunDirError(f"{path}: files of drone {key} are not a table")
        out[drone] = value
    return out


def _inside(run_dir: Path, relative: Any, path: Path) -> Path:
    """A file results.json names, refused if it points outside the run folder."""
    if not isinstance(relative, str) or not relative or Path(relative).is_absolute() or ".." in Path(relative).parts:
        raise RunDirError(f"{path}: file name {relative!r} is not a path inside the run folder")
    return run_dir / relative


def _truth_track(run_dir: Path, relative: Any, results_path: Path) -> list[dict[str, Any]]:
    path = _inside(run_dir, relative, results_path)
    if not path.exists():
        raise RunDirError(f"{path}: truth file missing (results.json names it)")
    return read_json_lines(path)


def load_flown_mission(path: Path) -> Mission:
    """The mission as flown, without its key: a replay re-signs nothing with it, and a run
    folder copied to another machine (without the key file beside it) must still play."""
    text, _ = read_text_and_digest(path, MAX_MISSION_BYTES, "mission file")
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError, ValueError) as exc:
        raise RunDirError(f"{path}: invalid TOML: {exc}") from None
    swarm = data.get("swarm")
    if isinstance(swarm, dict):
        swarm.pop("key_file", None)
    return parse_mission(data, str(path), path.parent)


def _tlog_track(path: Path, mission: Mission) -> list[dict[str, Any]]:
    from swarmot.runner.tracks import track_from_tlog

    return track_from_tlog(path, mission.frame, 0.0)  # t0 = 0: the records' t is unix time


def load_strategy(run_dir: Path, doc: Mapping[str, Any], strategy: str) -> RecordedStrategy:
    """One strategy of a run folder, its tracks on the unix clock."""
    results_path = run_dir / "results.json"
    section = doc["strategies"].get(strategy)
    if not isinstance(section, dict):
        raise RunDirError(f"{results_path}: no strategy {strategy!r} (it has {', '.join(doc['strategies'])})")
    mission_rel = (section.get("files") or {}).get("mission", f"{strategy}/mission.toml")
    mission_path = _inside(run_dir, mission_rel, results_path)
    if not mission_path.exists():
        raise RunDirError(f"{mission_path}: the mission as flown is missing")
    mission = load_flown_mission(mission_path)
    tracks: dict[int, tuple[list[dict[str, Any]], str]] = {}
    logs: dict[int, list[dict[str, Any]]] = {}
    for drone, names in sorted(_drone_files(section, results_path).items()):
        if "truth" in names:
            tracks[drone] = (_truth_track(run_dir, names["truth"], results_path), "truth")
        elif "tlog" in names:
            tlog = _inside(run_dir, names["tlog"], results_path)
            track = _tlog_track(tlog, mission) if tlog.exists() else []
            tracks[drone] = (track, "tlog" if track else "none")
        else:
            tracks[drone] = ([], "none")
        log_path = _inside(run_dir, names.get("log", f"{strategy}/logs/companion_{drone}.jsonl"), results_path)
        if not log_path.exists():
            raise RunDirError(f"{log_path}: companion log missing (results.json names it)")
        logs[drone] = read_json_lines(log_path, log=True)
    truth_zero = _truth_zero(section, {d: t for d, (t, src) in tracks.items() if src == "truth"}, results_path)
    drones = {}
    for drone, (track, source) in tracks.items():
        if source == "truth":
            track = [_shifted(rec, truth_zero, run_dir) for rec in track]
        drones[drone] = RecordedDrone(drone, tuple(track), tuple(logs[drone]), source)
    return RecordedStrategy(strategy, mission, drones, section, dict(section.get("settings") or {}))


def _shifted(rec: dict[str, Any], zero: float, run_dir: Path) -> dict[str, Any]:
    t = rec.get("t")
    if not isinstance(t, (int, float)) or not math.isfinite(t):
        raise RunDirError(f"{run_dir}: a truth record without a time: {json.dumps(rec)[:80]}")
    return {**rec, "t": zero + float(t)}


def _truth_zero(section: Mapping[str, Any], truths: Mapping[int, list[dict[str, Any]]], path: Path) -> float:
    """Unix time of the truth clock's zero: results.json's `started_at` less the first take-off."""
    if not truths:
        return 0.0
    started = section.get("started_at")
    if not isinstance(started, (int, float)) or not math.isfinite(started):
        raise RunDirError(f"{path}: strategy {section.get('strategy')!r} has no started_at")
    takeoffs = [t for track in truths.values() if (t := takeoff_t(track)) is not None]
    return float(started) - (min(takeoffs) if takeoffs else 0.0)


def load_run(run_dir: str | Path, strategy: str | None = None) -> RecordedStrategy:
    """The strategy `strategy` of a finished run (default: its only one, or the first flown)."""
    folder = Path(run_dir)
    doc = read_results(folder)
    chosen = strategy if strategy is not None else next(iter(doc["strategies"]))
    return load_strategy(folder, doc, chosen)


__all__ = ["RecordedDrone", "RecordedStrategy", "RunDirError", "load_run", "load_strategy", "read_json_lines",
           "read_results"]
