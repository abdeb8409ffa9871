"""Reading the JSON-lines files every part writes (companion logs, simulator ground truth).

Those files are appended to as things happen and may end in a torn line if a process died
mid-write; readers skip what does not parse instead of failing, so a report or a drill check
still sees everything that was recorded.
"""

from __future__ import annotations

import json
import os
from pathlib import Path


def read_jsonl(path: str | Path) -> list[dict]:
    """Objects of a JSON-lines file; torn or non-object lines are skipped, a missing file is []."""
    out = []
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            for line in f:
                line = line.strip()
                if not line:
                    continue
                try:
                    obj = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if isinstance(obj, dict):
                    out.append(obj)
    except OSError:
        return []
    return out


def last_jsonl(path: str | Path) -> dict | None:
    """The last complete record of a JSON-lines file (reads only its tail)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            f.seek(max(size - 4096, 0))
            lines = f.read().splitlines()
    except OSError:
        return None
    for line in reversed(lines):
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            continue
        if isinstance(rec, dict):
            return rec
    return None
