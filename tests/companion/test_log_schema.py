"""The `final_state` record is plain JSON a tool reads: null for no reading, objects for members."""

from __future__ import annotations

import json

from swarmot.companion.log_schema import final_state_fields
from swarmot.swarm import Arrived, DropCause, Dropout, Heading, Join, MissionState, reading_to_raw


def test_final_state_fields_are_plain_json():
    state = MissionState()
    for report in (Join(1, 1), Heading(2, 7, 3), Dropout(3, 6, DropCause.SILENT),
                   Arrived(1, 4, reading_to_raw(None)), Arrived(2, 5, reading_to_raw(1.25))):
        state.apply(report)
    fields = json.loads(json.dumps(final_state_fields(state)))  # survives JSON as it is
    assert fields["visited"] == [4, 5]
    assert fields["arrivals"] == {"4": {"1": None}, "5": {"2": 1250}}  # not -2147483648
    assert fields["members"] == {
        "1": {"version": 1, "status": "joined", "waypoint": None, "cause": None},
        "2": {"version": 3, "status": "heading", "waypoint": 7, "cause": None},
        "3": {"version": 6, "status": "dropped", "waypoint": None, "cause": "SILENT"},
    }
