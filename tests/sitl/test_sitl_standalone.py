"""The simulator stands alone: nothing in sitl/ imports swarmot (the runner depends on sitl,
never the reverse), so the vehicles the companion is tested against share no code with it."""

from __future__ import annotations

import ast
import subprocess
import sys
import types
from pathlib import Path

import pytest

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


def _public(module) -> set[str]:
    """What a module defines and exports (not what it imports)."""
    return {name for name, value in vars(module).items()
            if not name.startswith("_") and not isinstance(value, types.ModuleType)
            and getattr(value, "__module__", module.__name__) == module.__name__}


def test_the_simulator_geo_has_the_companion_geos_public_names():
    """sitl.geo is the simulator's own copy of swarmot.geo (it must not import it): the same
    functions and constants, so neither drifts without this failing (issue #24: only one had
    wrap_longitude)."""
    import sitl.geo as sim
    import swarmot.geo as companion

    assert _public(sim) == _public(companion) == {"WGS84_A", "WGS84_E2", "GeoPoint", "LocalFrame", "wrap_longitude"}
    assert (sim.WGS84_A, sim.WGS84_E2) == (companion.WGS84_A, companion.WGS84_E2)


@pytest.mark.parametrize("home", [(47.397742, 8.545594, 488.0), (-33.9, 151.2, 0.0), (64.1, -21.9, 30.0),
                                  (-16.5, 179.9995, 10.0), (65.8, -179.999, 0.0), (0.0, 180.0, 0.0)])
def test_the_simulator_frame_agrees_with_the_companion_frame(home):
    """"100 m east" means the same on both sides of the MAVLink link, also for a home next to
    the antimeridian, where both frames wrap the longitude."""
    import sitl.geo as sim
    import swarmot.geo as companion

    lat, lon, alt = home
    s, c = sim.LocalFrame(sim.GeoPoint(lat, lon, alt)), companion.LocalFrame(companion.GeoPoint(lat, lon, alt))
    for east, north, up in [(100.0, 0.0, 0.0), (-2500.0, 1800.0, 40.0), (7.5, -9000.0, 120.0), (300.0, 5.0, 0.0)]:
        a, b = s.to_geo(east, north, up), c.to_geo(east, north, up)
        assert (a.lat, a.lon, a.alt) == (b.lat, b.lon, b.alt)
        assert -180.0 <= a.lon <= 180.0
        assert s.to_enu(a) == c.to_enu(b)
        assert s.to_enu(a) == pytest.approx((east, north, up), abs=1e-6)
    for point in [(lat, -179.9999, 5.0), (lat, 179.9999, 5.0), (lat, lon + 360.0, 0.0)]:
        assert s.to_enu(sim.GeoPoint(*point)) == c.to_enu(companion.GeoPoint(*point))


@pytest.mark.parametrize("lon", [-540.0, -190.0, -180.0, -179.5, 0.0, 179.5, 180.0, 180.5, 359.0, 725.25])
def test_both_wrap_longitude_alike(lon):
    import sitl.geo as sim
    import swarmot.geo as companion

    assert sim.wrap_longitude(lon) == companion.wrap_longitude(lon)
    assert -180.0 <= sim.wrap_longitude(lon) <= 180.0
