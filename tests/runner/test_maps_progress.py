"""Maps render a real PNG; progress renders a table on a TTY and plain lines otherwise."""

from __future__ import annotations

import io
import struct

import pytest

from swarmot.runner.maps import draw_maps
from swarmot.runner.progress import DroneRow, Header, ProgressPrinter, render_line, render_table

WAYPOINTS = [{"id": 1, "name": "WP1", "east": -20.0, "north": 20.0, "chemical": False},
             {"id": 2, "name": "WP2", "east": 20.0, "north": 20.0, "chemical": True}]


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert data[12:16] == b"IHDR" and data[-8:-4] == b"IEND"
    return struct.unpack(">II", data[16:24])


def test_maps_png(tmp_path):
    panels = {"greedy": {1: [(0, 0), (-20, 20), (0, 0)], 2: [(0, 0), (20, 20)]},
              "ot": {1: [(0, 0), (20, 20)], 2: []}}  # a drone without a track still draws
    out = draw_maps(tmp_path / "sub" / "maps.png", WAYPOINTS, panels, chemical=[2],
                    sources=[{"east": 20.0, "north": 22.0, "radius_m": 5.0}],
                    distances={"greedy": {1: 56.6, 2: 28.3}}, title="test")
    assert out.stat().st_size > 10_000
    width, height = _png_size(out)
    assert width > 2 * height > 0  # three panels side by side


def test_maps_png_waypoints_only(tmp_path):
    out = draw_maps(tmp_path / "m.png", WAYPOINTS, {})
    assert _png_size(out)[0] > 0


ROWS = [DroneRow(1, "HOLD", True, True, 87.4, 5, 2), DroneRow(2, None),
        DroneRow(3, "LAND", False, False, 60, None, 4, "exit 0")]
HEADER = Header("ot", 12.3, 6, 12, 200.0)


def test_render_table_and_line():
    table = render_table(HEADER, ROWS)
    assert table[0].startswith("[ot]") and "6/12" in table[0] and "200 s" in table[0]
    assert len(table) == 2 + len(ROWS)
    assert "hold" in table[2] and "87%" in table[2] and "WP5" in table[2]
    assert "?" in table[3]
    assert "landed" in table[4] and "exit 0" in table[4]
    line = render_line(HEADER, ROWS)
    assert "\n" not in line and "UAV1 hold 87% ->WP5 v2" in line and "(exit 0)" in line


def test_printer_redraws_in_place_on_a_tty():
    buf = io.StringIO()
    p = ProgressPrinter(buf, tty=True)
    p.update(HEADER, ROWS, 0.0)
    p.update(HEADER, ROWS, 1.0)
    text = buf.getvalue()
    assert text.count("\x1b[5F\x1b[J") == 1  # cursor up over the 5 drawn lines, clear
    p.event("UAV 1 arrived")
    assert buf.getvalue().endswith("\x1b[5F\x1b[JUAV 1 arrived\n")


def test_printer_plain_lines_are_rate_limited():
    buf = io.StringIO()
    p = ProgressPrinter(buf, tty=False, line_interval_s=5.0)
    for t in range(12):
        p.update(HEADER, ROWS, float(t))
    assert buf.getvalue().count("\n") == 3  # t = 0, 5, 10
    assert "\x1b" not in buf.getvalue()


def test_many_drones_get_distinct_styles(tmp_path):
    from swarmot.runner.maps import drone_style

    styles = [drone_style(k, 20) for k in range(20)]
    assert len(set((tuple(c), ls) for c, ls in styles)) == 20
    panels = {"ot": {d: [(0, 0), (d, d)] for d in range(1, 13)}}
    assert _png_size(draw_maps(tmp_path / "many.png", WAYPOINTS, panels))[0] > 0


def _fenced_results(mission_path, far_east: float = 30.0):
    """results.json of the small mission with a given fence (a square and a no-fly circle) and one
    drone that flew `far_east` m past the square's east side, then returned and landed."""
    import dataclasses

    from swarmot.mission import load_mission
    from swarmot.mission.fence import FenceZone, Geofence
    from swarmot.runner import results
    from swarmot.runner.results import DroneRun, StrategyRun

    base = load_mission(mission_path)
    square = FenceZone(True, ((-60.0, -20.0), (-60.0, 70.0), (60.0, 70.0), (60.0, -20.0)))
    mission = dataclasses.replace(base, fence=Geofence((square, FenceZone(False, center=(-35.0, 45.0), radius_m=8.0)),
                                                       ceiling_m=base.max_altitude_m))

    def rec(t, east, north, in_air=True, mode="MISSION"):
        return {"t": t, "east": east, "north": north, "up": 15.0 if in_air else 0.0, "in_air": in_air, "mode": mode}

    out = [rec(0.0, 0.0, 0.0, False)] + [rec(0.2 * k, 3.0 * k, 1.0 * k) for k in range(1, 31)]
    out += [rec(6.2 + 0.2 * k, 90.0 - 4.5 * k, 30.0 - 1.5 * k, mode="RTL") for k in range(21)]
    out.append(rec(10.6, 0.5, 0.0, False, mode="RTL"))
    inside = [rec(0.0, 5.0, 0.0, False)] + [rec(0.2 * k, 5.0 - 1.0 * k, 1.5 * k) for k in range(1, 31)]
    runs = [StrategyRun("ot", {1: DroneRun(1, truth=out, exit_code=0), 2: DroneRun(2, truth=inside, exit_code=0)},
                        sim_start=1000.0, launched_at=998.0)]
    return mission, runs, results.results_document(mission, runs)


def test_maps_draw_the_fence_and_mark_each_breach(tmp_path, small_mission):
    _, runs, doc = _fenced_results(small_mission)
    fence = doc["strategies"]["ot"]["fence"]
    assert [b["drone"] for b in fence["breaches"]] == [1] and fence["breaches"][0]["outside_m"] == pytest.approx(30.0)
    panels = {r.strategy: {d: [(x["east"], x["north"]) for x in r.drones[d].truth] for d in r.drones} for r in runs}
    out = draw_maps(tmp_path / "fence.png", doc["mission"]["waypoints"], panels, fence={"ot": fence},
                    separation={"ot": doc["strategies"]["ot"]["separation"]}, title="fence and breach")
    assert out.stat().st_size > 10_000 and _png_size(out)[0] > _png_size(out)[1]


def test_the_fence_widens_the_panels_extent():
    import matplotlib.pyplot as plt

    from swarmot.runner.maps import _fence

    fig, ax = plt.subplots()
    ax.scatter([0.0], [0.0])
    _fence(ax, {"zones": [{"inclusion": True, "shape": "polygon", "points": [[-300, -10], [-300, 50], [40, 50]]},
                          {"inclusion": False, "shape": "circle", "center": [0, -200], "radius_m": 20}]})
    ax.autoscale_view()
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    plt.close(fig)
    assert x0 <= -300 and x1 >= 40 and y0 <= -220 and y1 >= 50
