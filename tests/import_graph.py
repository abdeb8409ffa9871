"""What a source file imports, read from its syntax tree (nothing is imported): the one
reader the layering tests share."""

from __future__ import annotations

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# What a pure core may not import: sockets, event loops, processes, threads, signals, MAVSDK.
IO_MODULES = frozenset({"socket", "selectors", "asyncio", "subprocess", "multiprocessing", "threading", "signal",
                        "mavsdk"})
# The decision floors (the swarm protocol, the companion's decisions) also read no clock (the
# time comes in as an argument) and speak no MAVLink (that is the vehicle shell's).
DECISION_IO_MODULES = IO_MODULES | {"time", "pymavlink"}


def imports(path: Path) -> set[str]:
    """Absolute dotted names of everything `path` imports (relative imports resolved)."""
    package = list(path.relative_to(REPO).with_suffix("").parts[:-1])
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):  # `from a.b import c` counts as a.b.c (c may be a module)
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            names |= {f"{module}.{alias.name}" for alias in node.names}
    return names


def imported_roots(path: Path) -> set[str]:
    """Top-level packages of the absolute imports (`os`, `swarmot`, ...)."""
    roots = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def imported_modules(path: Path) -> set[str]:
    """Modules named by absolute imports (`from a.b import c` counts as a.b)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
    return names
