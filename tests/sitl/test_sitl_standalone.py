"""The simulator stands alone: nothing in sitl/ imports swarmot (the runner depends on sitl,
never the reverse), so the vehicles the companion is tested against share no code with it."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import sitl

PACKAGE = Path(sitl.__file__).resolve().parent


def _imports_swarmot(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.split(".")[0] == "swarmot"]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] == "swarmot":
                found.append(node.module)
    return found


def test_no_sitl_module_imports_swarmot():
    modules = sorted(PACKAGE.rglob("*.py"))
    assert len(modules) > 20
    offenders = {str(p.relative_to(PACKAGE)): names for p in modules if (names := _imports_swarmot(p))}
    assert offenders == {}


def test_importing_every_sitl_module_loads_no_swarmot():
    """Also catches imports the syntax scan cannot see (importlib, __import__)."""
    code = (
        "import importlib, pkgutil, sys, sitl\n"
        "for m in pkgutil.walk_packages(sitl.__path__, 'sitl.'):\n"
        "    if m.name != 'sitl.__main__':\n"
        "        importlib.import_module(m.name)\n"
        "print(sorted(n for n in sys.modules if n == 'swarmot' or n.startswith('swarmot.')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=PACKAGE.parent, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_the_simulator_frame_agrees_with_the_companion_frame():
    """sitl.geo is the simulator's own copy of the frame: "100 m east" must mean the same
    on both sides of the MAVLink link (away from the antimeridian, which only the
    companion's frame wraps)."""
    import sitl.geo as sim
    import swarmot.geo as companion

    for lat, lon, alt in [(47.397742, 8.545594, 488.0), (-33.9, 151.2, 0.0), (64.1, -21.9, 30.0)]:
        s, c = sim.LocalFrame(sim.GeoPoint(lat, lon, alt)), companion.LocalFrame(companion.GeoPoint(lat, lon, alt))
        for east, north, up in [(100.0, 0.0, 0.0), (-2500.0, 1800.0, 40.0), (7.5, -9000.0, 120.0)]:
            a, b = s.to_geo(east, north, up), c.to_geo(east, north, up)
            assert (a.lat, a.lon, a.alt) == (b.lat, b.lon, b.alt)
            assert s.to_enu(a) == c.to_enu(b)
