"""Allocator benchmark: iterations and time to a certified optimum, against the exact references.

    python3 benchmarks/allocator.py [--instances K] [--sizes 3x12,4x40,...] [--max-iterations N]

For each size, K random instances (gamma, delta uniform in [1, 10], as in the paper's §IV) are
solved by the paper's plain ADMM (eta = 10) until certified, by `linear_sum_assignment` and by
HiGHS, in the same run. "warm" re-solves after one event (the drone at row 0 visits its
waypoint, which leaves the network, and its distances change) from the previous iterate.
Optimality is checked for every instance: ADMM's value must equal the exact optimum.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from swarmot.allocation import DynamicAllocator, solve  # noqa: E402

DEFAULT_SIZES = "3x12,4x40,10x100,30x300,100x1000"


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def bench_size(n: int, m: int, instances: int, max_iterations: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    rows: dict[str, list[float]] = {k: [] for k in (
        "iters", "admm_s", "lsa_s", "highs_s", "warm_iters", "warm_s", "cold_iters")}
    optimal = certified = 0
    for _ in range(instances):
        gamma, delta = rng.uniform(1, 10, (n, m)), rng.uniform(1, 10, (n, m))
        exact, lsa_s = _timed(lambda: solve(gamma, delta, method="assignment"))
        _, highs_s = _timed(lambda: solve(gamma, delta, method="highs"))
        dyn = DynamicAllocator(range(n), range(m), gamma, delta)
        ok, admm_s = _timed(lambda: dyn.run(max_iterations))
        certified += ok
        optimal += abs(dyn.certificate.value - exact.value) <= 1e-6 * 20
        rows["iters"].append(dyn.iterations)
        rows["admm_s"].append(admm_s)
        rows["lsa_s"].append(lsa_s)
        rows["highs_s"].append(highs_s)
        # one event: drone 0 arrives at its waypoint; that column leaves, its gammas change
        visited = dyn.assignment()[0]
        j = dyn.waypoints.index(visited)
        g2, d2 = np.delete(gamma, j, axis=1), np.delete(delta, j, axis=1)
        g2[0] = rng.uniform(1, 10, m - 1)
        dyn.remove_waypoint(visited)
        dyn.set_utilities(gamma=g2)
        _, warm_s = _timed(lambda: dyn.run(max_iterations))
        rows["warm_iters"].append(dyn.iterations_since_change)
        rows["warm_s"].append(warm_s)
        cold = solve(g2, d2, max_iterations=max_iterations)
        rows["cold_iters"].append(cold.iterations)
    med = {k: statistics.median(v) for k, v in rows.items()}
    med.update(n=n, m=m, instances=instances, optimal=optimal, certified=certified,
               max_iters=max(rows["iters"]), ms_per_iter=1e3 * sum(rows["admm_s"]) / sum(rows["iters"]))
    return med


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instances", type=int, default=5)
    ap.add_argument("--sizes", default=DEFAULT_SIZES)
    ap.add_argument("--max-iterations", type=int, default=20_000)
    ap.add_argument("--seed", type=int, default=2024)
    args = ap.parse_args(argv)
    sizes = [tuple(int(x) for x in s.split("x")) for s in args.sizes.split(",")]
    print(f"Paper ADMM (eta=10) vs exact references; medians over {args.instances} instances "
          "(gamma, delta ~ U[1,10])")
    header = (f"{'size':>9} | {'iters':>6} {'max':>6} {'ms/it':>6} {'ADMM ms':>9} | {'LSA ms':>7} "
              f"{'HiGHS ms':>8} | {'warm it':>7} {'cold it':>7} {'warm ms':>8} | {'optimal':>8}")
    print(header)
    print("-" * len(header))
    for n, m in sizes:
        r = bench_size(n, m, args.instances, args.max_iterations, args.seed + n)
        print(f"{n:>4}x{m:<4} | {r['iters']:>6.0f} {r['max_iters']:>6.0f} {r['ms_per_iter']:>6.2f} "
              f"{1e3 * r['admm_s']:>9.1f} | {1e3 * r['lsa_s']:>7.2f} {1e3 * r['highs_s']:>8.1f} | "
              f"{r['warm_iters']:>7.0f} {r['cold_iters']:>7.0f} {1e3 * r['warm_s']:>8.1f} | "
              f"{r['optimal']:>3}/{r['instances']:<4}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
