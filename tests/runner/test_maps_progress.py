"""Maps render a real PNG; progress renders a table on a TTY and plain lines otherwise."""

from __future__ import annotations

import io
import struct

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
