"""The one loop that drives a core (`driver.py`): its dispatch, its cadence, and that both shells
(the companion process and the in-memory fleet) run their cores through it and nothing else."""

from __future__ import annotations

import ast
from pathlib import Path

from swarmot.companion.driver import Cadence, CoreDriver
from swarmot.companion.events import Arm, Broadcast, Command, Exit, Record
from swarmot.exit_codes import ExitCode
from swarmot.log_kinds import LogKind

from .test_core import at, make_core

REPO = Path(__file__).resolve().parents[2]
SHELLS = ("swarmot/companion/process.py", "swarmot/virtual/fleet.py")


class Recorder:
    """`Effects` that writes down what it was asked to do, in order."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def record(self, record):
        self.calls.append(("record", record.kind))

    def make_durable(self):
        self.calls.append(("durable",))

    def end_of_batch(self, durable):
        self.calls.append(("end", durable))

    def broadcast(self, datagram):
        self.calls.append(("broadcast", datagram))

    def command(self, command):
        self.calls.append(("command", command))

    def exit(self, decided):
        self.calls.append(("exit", decided.code))


def test_own_records_are_durable_before_anything_leaves():
    rec = Recorder()
    driver = CoreDriver(make_core(), rec)
    driver.feed([Record(LogKind.COMMAND, {}), Record(LogKind.REPORT_RECEIVED, {}), Command(Arm()),
                 Record(LogKind.REPORT_RECEIVED, {}), Broadcast(b"x")])
    assert rec.calls == [("record", "command"), ("record", "report_received"), ("durable",), ("command", Arm()),
                         ("record", "report_received"), ("broadcast", b"x"), ("end", False)]
    rec.calls.clear()
    driver.feed([Broadcast(b"y"), Record(LogKind.DROPOUT, {})])  # own, last: durable before the batch ends
    assert rec.calls == [("broadcast", b"y"), ("record", "dropout"), ("durable",), ("end", True)]


def test_only_the_first_exit_is_carried_out():
    rec = Recorder()
    driver = CoreDriver(make_core(), rec)
    driver.feed([Exit(ExitCode.NOT_READY, "not ready"), Exit(ExitCode.OK, "later")])
    driver.feed([Exit(ExitCode.REFUSED, "again")])
    assert [c for c in rec.calls if c[0] == "exit"] == [("exit", ExitCode.NOT_READY)]
    assert driver.exit == Exit(ExitCode.NOT_READY, "not ready")


def test_the_cadence_polls_telemetry_and_ticks_at_their_periods():
    rec = Recorder()
    core = make_core()
    driver = CoreDriver(core, rec, Cadence(telemetry_period_s=0.5, tick_period_s=1.0))
    driver.start(0.0)
    asked: list[float] = []

    def latest():
        asked.append(now)
        return at(0, 0, alt=0, in_air=False, armed=False) if len(asked) % 2 else None  # every other one is new

    ticks = []
    for step in range(11):
        now = step * 0.25  # exact in binary: the periods add up without drift
        if driver.poll(now, latest):
            ticks.append(now)
    assert asked == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]
    assert ticks == [0.0, 1.0, 2.0]
    assert core.telemetry is not None and driver.next_due == 3.0


def test_the_cpu_clock_charges_the_core_not_the_effects():
    ticks = iter(range(100))
    rec = Recorder()
    driver = CoreDriver(make_core(), rec, cpu_clock=lambda: float(next(ticks)))
    driver.start(0.0)
    driver.think(0.1)
    assert driver.cpu_s == 2.0  # one unit per core call, whatever the effects did


def _core_calls(path: Path) -> list[str]:
    """`x.on_*(...)` / `x.think(...)` calls and isinstance checks on actions in a shell module."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            attr = node.func.attr
            base = ast.unparse(node.func.value)
            if base.endswith("core") and (attr.startswith("on_") or attr in ("think", "stop")):
                found.append(f"{node.lineno}: {ast.unparse(node.func)}")
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "isinstance":
            kinds = ast.unparse(node.args[1])
            if any(k in kinds for k in ("Broadcast", "Command", "Exit", "Record")):
                found.append(f"{node.lineno}: isinstance(..., {kinds})")
    return found


def test_both_shells_feed_their_cores_only_through_the_driver():
    """Neither shell calls a core input or dispatches an action itself: the driver does both."""
    for rel in SHELLS:
        assert _core_calls(REPO / rel) == [], rel


def test_both_shells_run_a_core_driver(tmp_path):
    from swarmot.companion.process import Companion, CompanionOptions
    from swarmot.companion.virtual_vehicle import VirtualVehicle
    from swarmot.mission import load_mission
    from swarmot.runner.bundled import resolve_mission
    from swarmot.runner.settings import flight_settings
    from swarmot.swarm.flight import new_flight_id
    from swarmot.swarm.virtual_radio import VirtualAirspace
    from swarmot.virtual import VirtualFleet, scenario_of, simulated_vehicle

    mission = load_mission(resolve_mission("default"))
    fleet = VirtualFleet(mission)
    assert all(isinstance(d.driver, CoreDriver) and d.driver.effects is d for d in fleet.drones.values())
    fs = flight_settings(mission, None, None, None)
    opts = CompanionOptions(drone=1, connect="virtual://1", mission=mission, swarm_address="239.0.0.1",
                            swarm_port=1, key=bytes(32), log_path=tmp_path / "d1.jsonl", flight_id=new_flight_id())
    vehicle = VirtualVehicle(simulated_vehicle(mission, 1, fs), scenario_of(mission))
    companion = Companion(opts, vehicle=vehicle, radio=VirtualAirspace().open, signals=False)
    assert isinstance(companion.driver, CoreDriver) and companion.driver.core is companion.core
    assert companion.driver.cadence == fleet.options.cadence == Cadence()  # one cadence, not two copies
