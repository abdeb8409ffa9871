"""`swarmot solve`: allocate drones to waypoints from a utility file, or replay the paper's §IV."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarmot.allocation.methods import ALIASES, METHODS, PAPER_ETA, PENALTY_FREE, default_eta
from swarmot.cli import CliError, add_command

if TYPE_CHECKING:
    from swarmot.allocation import AllocationResult

# The solvers (numpy, scipy) and the input readers (numpy) are imported in `run`, not here:
# `swarmot solve --help` needs only the method names.

HELP = """Input files: JSON {"gamma": [[...]], "delta": [[...]], "row_bounds": [[lo, hi], ...],
"col_bounds": [...], "edges": [[true, ...]]} (only gamma is required), or CSV: one row per
drone, one column per waypoint, holding gamma (add --delta FILE.csv for delta).
Drones and waypoints are printed one-based, as in the paper."""


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(sub, "solve", description=__doc__, epilog=HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", nargs="?", type=Path, help="utilities as JSON or CSV")
    p.add_argument("--delta", type=Path, help="CSV of waypoint-side utilities delta")
    p.add_argument("--case-study", action="store_true", help="reproduce the paper's §IV case study")
    p.add_argument("--method", choices=(*METHODS, *ALIASES), default=None,
                   help=f"solver (default: {METHODS[0]}; admm for --case-study, the paper's own "
                        f"method; " + ", ".join(f"{a} = {m}" for a, m in ALIASES.items()) + ")")
    p.add_argument("--eta", type=float, default=None,
                   help=f"ADMM penalty (default: the method's own; paper's admm: {PAPER_ETA:g})")
    p.add_argument("--max-iterations", type=int, default=20_000)
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from swarmot.allocation import solve
    from swarmot.cli.solve_input import check_options, read_inputs

    if args.case_study == (args.file is not None):
        raise CliError("give a utility file or --case-study (one of the two)")
    check_options(args.eta, args.max_iterations)
    if args.case_study:
        args.method = args.method or "admm"
        return _case_study(args)
    args.method = args.method or METHODS[0]
    inputs = read_inputs(args.file, args.delta)
    result = solve(**inputs, method=args.method, eta=args.eta, max_iterations=args.max_iterations)
    if args.json:
        print(json.dumps(_as_json(result), indent=2))
    else:
        _print_result(f"{args.file.name} ({result.method})", result)
    return 0 if result.converged else 1


def _case_study(args: argparse.Namespace) -> int:
    from swarmot.allocation import case_study, solve

    runs: dict[str, dict[str, Any]] = {
        "printed delta + gamma matrix": dict(gamma=case_study.PRINTED_SUM),
        "printed delta and gamma": dict(gamma=case_study.GAMMA, delta=case_study.DELTA),
    }
    out: dict[str, Any] = {}
    for title, inputs in runs.items():
        result = solve(**inputs, method=args.method, eta=args.eta, max_iterations=args.max_iterations)
        exact = solve(**inputs, method="assignment")
        out[title] = {**_as_json(result), "exact_value": exact.value}
        if not args.json:
            eta = args.eta
            if eta is None and args.method not in PENALTY_FREE:
                eta = default_eta(args.method)
            how = args.method + (f", eta={eta:g}" if eta is not None else "")
            _print_result(f"Case study, {title} ({how})", result)
            print(f"  exact optimum (linear_sum_assignment): {exact.value:g}")
            if title.startswith("printed delta +"):
                paper = ", ".join(f"{i + 1}->{j + 1}" for i, j in enumerate(case_study.PAPER_ASSIGNMENT))
                match = tuple(result.assignment) == case_study.PAPER_ASSIGNMENT
                print(f"  paper reports UAV->waypoint {paper}: {'reproduced' if match else 'NOT reproduced'}")
            else:
                print("  (the printed delta + gamma is not their sum; this reading has tied optima)")
            print()
    if args.json:
        print(json.dumps(out, indent=2))
    return 0


def _print_result(title: str, result: AllocationResult) -> None:
    print(title)
    for i, j in enumerate(result.assignment):
        print(f"  drone {i + 1} -> " + (f"waypoint {j + 1}" if j >= 0 else "no waypoint"))
    status = "certified optimal" if result.converged else "NOT converged"
    print(f"  utility {result.value:g}, {status} (gap {result.gap:.2e}), "
          f"{result.iterations} iterations, {result.seconds * 1e3:.1f} ms")


def _as_json(result: AllocationResult) -> dict[str, Any]:
    return {
        "assignment": [int(j) for j in result.assignment],
        "value": result.value, "iterations": result.iterations, "converged": result.converged,
        "gap": result.gap, "bound": result.bound, "method": result.method, "seconds": result.seconds,
    }
