"""`swarmot run --fault`: parsing and scheduling (pure)."""

import pytest

from swarmot.runner.vehicle_faults import Fault, FaultSchedule, parse_fault


def test_specs_parse():
    assert parse_fault("battery:2:15@40") == Fault("battery", 2, 15.0, 40.0)
    assert parse_fault("link:1:5@30.5") == Fault("link", 1, 5.0, 30.5)
    assert parse_fault("kill:3@25") == Fault("kill", 3, None, 25.0)
    assert parse_fault(" swap:2 ") == Fault("swap", 2)


@pytest.mark.parametrize(("spec", "message"), [
    ("battery:2@40", "battery needs a percent"),
    ("battery:2:150@40", "battery needs a percent"),
    ("link:1:5", "link needs seconds"),
    ("kill:3:1@2", "kill takes only a time"),
    ("swap:2@10", "swap takes no value"),
    ("explode:1@3", "expected battery:DRONE"),
    ("battery:9:10@1", "drone 9 is not in the mission"),
])
def test_bad_specs_are_named(spec, message):
    with pytest.raises(ValueError, match=message):
        parse_fault(spec, drones={1, 2, 3})


def test_schedule_fires_once_in_time_order_and_swaps_after_landing():
    s = FaultSchedule((parse_fault("kill:3@25"), parse_fault("battery:2:15@10"), parse_fault("swap:2")))
    assert s.due(5) == []
    assert [f.kind for f in s.due(12)] == ["battery"]
    assert s.due(12) == []
    assert not s.swap_due(2, landed_and_disarmed=False)
    assert s.swap_due(2, landed_and_disarmed=True)
    assert not s.swap_due(2, landed_and_disarmed=True)
    assert [f.kind for f in s.due(100)] == ["kill"]


def test_each_fault_maps_onto_the_simulator_control_socket_or_the_runner():
    from sitl.control import ACTIONS

    requests = {spec: parse_fault(spec).control_request()
                for spec in ("battery:2:15@40", "link:1:5@30", "swap:2", "kill:3@25")}
    assert requests == {"battery:2:15@40": ("battery", {"percent": 15.0}),
                        "link:1:5@30": ("link_cut", {"seconds": 5.0}),
                        "swap:2": ("battery_swap", {}), "kill:3@25": None}
    assert all(r is None or r[0] in ACTIONS for r in requests.values())
