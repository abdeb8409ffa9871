"""The live page in a real headless Chromium against a real `swarmot run` of the default mission
(the real simulator and companions, sped up): the page loads, every drone appears and moves,
waypoints go free -> claimed -> visited as the reports say and end as results.json says, the
"return all" button sends the operator's RETURN_ALL and every drone lands (ground truth), and a
screenshot is saved. Skips only when chromium, chromedriver or selenium is really missing."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from swarmot.audit.truth import landed
from swarmot.exit_codes import ExitCode
from swarmot.jsonl import read_jsonl

from . import browser

REPO = Path(__file__).resolve().parents[2]
URL_LINE = re.compile(r"live page: (http://\S+)")

pytestmark = pytest.mark.realtime


class LiveRun:
    """`swarmot run ... --live 127.0.0.1:0` as a subprocess; its output drained by a thread."""

    def __init__(self, out: Path, *args: str) -> None:
        env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        self.proc = subprocess.Popen([sys.executable, "-m", "swarmot", "run", *args, "--out", str(out),
                                      "--live", "127.0.0.1:0"], cwd=REPO, env=env, text=True,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        self.lines: list[str] = []
        self.thread = threading.Thread(target=self._drain, daemon=True)
        self.thread.start()

    def _drain(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def url(self, timeout_s: float = 30.0) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in self.lines[:8]:  # printed in the first lines, before anything flies
                if m := URL_LINE.search(line):
                    return m.group(1)
            if self.proc.poll() is not None:
                break
            time.sleep(0.1)
        raise AssertionError("no live page URL in the run's first lines:\n" + "\n".join(self.lines[-20:]))

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(2)
            try:
                self.proc.wait(60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)


STATE_JS = """
const S = window.swarmot;
return {messages: S.messages, mission: S.mission && S.mission.name, visited: S.visited, total: S.total,
        drones: [...S.drones.values()].map(d => ({id: d.id, east: d.east, north: d.north, in_air: d.in_air,
                                                    phase: d.phase, track: d.track.length})),
        waypoints: [...S.waypoints.values()].map(w => ({id: w.id, state: w.state,
                                                       visited: w.visited.map(v => v.drone)})),
        rows: document.querySelectorAll('#grid tbody tr').length,
        timeline: document.querySelectorAll('#timeline li').length,
        header: document.querySelector('header').innerText,
        result: document.getElementById('command-result').textContent};
"""

# pixels of the map that are not its background (the canvas is really drawn on)
INKED_JS = """
const c = document.getElementById('map'), g = c.getContext('2d');
const d = g.getImageData(0, 0, c.width, c.height).data;
let n = 0;
for (let i = 0; i < d.length; i += 16) if (d[i + 3] > 0 && !(d[i] > 240 && d[i + 1] > 240 && d[i + 2] > 240)) n++;
return n;
"""


def wait_for(driver, predicate, timeout_s: float, what: str) -> dict:
    deadline = time.monotonic() + timeout_s
    state: dict = {}
    while time.monotonic() < deadline:
        state = driver.execute_script(STATE_JS)
        if predicate(state):
            return state
        time.sleep(0.25)
    raise AssertionError(f"the page never showed {what}; last: {state}")


def test_the_page_follows_a_real_run_of_the_default_mission(tmp_path):
    reason = browser.missing()
    if reason:
        pytest.skip(reason)
    out = tmp_path / "run"
    run = LiveRun(out, "--strategy", "ot", "--speed-up", "--no-maps")
    driver = None
    try:
        url = run.url()
        assert url.startswith("http://127.0.0.1:")
        driver = browser.chromium(1400, 900)
        driver.get(url)
        first = wait_for(driver, lambda s: s["mission"] == "paper-simulation" and s["rows"] == 3
                         and all(d["east"] is not None for d in s["drones"]), 30, "three drones on the map")
        assert len(first["drones"]) == 3 and first["total"] == 12
        start = {d["id"]: (d["east"], d["north"]) for d in first["drones"]}
        moved = {i: 0.0 for i in start}
        airborne: set[int] = set()
        seen: dict[int, list[str]] = {}  # waypoint -> its states in the order the page showed them
        shot = tmp_path / "live-default.png"
        pressed = False
        state = first
        while run.proc.poll() is None:
            state = driver.execute_script(STATE_JS)
            for d in state["drones"]:
                if d["east"] is not None:
                    sx, sy = start[d["id"]]
                    moved[d["id"]] = max(moved[d["id"]], math.hypot(d["east"] - sx, d["north"] - sy))
                if d["in_air"]:
                    airborne.add(d["id"])
            for w in state["waypoints"]:
                states = seen.setdefault(w["id"], [])
                if not states or states[-1] != w["state"]:
                    states.append(w["state"])
            if state["visited"] >= 4 and not shot.exists():
                assert driver.execute_script(INKED_JS) > 2000  # fence, waypoints, tracks, markers
                driver.save_screenshot(str(shot))
            if state["visited"] >= 6 and not pressed:
                pressed = True
                driver.find_element("id", "return-all").click()
                driver.switch_to.alert.accept()  # the confirm
                reply = wait_for(driver, lambda s: s["result"] not in ("", "sending…"), 10, "the button's answer")
                assert "RETURN_ALL" in reply["result"], reply["result"]
            time.sleep(0.3)
        final = driver.execute_script(STATE_JS)
        # the operator ended the survey: not complete, every companion home on the operator's command
        assert run.proc.returncode == ExitCode.INCOMPLETE, "\n".join(run.lines[-30:])
    finally:
        if driver is not None:
            driver.quit()
        run.stop()
    assert shot.exists() and shot.stat().st_size > 20_000
    assert pressed
    assert airborne == {1, 2, 3} and all(m > 20.0 for m in moved.values()), moved
    assert final["timeline"] > 12  # take-offs, claims, arrivals
    import json

    results = json.loads((out / "results.json").read_text())["strategies"]["ot"]
    expected: dict[int, list[int]] = {}
    for drone, d in results["drones"].items():
        for v in d["visited"]:
            expected.setdefault(v["waypoint"], []).append(int(drone))
    shown = {w["id"]: sorted(w["visited"]) for w in final["waypoints"] if w["state"] == "visited"}
    assert shown == {w: sorted(ds) for w, ds in expected.items()}
    assert final["visited"] == len(expected)
    # Until the button: every waypoint the page showed visited went free/claimed -> visited, claims seen.
    for w, states in seen.items():
        assert set(states) <= {"free", "claimed", "visited"}, (w, states)
        if "visited" in states:
            assert states.index("visited") == len(states) - 1, (w, states)
    assert sum("claimed" in s for s in seen.values()) >= 3, seen  # claims are seen, not only arrivals
    # "return all" ended it: every drone landed, on the page, in ground truth, and on the operator's command.
    assert all(not d["in_air"] for d in final["drones"]), final["drones"]
    for drone, d in results["drones"].items():
        truth = read_jsonl(out / "ot" / "truth" / f"vehicle_{drone}.jsonl")
        assert truth and landed(truth), f"drone {drone} is not on the ground"
        assert d["exit_code"] == ExitCode.OPERATOR, (drone, d["exit_code"])
    assert any("operator" in b.lower() for b in results["incomplete_because"]), results["incomplete_because"]
