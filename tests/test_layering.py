"""The house's ground floor stays pure: every pure core docs/architecture.md names
imports no sockets, event loop, processes, threads or MAVSDK, and no import runs back up.

Read from each file's AST (every `import`, also inside functions), not from what importing it
does, so a lazy import inside a function counts too. A module that must do I/O is listed below
as a documented shell, with what it may import and why; anything else in a core folder is pure.
(tests/swarm/test_swarm_layering.py holds the swarm to a stricter rule: no clock, stdlib only.)
"""

from __future__ import annotations

from pathlib import Path

import pytest

from .import_graph import IO_MODULES, imports

REPO = Path(__file__).resolve().parents[1]


# folder -> the swarmot packages (besides itself) it may import: lower floors only.
GROUND = {"swarmot.errors", "swarmot.files", "swarmot.geo",
          "swarmot.hexkey", "swarmot.jsonl", "swarmot.log_kinds", "swarmot.exit_codes"}
CORES: dict[str, set[str]] = {
    "swarmot/allocation": GROUND,
    "swarmot/swarm": GROUND,
    "swarmot/mission": GROUND | {"swarmot.swarm"},  # the protocol's defaults live once, in swarm/node.py
    "swarmot/audit": GROUND,
    "swarmot/companion": GROUND | {"swarmot.allocation", "swarmot.swarm", "swarmot.mission"},
    "swarmot/virtual": GROUND | {"swarmot.allocation", "swarmot.swarm", "swarmot.mission", "swarmot.audit",
                                 "swarmot.companion", "sitl"},  # the in-memory fleet: cores on the simulator
    "sitl": set(),  # the simulator stands alone: the runner depends on it, never the reverse
    "sitl/px4": set(),
    "sitl/ardupilot": set(),
}

# file -> (what it may import of IO_MODULES, why). Shells and twins around the pure cores.
SHELLS: dict[str, tuple[set[str], str]] = {
    "swarmot/swarm/transport.py": ({"socket", "asyncio"}, "the UDP radio (SwarmTransport)"),
    "swarmot/swarm/virtual_radio.py": ({"asyncio"}, "the radio's in-memory twin: deliveries are event-loop timers"),
    "swarmot/companion/mavsdk_vehicle.py": ({"asyncio", "mavsdk"}, "the autopilot link (MavsdkVehicle)"),
    "swarmot/companion/process.py": ({"asyncio", "signal"}, "the companion process: event loop, SIGTERM"),
    "swarmot/companion/virtual_vehicle.py": ({"asyncio"},
                                             "the vehicle's in-memory twin: the simulator on the loop's clock"),
    "sitl/cli.py": ({"asyncio", "signal", "socket"}, "the simulator process (socket: --bind-host resolves)"),
    "sitl/fleet.py": ({"asyncio"}, "N vehicles ticked in one event loop"),
    "sitl/links.py": ({"asyncio"}, "MAVLink over UDP or TCP"),
    "sitl/control.py": ({"socket", "asyncio"}, "the fault-injection socket (asyncio datagrams) and its client"),
    "sitl/mavsdk_sensor.py": ({"mavsdk"}, "reads the payload sensor through MAVSDK (a client-side helper)"),
}
# file -> packages it may import beyond its folder's floors, and why.
EXTRA_IMPORTS: dict[str, tuple[set[str], str]] = {
    "swarmot/companion/virtual_vehicle.py": ({"sitl"}, "the twin flies the simulator's PX4 in-process"),
    "swarmot/companion/sim_commands.py": ({"sitl"}, "the twins' mapping onto the simulator's PX4 body"),
    "swarmot/virtual/fleet.py": ({"swarmot.runner"},
                                 "runner/settings.py only (pure): it flies what `swarmot run` flies"),
}




def core_files(folder: str) -> list[Path]:
    return sorted((REPO / folder).glob("*.py"))


@pytest.mark.parametrize("folder", sorted(CORES))
def test_pure_cores_do_no_io(folder):
    problems = []
    for path in core_files(folder):
        rel = path.relative_to(REPO).as_posix()
        allowed = SHELLS.get(rel, (set(), ""))[0]
        io = {name.split(".")[0] for name in imports(path)} & IO_MODULES
        if io - allowed:
            problems.append(f"{rel} imports {sorted(io - allowed)}")
    assert not problems, ("pure cores must not do I/O (or list the module in SHELLS with a reason):\n"
                          + "\n".join(problems))


@pytest.mark.parametrize("folder", sorted(CORES))
def test_no_import_runs_back_up(folder):
    own = folder.replace("/", ".")
    own_package = own if own.startswith("swarmot") else "sitl"
    problems = []
    for path in core_files(folder):
        extra = EXTRA_IMPORTS.get(path.relative_to(REPO).as_posix(), (set(), ""))[0]
        for name in imports(path):
            parts = name.split(".")
            if parts[0] not in ("swarmot", "sitl"):
                continue
            target = ".".join(parts[:2]) if parts[0] == "swarmot" else "sitl"
            if target == own_package or target in CORES[folder] | extra or name in CORES[folder]:
                continue
            problems.append(f"{path.relative_to(REPO).as_posix()} imports {name}")
    assert not problems, "\n".join(problems)


def test_every_documented_shell_exists():
    missing = [rel for rel in SHELLS if not (REPO / rel).is_file()]
    assert not missing, f"SHELLS lists modules that are gone (update the list and docs/architecture.md): {missing}"


def test_the_ground_floor_imports_only_itself():
    for name in sorted(GROUND):
        path = REPO / (name.replace(".", "/") + ".py")
        io = {imported.split(".")[0] for imported in imports(path)} & IO_MODULES
        assert not io, f"{name} imports {sorted(io)}"
        above = {imported for imported in imports(path) if imported.split(".")[0] in ("swarmot", "sitl")
                 and ".".join(imported.split(".")[:2]) not in GROUND}
        assert not above, f"{name} imports {sorted(above)}"
