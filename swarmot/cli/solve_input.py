"""`swarmot solve`'s input files and options, validated before any solver sees them.

Every problem is one `CliError` naming the file and the field (`u.json: gamma[2][0]: ...`).
Magnitudes are bounded here, at the boundary, rather than inside the solvers: utilities near
the float limit (1.8e308) overflow when summed or subtracted, and the auction then never stops
raising prices (measured: over a minute on 3 x 4 values near 1e308). Within +-1e100 every sum
over a plan and every difference of two utilities stays finite with 200 orders of magnitude to
spare, and no real utility is anywhere near it.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from swarmot.allocation.problem import make_problem
from swarmot.cli import CliError
from swarmot.mission.files import MAX_FILE_BYTES, read_text, shown

MAX_ABS_UTILITY = 1e100
# Nonzero utilities nearer 0 than this are refused (0 itself is fine): the penalty is scaled by
# the utilities' spread, and a spread of 5e-324 made 1/eta overflow (numpy RuntimeWarnings, issue #23).
MIN_ABS_UTILITY = 1e-100
MAX_BOUND = 1e9  # flow bounds count drones or waypoints
MAX_ITERATIONS = 10_000_000
MAX_ETA = 1e100
JSON_FIELDS = ("gamma", "delta", "row_bounds", "col_bounds", "edges")


def check_options(eta: float | None, max_iterations: int) -> None:
    """--eta and --max-iterations: the solvers' own checks would come too late (or never)."""
    if eta is not None and not (math.isfinite(eta) and 0 < eta <= MAX_ETA):
        raise CliError(f"--eta must be a positive number up to {MAX_ETA:g}, got {eta!r}")
    if not 1 <= max_iterations <= MAX_ITERATIONS:
        raise CliError(f"--max-iterations must be between 1 and {MAX_ITERATIONS:,}, got {shown(max_iterations)}")


def read_inputs(path: Path, delta_path: Path | None) -> dict[str, Any]:
    """The solver's keyword arguments from a JSON or CSV file (plus a delta CSV)."""
    suffix = path.suffix.lower()
    if suffix == ".json":
        if delta_path is not None:
            raise CliError("--delta is for CSV input; put delta in the JSON file")
        inputs = _read_json(path)
    elif suffix == ".csv":
        inputs = {"gamma": _read_csv(path)}
        if delta_path is not None:
            inputs["delta"] = _read_csv(delta_path)
    else:
        raise CliError(f"{path}: unsupported file type {shown(suffix or '(none)')}; use .json or .csv")
    try:
        make_problem(**inputs)  # shapes, bounds and feasibility, with the solver's own messages
    except ValueError as exc:
        raise CliError(f"{path}: {exc}") from None
    return inputs


def _read_json(path: Path) -> dict[str, Any]:
    text = read_text(path, MAX_FILE_BYTES, "solve input file")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CliError(f"{path}: not valid JSON: {exc}") from None
    except RecursionError:
        raise CliError(f"{path}: not valid input: JSON nested too deeply") from None
    except ValueError as exc:  # an integer of more than 4,300 digits
        raise CliError(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(data, dict) or "gamma" not in data:
        raise CliError(f'{path}: expected a JSON object with at least "gamma"')
    unknown = sorted(set(data) - set(JSON_FIELDS))
    if unknown:
        raise CliError(f"{path}: unknown field(s) {', '.join(shown(k)[1:-1] for k in unknown)}; "
                       f"allowed: {', '.join(sorted(JSON_FIELDS))}")
    out: dict[str, Any] = {}
    for name in ("gamma", "delta"):
        if name in data:
            out[name] = _matrix(path, name, data[name], _utility)
    if "edges" in data:
        out["edges"] = _matrix(path, "edges", data["edges"], _edge)
    for name in ("row_bounds", "col_bounds"):
        if name in data:
            out[name] = _bounds(path, name, data[name])
    return out


def _utility(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CliError(f"{where}: expected a number, got {shown(value)}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not (math.isfinite(number) and abs(number) <= MAX_ABS_UTILITY):
        raise CliError(f"{where}: expected a finite number within ±{MAX_ABS_UTILITY:g}, got {shown(value)}")
    if 0 < abs(number) < MIN_ABS_UTILITY:
        raise CliError(f"{where}: {number!r} is nonzero but nearer 0 than {MIN_ABS_UTILITY:g}: use 0 or a larger "
                       "magnitude (rescale the table)")
    return number


def _edge(where: str, value: Any) -> bool:
    if isinstance(value, bool) or (isinstance(value, int) and value in (0, 1)):
        return bool(value)
    raise CliError(f"{where}: expected true/false (or 1/0), got {shown(value)}")


def _bound(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CliError(f"{where}: expected a number, got {shown(value)}")
    if not (isinstance(value, int) or math.isfinite(value)) or not 0 <= value <= MAX_BOUND:
        raise CliError(f"{where}: expected a whole number between 0 and {MAX_BOUND:g}, got {shown(value)}")
    return float(value)


def _matrix(path: Path, name: str, value: Any, cell) -> np.ndarray:
    """A rectangular, non-empty array of arrays, each cell checked by `cell`."""
    if not isinstance(value, list) or not value:
        raise CliError(f"{path}: {name}: expected a non-empty array of rows, got {shown(value)}")
    rows = []
    for i, row in enumerate(value):
        if not isinstance(row, list) or not row:
            raise CliError(f"{path}: {name}[{i}]: expected a non-empty array, got {shown(row)}")
        if len(row) != len(value[0]):
            raise CliError(f"{path}: {name}[{i}]: has {len(row)} values, {name}[0] has {len(value[0])}")
        rows.append([cell(f"{path}: {name}[{i}][{j}]", x) for j, x in enumerate(row)])
    return np.array(rows)


def _bounds(path: Path, name: str, value: Any) -> np.ndarray:
    """One [lower, upper] pair for all, or one pair per drone / waypoint."""
    if isinstance(value, list) and len(value) == 2 and not any(isinstance(v, list) for v in value):
        return np.array([_bound(f"{path}: {name}[{k}]", v) for k, v in enumerate(value)])
    if not isinstance(value, list) or not value:
        raise CliError(f"{path}: {name}: expected [lower, upper] or one such pair per node, got {shown(value)}")
    pairs = []
    for i, pair in enumerate(value):
        if not isinstance(pair, list) or len(pair) != 2:
            raise CliError(f"{path}: {name}[{i}]: expected [lower, upper], got {shown(pair)}")
        pairs.append([_bound(f"{path}: {name}[{i}][{k}]", v) for k, v in enumerate(pair)])
    return np.array(pairs)


def _read_csv(path: Path) -> np.ndarray:
    text = read_text(path, MAX_FILE_BYTES, "solve input file")
    try:
        rows = [r for r in csv.reader(io.StringIO(text)) if r and any(c.strip() for c in r)]
    except csv.Error as exc:
        raise CliError(f"{path}: not valid CSV: {exc}") from None
    if not rows:
        raise CliError(f"{path}: empty CSV")
    width = len(rows[0])
    values = []
    for line, row in enumerate(rows, start=1):
        if len(row) != width:
            raise CliError(f"{path}: row {line} has {len(row)} columns, row 1 has {width}")
        try:
            numbers = [float(c) for c in row]
        except ValueError:
            raise CliError(f"{path}: row {line} holds a value that is not a number: {shown(row)}") from None
        for column, x in enumerate(numbers, start=1):
            if not (math.isfinite(x) and abs(x) <= MAX_ABS_UTILITY):
                raise CliError(f"{path}: row {line}, column {column}: expected a finite number within "
                               f"±{MAX_ABS_UTILITY:g}, got {shown(row[column - 1].strip())}")
            if 0 < abs(x) < MIN_ABS_UTILITY:
                raise CliError(f"{path}: row {line}, column {column}: {x!r} is nonzero but nearer 0 than "
                               f"{MIN_ABS_UTILITY:g}: use 0 or a larger magnitude (rescale the table)")
        values.append(numbers)
    return np.array(values)
