"""Shared fixture: write variants of a mission file next to a valid key file."""

from __future__ import annotations

from pathlib import Path

import pytest

from .mission_texts import KEY_HEX


@pytest.fixture
def write_mission(tmp_path: Path):
    """Write `text` as tmp/m.toml next to a valid key file and return its path."""
    (tmp_path / "k.key").write_text(KEY_HEX + "\n")

    def write(text: str, name: str = "m.toml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return write
