"""Swarm codec throughput and packet size; with --loss-sweep also the convergence-vs-loss table.

    python benchmarks/swarm_codec.py [--n 200000] [--loss-sweep]
"""

from __future__ import annotations

import argparse
import time

from swarmot.swarm import PACKET_SIZE, Arrived, ReplayGuard, decode, encode, simulation

KEY = bytes(range(32))


def bench_codec(n: int) -> None:
    reports = [Arrived(i % 50, i % 997, i) for i in range(1000)]
    start = time.perf_counter()
    packets = [encode(reports[i % 1000], key=KEY, mission=1, sender=i % 50, seq=i) for i in range(n)]
    encode_s = time.perf_counter() - start
    guard = ReplayGuard()
    start = time.perf_counter()
    for data in packets:
        decode(data, KEY, mission=1, replay=guard)
    decode_s = time.perf_counter() - start
    print(f"packet size: {PACKET_SIZE} bytes (12-byte payload)")
    print(f"encode: {n / encode_s:,.0f} packets/s ({encode_s / n * 1e6:.2f} us each)")
    print(f"decode + verify + replay check: {n / decode_s:,.0f} packets/s ({decode_s / n * 1e6:.2f} us each)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200_000)
    parser.add_argument("--loss-sweep", action="store_true")
    args = parser.parse_args()
    bench_codec(args.n)
    if args.loss_sweep:
        simulation.main([])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
