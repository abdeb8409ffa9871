"""Reading the JSON-lines files every part writes (companion logs, simulator ground truth).

Those files are appended to as things happen and may end in a torn line if a process died
mid-write; readers skip what does not parse instead of failing, so a report or a drill check
still sees everything that was recorded.
"""

from __future__ import annotations

import io
import json
import os
import sys
from pathlib import Path

from swarmot import files
from swarmot.files import FileRefused

MAX_JSONL_BYTES = 256 * files.MIB  # a whole file read at once (companion log, ground truth)
MAX_TAIL_READ = 16 * files.MIB  # read per call of JsonlTail.read_new; the rest waits for the next call


def read_jsonl(path: str | Path, limit: int = MAX_JSONL_BYTES) -> list[dict]:
    """Objects of a JSON-lines file; torn or non-object lines are skipped, a missing file is [].
    A FIFO, a device or a file over `limit` bytes raises `FileRefused` naming it."""
    out = []
    try:
        with files.open_input(path, limit, what="JSON-lines file") as raw:
            for line in io.TextIOWrapper(raw, encoding="utf-8", errors="replace"):
                line = line.strip()
                if not line:
                    continue
                try:
                    obj = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if isinstance(obj, dict):
                    out.append(obj)
    except FileRefused as exc:
        if not Path(path).exists():
            return []
        raise exc from None
    return out


def last_jsonl(path: str | Path) -> dict | None:
    """The last complete record of a JSON-lines file (reads only its tail)."""
    try:
        with files.open_input(path, sys.maxsize, what="JSON-lines file") as f:  # only the tail is read
            f.seek(0, os.SEEK_END)
            size = f.tell()
            f.seek(max(size - 4096, 0))
            lines = f.read().splitlines()
    except (OSError, FileRefused):
        return None
    for line in reversed(lines):
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            continue
        if isinstance(rec, dict):
            return rec
    return None


class JsonlTail:
    """Reads the records appended to a JSON-lines file since the last call (a live log).

    A line still being written (no newline yet) waits for the next call; a torn line that
    never parses is skipped, as `read_jsonl` does.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._offset = 0
        self._partial = b""

    def read_new(self) -> list[dict]:
        try:
            with files.open_input(self.path, sys.maxsize, what="JSON-lines file") as f:
                f.seek(self._offset)
                chunk = f.read(MAX_TAIL_READ)
        except (OSError, FileRefused):
            return []
        self._offset += len(chunk)
        lines = (self._partial + chunk).split(b"\n")
        self._partial = lines.pop()
        out = []
        for line in lines:
            try:
                obj = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError):
                continue
            if isinstance(obj, dict):
                out.append(obj)
        return out
