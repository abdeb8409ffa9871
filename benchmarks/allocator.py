"""Allocator benchmark: rounds and time to a certified optimum, every method on the same instances.

    python3 benchmarks/allocator.py [--instances K] [--large-instances K] [--sizes 4x40,...]
                                    [--suites uniform,distance,ties,clustered,two-clusters]
                                    [--methods admm,admm-bellman-ford,auction,pruned-admm]
                                    [--no-warm] [--workers 2]

Suites (all with each drone taking exactly one waypoint, waypoints optional):

- uniform:  gamma, delta ~ U[1, 10] (the paper's §IV);
- distance: drones and waypoints uniform in a 1 km square, gamma from distance
            (`utilities.gamma_from_distance`, scale = the square's diagonal), delta from a
            per-waypoint importance U[0, 1] (`delta_from_importance`, weight 2);
- ties:     gamma, delta integers in [1, 10], so optima are massively tied;
- clustered: every drone starts on one take-off field, a 50 m square in a corner of the
            1 km square the waypoints are spread over; utility 100 - distance / 10 (m), as
            in issue #14. Every drone wants the same waypoints, so their prices have to be
            found through long chains of drones that are nearly indifferent between two;
- two-clusters: the same with half the drones on a second field in the opposite corner;
- clustered-10m: the first with a 10 m field (closer to ties, harder still).

Methods: the paper's plain ADMM (eta = 10, iterations capped: "not certified within cap" is
reported as such), the default `admm-bellman-ford` ("ADMM+BF": the pruned ADMM with the
cycle-cancelling price relaxation beside it, one pass per round), the pruned ADMM alone
(`pruned-admm`, not run unless asked), the distributed auction baseline (Bertsekas,
eps-scaling, synchronous rounds) and `linear_sum_assignment`. Iterations are synchronous
rounds (one exchange of messages in the swarm); "+pass" is the median number of price passes
the certificate checks ran on top of them (each also an exchange between neighbours). Every
result is checked: "optimal" counts instances whose value equals the exact optimum (LSA). The
LSA row's rounds are the chain length: the price passes that prove its optimum from scratch.

Warm: after the cold solve, three events in turn, each re-solved from the previous iterate
(`DynamicAllocator`; the auction from its previous prices): "visit" (drone 0 reaches its
waypoint, which leaves the network; drone 0's utilities change as it now starts there),
"change" (another drone's utilities change) and "leave" (a drone drops out).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from multiprocessing import Pool
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from swarmot.allocation import DynamicAllocator, make_problem, solve
from swarmot.allocation.admm import ADMMState, admm_step
from swarmot.allocation.auction import EPS_FACTOR, solve_auction
from swarmot.allocation.certificate import default_tolerance
from swarmot.allocation.dense_certifier import DenseCertifier
from swarmot.allocation.methods import PAPER_ETA
from swarmot.allocation.price_certificate import PriceCertifier
from swarmot.allocation.pruning import EdgeLayout, kept_edges, utility_spread
from swarmot.allocation.utilities import delta_from_importance, gamma_from_distance

DEFAULT_SIZES = "4x40,10x100,30x300,100x1000"
SUITES = ("uniform", "distance", "ties", "clustered", "two-clusters", "clustered-10m")
DEFAULT_SUITES = ("uniform", "distance", "ties", "clustered", "two-clusters")
METHODS = ("admm", "admm-bellman-ford", "auction", "pruned-admm")
DEFAULT_METHODS = ("admm", "admm-bellman-ford", "auction")
DYNAMIC = ("admm-bellman-ford", "pruned-admm", "admm")  # re-solved warm by DynamicAllocator
SIDE = 1000.0
FIELD = {"clustered": 50.0, "two-clusters": 50.0, "clustered-10m": 10.0}  # take-off field side, m
EVENTS = ("visit", "change", "leave")


class Instance:
    """One random instance that can replay the events (positions kept for the distance suite)."""

    def __init__(self, suite: str, n: int, m: int, rng: np.random.Generator) -> None:
        self.suite, self.rng = suite, rng
        if suite in FIELD:
            self.fields = self.field_of(n)
            self.drones = np.array([self.in_field(k) for k in self.fields])
            self.waypoints = rng.uniform(0, SIDE, (m, 2))
            self.gamma = self.clustered_gamma(self.drones)
            self.delta = np.zeros_like(self.gamma)
        elif suite == "distance":
            self.drones = rng.uniform(0, SIDE, (n, 2))
            self.waypoints = rng.uniform(0, SIDE, (m, 2))
            self.gamma = gamma_from_distance(self.drones, self.waypoints, distance_scale=SIDE * np.sqrt(2))
            self.delta = delta_from_importance(n, rng.uniform(0, 1, m), importance_weight=2.0)
        else:
            self.gamma, self.delta = self.row(n, m), self.row(n, m)

    def field_of(self, n: int) -> np.ndarray:
        """Which take-off field each drone starts on (0, or 1 for the second half)."""
        return (np.arange(n) >= (n + 1) // 2).astype(int) if self.suite == "two-clusters" else np.zeros(n, int)

    def in_field(self, field: int) -> np.ndarray:
        side = FIELD[self.suite]
        corner = np.zeros(2) if field == 0 else np.full(2, SIDE - side)
        return corner + self.rng.uniform(0, side, 2)

    def clustered_gamma(self, drones: np.ndarray) -> np.ndarray:
        """100 - distance / 10: `gamma_from_distance` with scale 1 km and weight 100."""
        return gamma_from_distance(drones, self.waypoints, distance_scale=SIDE, distance_weight=100.0)

    def row(self, n: int, m: int) -> np.ndarray:
        if self.suite == "ties":
            return self.rng.integers(1, 11, (n, m)).astype(float)
        return self.rng.uniform(1, 10, (n, m))

    def new_gamma_row(self, i: int, position: np.ndarray | None = None) -> np.ndarray:
        m = self.gamma.shape[1]
        if self.suite in FIELD:  # a drone that moved, to a waypoint or elsewhere on its field
            self.drones[i] = self.in_field(self.fields[i]) if position is None else position
            return self.clustered_gamma(self.drones[i : i + 1])[0]
        if self.suite != "distance":
            return self.row(1, m)[0]
        self.drones[i] = self.rng.uniform(0, SIDE, 2) if position is None else position
        return gamma_from_distance(self.drones[i : i + 1], self.waypoints, distance_scale=SIDE * np.sqrt(2))[0]

    def remove_waypoint(self, j: int) -> None:
        self.gamma, self.delta = np.delete(self.gamma, j, axis=1), np.delete(self.delta, j, axis=1)
        if self.suite == "distance" or self.suite in FIELD:
            self.waypoints = np.delete(self.waypoints, j, axis=0)

    def remove_drone(self, i: int) -> None:
        self.gamma, self.delta = np.delete(self.gamma, i, axis=0), np.delete(self.delta, i, axis=0)
        if self.suite == "distance" or self.suite in FIELD:
            self.drones = np.delete(self.drones, i, axis=0)
        if self.suite in FIELD:
            self.fields = np.delete(self.fields, i)


def _exact(gamma: np.ndarray, delta: np.ndarray) -> tuple[float, float]:
    result = solve(gamma, delta, method="assignment")
    return result.value, result.seconds


def chain_passes(gamma: np.ndarray, delta: np.ndarray) -> int:
    """Price passes the certificate's relaxation needs to prove LSA's optimum from "taken
    waypoints cost anything" (the last pass finds nothing left to lower): the length of the
    chains of nearly indifferent drones that the prices hang on, a floor for any method whose
    information moves one link per exchange."""
    problem = make_problem(gamma, delta)
    matrix = solve(gamma, delta, method="assignment").matrix
    assignment = np.where(matrix.any(axis=1), np.argmax(matrix, axis=1), -1)
    certifier = PriceCertifier(problem, EdgeLayout.build(kept_edges(problem)))
    cert = certifier.certify(assignment, np.zeros(problem.shape[1]), default_tolerance(problem), passes=100_000)
    return certifier.passes if cert.certified else -1


def _is_optimal(value: float, exact: float, gamma: np.ndarray, delta: np.ndarray) -> bool:
    return abs(value - exact) <= 1e-6 * max(1.0, float(np.max(np.abs(gamma + delta))))


def paper_ms_per_iteration(gamma: np.ndarray, delta: np.ndarray, rounds: int) -> float:
    """The paper ADMM's cost of one round (step plus certificate check), setup excluded.

    Runs from a cold start until certified or `rounds` rounds: at 100 x 1,000 a capped run
    of thousands of rounds would take minutes, and its rounds all cost the same.
    """
    problem = make_problem(gamma, delta)
    tol = default_tolerance(problem)
    checker = DenseCertifier(problem)
    dense = ADMMState.zeros(problem.shape)
    started = time.perf_counter()
    for done in range(1, rounds + 1):  # noqa: B007 - the rounds run, read after the loop
        dense = admm_step(problem, dense, PAPER_ETA)
        if checker.certify(dense.plan, dense.alpha, tol).certified:
            break
    return 1e3 * (time.perf_counter() - started) / done


def run_instance(task: tuple[str, int, int, int, int, tuple[str, ...], bool]) -> dict:
    suite, n, m, seed, admm_cap, methods, warm = task
    rng = np.random.default_rng(seed)
    inst = Instance(suite, n, m, rng)
    out: dict = {}
    exact, lsa_s = _exact(inst.gamma, inst.delta)
    out["lsa"] = dict(iters=0, certified=True, optimal=True, seconds=lsa_s, setup=0.0, warm={},
                      chain=chain_passes(inst.gamma, inst.delta))
    for method in methods:
        r = solve(inst.gamma, inst.delta, method=method, max_iterations=admm_cap if method == "admm" else 20_000)
        # Rounds with their certificate checks (the pruned methods' on their schedule), setup apart.
        per_iteration = (paper_ms_per_iteration(inst.gamma, inst.delta, 20 if n * m >= 100_000 else 200)
                         if method == "admm" else 1e3 * (r.seconds - r.setup_seconds) / max(r.iterations, 1))
        out[method] = dict(iters=r.iterations, certified=r.converged, seconds=r.seconds,
                           setup=r.setup_seconds, ms_it=per_iteration, passes=r.check_passes,
                           optimal=r.converged and _is_optimal(r.value, exact, inst.gamma, inst.delta), warm={})
    # Warm re-solves: the ADMM methods (the paper's capped) through DynamicAllocator, the
    # auction from its previous prices.
    if not warm:
        return dict(suite=suite, n=n, m=m, results=out)
    dyn = {k: DynamicAllocator(range(n), range(m), inst.gamma, inst.delta, method=k)
           for k in DYNAMIC if k in methods}
    driver = next(iter(dyn.values()), None)  # the first of DYNAMIC run: its answers drive the events
    for k, d in dyn.items():
        d.run(admm_cap if k == "admm" else 20_000)
    problem = make_problem(inst.gamma, inst.delta)
    prices = solve_auction(problem, default_tolerance(problem)).prices if "auction" in methods else None
    for event in EVENTS:
        if driver is None:
            break
        assignment = driver.assignment()
        drones, waypoints = driver.drones, driver.waypoints
        if event == "visit":
            visited = assignment[drones[0]]
            j = waypoints.index(visited)
            position = inst.waypoints[j].copy() if suite == "distance" or suite in FIELD else None
            inst.remove_waypoint(j)
            prices = None if prices is None else np.delete(prices, j)
            inst.gamma[0] = inst.new_gamma_row(0, position)

            def after_visit(d: DynamicAllocator) -> None:  # applied below, in this same iteration
                d.remove_waypoint(visited)  # noqa: B023
                d.set_utilities(gamma=inst.gamma)

            apply: Callable[[DynamicAllocator], object] = after_visit
        elif event == "change":
            i = int(rng.integers(1, len(drones)))
            inst.gamma[i] = inst.new_gamma_row(i)
            apply = lambda d: d.set_utilities(gamma=inst.gamma)  # noqa: E731
        else:
            i = int(rng.integers(1, len(drones)))
            leaving = drones[i]
            inst.remove_drone(i)
            apply = lambda d: d.remove_drone(leaving)  # noqa: E731, B023
        exact, _ = _exact(inst.gamma, inst.delta)
        for k, d in dyn.items():
            if k == "admm" and event != "visit":
                continue
            if k == "admm" and not d.converged:
                continue
            apply(d)
            started = time.perf_counter()
            d.run(admm_cap if k == "admm" else 20_000)
            seconds = time.perf_counter() - started
            cert = d.certificate
            out[k]["warm"][event] = dict(
                iters=d.iterations_since_change, seconds=seconds, certified=d.converged,
                optimal=d.converged and cert is not None and _is_optimal(cert.value, exact, inst.gamma, inst.delta))
        if prices is None:
            continue
        problem = make_problem(inst.gamma, inst.delta)
        tol = default_tolerance(problem)
        eps_start = utility_spread(problem) / EPS_FACTOR**3
        started = time.perf_counter()
        auction = solve_auction(problem, tol, prices=prices, eps_start=eps_start)
        prices = auction.prices
        out["auction"]["warm"][event] = dict(
            iters=auction.rounds, seconds=time.perf_counter() - started,
            certified=auction.certificate.certified,
            optimal=auction.certificate.certified
            and _is_optimal(auction.certificate.value, exact, inst.gamma, inst.delta))
    return dict(suite=suite, n=n, m=m, results=out)


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def summarise(rows: list[dict], cap: int, methods: tuple[str, ...]) -> list[str]:
    lines = []
    names = {"admm": "paper ADMM", "admm-bellman-ford": "ADMM+BF", "pruned-admm": "pruned ADMM",
             "auction": "auction", "lsa": "LSA (exact)"}
    for method in (*methods, "lsa"):
        res = [r["results"][method] for r in rows]
        k = len(res)
        cert = sum(r["certified"] for r in res)
        opt = sum(r["optimal"] for r in res)
        iters = [r["iters"] for r in res]
        seconds = [r["seconds"] for r in res]
        setups = [r["setup"] for r in res]
        if method == "lsa":
            chains = [r["chain"] for r in res]
            cold = (f"{_median(chains):>7.0f} {max(chains):>6d} {'-':>5} {k:>3}/{k:<3} {k:>3}/{k:<3} {'-':>6} {'-':>6} "
                    f"{1e3 * _median(seconds):>8.2f}")
        else:
            ms_it = _median([r["ms_it"] for r in res])
            passes = _median([r["passes"] for r in res])
            cold = (f"{_median(iters):>7.0f} {max(iters):>6d} {passes:>5.0f} {cert:>3}/{k:<3} {opt:>3}/{k:<3} "
                    f"{ms_it:>6.2f} {1e3 * _median(setups):>6.1f} {1e3 * _median(seconds):>8.1f}")
            if cert < k:
                cold += (f"  ({k - cert} not certified within cap {cap})" if method == "admm"
                         else f"  ({k - cert} NOT CERTIFIED)")
        warm_parts = []
        for event in EVENTS:
            w = [r["warm"][event] for r in res if event in r["warm"]]
            if not w:
                warm_parts.append(f"{'-':>6}")
                continue
            ok = all(x["optimal"] for x in w)
            mark = "" if ok else "!"
            warm_parts.append(f"{_median([x['iters'] for x in w]):>5.0f}{mark:1}")
        warm_all = [x for r in res for x in r["warm"].values()]
        warm_ms = f"{1e3 * _median([x['seconds'] for x in warm_all]):>7.1f}" if warm_all else f"{'-':>7}"
        warm_ok = f"{sum(x['optimal'] for x in warm_all):>3}/{len(warm_all):<3}" if warm_all else f"{'-':>7}"
        lines.append(f"{'':>10}{names[method]:<12} {cold} | {' '.join(warm_parts)} {warm_ms} {warm_ok}")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instances", type=int, default=5, help="instances per size below 100x1000")
    ap.add_argument("--large-instances", type=int, default=5, help="instances at 100x1000 and up")
    ap.add_argument("--sizes", default=DEFAULT_SIZES)
    ap.add_argument("--suites", default=",".join(DEFAULT_SUITES), help=f"any of {', '.join(SUITES)}")
    ap.add_argument("--methods", default=",".join(DEFAULT_METHODS),
                    help=f"distributed methods to run (LSA always runs): any of {', '.join(METHODS)}")
    ap.add_argument("--no-warm", action="store_true", help="cold solves only (no warm events)")
    ap.add_argument("--admm-cap", type=int, default=3000, help="iteration cap for the paper's ADMM")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=2024)
    args = ap.parse_args(argv)
    sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes.split(",")]
    suites = args.suites.split(",")
    methods = tuple("admm-bellman-ford" if k == "fast" else k for k in args.methods.split(","))
    for name, allowed, given in (("suite", SUITES, suites), ("method", METHODS, methods)):
        unknown = sorted(set(given) - set(allowed))
        if unknown:
            ap.error(f"unknown {name}(s) {', '.join(unknown)}; choose from {', '.join(allowed)}")
    tasks = []
    for suite in suites:
        for n, m in sizes:
            count = args.large_instances if n * m >= 100_000 else args.instances
            tasks += [(suite, n, m, args.seed + 1000 * n + k, args.admm_cap, methods, not args.no_warm)
                      for k in range(count)]
    started = time.perf_counter()
    solve(np.ones((1, 1)), method="assignment")  # imports scipy before the workers fork: LSA's times exclude it
    with Pool(args.workers) as pool:
        done = pool.map(run_instance, sorted(tasks, key=lambda t: -t[1] * t[2]), chunksize=1)
    print("Allocator benchmark: rounds (synchronous iterations) and time to a CERTIFIED optimum;")
    print("medians over instances; 'cert' = certified, 'opt' = value equals the LSA optimum;")
    print("warm = rounds to re-certify after one event (visit / change / leave; '!' = a non-optimal result);")
    print(f"paper ADMM: eta = 10, cap {args.admm_cap} iterations, warm shown for 'visit' only.")
    print("+pass: median price passes of the certificate checks per cold solve, on top of the rounds.")
    print("LSA's 'cold it' (max): passes the price relaxation needs to prove LSA's optimum from scratch,")
    print("the chain every price has to travel (a link per round; ADMM+BF's walks along pointers carry falls")
    print("further within a round under its round model, see cycle_cancelling.py).")
    print("ms/it: one round of the cold solve, its certificate checks included (ADMM+BF, pruned: checked on")
    print("their schedule, every round at first, then every other; the paper ADMM at 100x1000 over its")
    print("first 20 rounds; auction: per round of its run), setup excluded (pruning, tables: the")
    print("'setup' column, once per network); cold ms and warm ms are wall time including setup")
    print(f"(warm: the rebuild after the change). {args.workers} worker(s) on this machine's cores.")
    header = (f"{'size':>9} {'method':<12} {'cold it':>7} {'max':>6} {'+pass':>5} {'cert':>7} {'opt':>7} {'ms/it':>6} "
              f"{'setup':>6} {'cold ms':>8} | {'visit':>6} {'change':>6} {'leave':>6} {'warm ms':>7} "
              f"{'warm ok':>7}")
    for suite in suites:
        print()
        print(f"suite: {suite}")
        print(header)
        print("-" * len(header))
        for n, m in sizes:
            rows = [d for d in done if d["suite"] == suite and (d["n"], d["m"]) == (n, m)]
            lines = summarise(rows, args.admm_cap, methods)
            lines[0] = f"{n:>4}x{m:<4}" + lines[0][9:]
            lines[0] = lines[0][:10] + lines[0][10:]
            print("\n".join(lines), flush=True)
    print(f"\n{len(tasks)} instances in {time.perf_counter() - started:.0f} s on {args.workers} worker(s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
