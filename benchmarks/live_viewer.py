"""Does watching slow the flight? `swarmot run` of the 50-drone mission without the live page,
then with the page served and a real headless Chromium viewing it the whole flight.

    python3 benchmarks/live_viewer.py                          # swarm50, both runs (~15 min on 2 cores)
    python3 benchmarks/live_viewer.py --screenshot docs/images/live-swarm50.png --json out.json
    python3 benchmarks/live_viewer.py --mission default --runs with    # a quick look

Per run: report latency (the companions' logs: `report_sent` to each peer's `report_received`,
as in `swarm_scale.py`), CPU per companion (its own getrusage over its lifetime), the runner's
CPU (it hosts the page's server thread), the viewer's CPU (every Chromium process under our
chromedriver) and what the page received (bytes and messages of the event stream), with the
machine's load average over the run: the host is shared, so say how loaded it was.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from swarm_scale import real_metrics  # noqa: E402

from swarmot.mission import load_mission  # noqa: E402
from swarmot.runner.bundled import resolve_mission  # noqa: E402
from tests.live import browser  # noqa: E402

URL_LINE = re.compile(r"live page: (http://\S+)")
TICK = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int) -> float | None:
    """utime + stime of one process, seconds (None: gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / TICK


def _descendants(root: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [root]
    while todo:
        pid = todo.pop()
        for c in children.get(pid, []):
            out.append(c)
            todo.append(c)
    return out


class Sampler:
    """Samples the runner's CPU and the load average every second while the run lasts."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self.runner_cpu_s = 0.0
        self.loads: list[float] = []
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            cpu = _cpu_s(self.pid)
            if cpu is not None:
                self.runner_cpu_s = cpu
            self.loads.append(os.getloadavg()[0])
            self._stop.wait(1.0)

    def stop(self) -> None:
        self._stop.set()
        self.thread.join(2)


def one_run(mission_path: Path, viewer: bool, folder: Path, screenshot: Path | None) -> dict[str, Any]:
    out = folder / ("with-viewer" if viewer else "without-viewer")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    argv = [sys.executable, "-m", "swarmot", "run", str(mission_path), "--strategy", "ot", "--no-maps",
            "--out", str(out), *(["--live", "127.0.0.1:0"] if viewer else ["--no-live"])]
    start = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=folder, env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    lines: list[str] = []
    drain = threading.Thread(target=lambda: lines.extend(line.rstrip("\n") for line in proc.stdout or ()),
                             daemon=True)
    drain.start()
    sampler = Sampler(proc.pid)
    page: dict[str, Any] = {}
    driver = None
    try:
        if viewer:
            deadline = time.monotonic() + 60
            url = None
            while url is None and time.monotonic() < deadline and proc.poll() is None:
                url = next((m.group(1) for line in list(lines[:8]) if (m := URL_LINE.search(line))), None)
                time.sleep(0.1)
            if url is None:
                raise RuntimeError("no live page URL:\n" + "\n".join(lines[-10:]))
            driver = browser.chromium(1600, 1140)  # a 1600 x 1000 page: headless keeps ~140 px of window
            driver.get(url)
            shot_taken = False
            while proc.poll() is None:
                state = driver.execute_script(
                    "const S = window.swarmot; return {v: S.visited, n: S.total, b: S.bytes, m: S.messages,"
                    " air: [...S.drones.values()].filter(d => d.in_air).length};")
                page = {"bytes": state["b"], "messages": state["m"]}
                if screenshot is not None and not shot_taken and state["n"] and state["v"] >= 0.45 * state["n"] \
                        and state["air"] >= 0.6 * len(load_mission(mission_path).drones):
                    screenshot.parent.mkdir(parents=True, exist_ok=True)
                    driver.save_screenshot(str(screenshot))
                    shot_taken = True
                    print(f"# screenshot {screenshot} at {state['v']}/{state['n']} visited", file=sys.stderr)
                time.sleep(1.0)
            pids = _descendants(driver.service.process.pid)
            page["viewer_cpu_s"] = round(sum(c for p in pids if (c := _cpu_s(p)) is not None), 1)
        proc.wait()
    finally:
        sampler.stop()
        if driver is not None:
            driver.quit()
        if proc.poll() is None:
            proc.terminate()
            proc.wait(30)
    drain.join(5)
    wall = time.perf_counter() - start
    (folder / f"{out.name}.stdout").write_text("\n".join(lines) + "\n", encoding="utf-8")
    row = real_metrics(out / "ot", load_mission(mission_path))
    row.update(viewer=viewer, exit_code=proc.returncode, wall_s=round(wall, 1),
               runner_cpu_s=round(sampler.runner_cpu_s, 1),
               runner_cpu_share=round(sampler.runner_cpu_s / wall, 3) if wall else None,
               load_mean=round(sum(sampler.loads) / len(sampler.loads), 2) if sampler.loads else None,
               load_max=round(max(sampler.loads), 2) if sampler.loads else None, cores=os.cpu_count(), **page)
    if viewer and page.get("messages") and row.get("mission_time_s"):
        row["page_bytes_per_s"] = round(page["bytes"] / wall)
        row["page_messages_per_s"] = round(page["messages"] / wall, 2)
    return row


def _fmt(v: Any, spec: str = "") -> str:
    return "–" if v is None else format(v, spec)


def print_table(rows: list[dict[str, Any]]) -> None:
    print("| viewer | complete | mission s | latency p50 / p99 / max s | CPU per companion | runner CPU "
          "| viewer CPU | page kB/s | load avg (mean / max) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        lat = r["latency"]
        kb = None if r.get("page_bytes_per_s") is None else r["page_bytes_per_s"] / 1000
        print(f"| {'Chromium on the page' if r['viewer'] else 'none (--no-live)'} | {r['complete']} "
              f"| {_fmt(r['mission_time_s'], '.0f')} | {_fmt(lat['p50_s'], '.3f')} / {_fmt(lat['p99_s'], '.3f')} / "
              f"{_fmt(lat['max_s'], '.3f')} | {_fmt(r['cpu_per_companion'], '.1%')} "
              f"| {_fmt(r['runner_cpu_share'], '.1%')} | "
              f"{_fmt(None if not r['viewer'] else r.get('viewer_cpu_s'), '.0f')} s | {_fmt(kb, '.1f')} "
              f"| {_fmt(r['load_mean'], '.2f')} / {_fmt(r['load_max'], '.2f')} on {r['cores']} cores |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission", default="swarm50", help="a bundled mission name or a file (default swarm50)")
    parser.add_argument("--runs", default="without,with", help="'without', 'with' or both, in that order")
    parser.add_argument("--screenshot", type=Path, help="save the page mid-flight here (the run with a viewer)")
    parser.add_argument("--keep", type=Path, help="folder for the runs' files (default: a temp dir)")
    parser.add_argument("--json", type=Path, help="also write the rows as JSON here")
    args = parser.parse_args(argv)
    reason = browser.missing()
    runs = [r.strip() for r in args.runs.split(",") if r.strip()]
    if set(runs) - {"with", "without"} or not runs:
        parser.error("--runs takes without, with or both")
    if "with" in runs and reason:
        parser.error(f"a viewer needs Chromium: {reason}")
    mission_path = resolve_mission(args.mission)
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix="live_viewer_", dir=args.keep))
    rows = []
    for run in runs:
        rows.append(one_run(mission_path, run == "with", folder,
                            args.screenshot.resolve() if args.screenshot and run == "with" else None))
        print(f"# {run} viewer: {rows[-1]['wall_s']} s, exit {rows[-1]['exit_code']}, files in {folder}",
              file=sys.stderr, flush=True)
    print_table(rows)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
