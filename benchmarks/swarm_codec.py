"""Swarm codec throughput and packet size; with --loss-sweep also the convergence-vs-loss table.

    python benchmarks/swarm_codec.py [--n 200000] [--signed-n 20000] [--loss-sweep]

Signed missions (`[signatures]`): µs per Ed25519 sign and verify (through `cryptography`), and
a whole signed packet made (`encode` with the signature) and checked (decode + verify + replay).
"""

from __future__ import annotations

import argparse
import time

from swarmot.swarm import PACKET_SIZE, Arrived, ReplayGuard, decode, encode, simulation
from swarmot.swarm.packet import SIGNED_PACKET_SIZE
from swarmot.swarm.signatures import Signatures, private_key_from_bytes, public_bytes, verify_packet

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


def bench_signed(n: int) -> None:
    keys = {d: private_key_from_bytes(bytes([d]) * 32) for d in range(1, 51)}
    public = {d: public_bytes(k) for d, k in keys.items()}
    signers = {d: Signatures.for_flight(1, bytes(16), public, k) for d, k in keys.items()}
    reports = [Arrived(1 + i % 50, i % 997, i) for i in range(1000)]
    start = time.perf_counter()
    proofs = [signers[r.drone].sign(r.kind, r.payload()) for r in (reports[i % 1000] for i in range(n))]
    sign_s = time.perf_counter() - start
    verifier = Signatures.for_flight(1, bytes(16), public)
    start = time.perf_counter()
    for i, proof in enumerate(proofs):
        r = reports[i % 1000]
        assert verifier.verify(r.drone, proof, r.kind, r.payload())
    verify_s = time.perf_counter() - start
    start = time.perf_counter()
    packets = [encode(reports[i % 1000], key=KEY, mission=1, sender=1 + i % 50, seq=i, signature=proofs[i])
               for i in range(n)]
    encode_s = time.perf_counter() - start
    guard = ReplayGuard()
    start = time.perf_counter()
    for data in packets:
        assert verify_packet(verifier, decode(data, KEY, mission=1, replay=guard, signed=True))
    check_s = time.perf_counter() - start
    print(f"signed packet size: {SIGNED_PACKET_SIZE} bytes ({PACKET_SIZE} + 64-byte Ed25519 signature)")
    print(f"Ed25519 sign: {sign_s / n * 1e6:.1f} us each; verify: {verify_s / n * 1e6:.1f} us each")
    print(f"signed packet: encode (signature given) {encode_s / n * 1e6:.2f} us; "
          f"decode + HMAC + replay + verify {check_s / n * 1e6:.1f} us each")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200_000)
    parser.add_argument("--signed-n", type=int, default=20_000)
    parser.add_argument("--loss-sweep", action="store_true")
    args = parser.parse_args()
    bench_codec(args.n)
    bench_signed(args.signed_n)
    if args.loss_sweep:
        simulation.main([])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
