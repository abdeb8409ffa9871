"""Reading mission-related files: the one place where an OSError becomes a MissionError."""

from __future__ import annotations

from pathlib import Path

from swarmot.mission.model import MissionError


def read_text(path: Path) -> str:
    """The file's UTF-8 text, or a MissionError naming the file and what went wrong."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MissionError(f"{path}: file not found") from None
    except UnicodeDecodeError as exc:
        raise MissionError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise MissionError(f"{path}: cannot read: {exc.strerror or exc}") from None
