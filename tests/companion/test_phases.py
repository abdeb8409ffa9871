"""The phase machine is a table (`companion/phases.py`) and the core keeps to it."""

from __future__ import annotations

import ast
from pathlib import Path

import swarmot.companion.core as core_module
from swarmot.companion.core import CompanionCore
from swarmot.companion.phases import TRANSITIONS, Phase, Trigger, allowed


def test_every_trigger_has_a_transition_and_every_live_phase_a_step():
    assert set(TRANSITIONS) == set(Trigger)
    assert set(CompanionCore._STEPS) == set(Phase) - {Phase.DONE}
    reachable = {t.target for t in TRANSITIONS.values()} | {Phase.PREFLIGHT}
    assert reachable == set(Phase)


def test_the_core_changes_phase_only_through_the_table():
    tree = ast.parse(Path(core_module.__file__).read_text())
    writes = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef):
            for sub in ast.walk(node):
                targets = sub.targets if isinstance(sub, ast.Assign) else \
                    [sub.target] if isinstance(sub, (ast.AugAssign, ast.AnnAssign)) else []
                if any(isinstance(t, ast.Attribute) and t.attr == "phase" for t in targets):
                    writes.append(node.name)
    assert sorted(writes) == ["__init__", "_enter"]


def test_allowed():
    assert allowed(Phase.FLYING, Phase.DWELLING) and allowed(Phase.LANDED, Phase.PREFLIGHT)
    assert not allowed(Phase.PREFLIGHT, Phase.DWELLING) and not allowed(Phase.DONE, Phase.FLYING)


def test_a_virtual_flight_fires_triggers_only_from_their_phases(monkeypatch):
    from swarmot.mission.synthetic import survey_mission
    from swarmot.virtual import fly

    fired: list[tuple[Phase, Trigger]] = []
    enter = CompanionCore._enter

    def checked(self, trigger, now):
        fired.append((self.phase, trigger))
        return enter(self, trigger, now)

    monkeypatch.setattr(CompanionCore, "_enter", checked)
    result = fly(survey_mission(3, 12, seed=4), seed=3)
    assert result.complete
    assert {t for _, t in fired} >= {Trigger.READY, Trigger.ARMED, Trigger.AT_ALTITUDE, Trigger.HEADING,
                                     Trigger.SETTLED, Trigger.REPORTED, Trigger.LEAVE, Trigger.ON_GROUND,
                                     Trigger.COMPLETE}
    wrong = [(p, t) for p, t in fired if p not in TRANSITIONS[t].sources]
    assert not wrong
