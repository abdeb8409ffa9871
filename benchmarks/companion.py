"""Companion benchmark: decision latency, CPU and memory, on a real simulated mission.

    python3 benchmarks/companion.py [--mission missions/default.toml]

Flies the mission with one simulator process and one companion process per drone (real
MAVSDK, real UDP), then reads each companion's durable log: decision latency is the time from
writing ARRIVED (dwell done, reading taken) to issuing the next goto command, i.e. allocator
re-convergence plus the decision. CPU is sampled from /proc for each companion over the whole
flight and over a window while it cruises with a certified plan (idle); memory is peak RSS.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests" / "companion")]

from companion_harness import DEFAULT_MISSION, SwarmRun, fast_mission  # noqa: E402

from swarmot.companion.log_schema import is_own_arrival  # noqa: E402
from swarmot.log_kinds import LogKind  # noqa: E402

TICKS = 100.0  # os.sysconf("SC_CLK_TCK") on Linux


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mission", type=Path, default=DEFAULT_MISSION)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        run = SwarmRun(Path(tmp), fast_mission(Path(tmp), args.mission)).start()
        samples: dict[int, list[tuple[float, float, str]]] = {d: [] for d in run.ids}
        peak: dict[int, float] = {}
        stop = threading.Event()

        def sample() -> None:
            while not stop.is_set():
                for d, proc in run.companions.items():
                    try:
                        phase = next((r["phase"] for r in reversed(run.records(d)) if r["kind"] == LogKind.STATE), "?")
                        samples[d].append((time.monotonic(), cpu_seconds(proc.pid), phase))
                        rss = rss_mb(proc.pid)
                        if rss == rss:  # an exited (zombie) process reports no VmHWM
                            peak[d] = rss
                    except (FileNotFoundError, ProcessLookupError, IndexError):
                        pass
                time.sleep(0.5)

        thread = threading.Thread(target=sample, daemon=True)
        thread.start()
        codes = run.wait()
        stop.set()
        thread.join()
        run.stop()
        latencies = []
        for d in run.ids:
            recs = run.records(d)
            for k, r in enumerate(recs):
                if is_own_arrival(r):
                    nxt = next((x for x in recs[k + 1:] if x["kind"] == LogKind.COMMAND), None)
                    if nxt and nxt["command"]["name"] == "Goto":
                        latencies.append(1e3 * (nxt["t"] - r["t"]))
        print(f"mission {args.mission.name}: {len(run.ids)} drones, exit codes {codes}")
        print(f"{'drone':>5} | {'CPU % (flight)':>14} | {'CPU % (cruising, certified)':>27} | {'peak RSS MB':>11}")
        for d in run.ids:
            s = samples[d]
            total = 100 * (s[-1][1] - s[0][1]) / (s[-1][0] - s[0][0]) if len(s) > 1 else float("nan")
            idle = [(b[1] - a[1]) / (b[0] - a[0]) for a, b in itertools.pairwise(s) if a[2] == b[2] == "flying"]
            idle_pct = 100 * statistics.median(idle) if idle else float("nan")
            print(f"{d:>5} | {total:>14.1f} | {idle_pct:>27.1f} | {peak.get(d, float('nan')):>11.1f}")
        if latencies:
            print(f"decision latency, ARRIVED -> next goto (ms): median {statistics.median(latencies):.1f}, "
                  f"max {max(latencies):.1f}, n={len(latencies)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
