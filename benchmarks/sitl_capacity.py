"""How many simulated vehicles one process keeps at real time (``python3 benchmarks/sitl_capacity.py``).

For N vehicles in one asyncio loop (default 50 Hz physics, default telemetry rates, each vehicle
flying back and forth between random points), measure over a few seconds:

- achieved tick rate vs the nominal one, and tick lateness (mean / p99 / max, ms);
- CPU use of the simulator process (% of one core) and CPU per vehicle (ms per second);
- MAVLink messages sent per second.

Telemetry goes to a separate sink process that drains every vehicle's port, so the kernel path
is the real one. Lateness stays near zero while the loop has slack; once one tick's work
exceeds the period, ticks are late and the achieved rate falls: that is the capacity limit.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import random
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sitl.fleet import Fleet, FleetConfig  # noqa: E402
from sitl.vehicle import Result, VehicleConfig  # noqa: E402

SINK = r"""
import selectors, socket, sys
base, n = int(sys.argv[1]), int(sys.argv[2])
sel = selectors.DefaultSelector()
for i in range(1, n + 1):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", base + i)); s.setblocking(False)
    sel.register(s, selectors.EVENT_READ)
print("sink ready", flush=True)
while True:
    for key, _ in sel.select():
        try:
            while True:
                key.fileobj.recv(4096)
        except BlockingIOError:
            pass
"""


def free_base(n: int) -> int:
    rng = random.Random()
    for _ in range(200):
        base = rng.randrange(30000, 60000 - n)
        ok = True
        for i in range(1, n + 1):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                s.bind(("127.0.0.1", base + i))
            except OSError:
                ok = False
            finally:
                s.close()
            if not ok:
                break
        if ok:
            return base
    raise RuntimeError("no free port block")


async def measure(n: int, seconds: float, tick_hz: float) -> dict:
    base = free_base(n)
    sink = subprocess.Popen([sys.executable, "-c", SINK, str(base), str(n)], stdout=subprocess.PIPE, text=True)
    sink.stdout.readline()
    try:
        cfg = FleetConfig(vehicles=n, base_port=base, tick_hz=tick_hz, spacing=2.0,
                          vehicle=VehicleConfig(cruise_speed=12.0, accel=4.0, takeoff_alt=20.0))
        async with Fleet(cfg) as fleet:
            rng = random.Random(1)
            for vid in fleet.vehicle_ids:
                v = fleet.vehicle(vid)
                v.params.set("COM_DISARM_PRFLT", -1)
                assert v.arm() is Result.ACCEPTED and v.takeoff() is Result.ACCEPTED
            await asyncio.sleep(1.0)  # warm up: everyone climbing

            async def keep_flying():
                while True:
                    for vid in fleet.vehicle_ids:
                        v = fleet.vehicle(vid)
                        if v.in_air and v.horizontal_speed < 0.5:
                            p = fleet.frame.to_geo(rng.uniform(-300, 300), rng.uniform(-300, 300), 20.0)
                            v.goto(p.lat, p.lon, p.alt)
                    await asyncio.sleep(0.5)

            flyer = asyncio.create_task(keep_flying())
            fleet.stats.lates.clear()
            ticks0 = fleet.stats.ticks
            sent0 = sum(fleet.endpoint(v).sent_count for v in fleet.vehicle_ids)
            cpu0, wall0 = time.process_time(), time.monotonic()
            await asyncio.sleep(seconds)
            cpu1, wall1 = time.process_time(), time.monotonic()
            sent1 = sum(fleet.endpoint(v).sent_count for v in fleet.vehicle_ids)
            ticks1 = fleet.stats.ticks
            lates = sorted(fleet.stats.lates)
            flyer.cancel()
    finally:
        sink.kill()
        sink.wait()
    wall = wall1 - wall0
    cpu = cpu1 - cpu0
    return {
        "n": n,
        "rate": (ticks1 - ticks0) / wall,
        "late_mean_ms": 1000 * statistics.fmean(lates) if lates else 0.0,
        "late_p99_ms": 1000 * lates[int(0.99 * (len(lates) - 1))] if lates else 0.0,
        "late_max_ms": 1000 * lates[-1] if lates else 0.0,
        "cpu_pct": 100 * cpu / wall,
        "cpu_ms_per_vehicle_s": 1000 * cpu / wall / n,
        "msgs_per_s": (sent1 - sent0) / wall,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", default="1,10,25,50,100,250")
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--tick-hz", type=float, default=50.0)
    args = ap.parse_args()
    counts = [int(c) for c in args.counts.split(",")]
    print(f"sitl capacity: one process, {args.tick_hz:g} Hz physics, {os.cpu_count()} CPUs, {args.seconds:g} s per row")
    header = f"{'N':>5} {'tick Hz':>8} {'late mean':>10} {'late p99':>9} {'late max':>9} {'CPU %':>7} {'CPU ms/veh/s':>13} {'msg/s':>8}"
    print(header)
    print("-" * len(header))
    for n in counts:
        r = asyncio.run(measure(n, args.seconds, args.tick_hz))
        print(f"{r['n']:>5} {r['rate']:>8.1f} {r['late_mean_ms']:>8.2f}ms {r['late_p99_ms']:>7.2f}ms {r['late_max_ms']:>7.2f}ms "
              f"{r['cpu_pct']:>7.1f} {r['cpu_ms_per_vehicle_s']:>13.2f} {r['msgs_per_s']:>8.0f}", flush=True)


if __name__ == "__main__":
    main()
