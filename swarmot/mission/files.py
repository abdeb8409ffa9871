"""Reading mission-related files: the one place where an OSError becomes a MissionError.

The size limits of the files a mission is read from are stated here (docs/missions.md lists them).
"""

from __future__ import annotations

import hashlib
import reprlib
from pathlib import Path
from typing import Any

from swarmot import files
from swarmot.mission.model import MissionError

# The largest legal mission: MAX_WAYPOINTS (2,500) waypoints at about 120 bytes each (name,
# lat/lon to 14 digits, importance) is 300 KB; 512 KiB leaves room for comments and 255 drones'
# slots. tomllib is pure Python: its slowest input (an array of one-digit integers) takes 0.9 s
# per 512 KiB on the test machine, so the byte limit is what keeps a refusal under 2 s.
MAX_MISSION_BYTES = 512 * 1024
# A QGroundControl .plan (JSON, parsed in C) or .waypoints file spends far more bytes a waypoint
# (survey items, camera settings): 16 MiB.
MAX_IMPORT_BYTES = 16 * files.MIB
MAX_FILE_BYTES = 64 * files.MIB  # other inputs (`swarmot solve`'s JSON and CSV): keeps /dev/zero or a disk image out
UTF8_BOM = "\ufeff"


def read_text(path: Path, limit: int = MAX_FILE_BYTES, what: str = "file") -> str:
    """The file's UTF-8 text (a leading byte-order mark dropped), or a MissionError."""
    return read_text_and_digest(path, limit, what)[0]


def read_text_and_digest(path: Path, limit: int = MAX_FILE_BYTES, what: str = "file") -> tuple[str, str]:
    """The file's UTF-8 text and the SHA-256 (hex) of exactly the bytes it was decoded from."""
    data = read_bytes(path, limit, what)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MissionError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}); "
                           "is it a binary file?") from None
    if "\x00" in text:
        raise MissionError(f"{path}: not a text file (it holds NUL bytes)")
    return text.removeprefix(UTF8_BOM), hashlib.sha256(data).hexdigest()


def read_bytes(path: Path, limit: int = MAX_FILE_BYTES, what: str = "file") -> bytes:
    """The bytes of a regular file of at most `limit` bytes, or a MissionError naming the file
    (a FIFO, a device such as /dev/zero, a directory or a larger file: `swarmot.files`)."""
    return files.read_bytes(path, limit, MissionError, what)


_SHORT = reprlib.Repr()
_SHORT.maxlevel, _SHORT.maxlist, _SHORT.maxdict, _SHORT.maxstring, _SHORT.maxother = 2, 4, 4, 40, 40


def shown(value: Any) -> str:
    """A value as an error message shows it: short, on one line, whatever its size or depth
    (an integer of 400 digits, a list nested 100,000 deep, a string with newlines)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**15:
        return f"an integer of {len(str(abs(value))) if abs(value) < 10**4000 else 'thousands of'} digits"
    return _SHORT.repr(value)
