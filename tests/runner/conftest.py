"""Fixtures for runner tests (helpers live in runner_support.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from .runner_support import write_small_mission


@pytest.fixture
def small_mission(tmp_path: Path) -> Path:
    return write_small_mission(tmp_path)
