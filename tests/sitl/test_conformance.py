"""Replay every recorded conformance fixture against swarmot-sitl (issue #25).

Each fixture holds a real autopilot's answers (PX4 SIH, ArduCopter SITL) to the scripts of
sitl/conformance/scripts.py; the replay starts our simulator with the same personality, home
and version options and requires the same answers, except the few in
sitl/conformance/exceptions.py. A failure prints every differing exchange: script, phase,
step, the request, the real answer and ours.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from sitl.conformance.replay import format_report, replay_file

pytestmark = pytest.mark.realtime

FIXTURES = sorted((Path(__file__).resolve().parents[2] / "sitl" / "conformance" / "fixtures").glob("*.json"))


@pytest.mark.timeout(900)
@pytest.mark.parametrize("path", FIXTURES, ids=[p.stem for p in FIXTURES])
def test_simulator_answers_as_the_recorded_autopilot(path):
    result = replay_file(path)
    report = format_report(result)
    print(report)
    assert not result.aborted and not result.mismatches, "\n" + report
