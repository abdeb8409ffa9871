"""A real headless Chromium on `swarmot replay`'s page (the recorded default run): the slider
and speed control are there, playing moves the drones, dragging the slider to the end shows
every waypoint visited as results.json says, back to the start shows none."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from swarmot.live.replay_server import ReplayServer, ReplayShared
from swarmot.live.replay_session import ReplaySession
from swarmot.live.run_dir import load_run

from . import browser
from .test_live_browser import STATE_JS

FIXTURE = Path(__file__).parent / "fixtures" / "run_default"
pytestmark = pytest.mark.realtime

SLIDE_JS = """
const s = document.getElementById('replay-slider');
s.value = arguments[0] === 'end' ? s.max : arguments[0];
s.dispatchEvent(new Event('input')); s.dispatchEvent(new Event('change'));
"""


def _wait(driver, predicate, timeout_s: float, what: str) -> dict:
    deadline = time.monotonic() + timeout_s
    state: dict = {}
    while time.monotonic() < deadline:
        state = driver.execute_script(STATE_JS)
        state["bar"] = driver.execute_script(
            "return {label: document.getElementById('replay-time').textContent,"
            " play: document.getElementById('replay-play').dataset.playing}")
        if predicate(state):
            return state
        time.sleep(0.2)
    raise AssertionError(f"the page never showed {what}; last: {state}")


def test_the_replay_page_plays_and_its_slider_seeks(tmp_path: Path) -> None:
    reason = browser.missing()
    if reason:
        pytest.skip(reason)
    session = ReplaySession(load_run(FIXTURE))
    shared = ReplayShared(session, speed=1.0, playing=False)
    server = ReplayServer(shared)
    url = server.start()
    driver = None
    try:
        driver = browser.chromium(1400, 900)
        driver.get(url)
        first = _wait(driver, lambda s: s["mission"] == "paper-simulation" and s["rows"] == 3, 30, "the mission")
        assert first["visited"] == 0 and first["bar"]["play"] == "0"
        assert driver.find_element("id", "return-all").get_attribute("disabled") is not None
        options = [o.get_attribute("value") for o in driver.find_elements("css selector", "#replay-speed option")]
        assert options == ["1", "2", "5", "10", "20"]
        driver.execute_script("const s = document.getElementById('replay-speed'); s.value = '2';"
                              " s.dispatchEvent(new Event('change'));")
        deadline = time.monotonic() + 10
        while shared.clock.speed != 2.0 and time.monotonic() < deadline:  # the page's POST reached the server
            time.sleep(0.1)
        assert shared.clock.speed == 2.0
        driver.find_element("id", "replay-play").click()
        flying = _wait(driver, lambda s: s["bar"]["play"] == "1" and any(d["in_air"] for d in s["drones"]),
                       20, "drones in the air")
        assert flying["visited"] < 12
        moved = _wait(driver, lambda s: sum(d["track"] for d in s["drones"]) > sum(
            d["track"] for d in flying["drones"]) + 5, 10, "the tracks growing")
        assert moved["bar"]["label"] != flying["bar"]["label"]
        driver.find_element("id", "replay-play").click()  # pause
        _wait(driver, lambda s: s["bar"]["play"] == "0", 10, "paused")
        assert not shared.clock.playing
        driver.execute_script(SLIDE_JS, "end")
        end = _wait(driver, lambda s: s["visited"] == 12, 15, "every waypoint visited at the end")
        driver.save_screenshot(str(tmp_path / "replay-end.png"))
        driver.execute_script(SLIDE_JS, "0")
        back = _wait(driver, lambda s: s["visited"] == 0 and s["bar"]["label"].startswith("0.0"), 15,
                     "nothing visited at the start")
        assert all(w["state"] != "visited" for w in back["waypoints"])
    finally:
        if driver is not None:
            driver.quit()
        server.stop()
    results = json.loads((FIXTURE / "results.json").read_text())["strategies"]["ot"]
    expected = {v["waypoint"]: [int(d)] for d, drone in results["drones"].items() for v in drone["visited"]}
    assert {w["id"]: sorted(w["visited"]) for w in end["waypoints"]} == expected
    assert (tmp_path / "replay-end.png").stat().st_size > 20_000
