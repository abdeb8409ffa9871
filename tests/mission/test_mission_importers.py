"""Importers, against files written to the published formats (QGC plan docs, mavlink.io)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from swarmot.geo import GeoPoint
from swarmot.mission import MissionError, import_plan_file, parse_qgc_plan, parse_wpl

MISSIONS = Path(__file__).resolve().parents[2] / "missions"

HOME = [47.3977419, 8.545594, 487.989]


def simple(command: int, lat: float = 0.0, lon: float = 0.0, alt: float = 50.0, frame: int = 3) -> dict:
    return {"AMSLAltAboveTerrain": None, "Altitude": alt, "AltitudeMode": 1, "autoContinue": True,
            "command": command, "doJumpId": 1, "frame": frame,
            "params": [0, 0, 0, None, lat, lon, alt], "type": "SimpleItem"}


def plan(items: list, home: list | None = HOME) -> str:
    mission = {"cruiseSpeed": 15, "firmwareType": 12, "globalPlanAltitudeMode": 1, "hoverSpeed": 5,
               "items": items, "vehicleType": 2, "version": 2}
    if home is not None:
        mission["plannedHomePosition"] = home
    return json.dumps({"fileType": "Plan", "geoFence": {"circles": [], "polygons": [], "version": 2},
                       "groundStation": "QGroundControl", "mission": mission,
                       "rallyPoints": {"points": [], "version": 2}, "version": 1})


def test_plan_waypoints_and_skips() -> None:
    text = plan([simple(22, 47.3985099, 8.5451002), simple(16, 47.398, 8.546),
                 simple(16, 47.399, 8.547, alt=537.989, frame=0), simple(21, 47.3977, 8.5456), simple(20)])
    p = parse_qgc_plan(text, "x.plan")
    assert p.home == GeoPoint(*HOME)
    assert [(w.lat, w.lon) for w in p.waypoints] == [(47.398, 8.546), (47.399, 8.547)]
    assert [w.alt_m for w in p.waypoints] == pytest.approx([50.0, 50.0])
    assert p.skipped == {"TAKEOFF (22)": 1, "LAND (21)": 1, "RETURN_TO_LAUNCH (20)": 1}
    assert "TAKEOFF (22) x1" in p.describe_skipped()


def test_plan_survey_complex_item_uses_its_generated_items() -> None:
    survey = {"type": "ComplexItem", "complexItemType": "survey", "version": 4, "angle": 0,
              "polygon": [[47.39, 8.54], [47.39, 8.55], [47.40, 8.55]],
              "TransectStyleComplexItem": {"version": 1, "Items": [
                  simple(16, 47.391, 8.541), simple(206), simple(16, 47.392, 8.542)]}}
    p = parse_qgc_plan(plan([survey]), "x.plan")
    assert [(w.lat, w.lon) for w in p.waypoints] == [(47.391, 8.541), (47.392, 8.542)]
    assert p.skipped == {"DO_SET_CAM_TRIGG_DIST (206)": 1}


def test_plan_structure_scan_must_be_converted_first() -> None:
    scan = {"type": "ComplexItem", "complexItemType": "StructureScan", "version": 2, "polygon": []}
    with pytest.raises(MissionError, match=r"x\.plan: mission\.items\[1\]: complex item 'StructureScan' .*"
                                           r"convert it to waypoints in QGroundControl first"):
        parse_qgc_plan(plan([simple(16, 47.39, 8.54), scan]), "x.plan")


def test_plan_missing_home() -> None:
    with pytest.raises(MissionError, match=r"x\.plan: mission\.plannedHomePosition: missing"):
        parse_qgc_plan(plan([simple(16, 47.39, 8.54)], home=None), "x.plan")


def test_plan_home_override() -> None:
    p = parse_qgc_plan(plan([simple(16, 47.39, 8.54)], home=None), "x.plan", home=GeoPoint(47.3, 8.5, 400))
    assert p.home == GeoPoint(47.3, 8.5, 400)


@pytest.mark.parametrize(("text", "message"), [
    ('{"fileType": "Plan", "mission": {', r"x\.plan: line 1: invalid JSON"),
    ('{"fileType": "Fence"}', r"x\.plan: fileType: expected \"Plan\""),
    ("[1, 2]", r"x\.plan: fileType: expected \"Plan\""),
    (plan([simple(16, 147.39, 8.54)]),
     r"x\.plan: mission\.items\[0\]: latitude must be between -90 and 90, got 147\.39"),
    (plan([{**simple(16), "params": [0, 0, 0, 0, "47", 8.5, 50]}]),
     r"mission\.items\[0\]\.params\[4\] \(latitude\): expected a number, got '47'"),
    (plan([{**simple(16), "params": [0, 0, 0]}]), r"mission\.items\[0\]\.params: expected 7 values"),
    (plan([simple(16, 47.39, 8.54, frame=1)]), r"mission\.items\[0\]\.frame: unsupported coordinate frame 1"),
    (plan([simple(22), simple(20)]), r"mission\.items: no NAV_WAYPOINT \(16\) items .*skipped: RETURN_TO_LAUNCH"),
    (plan([{"type": "Waypoint"}]), r"mission\.items\[0\]\.type: expected \"SimpleItem\" or \"ComplexItem\""),
    (plan([simple(16)]), r"mission\.items\[0\]: position is 0, 0"),
    (plan([simple(16, 47.39, 8.54)], home=[47.39, "8.5", 0]),
     r"mission\.plannedHomePosition: expected \[lat, lon, alt\]"),
])
def test_plan_errors(text: str, message: str) -> None:
    with pytest.raises(MissionError, match=message):
        parse_qgc_plan(text, "x.plan")


def wpl(*rows: list, header: str = "QGC WPL 110") -> str:
    return header + "\n" + "".join("\t".join(str(v) for v in row) + "\n" for row in rows)


HOME_ROW = [0, 1, 0, 16, 0, 0, 0, 0, 47.3759999999999977, 8.54800000000000004, 550, 1]


def test_wpl_waypoints_home_and_skips() -> None:
    text = wpl(HOME_ROW,
               [1, 0, 3, 22, 0, 0, 0, 0, 47.376, 8.548, 30, 1],
               [2, 0, 3, 16, 0.15, 0, 0, 0, 47.377, 8.549, 30, 1],
               [3, 0, 0, 16, 0, 0, 0, 0, 47.378, 8.550, 590, 1],
               [4, 0, 3, 178, 1, 5, -1, 0, 0, 0, 0, 1],
               [5, 0, 3, 20, 0, 0, 0, 0, 0, 0, 0, 1])
    p = parse_wpl(text, "m.waypoints")
    assert p.home == GeoPoint(47.376, 8.548, 550.0)
    assert [(w.lat, w.lon, w.alt_m) for w in p.waypoints] == [(47.377, 8.549, 30.0), (47.378, 8.55, 40.0)]
    assert p.skipped == {"TAKEOFF (22)": 1, "DO_CHANGE_SPEED (178)": 1, "RETURN_TO_LAUNCH (20)": 1}


def test_wpl_accepts_space_separated_lines_too() -> None:
    text = "QGC WPL 110\n0 1 0 16 0 0 0 0 47.376 8.548 550 1\n1 0 3 16 0 0 0 0 47.377 8.549 30 1\n"
    assert len(parse_wpl(text, "m.waypoints").waypoints) == 1


@pytest.mark.parametrize(("text", "message"), [
    ("QGC WPL 100\n", r"m\.waypoints: line 1: expected header 'QGC WPL 110', got 'QGC WPL 100'"),
    ("", r"line 1: expected header"),
    ('{"fileType": "Plan"}', r"line 1: expected header"),
    (wpl(HOME_ROW, [1, 0, 3, 16, 0, 0, 0, 0, "abc", 8.549, 30, 1]),
     r"m\.waypoints: line 3 \(x/latitude\): expected a number, got 'abc'"),
    (wpl(HOME_ROW, [1, 0, 3, 16, 0, 0, 0, 0, 8.549, 30, 1]), r"line 3: expected 12 tab-separated fields"),
    (wpl(HOME_ROW, [1, 0, 3, 16.5, 0, 0, 0, 0, 47.3, 8.549, 30, 1]), r"line 3 \(command\): expected an integer"),
    (wpl(HOME_ROW, [1, 0, 3, 16, 0, 0, 0, 0, 47.3, 8.549, "nan", 1]), r"line 3 \(z/altitude\): expected a finite"),
    (wpl(HOME_ROW, [1, 0, 3, 16, 0, 0, 0, 0, 97.3, 8.549, 30, 1]), r"line 3: latitude must be between"),
    (wpl([0, 1, 0, 16, 0, 0, 0, 0, 0, 0, 0, 1], [1, 0, 3, 16, 0, 0, 0, 0, 47.3, 8.5, 30, 1]),
     r"line 2 \(home\): position is 0, 0"),
    (wpl([1, 0, 3, 16, 0, 0, 0, 0, 47.3, 8.5, 30, 1]), r"line 2: no home item \(index 0\)"),
    (wpl(HOME_ROW, [1, 0, 3, 21, 0, 0, 0, 0, 47.3, 8.5, 0, 1]), r"no NAV_WAYPOINT \(16\) items .*LAND \(21\) x1"),
    ("QGC WPL 110\n", r"line 2: no items"),
])
def test_wpl_errors(text: str, message: str) -> None:
    with pytest.raises(MissionError, match=message):
        parse_wpl(text, "m.waypoints")


def test_wpl_missing_home_can_be_supplied() -> None:
    text = wpl([1, 0, 3, 16, 0, 0, 0, 0, 47.3, 8.5, 30, 1])
    p = parse_wpl(text, "m.waypoints", home=GeoPoint(47.29, 8.49, 400.0))
    assert p.home.alt == 400.0 and len(p.waypoints) == 1


def test_wpl_with_a_byte_order_mark_imports(tmp_path) -> None:
    path = tmp_path / "bom.waypoints"
    path.write_bytes(b"\xef\xbb\xbf" + (MISSIONS / "samples" / "survey.waypoints").read_bytes())
    sample = import_plan_file(MISSIONS / "samples" / "survey.waypoints")
    assert len(import_plan_file(path).waypoints) == len(sample.waypoints)


def test_plan_waypoint_below_home_and_plan_version_are_errors() -> None:
    below = plan([simple(16, 47.39, 8.54, frame=0)])  # 50 m AMSL with home at 488 m AMSL
    with pytest.raises(MissionError, match=r"x\.plan: mission\.items\[0\]: waypoint is 43\d\.\d+ m below home"):
        parse_qgc_plan(below, "x.plan")
    for version, got in ((2, "got 2"), (None, "missing"), (True, "got True")):
        doc = json.loads(plan([simple(16, 47.39, 8.54)]))
        doc.pop("version") if version is None else doc.update(version=version)
        with pytest.raises(MissionError, match=rf"x\.plan: version: expected plan file version 1 .*{got}"):
            parse_qgc_plan(json.dumps(doc), "x.plan")
