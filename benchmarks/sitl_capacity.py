"""How many simulated vehicles one process keeps at real time (``python3 benchmarks/sitl_capacity.py``).

For N vehicles in one asyncio loop (default 50 Hz physics, each vehicle flying back and forth
between random points), for each autopilot personality, measure over a few seconds:

- achieved tick rate vs the nominal one, and tick lateness (mean / p99 / max, ms);
- CPU use of the simulator process (% of one core) and CPU per vehicle (ms per second);
- MAVLink messages sent per second.

Telemetry goes to a separate sink process that drains every vehicle, so the kernel path is the
real one. PX4 streams its default set over UDP from boot. ArduCopter streams nothing until
asked, so the sink connects to every vehicle's TCP port and asks for what a MAVSDK companion
asks for once it has set its rates (REQUEST_DATA_STREAM ALL at 4 Hz, POSITION at 10 Hz,
EXTENDED_SYS_STATE at 1 Hz). Lateness stays near zero while the loop has slack; once one
tick's work exceeds the period, ticks are late and the achieved rate falls: the capacity limit.

``--gcs`` (PX4) measures each row twice, without and with every vehicle's GCS link streaming
to one more sink port (``swarmot run --gcs``: PX4's "normal" mode rates), to show what a
ground station watching the swarm costs the loop.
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

from sitl.ardupilot.modes import CopterMode
from sitl.config import VehicleConfig
from sitl.fleet import Fleet, FleetConfig
from sitl.multicopter import Result
from swarmot.ports import pick_ports

UDP_SINK = r"""
import selectors, socket, sys
base, n = int(sys.argv[1]), int(sys.argv[2])
sel = selectors.DefaultSelector()
for port in [base + i for i in range(1, n + 1)] + [int(p) for p in sys.argv[3:]]:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port)); s.setblocking(False)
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

TCP_SINK = r"""
import os, selectors, socket, sys
os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import ardupilotmega as mavlink
base, n = int(sys.argv[1]), int(sys.argv[2])
sel = selectors.DefaultSelector()
for i in range(1, n + 1):
    s = socket.create_connection(("127.0.0.1", base + 10 * (i - 1)))
    mav = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    for msg in (mav.request_data_stream_encode(i, 1, 0, 4, 1), mav.request_data_stream_encode(i, 1, 6, 10, 1),
                mav.command_long_encode(i, 1, 511, 0, 245, 1_000_000, 0, 0, 0, 0, 0)):
        s.sendall(msg.pack(mav))
    s.setblocking(False)
    sel.register(s, selectors.EVENT_READ)
print("sink ready", flush=True)
while True:
    for key, _ in sel.select():
        try:
            while key.fileobj.recv(65536):
                pass
        except BlockingIOError:
            pass
"""


def free_base(n: int, autopilot: str) -> int:
    """PX4: vehicle i on base + i (UDP); ArduPilot: instance k on base + 10 k (TCP)."""
    if autopilot == "px4":
        return pick_ports([i for i in range(1, n + 1)])
    return pick_ports([10 * k for k in range(n)], kind=socket.SOCK_STREAM)


def _fly_to(fleet: Fleet, v, east: float, north: float, up: float) -> None:
    p = fleet.frame.to_geo(east, north, up)
    if fleet.config.vehicle.autopilot == "px4":
        v.goto(p.lat, p.lon, p.alt)
    else:
        v.reposition(p.lat, p.lon, up, True)


def _take_off(v, autopilot: str) -> None:
    if autopilot == "px4":
        v.params.set("COM_DISARM_PRFLT", -1)
        assert v.arm() is Result.ACCEPTED and v.takeoff() is Result.ACCEPTED
    else:
        assert v.set_mode(CopterMode.GUIDED) is Result.ACCEPTED
        assert v.arm() is Result.ACCEPTED and v.takeoff(20.0) is Result.ACCEPTED


async def measure(n: int, seconds: float, tick_hz: float, autopilot: str, gcs: bool = False) -> dict:
    base = free_base(n, autopilot)
    vehicle = VehicleConfig(autopilot=autopilot, cruise_speed=12.0, accel=4.0, takeoff_alt=20.0,
                            gps_fix_s=0.0, ekf_ready_s=0.0)  # ArduPilot: ready at boot, to measure flight
    cfg = FleetConfig(vehicles=n, base_port=base, tcp_base_port=base, tick_hz=tick_hz, spacing=2.0, vehicle=vehicle)
    extra: list[str] = []
    if gcs:
        taken = {base + i for i in range(1, n + 1)}
        cfg.gcs_port = pick_ports([0], avoid=taken)
        cfg.gcs_local_base = pick_ports(list(range(1, n + 1)), avoid=taken | {cfg.gcs_port})
        extra = [str(cfg.gcs_port)]
    sink_code = UDP_SINK if autopilot == "px4" else TCP_SINK

    def start_sink() -> subprocess.Popen:
        sink = subprocess.Popen([sys.executable, "-c", sink_code, str(base), str(n), *extra], stdout=subprocess.PIPE,
                                text=True)
        assert sink.stdout is not None  # stdout=PIPE
        sink.stdout.readline()
        return sink

    # The UDP sink binds before the fleet takes its ephemeral ports; the TCP sink needs the servers up.
    sink = start_sink() if autopilot == "px4" else None
    try:
        async with Fleet(cfg) as fleet:
            if sink is None:
                sink = start_sink()
            await asyncio.sleep(0.5)  # ArduPilot: every vehicle boots on its first client
            rng = random.Random(1)
            for vid in fleet.vehicle_ids:
                _take_off(fleet.vehicle(vid), autopilot)
            await asyncio.sleep(1.0)  # warm up: everyone climbing

            async def keep_flying():
                while True:
                    for vid in fleet.vehicle_ids:
                        v = fleet.vehicle(vid)
                        if v.in_air and v.horizontal_speed < 0.5:
                            _fly_to(fleet, v, rng.uniform(-300, 300), rng.uniform(-300, 300), 20.0)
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
        if sink is not None:
            sink.kill()
            sink.wait()
    wall = wall1 - wall0
    cpu = cpu1 - cpu0
    return {
        "autopilot": autopilot + ("+gcs" if gcs else ""),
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
    ap.add_argument("--autopilots", default="px4,ardupilot")
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--tick-hz", type=float, default=50.0)
    ap.add_argument("--gcs", action="store_true", help="PX4: each row also with every vehicle's GCS link on")
    args = ap.parse_args()
    counts = [int(c) for c in args.counts.split(",")]
    print(f"sitl capacity: one process, {args.tick_hz:g} Hz physics, {os.cpu_count()} CPUs, {args.seconds:g} s per row")
    header = (f"{'autopilot':>9} {'N':>5} {'tick Hz':>8} {'late mean':>10} {'late p99':>9} {'late max':>9} "
              f"{'CPU %':>7} {'CPU ms/veh/s':>13} {'msg/s':>8}")
    print(header)
    print("-" * len(header))
    for autopilot in args.autopilots.split(","):
        for n, gcs in ((n, g) for n in counts for g in ((False, True) if args.gcs and autopilot == "px4"
                                                             else (False,))):
            r = asyncio.run(measure(n, args.seconds, args.tick_hz, autopilot, gcs))
            print(f"{r['autopilot']:>9} {r['n']:>5} {r['rate']:>8.1f} {r['late_mean_ms']:>8.2f}ms "
                  f"{r['late_p99_ms']:>7.2f}ms {r['late_max_ms']:>7.2f}ms {r['cpu_pct']:>7.1f} "
                  f"{r['cpu_ms_per_vehicle_s']:>13.2f} {r['msgs_per_s']:>8.0f}",
                  flush=True)


if __name__ == "__main__":
    main()
