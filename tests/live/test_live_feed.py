"""The runner's feed of the live page: truth files read as they grow, fed in time order."""

from __future__ import annotations

import json

from swarmot.live.model import LiveModel
from swarmot.live.shared import SharedModel
from swarmot.mission import load_mission
from swarmot.runner.bundled import resolve_mission
from swarmot.runner.live_page import LiveFeed

MISSION = load_mission(resolve_mission("default"))


def test_truth_records_are_fed_in_time_order_across_drones(tmp_path):
    """Two drones cross 5 m apart at t = 1 s; a batch fed drone by drone would compare each fix
    only with the other's last one (2 s later) and miss it."""
    for drone, (e0, e1) in {1: (0.0, 20.0), 2: (20.0, 0.0)}.items():
        with (tmp_path / f"vehicle_{drone}.jsonl").open("w") as f:
            for k in range(11):
                t = 0.2 * k
                east = e0 + (e1 - e0) * t / 2.0
                f.write(json.dumps({"t": round(t, 3), "east": east, "north": 0.0, "up": 20.0 + 5.0 * (drone - 1),
                                    "in_air": True, "battery_pct": 99.0, "mode": "HOLD"}) + "\n")
    model = LiveModel(MISSION, key=bytes(32), channel_positions=False)
    feed = LiveFeed(SharedModel(model), model, tmp_path)
    assert feed.poll(sim_start=1000.0)
    closest = model.snapshot(1003.0)["channel"]["closest"]
    assert closest["drones"] == [1, 2] and closest["distance_m"] == 5.0 and closest["t"] == 1001.0
    assert not feed.poll(sim_start=1000.0)  # not due again yet
