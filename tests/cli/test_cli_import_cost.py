"""`swarmot --help` and `swarmot <command> --help` answer at once: they import neither numpy,
scipy nor MAVSDK (about a second together), and `swarmot --help` no subcommand module."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from swarmot.cli import SUBCOMMANDS, SUMMARIES

REPO = Path(__file__).resolve().parents[2]
HEAVY = ("numpy", "scipy", "mavsdk", "matplotlib")
PROBE = """
import json, sys
from swarmot.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print(json.dumps(sorted(sys.modules)))
"""


def loaded_by(*argv: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, cwd=REPO,
                         timeout=60, check=True)
    return set(json.loads(out.stdout.splitlines()[-1]))


def test_every_command_has_a_summary():
    assert list(SUMMARIES) == SUBCOMMANDS


def test_top_level_help_imports_no_subcommand_module_and_nothing_heavy():
    loaded = loaded_by("--help")
    assert {m.split(".")[0] for m in loaded} & set(HEAVY) == set()
    assert not [m for m in loaded if m.startswith("swarmot.cli.")]


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_command_help_imports_nothing_heavy(command):
    loaded = loaded_by(command, "--help")
    assert f"swarmot.cli.{command.replace('-', '_')}" in loaded
    assert sorted({m.split(".")[0] for m in loaded} & set(HEAVY)) == []
    others = {f"swarmot.cli.{c.replace('-', '_')}" for c in SUBCOMMANDS if c != command}
    assert loaded & others <= {"swarmot.cli.checks"}, loaded & others
