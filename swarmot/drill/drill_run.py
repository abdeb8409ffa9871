"""Run one drill scenario (thin shell): namespaces, nft rules, processes, triggers, evidence.

Per drone K, inside namespace `swd<pid>s<slot>dK`: one simulator (`python3 -m sitl --vehicles 1
--first-id K --base-port 14540`, so vehicle K talks to 127.0.0.1:14540+K on that namespace's
own loopback) and one companion broadcasting on the drill subnet. The attacker, if any, runs in
its own namespace on the same bridge. Everything decided here is in `drill_scenarios.py` (what and
when) and `checker.py` (verdict); this module only starts, polls, signals and collects.
"""

from __future__ import annotations

import dataclasses
import json
import os
import random
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from swarmot.companion.log_schema import is_own_arrival, reported_arrivals
from swarmot.drill.attack import earlier_flight_capture
from swarmot.drill.checker import MissionFacts, RunData, Verdict, check
from swarmot.drill.drill_scenarios import (
    After,
    AllJoined,
    AllVisited,
    Arrivals,
    Control,
    InPhase,
    KillCompanion,
    LandedDisarmed,
    Scenario,
    StartAttacker,
    StartCompanion,
    Step,
    StopAttacker,
    resolved,
)
from swarmot.drill.netns import Network, call_in_namespace
from swarmot.drill.nft import TABLE, NsRules, parse_counters, parse_udp_snmp, ruleset
from swarmot.jsonl import last_jsonl, read_jsonl
from swarmot.log_kinds import LogKind
from swarmot.mission import Mission, mission_toml, world_scenario_toml
from swarmot.processes import Child, stop_all
from swarmot.runner.settings import STRICT_PX4
from swarmot.swarm.flight import flight_key, format_flight_id, new_flight_id
from swarmot.swarm.node import FIELD_CLOCK_SKEW_S

BASE_PORT = 14540
CONTROL_PORT = 14600
SWARM_PORT = 14900
POLL_S = 0.2
STOP_GRACE_S = 8.0  # SIGINT, then this long for a clean exit, then SIGKILL to the group


class DrillAborted(Exception):
    """The drill was interrupted (Ctrl-C / SIGTERM): the scenario tore its network down."""


@dataclasses.dataclass(frozen=True)
class DrillSettings:
    speed_m_s: float = 20.0  # simulator cruise speed and the companions' --speed
    dwell_s: float = 0.5
    altitude_m: float = 8.0
    truth_rate_hz: float = 10.0
    grace_s: float = 30.0  # beyond the scenario's mission time limit, before the drill gives up


def fast_mission(mission: Mission, settings: DrillSettings, out: Path) -> Path:
    """Write the drill's copy of `mission` (short dwell, low altitude) with its key beside it."""
    swarm = mission.swarm
    if swarm.key_file is None:
        if swarm.key is None:
            raise ValueError("the mission has no key (key_file or $SWARMOT_KEY)")
        key_path = out / "mission.key"
        key_path.write_text(swarm.key.hex() + "\n")
        os.chmod(key_path, 0o600)
        swarm = dataclasses.replace(swarm, key_file=key_path.resolve())
    fast = dataclasses.replace(mission, dwell_s=settings.dwell_s, altitude_m=settings.altitude_m, swarm=swarm)
    path = out / "mission.toml"
    path.write_text(mission_toml(fast, base_dir=out))
    return path


class ScenarioRun:
    """One scenario on its own network. `run()` returns the checker's verdict."""

    def __init__(self, scenario: Scenario, mission: Mission, out: Path, *, slot: int,
                 settings: DrillSettings = DrillSettings(), repo: Path | None = None, seed: int = 0,
                 abort: threading.Event | None = None) -> None:
        self.drones = tuple(sorted(d.id for d in mission.drones))
        self.scenario = scenario.resolve(list(self.drones))
        self.mission = mission
        self.out = out
        self.slot = slot
        self.settings = settings
        self.repo = repo or Path.cwd()
        self.seed = seed
        self.abort = abort or threading.Event()
        self.flight_id = new_flight_id()  # every scenario is a flight of its own
        self.net = Network(slot, self.drones, attacker=self.scenario.attack is not None)
        # Every process in its own group (a SIGKILL reaches whatever it started), dying with
        # the drill (PR_SET_PDEATHSIG), stderr appended to <name>.err in the scenario folder.
        self.sims: dict[int, Child] = {}
        self.companions: dict[int, Child] = {}
        self.attacker: Child | None = None
        self.events: list[dict] = []
        self.started_at: float | None = None
        self.finished_at: float | None = None

    # paths
    def log_path(self, d: int) -> Path:
        return self.out / f"drone{d}.jsonl"

    def truth_path(self, d: int) -> Path:
        return self.out / "truth" / f"vehicle_{d}.jsonl"

    def _start(self, name: str, ns: str, argv: list[str]) -> Child:
        """Start `argv` inside namespace `ns`, stdout discarded, stderr to `<name>.err`."""
        return Child(name, self.net.exec_argv(ns, argv), stdout_path=None, stderr_path=self.out / f"{name}.err",
                     cwd=self.repo).start()

    # the whole scenario
    def run(self) -> Verdict:
        self.out.mkdir(parents=True, exist_ok=True)
        for stale in list(self.out.glob("drone*.jsonl")) + list(self.out.glob("truth/*.jsonl")):
            stale.unlink()
        self.mission_path = fast_mission(self.mission, self.settings, self.out)
        self.world_path = self.out / "world.toml"
        self.world_path.write_text(world_scenario_toml(self.mission))
        codes: dict[int, int | None] = {}
        counters: dict[int, dict[str, int]] = {}
        udp: dict[int, dict[str, int]] = {}
        try:
            if self.abort.is_set():
                raise DrillAborted(self.scenario.name)
            self.net.create()
            for d in self.drones:
                self.net.nft_apply(self.net.drone_ns(d), ruleset(self._rules(d)))
            self.started_at = time.time()
            for d in self.drones:
                self._start_sim(d)
            for d in self.drones:
                self._start_companion(d)
            codes = self._drive()
            if self.attacker is not None:
                self.attacker.stop(grace_s=STOP_GRACE_S, term_s=0.0)
            for d in self.drones:
                ns = self.net.drone_ns(d)
                counters[d] = parse_counters(self.net.nft_json(ns, TABLE))
                udp[d] = parse_udp_snmp(self.net.read_file(ns, "/proc/net/snmp"))
        finally:
            self.finished_at = time.time()
            self._stop_all()
            self.net.destroy()
        (self.out / "events.jsonl").write_text("".join(json.dumps(e) + "\n" for e in self.events))
        (self.out / "counters.json").write_text(json.dumps({"nft": counters, "udp": udp}, indent=1))
        verdict = check(self.collect(codes, counters, udp))
        (self.out / "verdict.json").write_text(json.dumps(verdict.to_dict(), indent=1))
        return verdict

    def collect(self, codes, counters, udp) -> RunData:
        m = self.mission
        facts = MissionFacts(
            waypoints={w.id: (w.enu[0], w.enu[1]) for w in m.waypoints}, drones=self.drones,
            dwell_s=self.settings.dwell_s, acceptance_radius_m=m.acceptance_radius_m, fence=m.geofence)
        attacker = None
        manifest = self.out / "attacker.json"
        if manifest.exists():
            try:
                attacker = json.loads(manifest.read_text())
            except json.JSONDecodeError:
                attacker = None
        return RunData(
            scenario=self.scenario, mission=facts,
            logs={d: read_jsonl(self.log_path(d)) for d in self.drones},
            truth={d: read_jsonl(self.truth_path(d)) for d in self.drones},
            exit_codes=codes, counters=counters,
            udp_errors={d: max(u.get("InErrors", 0), u.get("RcvbufErrors", 0)) for d, u in udp.items()},
            attacker=attacker, events=self.events)

    def _rules(self, d: int) -> NsRules:
        return NsRules(
            interface="eth0", own=self.net.address(d),
            peers=tuple(self.net.address(p) for p in self.drones if p != d), swarm_port=SWARM_PORT,
            loss_percent=self.scenario.loss_percent,
            attacker=self.net.attacker_address if self.scenario.attack else None, drone_ids=self.drones)

    # processes
    def _start_sim(self, d: int) -> None:
        home = self.mission.home
        s = self.settings
        argv = [sys.executable, "-m", "sitl", "--vehicles", "1", "--first-id", str(d),
                "--home", f"{home.lat},{home.lon},{home.alt}", "--base-port", str(BASE_PORT),
                "--control-port", str(CONTROL_PORT), "--speed", str(s.speed_m_s), "--accel", "20",
                "--climb-rate", "8", "--descent-rate", "8", "--land-speed", "5",
                "--rtl-alt", str(s.altitude_m), "--disarm-after-land", "1",
                "--scenario", str(self.world_path), "--truth-dir", str(self.out / "truth"),
                "--truth-rate", str(s.truth_rate_hz), "--quiet", *STRICT_PX4]
        self.sims[d] = self._start(f"sitl{d}", self.net.drone_ns(d), argv)

    def _start_companion(self, d: int) -> None:
        argv = [sys.executable, "-m", "swarmot", "companion", "--id", str(d),
                "--connect", f"udpin://127.0.0.1:{BASE_PORT + d}", "--mission", str(self.mission_path),
                "--swarm", f"{self.net.broadcast}:{SWARM_PORT}", "--bind", "0.0.0.0",
                "--log", str(self.log_path(d)), "--speed", str(self.settings.speed_m_s),
                "--max-mission-time", str(self.scenario.max_mission_s), "--flight", format_flight_id(self.flight_id)]
        if self.scenario.companion_faults:
            argv += ["--faults", f"{self.scenario.companion_faults},seed={self.seed * 100 + d}"]
        self.companions[d] = self._start(f"companion{d}", self.net.drone_ns(d), argv)

    def _start_attacker(self) -> None:
        plan = self.scenario.attack
        assert plan is not None
        capture = self.out / "earlier_flight.hex"
        packets = earlier_flight_capture(
            random.Random(self.seed), mission_key=self._mission_key(), mission=self.mission.id,
            drones=list(self.drones), waypoints=[w.id for w in self.mission.waypoints],
            now_ms=int(time.time() * 1000))
        capture.write_text("".join(p.hex() + "\n" for p in packets))
        insider_key = self.out / "insider.key"  # what a key holder has: this flight's key
        fd = os.open(insider_key, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(flight_key(self._mission_key(), self.flight_id, mission_id=self.mission.id).hex() + "\n")
        argv = [sys.executable, "-m", "swarmot.drill.attacker", "--address", self.net.broadcast,
                "--port", str(SWARM_PORT), "--bind-ip", self.net.attacker_address,
                "--mission-id", str(self.mission.id), "--drones", ",".join(map(str, self.drones)),
                "--waypoints", ",".join(str(w.id) for w in self.mission.waypoints),
                "--forged-rate", str(plan.forged_rate), "--garbage-rate", str(plan.garbage_rate),
                "--replay-after", ",".join(str(a) for a in plan.replay_after_s),
                "--cross-flight", str(capture), "--cross-flight-rate", str(plan.cross_flight_rate),
                "--insider-key", str(insider_key), "--insider-rate", str(plan.insider_rate),
                "--forge-arrivals", str(plan.forged_arrivals),
                "--forge-arrivals-after", str(plan.forged_arrivals_after_s),
                "--skew-s", str(FIELD_CLOCK_SKEW_S),
                "--max-rate", str(plan.max_rate), "--duration", str(plan.duration_s),
                "--manifest", str(self.out / "attacker.json"), "--seed", str(self.seed)]
        self.attacker = self._start("attacker", self.net.attacker_ns, argv)

    def _mission_key(self) -> bytes:
        """The key the companions fly with (the drill's mission copy names its key file)."""
        from swarmot.mission import load_mission

        key = load_mission(self.mission_path).swarm.key
        assert key is not None, "fast_mission always writes a key file"
        return key

    def _stop_all(self) -> None:
        procs = ([self.attacker] if self.attacker else []) + list(self.companions.values()) + list(self.sims.values())
        stop_all(procs, signal.SIGINT, grace_s=STOP_GRACE_S, term_s=0.0)

    # triggers and acts
    def _drive(self) -> dict[int, int | None]:
        steps = list(self.scenario.steps)
        step_i, since = 0, time.monotonic()
        deadline = time.monotonic() + self.scenario.max_mission_s + self.settings.grace_s
        while time.monotonic() < deadline:
            if self.abort.is_set():
                raise DrillAborted(self.scenario.name)
            if step_i < len(steps):
                step = steps[step_i]
                if self._triggered(step, since):
                    self._act(step, step_i)
                    step_i, since = step_i + 1, time.monotonic()
                elif time.monotonic() - since > step.timeout_s:
                    self._event(step_i, step, "timeout", detail=f"{_describe(step.when)} not seen "
                                f"within {step.timeout_s:g} s")
                    step_i = len(steps)
            # done when every companion is, unless a step still waits to start one or for a vehicle
            # (a vehicle whose companion is dead may still be flying home on its own)
            if all(p.poll() is not None for p in self.companions.values()) \
                    and not any(isinstance(s.do, StartCompanion) or isinstance(s.when, LandedDisarmed)
                                for s in steps[step_i:]):
                break
            time.sleep(POLL_S)
        for i, step in enumerate(steps[step_i:], start=step_i):
            self._event(i, step, "timeout", detail="mission ended before the trigger")
        return {d: p.poll() for d, p in self.companions.items()}

    def _triggered(self, step: Step, since: float) -> bool:
        w = step.when
        if isinstance(w, After):
            return time.monotonic() - since >= w.seconds
        if isinstance(w, AllJoined):
            return all(any(r.get("kind") == LogKind.REPORT_SENT for r in read_jsonl(self.log_path(d)))
                       for d in self.drones)
        if isinstance(w, AllVisited):
            believed = reported_arrivals({d: read_jsonl(self.log_path(d)) for d in self.drones})
            return {w for _, w in believed} >= {wp.id for wp in self.mission.waypoints}
        if isinstance(w, Arrivals):
            return sum(1 for r in read_jsonl(self.log_path(resolved(w.drone))) if is_own_arrival(r)) >= w.count
        if isinstance(w, InPhase):
            states = [r for r in read_jsonl(self.log_path(resolved(w.drone))) if r.get("kind") == LogKind.STATE]
            return bool(states) and states[-1].get("phase") == w.phase
        if isinstance(w, LandedDisarmed):
            last = last_jsonl(self.truth_path(resolved(w.drone)))
            if not last:
                return False
            return not last.get("in_air") and not last.get("armed")
        raise ValueError(f"unknown trigger {w!r}")

    def _act(self, step: Step, i: int) -> None:
        a = step.do
        if isinstance(a, Control):
            ok, detail = self._control(a)
            self._event(i, step, "done" if ok else "failed", ok=ok, detail=detail)
        elif isinstance(a, KillCompanion):
            proc = self.companions[resolved(a.drone)]
            proc.kill()
            self._event(i, step, "done", detail=f"SIGKILL companion {a.drone} (pid {proc.pid})")
        elif isinstance(a, StartCompanion):
            self._start_companion(resolved(a.drone))
            self._event(i, step, "done", detail=f"companion {a.drone} started again")
        elif isinstance(a, StartAttacker):
            self._start_attacker()
            self._event(i, step, "done", detail="attacker started")
        elif isinstance(a, StopAttacker):
            if self.attacker is not None:
                self.attacker.stop(grace_s=STOP_GRACE_S, term_s=0.0)
            self._event(i, step, "done", detail="attacker stopped")

    def _control(self, a: Control, tries: int = 25) -> tuple[bool, str]:
        """Send a simulator control command inside the drone's namespace (retried: battery_swap
        is refused until the vehicle has landed and disarmed)."""
        from sitl.control import send_command

        kwargs: dict[str, Any] = dict(a.args)
        ns = self.net.drone_ns(resolved(a.drone))
        detail = ""
        for _ in range(tries):
            try:
                reply = call_in_namespace(ns, lambda: send_command(CONTROL_PORT, resolved(a.drone), a.action, **kwargs))
            except (OSError, TimeoutError) as exc:
                reply = {"ok": False, "error": str(exc)}
            detail = json.dumps(reply)[-300:]
            if reply.get("ok"):
                return True, detail
            time.sleep(0.2)
        return False, detail

    def _event(self, i: int, step: Step, status: str, ok: bool | None = None, detail: str = "") -> None:
        act = step.do.action if isinstance(step.do, Control) else type(step.do).__name__
        self.events.append({"t": round(time.time(), 3), "step": i, "when": _describe(step.when), "act": act,
                            "status": status, "ok": ok if ok is not None else status == "done", "detail": detail})


def _describe(obj) -> str:
    fields = ", ".join(f"{f.name}={getattr(obj, f.name)}" for f in dataclasses.fields(obj))
    return f"{type(obj).__name__}({fields})"
