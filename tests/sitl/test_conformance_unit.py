"""The conformance scripts and the answer normalization, without a vehicle (fast)."""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import pytest

from sitl.conformance import normalize as norm
from sitl.conformance.exceptions import EXCEPTIONS
from sitl.conformance.replay import compare, real_answer
from sitl.conformance.scripts import AUTOPILOTS, PHASES, Context, request_record, scripts_for

FIXTURES = sorted((Path(__file__).resolve().parents[2] / "sitl" / "conformance" / "fixtures").glob("*.json"))
HOME = (41.3905, -73.957, 55.0)


@pytest.mark.parametrize("autopilot", AUTOPILOTS)
def test_scripts_cover_every_phase_with_unique_step_names(autopilot):
    scripts = scripts_for(Context(autopilot, *HOME))
    phases = {p for s in scripts for p in s.phases}
    assert phases == set(PHASES)
    assert {s.name for s in scripts} >= {"ground_disarmed", "params", "bad_values", "mission_protocol", "armed",
                                         "climbing", "in_air", "returning", "landed", "companion_flight"}
    for s in scripts:
        names = [step.name for step in s.steps]
        assert len(names) == len(set(names)), s.name
    assert sum(len(s.steps) for s in scripts) >= 60


def test_requests_are_strict_json():
    for autopilot in AUTOPILOTS:
        for s in scripts_for(Context(autopilot, *HOME)):
            for step in s.steps:
                json.dumps(request_record(step), allow_nan=False)


def test_unknown_autopilot_is_refused():
    with pytest.raises(ValueError):
        scripts_for(Context("inav", *HOME))


def test_command_ack_keeps_command_and_result_only():
    msg = {"mavpackettype": "COMMAND_ACK", "command": 22, "result": 2, "progress": 0, "result_param2": 7,
           "target_system": 245, "target_component": 190}
    assert norm.normalize(msg) == {"type": "COMMAND_ACK", "command": 22, "result": "DENIED"}
    assert norm.normalize(None) == {"type": None}


def test_mission_messages():
    ack = {"mavpackettype": "MISSION_ACK", "type": 13, "mission_type": 1, "target_system": 1}
    assert norm.normalize(ack) == {"type": "MISSION_ACK", "result": "INVALID_SEQUENCE", "mission_type": "fence"}
    item = {"mavpackettype": "MISSION_ITEM_INT", "seq": 2, "frame": 5, "command": 5001, "current": 0,
            "autocontinue": 1, "param1": 4.0, "param2": 0.0, "param3": 0.0, "param4": math.nan, "x": 413932000,
            "y": -739570000, "z": 0.10000000149, "mission_type": 1, "target_system": 1, "target_component": 1}
    n = norm.normalize(item)
    assert n["params"] == [4, 0.0, 0.0, "NaN"] and n["z"] == 0.1 and n["x"] == 413932000


def test_param_value_decodes_bytewise_integers():
    bytewise = struct.unpack("<f", struct.pack("<i", 2))[0]
    px4 = {"mavpackettype": "PARAM_VALUE", "param_id": "GF_ACTION", "param_type": 6, "param_value": bytewise,
           "param_index": 12, "param_count": 900}
    assert norm.normalize(px4) == {"type": "PARAM_VALUE", "param_id": "GF_ACTION", "param_type": 6, "value": 2,
                                   "encoding": "bytewise"}
    cast = {**px4, "param_value": 2.0}
    assert norm.normalize(cast)["value"] == 2 and "encoding" not in norm.normalize(cast)
    real = {**px4, "param_type": 9, "param_value": 0.15000000596}
    assert norm.normalize(real)["value"] == 0.15


def test_jsonable_round_trip():
    raw = {"a": math.nan, "b": [math.inf, 1.5], "c": b"\x01\x02"}
    text = json.dumps(norm.jsonable(raw), allow_nan=False)
    back = norm.unjson(json.loads(text))
    assert math.isnan(back["a"]) and back["b"] == [math.inf, 1.5] and back["c"] == "0102"


def test_compare_reports_differences_and_exceptions():
    rec = {"script": "s", "phase": "p", "step": "a", "request": {"type": "X"}, "answer": {"type": None}}
    fixture = {"autopilot": "px4", "exchanges": [rec, {**rec, "step": "b"}, {**rec, "step": "c"}]}
    ours = [dict(rec), {**rec, "step": "b", "answer": {"type": "COMMAND_ACK"}}]
    compared, bad, excused = compare(fixture, ours)
    assert compared == 3 and [m.step for m in bad] == ["b", "c"] and not excused
    assert bad[1].ours.startswith("not run")


def test_exceptions_have_reasons():
    for e in EXCEPTIONS:
        assert e.reason and e.autopilot in ("*", *AUTOPILOTS)


@pytest.mark.parametrize("path", FIXTURES, ids=[p.name for p in FIXTURES])
def test_fixture_matches_the_scripts(path):
    """A fixture is recorded from the current scripts: same steps, same requests, a version, 60+ exchanges."""
    fixture = json.loads(path.read_text())
    assert fixture["version"].get("flight_sw_version") and fixture["recorded_from"]
    assert len(fixture["exchanges"]) >= 60
    home = fixture["home"]
    ctx = Context(fixture["autopilot"], home["lat"], home["lon"], home["alt"], fixture.get("sysid", 1))
    wanted = {(s.name, st.name): request_record(st) for s in scripts_for(ctx) for st in s.steps}
    for e in fixture["exchanges"]:
        assert wanted.get((e["script"], e["step"])) == e["request"], (e["script"], e["step"])
        real_answer(e)  # the raw messages normalize
    assert {e["phase"] for e in fixture["exchanges"]} == set(PHASES)


def test_a_missing_malformed_or_foreign_fixture_is_one_line_and_exit_2(tmp_path, capsys):
    from sitl.cli import main

    not_json = tmp_path / "garbage.json"
    not_json.write_text("garbage")
    foreign = tmp_path / "foreign.json"
    foreign.write_text('{"x": 1}')
    for path, words in ((tmp_path / "missing.json", "missing.json: file not found"), (not_json, "not JSON"),
                        (foreign, "not a conformance fixture")):
        assert main(["conformance", "replay", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("swarmot-sitl conformance: error:") and words in err and err.count("\n") == 1
