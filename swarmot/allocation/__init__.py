"""The allocator: drones x waypoints by the paper's dynamic, distributed ADMM optimal transport.

`solve` (`solvers.py`) is the one-shot entry point, returning an `AllocationResult`;
`DynamicAllocator` (`dynamic.py`) is the long-lived solver a companion runs (Alg. 2).

The names below are imported on first use (PEP 562), not with the package: numpy and
scipy.optimize take about a second to import, and `swarmot ... --help`, the method names
(`methods.py`) and the swarm's pure cores must not pay for that.
"""

from __future__ import annotations

import importlib as _importlib
from typing import TYPE_CHECKING

_EXPORTS = {
    "AllocationResult": "solvers",
    "Certificate": "certificate",
    "DynamicAllocator": "dynamic",
    "METHODS": "methods",
    "Problem": "problem",
    "certify": "certificate",
    "default_bounds": "problem",
    "default_tolerance": "certificate",
    "greedy_routes": "greedy",
    "make_problem": "problem",
    "solve": "solvers",
}

__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # `X as X`: re-exported, for the type checker (imported for real by __getattr__)
    from swarmot.allocation.certificate import Certificate as Certificate
    from swarmot.allocation.certificate import certify as certify
    from swarmot.allocation.certificate import default_tolerance as default_tolerance
    from swarmot.allocation.dynamic import DynamicAllocator as DynamicAllocator
    from swarmot.allocation.greedy import greedy_routes as greedy_routes
    from swarmot.allocation.methods import METHODS as METHODS
    from swarmot.allocation.problem import Problem as Problem
    from swarmot.allocation.problem import default_bounds as default_bounds
    from swarmot.allocation.problem import make_problem as make_problem
    from swarmot.allocation.solvers import AllocationResult as AllocationResult
    from swarmot.allocation.solvers import solve as solve


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(_EXPORTS) | {n for n in globals() if n.startswith('__')})
