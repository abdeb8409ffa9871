"""The companion's pure parts stay pure: no sockets, no event loop, no clock, no MAVSDK, no
simulator, directly or through what they import; only the shells do I/O."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import swarmot.companion

from ..import_graph import DECISION_IO_MODULES as IO_MODULES
from ..import_graph import imported_modules, imported_roots

PACKAGE = Path(swarmot.companion.__file__).parent
PURE = ("core", "driver", "events", "settings", "battery", "phases", "planner", "build", "vehicle", "autopilots",
        "log_schema", "commands", "readiness", "link", "held", "view", "separation", "fence_guard", "connection_url")
SHELLS = ("process", "mavsdk_vehicle", "virtual_vehicle", "journal", "tlog",
          "sim_commands")  # the last: the twins' pure mapping onto the simulator (loads sitl)
NEVER_LOADED = ("socket", "asyncio", "selectors", "mavsdk", "pymavlink", "sitl")






def test_every_module_is_either_pure_or_a_shell():
    assert {p.stem for p in PACKAGE.glob("*.py")} - {"__init__"} == set(PURE) | set(SHELLS)


def test_pure_modules_import_no_io_and_no_shell():
    shells = {f"swarmot.companion.{s}" for s in SHELLS}
    for name in PURE:
        path = PACKAGE / f"{name}.py"
        assert not imported_roots(path) & IO_MODULES, (name, imported_roots(path) & IO_MODULES)
        assert not imported_modules(path) & shells, (name, imported_modules(path) & shells)


def test_pure_modules_load_no_io_module_even_indirectly():
    """Importing them (and everything they import: the swarm, the allocator, the mission
    loader) loads no socket, event loop, MAVSDK or simulator module."""
    code = ("import json, sys\n"
            + "".join(f"import swarmot.companion.{name}\n" for name in PURE)
            + f"print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {list(NEVER_LOADED)!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == []


def test_the_process_shell_loads_mavsdk_only_when_it_connects():
    code = "import sys, swarmot.companion.process; print(sorted(m for m in sys.modules if m.startswith('mavsdk')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
