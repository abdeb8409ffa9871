"""Whatever a mission document contains, loading it succeeds or raises MissionError: no
KeyError, TypeError or other traceback reaches the user."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.mission import MissionError, parse_mission, parse_qgc_plan, parse_wpl

from ..hypothesis_profiles import examples
from .mission_texts import VALID

SCHEMA_KEYS = ["mission", "home", "drones", "waypoints", "world", "swarm", "sensor", "sources",
               "name", "id", "altitude_m", "lat", "lon", "alt", "east", "north", "count", "ids",
               "start_percent", "dropout_percent", "reserve_percent", "overrides", "importance",
               "radius_m", "strength", "model", "rate_hz", "address", "port", "heartbeat_s",
               "silence_timeout_s", "strategy", "dwell_s", "key_file"]
scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True),
                    st.integers(10**15, 10**400), st.integers(-10**400, -10**15),
                    st.text(max_size=12), st.sampled_from(["binary", "ot", "127.0.0.1", "k.key"]))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.sampled_from(SCHEMA_KEYS), inner, max_size=5)),
    max_leaves=20)


def _mutate(doc: dict, path: list[str], value) -> dict:
    """`doc` with the value at `path` replaced (or inserted)."""
    out = dict(doc)
    if len(path) == 1 or not isinstance(out.get(path[0]), dict):
        out[path[0]] = value
    else:
        out[path[0]] = _mutate(out[path[0]], path[1:], value)
    return out


@settings(max_examples=examples(300), deadline=None)
@given(path=st.lists(st.sampled_from(SCHEMA_KEYS), min_size=1, max_size=3), value=values)
def test_any_mutation_gives_mission_error_or_a_mission(path, value) -> None:
    doc = _mutate(tomllib.loads(VALID), path, value)
    try:
        parse_mission(doc, "fuzz.toml", Path("/nonexistent"))
    except MissionError as exc:
        assert str(exc).startswith("fuzz.toml: ")


@settings(max_examples=examples(200), deadline=None)
@given(st.text(max_size=300))
def test_importers_never_crash_on_garbage(text: str) -> None:
    for parse in (parse_qgc_plan, parse_wpl):
        try:
            parse(text, "g")
        except MissionError:
            pass
    try:
        parse_wpl("QGC WPL 110\n" + text, "g")
    except MissionError:
        pass


PLAN_KEYS = ["items", "plannedHomePosition", "type", "command", "params", "frame",
             "complexItemType", "TransectStyleComplexItem", "Items"]
plan_values = st.recursive(
    st.one_of(scalars, st.sampled_from(["SimpleItem", "ComplexItem", 16, 22, 3, 47.3])),
    lambda inner: st.one_of(st.lists(inner, max_size=7),
                            st.dictionaries(st.sampled_from(PLAN_KEYS), inner, max_size=5)),
    max_leaves=30)


@settings(max_examples=examples(300), deadline=None)
@given(mission=plan_values)
def test_plan_importer_never_crashes_on_odd_structures(mission) -> None:
    text = json.dumps({"fileType": "Plan", "version": 1, "mission": mission})
    try:
        parse_qgc_plan(text, "g.plan")
    except MissionError as exc:
        assert str(exc).startswith("g.plan: ")
