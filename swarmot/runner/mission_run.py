"""`swarmot run` orchestration: for each strategy, one simulator process hosting every drone,
one companion process per drone, a passive swarm listener and the simulator's control port
for progress; then ground truth, logs and reports into the output directory.

The pure parts live elsewhere (`results`, `progress`, `observer.SwarmObserver`, `maps`); this
module is the shell that owns processes, sockets, files and the clock.

Stopping order matters and is the same for a finished run, a timeout and Ctrl-C: companions
first (SIGINT: they command RTL / land and exit), then wait for the drones to touch down,
then the simulator (SIGINT: it flushes truth and tlog files), then SIGKILL for anything left.
A second Ctrl-C skips the waiting.

With `vehicles` (`swarmot run --vehicles URL,...`) no simulator is started: each companion
connects to one of the user's vehicles (PX4 or ArduPilot SITL, real drones) and records its
link as a tlog; progress comes from the swarm listener and the companions' logs, and the
tracks for Table I and the maps from those tlogs (`tracks`), as there is no ground truth.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import swarmot
from sitl.control import send_command
from sitl.truth import load as load_truth
from sitl.truth import truth_clock_origin
from swarmot.audit import LatencyTracker, summarize
from swarmot.audit.truth import truth_path
from swarmot.companion.phases import IN_FLIGHT_PHASES
from swarmot.exit_codes import DECIDED, ExitCode
from swarmot.jsonl import JsonlTail, read_jsonl
from swarmot.live.controls import ControlRefused, Controls
from swarmot.log_kinds import LogKind
from swarmot.mission import Mission, load_mission, mission_toml, world_scenario_toml
from swarmot.mission.containment import refuse_outside_fence
from swarmot.mission.model import SignatureSettings
from swarmot.mission.summary import waypoints_in_sources
from swarmot.ports import NoFreePorts, pick_ports, port_free
from swarmot.processes import Child, ProcessError, stop_all
from swarmot.runner import results
from swarmot.runner.live_page import LiveFeed, LivePage
from swarmot.runner.maps import draw_maps
from swarmot.runner.observer import SwarmListener, SwarmObserver
from swarmot.runner.operator import SwarmOperator
from swarmot.runner.options import RunError, RunOptions, check_vehicles
from swarmot.runner.progress import DroneRow, Header, ProgressPrinter
from swarmot.runner.rescue import rescue_if_airborne
from swarmot.runner.results import TABLE_ORDER
from swarmot.runner.settings import STRICT_PX4, FlightSettings, flight_settings, mission_timeout
from swarmot.runner.tracks import track_from_tlog
from swarmot.runner.vehicle_faults import OPERATOR_KINDS, Fault, FaultSchedule, stray_point
from swarmot.swarm.flight import format_flight_id, new_flight_id
from swarmot.swarm.keys import (
    OPERATOR_KEY_NAME,
    drone_key_name,
    generate_drone_keys,
    generate_operator_key,
    load_drone_key,
    load_key,
)
from swarmot.swarm.reports import DropCause
from swarmot.swarm.signatures import private_key_from_bytes

SIM_READY = "swarmot-sitl: ready"
LOOP_S = 0.1
STATUS_EVERY_S = 1.0
# After the operator's RETURN_ALL, a companion not heard leaving on that order by then (a
# DROPOUT with cause OPERATOR on the swarm channel) is not waited for: it is stopped as before.
OBEY_WAIT_S = 5.0
# Every companion shares this host with the one simulator process that plays all the autopilots.
# Real autopilots have their own processors and answer whatever the companions do, so the
# companions run at a lower priority than the simulator: a 50-drone swarm that keeps both cores
# busy must not starve the "autopilots" of the CPU they need to acknowledge a command in time.
COMPANION_NICENESS = 10
LATENCY_WINDOW_S = 30.0  # the progress display's report latency covers reports sent this recently
GCS_LOCAL_BASE = 18570  # PX4 SITL: instance i's GCS link binds 18570 + i (px4-rc.mavlink)
VEHICLES_PREFLIGHT_S = 120.0  # extra limit with user vehicles: their EKF and GPS (ArduCopter SITL ~40 s)


def _child_env() -> dict[str, str]:
    env = dict(os.environ)
    root = str(Path(swarmot.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def default_companion_command() -> list[str]:
    return [sys.executable, "-m", "swarmot", "companion"]


class Interrupts:
    """Counts SIGINT / SIGTERM while installed; the run polls it instead of unwinding."""

    def __init__(self) -> None:
        self.count = 0
        self._old: dict[int, Any] = {}

    def _handle(self, signum, frame) -> None:
        self.count += 1

    def __enter__(self) -> Interrupts:
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[sig] = signal.signal(sig, self._handle)
            except ValueError:  # not the main thread
                pass
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


def _sleep(seconds: float, interrupts: Interrupts, at_least: int = 1) -> bool:
    """Sleep unless interrupted `at_least` times; True if the sleep was cut short."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if interrupts.count >= at_least:
            return True
        time.sleep(min(0.05, max(0.0, end - time.monotonic())))
    return interrupts.count >= at_least


# --------------------------------------------------------------------------- one strategy


class StrategyFlight:
    """One strategy: simulator + companions + listener, from start to collected results."""

    def __init__(self, mission: Mission, strategy: str, options: RunOptions, fs: FlightSettings,
                 out: Path, key_file: Path, key: bytes, interrupts: Interrupts, printer: ProgressPrinter,
                 live: LivePage | None = None) -> None:
        self.mission = mission
        self.strategy = strategy
        self.options = options
        self.fs = fs
        self.dir = out / strategy
        self.key_file = key_file
        self.key = key
        self.interrupts = interrupts
        self.printer = printer
        self.ids = [d.id for d in mission.drones]
        self.sim: Child | None = None
        self.companions: dict[int, Child] = {}
        self.listener: SwarmListener | None = None
        self.flight_id = new_flight_id()  # one per strategy flight: no packet of another run applies
        self.drone_keys: Path | None = None
        if mission.signatures is not None:  # per-drone signatures: fresh keys for this flight, in the run dir
            self.drone_keys = self.dir / "keys"
            public = generate_drone_keys(self.drone_keys, self.ids, overwrite=True)
            operator_public = generate_operator_key(self.drone_keys, overwrite=True)  # signs RETURN_ALL / LAND
            self.mission = mission = dataclasses.replace(
                mission, signatures=SignatureSettings(tuple(sorted(public.items())), operator_public))
        self.observer = SwarmObserver.for_flight(
            key, self.flight_id, mission.id, members=self.ids, waypoints=[w.id for w in mission.waypoints],
            silence_timeout_s=mission.swarm.silence_timeout_s,
            public_keys=mission.signatures.as_dict() if mission.signatures is not None else None)
        self.status: dict[int, dict] = {}
        self.result = results.StrategyRun(strategy, {i: results.DroneRun(i) for i in self.ids})
        self.vehicles = dict(zip(self.ids, options.vehicles, strict=True)) if options.vehicles else {}
        self.timeout_s = options.timeout_s or (mission_timeout(mission, fs)
                                               + (VEHICLES_PREFLIGHT_S if self.vehicles else 0.0))
        self.result.timeout_s = self.timeout_s
        self._reported_exit: set[int] = set()
        self._arrivals_printed = 0
        self._stop_mark = 10**9
        self._stopped: set[int] = set()  # companions the runner itself told to stop
        self.rescued: set[int] = set()  # drones the runner sent home after their companion died
        self.control_port: int | None = None
        # The operator's voice on this flight's swarm channel (RETURN_ALL, LAND): the Ctrl-C path
        # uses it, and so can the live page (its `Controls`). Set once the swarm address is known.
        self.operator: SwarmOperator | None = None
        self.gcs_local_base: int | None = None
        self.schedule = FaultSchedule(options.faults)
        self.latency = LatencyTracker()
        self._log_tails: dict[int, JsonlTail] = {}
        self._companion_state: dict[int, dict] = {}  # latest phase and battery from each companion's log
        self.feed: LiveFeed | None = None if live is None else live.flight(
            self.observer, strategy, None if self.vehicles else self.dir / "truth", self._live_controls())

    def _live_controls(self) -> Controls:
        """What the page's "return all" and "land" buttons call: this flight's operator command
        (`runner/operator.py`, a signed swarm message every companion obeys), the same the Ctrl-C
        path sends. The operator exists once the swarm channel is open; before, a press is refused."""
        return _OperatorControls(self)

    def _listen(self) -> None:
        """Drain the swarm listener (through the live page's model when there is one)."""
        if self.listener is None:
            return
        if self.feed is not None:
            self.feed.listen(self.listener, time.time())
        else:
            self.listener.poll(time.time())

    def log(self, text: str) -> None:
        self.printer.event(f"[{self.strategy}] {text}")

    # -- setup ------------------------------------------------------------------------------

    def _ports(self) -> tuple[int, int, int]:
        first, last = min(self.ids), max(self.ids)
        hosted = list(range(first, last + 1))
        gcs = {self.options.gcs_port} if self.options.gcs_port is not None else set()
        base = pick_ports(hosted, avoid=gcs)  # base + id for every hosted vehicle
        taken = {base + i for i in hosted} | gcs
        control = pick_ports([0], avoid=taken)
        swarm = pick_ports([0], avoid=taken | {control})
        self.gcs_local_base = self._gcs_local_base(hosted, taken | {control, swarm}) if gcs else None
        return base, control, swarm

    @staticmethod
    def _gcs_local_base(hosted: list[int], taken: set[int]) -> int:
        """PX4 SITL's 18570 + id if all of those are free, else a free block (another run, a
        real PX4 SITL on this host)."""
        ports = [GCS_LOCAL_BASE + i for i in hosted]
        if not taken.intersection(ports) and all(port_free(p) for p in ports):
            return GCS_LOCAL_BASE
        return pick_ports(hosted, avoid=taken)

    def _swarm_address(self) -> str:
        if self.options.swarm_address:
            return self.options.swarm_address
        import ipaddress

        addr = ipaddress.ip_address(self.mission.swarm.address)
        if addr.is_loopback or addr.is_multicast:
            return self.mission.swarm.address
        self.log(f"swarm address {addr} is not on this host; simulated run uses 127.255.255.255")
        return "127.255.255.255"

    def _write_inputs(self, swarm_address: str, swarm_port: int) -> tuple[Path, Path]:
        self.dir.mkdir(parents=True, exist_ok=True)
        swarm = dataclasses.replace(self.mission.swarm, address=swarm_address, port=swarm_port,
                                    key_file=self.key_file.resolve(), key=self.key)
        flown = dataclasses.replace(self.mission, cruise_speed_m_s=self.fs.cruise_m_s, dwell_s=self.fs.dwell_s,
                                    strategy=self.strategy, swarm=swarm)
        mission_file = self.dir / "mission.toml"
        mission_file.write_text(mission_toml(flown, self.dir), encoding="utf-8")
        load_mission(mission_file)  # what the companions get must load
        scenario = self.dir / "scenario.toml"
        scenario.write_text(world_scenario_toml(self.mission), encoding="utf-8")
        return mission_file, scenario

    def _start_sim(self, base: int, control: int, scenario: Path) -> None:
        first, last = min(self.ids), max(self.ids)
        home = self.mission.home
        starts = {d.start_percent for d in self.mission.drones}
        argv = [sys.executable, "-m", "sitl", "--vehicles", str(last - first + 1), "--first-id", str(first),
                "--home", f"{home.lat!r},{home.lon!r},{home.alt!r}", "--base-port", str(base),
                "--control-port", str(control), "--speed", str(self.fs.cruise_m_s),
                "--climb-rate", str(self.fs.climb_m_s), "--descent-rate", str(self.fs.descent_m_s),
                "--land-speed", str(self.fs.land_m_s), "--accel", str(self.fs.accel_m_s2),
                "--rtl-alt", str(self.mission.altitude_m), "--scenario", str(scenario),
                "--truth-dir", str(self.dir / "truth"), "--tlog-dir", str(self.dir / "tlog"),
                *STRICT_PX4]
        if len(starts) == 1:
            argv += ["--battery-start", str(starts.pop())]
        if self.fs.factor > 1:
            argv += ["--disarm-after-land", "1.0"]
        if self.options.gcs_port is not None and self.gcs_local_base is not None:
            argv += ["--gcs-port", str(self.options.gcs_port), "--gcs-local-base", str(self.gcs_local_base)]
        logs = self.dir / "logs"
        self.sim = Child("simulator", argv, logs / "sitl.stdout", logs / "sitl.stderr", env=_child_env()).start()
        deadline = time.monotonic() + self.options.sim_ready_timeout_s
        while True:
            printed = self.sim.stdout_text()
            if SIM_READY in printed:
                # the simulator's own zero: this loop sees "ready" late on a loaded host
                origin = truth_clock_origin(printed)
                self.result.sim_start = origin if origin is not None else time.time()
                break
            if self.sim.poll() is not None:
                tail = self.sim.stderr_tail(3) or f"exit code {self.sim.returncode}"
                raise RunError(f"simulator failed to start: {tail.splitlines()[-1]}")
            if time.monotonic() > deadline or self.interrupts.count:
                self.sim.stop(signal.SIGINT, 3.0, 2.0)
                if self.interrupts.count:
                    raise KeyboardInterrupt
                raise RunError(f"simulator did not report ready within {self.options.sim_ready_timeout_s:g} s")
            time.sleep(0.05)
        for d in self.mission.drones:
            if len({x.start_percent for x in self.mission.drones}) > 1 and d.start_percent != 100.0:
                reply = send_command(control, d.id, "battery", percent=d.start_percent)
                if not reply.get("ok"):
                    raise RunError(f"simulator refused battery {d.start_percent}% for drone {d.id}: "
                                   f"{reply.get('error')}")
        self.result.files["simulator"] = {"stdout": "logs/sitl.stdout", "stderr": "logs/sitl.stderr"}

    def _start_companions(self, base: int, mission_file: Path, swarm_address: str, swarm_port: int) -> None:
        command = self.options.companion_command or default_companion_command()
        logs = self.dir / "logs"
        for drone in self.ids:
            url = self.vehicles.get(drone, f"udpin://127.0.0.1:{base + drone}")
            argv = [*command, "--id", str(drone), "--connect", url,
                    "--mission", str(mission_file.resolve()), "--swarm", f"{swarm_address}:{swarm_port}",
                    "--key", str(self.key_file.resolve()), "--log", str((logs / f"companion_{drone}.jsonl").resolve()),
                    "--strategy", self.strategy, "--speed", str(self.fs.cruise_m_s),
                    "--flight", format_flight_id(self.flight_id)]
            if self.drone_keys is not None:  # its own key only
                argv += ["--drone-key", str((self.drone_keys / drone_key_name(drone)).resolve())]
            if self.options.swarm_faults:
                argv += ["--faults", self.options.swarm_faults]
            if any(f.kind == "stray" and f.drone == drone for f in self.options.faults):
                wp, east, north = stray_point(self.mission, drone)
                argv += ["--stray-waypoint", f"{wp}:{east!r}:{north!r}"]
                self.result.faults.append({"t_s": 0.0, "fault": Fault("stray", drone).describe(), "kind": "stray",
                                           "drone": drone, "ok": True,
                                           "detail": f"waypoint {wp} at {east:g} m E, {north:g} m N"})
            if not self.options.separation:
                argv += ["--no-separation"]
            if self.fs.factor > 1 and not self.vehicles:  # our simulator's vehicles, sped up
                argv += ["--sim-speed-up", f"{self.fs.factor:g}"]
            if self.vehicles:  # no simulator tlog: the companion records what its vehicle sends
                argv += ["--tlog", str((self.dir / "tlog" / f"vehicle_{drone}.tlog").resolve())]
            self.companions[drone] = Child(f"companion {drone}", argv, logs / f"companion_{drone}.stdout",
                                           logs / f"companion_{drone}.stderr", env=_child_env(),
                                           niceness=COMPANION_NICENESS).start()
        self.result.launched_at = time.time()

    # -- flight -----------------------------------------------------------------------------

    def _poll_status(self, control: int | None) -> None:
        if control is None:  # user vehicles: what their companions last logged
            self._read_logs()
            for drone in self.ids:
                st = self._companion_state.get(drone)
                if st:
                    self.status[drone] = {"mode": st.get("phase"), "battery_pct": st.get("battery_percent"),
                                          "in_air": st.get("phase") in IN_FLIGHT_PHASES, "armed": None}
            return
        for drone in self.ids:
            try:
                reply = send_command(control, drone, "status", timeout=0.3)
            except (TimeoutError, OSError, ValueError):
                self.status.pop(drone, None)
                continue
            if reply.get("ok"):
                self.status[drone] = reply.get("state", {})

    def _rows(self) -> list[DroneRow]:
        targets = self.observer.targets()
        members = self.observer.state.members()
        rows = []
        for drone in self.ids:
            s = self.status.get(drone)
            child = self.companions.get(drone)
            code = None if child is None else child.poll()
            companion = "starting" if child is None else "running" if code is None else f"exit {code}"
            status = members.get(drone)
            if code is None and status is not None and not status.active:
                companion = "done, returning" if status.cause == DropCause.MISSION_COMPLETE else "dropped out"
            rows.append(DroneRow(drone, mode=s.get("mode") if s else None, armed=s.get("armed") if s else None,
                                 in_air=s.get("in_air") if s else None,
                                 battery_pct=s.get("battery_pct") if s else None, target=targets.get(drone),
                                 visited=self.observer.visited_count(drone), companion=companion))
        return rows

    def _read_logs(self) -> None:
        for drone in self.ids:
            tail = self._log_tails.setdefault(drone, JsonlTail(self.dir / "logs" / f"companion_{drone}.jsonl"))
            records = tail.read_new()
            self.latency.feed(drone, records)
            if self.feed is not None:
                self.feed.records(drone, records)
            for r in records:
                if r.get("kind") == LogKind.STATE:
                    self._companion_state[drone] = r

    def _header(self) -> Header:
        start = self.result.launched_at or time.time()
        self._read_logs()
        recent = summarize(self.latency.deliveries, since=time.time() - LATENCY_WINDOW_S)
        return Header(self.strategy, time.time() - start, len(self.observer.visited()), len(self.mission.waypoints),
                      self.timeout_s, recent.p50_s, recent.p99_s)

    def _print_new_arrivals(self) -> None:
        names = {w.id: w.name for w in self.mission.waypoints}
        start = self.result.launched_at or time.time()
        while self._arrivals_printed < len(self.observer.arrivals):
            a = self.observer.arrivals[self._arrivals_printed]
            self._arrivals_printed += 1
            reading = "no reading" if a.reading is None else f"reading {a.reading:g}"
            self.log(f"{a.t - start:6.1f} s  UAV {a.drone} arrived at {names.get(a.waypoint, a.waypoint)}, {reading}")

    def _check_companions(self) -> None:
        for drone, child in self.companions.items():
            code = child.poll()
            if code is None or drone in self._reported_exit:
                continue
            self._reported_exit.add(drone)
            if self.feed is not None:
                self.feed.exited(drone, code)
            if code == 0:
                self.log(f"UAV {drone}: companion finished (landed)")
                continue
            if code == ExitCode.OPERATOR:
                self.log(f"UAV {drone}: companion finished: {'landed' if self._landing_ordered(drone) else 'returned'}"
                         " on the operator's command")
                continue
            if drone in self._stopped:
                self.result.drones[drone].stopped = True
                self.log(f"UAV {drone}: companion stopped (exit code {code})")
                continue
            tail = child.stderr_tail(6)
            self.result.drones[drone].stderr_tail = tail
            last = tail.splitlines()[-1] if tail else "(no stderr)"
            self.result.errors.append(f"companion {drone} exited with code {code}: {last}")
            self.log(f"UAV {drone}: companion exited with code {code}: {last}")
            if code not in DECIDED:  # a decided exit is on the ground, its vehicle landed
                self._rescue(drone)

    def _apply_faults(self, control: int) -> None:
        """Inject the faults that are due (`--fault`), and record each with its outcome."""
        if self.result.launched_at is None:
            return
        elapsed = time.time() - self.result.launched_at
        for fault in self.schedule.due(elapsed):
            self._inject(fault, control, elapsed)
        for drone in sorted(self.schedule.swaps_pending):
            st = self.status.get(drone, {})
            if self.schedule.swap_due(drone, st.get("in_air") is False and st.get("armed") is False):
                self._inject(Fault("swap", drone), control, elapsed)

    def _inject(self, fault: Fault, control: int, elapsed: float) -> None:
        ok, detail = True, ""
        if fault.kind in OPERATOR_KINDS:
            assert self.operator is not None  # made before the companions start
            said = self.operator.return_all() if fault.kind == "return" else self.operator.land(fault.drone)
            self.result.faults.append({"t_s": round(elapsed, 2), "fault": fault.describe(), "kind": fault.kind,
                                       "drone": fault.drone, "ok": True, "detail": said})
            self.log(f"at {elapsed:.1f} s: {said}")
            return
        request = fault.control_request()
        try:
            if request is not None:
                action, arguments = request
                reply = send_command(control, fault.drone, action, **arguments)
            else:
                reply = self._kill_and_restart(fault.drone)
            ok, detail = bool(reply.get("ok")), str(reply.get("error", ""))
        except (TimeoutError, OSError, ValueError) as exc:
            ok, detail = False, str(exc)
        self.result.faults.append({"t_s": round(elapsed, 2), "fault": fault.describe(), "kind": fault.kind,
                                   "drone": fault.drone, "ok": ok, "detail": detail})
        self.log(f"fault at {elapsed:.1f} s: {fault.describe()}" + ("" if ok else f" -- FAILED: {detail}"))

    def _kill_and_restart(self, drone: int) -> dict:
        """SIGKILL a companion mid-flight and start it again: it must recover from its log."""
        old = self.companions[drone]
        if old.poll() is not None:
            return {"ok": False, "error": "companion had already exited"}
        assert old.proc is not None  # it was started (poll() answered)
        old.proc.kill()
        old.proc.wait(5)
        time.sleep(1.0)
        self.companions[drone] = Child(old.name, old.argv, old.stdout_path, old.stderr_path,
                                       env=old.env, niceness=old.niceness).start()
        return {"ok": True}

    def _rescue(self, drone: int) -> None:
        """A drone left in the air by its crashed companion is sent home by the runner."""
        if self.vehicles:
            self.log(f"UAV {drone}: its companion is gone; the vehicle is on its own (its failsafes) - "
                     "take control of it")
            return
        if self.sim is None or self.control_port is None:
            return
        rescued, result = rescue_if_airborne(self.control_port, self.sim.stdout_text(), drone)
        if not rescued:
            return
        self.rescued.add(drone)
        self.log(f"UAV {drone}: left in the air; runner commanded RTL "
                 + ("(accepted)" if result == 0 else f"(result {result})"))

    def _fly(self, control: int | None) -> None:
        deadline = time.monotonic() + self.timeout_s
        next_status = 0.0
        while True:
            now = time.monotonic()
            self._listen()
            if self.feed is not None and self.feed.poll(self.result.sim_start):
                self._read_logs()
            self._print_new_arrivals()
            if control is not None:
                self._apply_faults(control)
            self._check_companions()
            if self.interrupts.count:
                self.result.interrupted = True
                self._bring_home("interrupted")
                return
            if all(c.poll() is not None for c in self.companions.values()):
                return
            if self.sim is not None and self.sim.poll() is not None:
                tail = self.sim.stderr_tail(3)
                self.result.errors.append(f"simulator exited with code {self.sim.returncode} during the flight"
                                          + (f": {tail.splitlines()[-1]}" if tail else ""))
                self.log(self.result.errors[-1])
                return
            if now > deadline:
                self.result.timed_out = True
                unvisited = [w.id for w in self.mission.waypoints if w.id not in self.observer.visited()]
                msg = (f"timeout after {self.timeout_s:.0f} s; waypoints not visited: "
                       f"{', '.join(map(str, unvisited)) or 'none'}")
                self.result.errors.append(msg)
                self.log(msg)
                return
            if now >= next_status:
                next_status = now + STATUS_EVERY_S
                self._poll_status(control)
                self.printer.update(self._header(), self._rows(), now)
            time.sleep(LOOP_S)

    def _wait_landed(self, control: int | None) -> None:
        """After the companions are gone: wait for drones whose companion landed them or was
        told to (not for a crashed companion's drone, which nobody commands any more).
        User vehicles cannot be watched once their companions have let go of the link."""
        if control is None:
            returning = [d for d in self._stopped if self._companion_state.get(d, {}).get("phase") in IN_FLIGHT_PHASES]
            if returning:
                self.log(f"UAV {', '.join(map(str, sorted(returning)))}: told to return and land; "
                         "watch them land (no simulator to ask)")
            return
        waiting = [d for d, c in self.companions.items() if c.returncode == 0 or d in self.rescued
                   or d in self._stopped]
        if not waiting:
            return
        deadline = time.monotonic() + self.options.land_wait_s
        announced = False
        while time.monotonic() < deadline:
            self._listen()
            if self.feed is not None:
                self.feed.poll(self.result.sim_start)
            self._poll_status(control)
            flying = [d for d in waiting if self.status.get(d, {}).get("in_air")]
            if not flying:
                return
            if not announced:
                announced = True
                self.log(f"waiting for UAV {', '.join(map(str, flying))} to land"
                         + (" (Ctrl-C again to stop now)" if self.interrupts.count else ""))
            self.printer.update(self._header(), self._rows(), time.monotonic())
            if _sleep(0.5, self.interrupts, at_least=self._stop_mark + 1):
                self.result.interrupted = True
                return

    def execute(self) -> results.StrategyRun:
        base, sim_control, swarm_port = self._ports()
        control = None if self.vehicles else sim_control  # with user vehicles: no simulator to ask
        self.control_port = control
        swarm_address = self._swarm_address()
        mission_file, scenario = self._write_inputs(swarm_address, swarm_port)
        self.result.settings = {"base_port": None if self.vehicles else base, "control_port": control,
                                "swarm": f"{swarm_address}:{swarm_port}",
                                "flight": format_flight_id(self.flight_id), **self.fs.as_dict()}
        if self.vehicles:
            self.result.settings.update(vehicles={str(d): u for d, u in self.vehicles.items()}, tracks="tlog")
        try:
            if self.vehicles:
                self.log(f"your vehicles: {', '.join(f'UAV {d} {u}' for d, u in self.vehicles.items())}; "
                         f"cruise {self.fs.cruise_m_s:g} m/s, dwell {self.fs.dwell_s:g} s; "
                         f"limit {self.timeout_s:.0f} s")
                self.result.sim_start = time.time()  # track time 0: the tlogs' clock is the wall clock
            else:
                self.log(f"simulator: {len(self.ids)} drone(s), cruise {self.fs.cruise_m_s:g} m/s, "
                         f"dwell {self.fs.dwell_s:g} s; limit {self.timeout_s:.0f} s")
                self._start_sim(base, sim_control, scenario)
                if self.options.gcs_port is not None and self.gcs_local_base is not None:
                    self.result.settings["gcs"] = {"port": self.options.gcs_port, "local_base": self.gcs_local_base}
                    first, last = min(self.ids), max(self.ids)
                    self.log(f"ground station: drones {first}-{last} (system ids {first}-{last}) stream to udp "
                             f"127.0.0.1:{self.options.gcs_port} from udp {self.gcs_local_base + first}-"
                             f"{self.gcs_local_base + last}")
            self.operator = self._make_operator(swarm_address, swarm_port)
            try:
                self.listener = SwarmListener(self.observer, swarm_address, swarm_port)
            except OSError as exc:
                raise RunError(f"cannot listen on swarm port {swarm_address}:{swarm_port}: "
                               f"{exc.strerror or exc}") from None
            self._start_companions(base, mission_file, swarm_address, swarm_port)
            self._fly(control)
            # a Ctrl-C beyond the one that started the stop (if any) means: do not wait
            self._stop_mark = 1 if self.result.interrupted else self.interrupts.count
            live = [c for c in self.companions.values() if c.running]
            self._stopped.update(d for d, c in self.companions.items() if c.running)
            if live:
                stop_all(live, signal.SIGINT, grace_s=15.0, term_s=3.0, hurry=self._hurry)
                self._check_companions()
            if not self._hurry():
                self._wait_landed(control)
        except KeyboardInterrupt:
            self.result.interrupted = True
        finally:
            self._shutdown()
        return self.result

    def _landing_ordered(self, drone: int) -> bool:
        return self.operator is not None and any(s.command == "LAND" and s.target == drone for s in self.operator.sent)

    def _make_operator(self, address: str, port: int) -> SwarmOperator:
        signatures = self.mission.signatures
        private = None
        if signatures is not None and self.drone_keys is not None:
            private = private_key_from_bytes(load_drone_key(self.drone_keys / OPERATOR_KEY_NAME))
        return SwarmOperator(self.key, self.flight_id, self.mission.id, address, port, frozenset(self.ids),
                             private_key=private, public_keys=signatures.as_dict() if signatures is not None else None)

    def _bring_home(self, why: str) -> None:
        """The Ctrl-C path's first step: the operator's RETURN_ALL on the swarm channel; every
        drone leaves, returns and lands, and its companion exits (OPERATOR) once on the ground.
        The processes are stopped as before only if they do not exit within `land_wait_s`
        (or at a second Ctrl-C)."""
        if self.operator is None:
            return
        self.log(f"{why}: {self.operator.return_all()} (Ctrl-C again to stop at once)")
        self.operator.wait_sent()
        self._stop_mark = self.interrupts.count
        sent = time.monotonic()
        deadline = sent + self.options.land_wait_s
        next_status = 0.0
        while time.monotonic() < deadline and not self._hurry():
            if self.listener is not None:
                self.listener.poll(time.time())
            self._check_companions()
            running = sorted(d for d, c in self.companions.items() if c.poll() is None)
            if not running:
                return
            if time.monotonic() - sent > OBEY_WAIT_S and not any(self._obeyed(d) for d in running):
                self.log(f"UAV {', '.join(map(str, running))}: not heard obeying the return within "
                         f"{OBEY_WAIT_S:.0f} s; stopping their companions")
                return
            if time.monotonic() >= next_status:
                next_status = time.monotonic() + STATUS_EVERY_S
                self._poll_status(self.control_port)
                self.printer.update(self._header(), self._rows(), time.monotonic())
            time.sleep(LOOP_S)

    def _obeyed(self, drone: int) -> bool:
        """Whether the swarm channel carried `drone` leaving on the operator's order."""
        status = self.observer.state.status(drone)
        return status is not None and not status.active and status.cause == DropCause.OPERATOR

    def _hurry(self) -> bool:
        """True once Ctrl-C was pressed (again) after stopping began: skip the waiting."""
        return self.interrupts.count > self._stop_mark

    def _shutdown(self) -> None:
        self._stopped.update(d for d, c in self.companions.items() if c.running)
        stop_all(list(self.companions.values()), signal.SIGINT, grace_s=10.0, term_s=2.0, hurry=self._hurry)
        self._check_companions()
        if self.listener is not None:
            self._listen()
            self.listener.close()
        if self.sim is not None:
            self.sim.stop(signal.SIGINT, grace_s=5.0, term_s=2.0)  # SIGINT: flush truth and tlog
        self._collect()

    def _collect(self) -> None:
        self.result.visits = [results.Visit(a.drone, a.waypoint, a.t, a.reading) for a in self.observer.arrivals]
        files: dict[str, Any] = {"mission": "mission.toml", "scenario": "scenario.toml", "drones": {}}
        track = "tlog" if self.vehicles else "truth"
        for drone in self.ids:
            d = self.result.drones[drone]
            truth = self.dir / "truth" / f"vehicle_{drone}.jsonl"
            if self.vehicles:
                tlog = self.dir / "tlog" / f"vehicle_{drone}.tlog"
                d.truth = track_from_tlog(tlog, self.mission.frame, self.result.sim_start or 0.0)
            else:
                d.truth = load_truth(truth) if truth.exists() else []
            log = self.dir / "logs" / f"companion_{drone}.jsonl"
            d.log_events = read_jsonl(log)
            child = self.companions.get(drone)
            d.exit_code = None if child is None else child.returncode
            if child is not None and d.exit_code not in (0, None) and not d.stderr_tail:
                d.stderr_tail = child.stderr_tail(6)
            files["drones"][str(drone)] = {
                **({"truth": f"truth/vehicle_{drone}.jsonl"} if track == "truth" else {}),
                "tlog": f"tlog/vehicle_{drone}.tlog",
                "log": f"logs/companion_{drone}.jsonl", "stderr": f"logs/companion_{drone}.stderr"}
        self.result.files = {k: (v if not isinstance(v, str) else f"{self.strategy}/{v}") for k, v in files.items()}
        self.result.files["drones"] = {k: {n: f"{self.strategy}/{p}" for n, p in v.items()}
                                       for k, v in files["drones"].items()}
        if self.operator is not None:
            self.result.operator = self.operator.history()
        self.result.files["observer"] = {"accepted": self.observer.accepted, "rejected": dict(self.observer.rejected)}


# --------------------------------------------------------------------------- whole run


def write_outputs(mission: Mission, runs: list[results.StrategyRun], out: Path, fs: FlightSettings,
                  maps: bool, vehicles: tuple[str, ...] = ()) -> dict[str, Any]:
    extra: dict[str, Any] = {"settings": fs.as_dict()}
    if vehicles:
        extra["tracks"] = "vehicle telemetry (the companions' tlogs)"  # no simulator ground truth
    doc = results.results_document(mission, runs, extra)
    if maps and runs:
        ordered = sorted(runs, key=lambda r: TABLE_ORDER.index(r.strategy) if r.strategy in TABLE_ORDER else 9)
        panels = {r.strategy: {d: truth_path(r.drones[d].truth) for d in sorted(r.drones)} for r in ordered}
        distances = {s: {int(d): v["distance_m"] for d, v in doc["strategies"][s]["drones"].items()}
                     for s in doc["strategies"]}
        chemical = {w.id for w in waypoints_in_sources(mission)}
        for s in doc["strategies"].values():
            chemical |= {f["waypoint"] for f in s["chemical_finds"]}
        sources = [{"east": s.east, "north": s.north, "radius_m": s.radius_m} for s in mission.world.sources]
        try:
            draw_maps(out / "maps.png", doc["mission"]["waypoints"], panels, sorted(chemical), sources, distances,
                      title=f"{mission.name}: flown paths ("
                            + ("vehicle telemetry" if vehicles else "simulator ground truth") + ")",
                      separation={s: v["separation"] for s, v in doc["strategies"].items() if "separation" in v},
                      fence={s: v["fence"] for s, v in doc["strategies"].items() if "fence" in v})
            doc["files"] = {"maps": "maps.png"}
        except Exception as exc:  # a drawing problem must not lose the results
            doc["files"] = {"maps_error": str(exc)}
    (out / "results.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return doc


class _OperatorControls:
    """The live page's `Controls` for one flight: its operator, once the swarm channel is open."""

    def __init__(self, flight: StrategyFlight) -> None:
        self._flight = flight

    def _operator(self) -> SwarmOperator:
        operator = self._flight.operator
        if operator is None:
            raise ControlRefused("the swarm channel is not open yet: nothing is flying")
        return operator

    def return_all(self) -> str:
        return self._operator().return_all()

    def land(self, drone: int) -> str:
        if drone not in self._flight.ids:
            raise ControlRefused(f"drone {drone} is not in this mission")
        return self._operator().land(drone)


def run_all(options: RunOptions, on_table: Callable[[str], None] | None = None) -> int:
    """Fly the mission with each strategy; returns the exit code (0 complete, 1 incomplete,
    130 interrupted). User errors raise ValueError / RunError with one-line messages."""
    mission = load_mission(options.mission_path)
    refuse_outside_fence(mission)
    key_file = options.key_file or mission.swarm.key_file
    if key_file is None:
        raise RunError(f"{mission.source}: swarm.key_file is not set; give --key FILE "
                       "(see missions/README.md, 'Keys')")
    key = load_key(key_file)
    fs = flight_settings(mission, options.speed, options.speed_up, options.dwell)
    if options.vehicles:
        check_vehicles(mission, options)
    out = options.out_dir
    used = [p for p in (out / "results.json", *(out / s for s in options.strategies)) if p.exists()]
    if used:
        # companions append to (and recover from) their logs: never mix two runs in one folder
        raise RunError(f"output directory {out} already holds a run ({used[0].name}); choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    printer = ProgressPrinter(options.stream, tty=options.tty)
    printer.event(f"swarmot run: mission {mission.name!r} ({mission.source}), {len(mission.drones)} drones x "
                  f"{len(mission.waypoints)} waypoints, strategies {', '.join(options.strategies)}; output {out}")
    printer.event(f"fence: {'; '.join(mission.geofence.describe())}")
    if options.gcs_port is not None:
        printer.event(f"ground station: open QGroundControl (it listens on UDP {options.gcs_port} by default"
                      + (")" if options.gcs_port == 14550 else f"; add a UDP comm link on port {options.gcs_port})")
                      + f" or mavproxy.py --master=udpin:0.0.0.0:{options.gcs_port}; every drone appears under "
                      "its own system id, once per strategy flown (docs/ground-stations.md)")
    live = _start_live(mission, key, options, printer)
    try:
        return _fly_all(mission, options, fs, out, Path(key_file), key, printer, live, on_table)
    finally:
        if live is not None:
            live.stop()


def _start_live(mission: Mission, key: bytes, options: RunOptions, printer: ProgressPrinter) -> LivePage | None:
    """The live page (`--live HOST:PORT`, on by default in `swarmot run`): its URL is printed
    before anything flies. A page that cannot be served stops the run before it starts."""
    if options.live is None:
        return None
    from swarmot.live.server import LiveError

    host, port = options.live
    live = LivePage(mission, key, host, port)
    try:
        url = live.start()
    except LiveError as exc:
        raise RunError(f"{exc} (choose another with --live HOST:PORT, or --no-live)") from None
    printer.event(f"live page: {url}")
    return live


def _fly_all(mission: Mission, options: RunOptions, fs: FlightSettings, out: Path, key_file: Path, key: bytes,
             printer: ProgressPrinter, live: LivePage | None, on_table: Callable[[str], None] | None) -> int:
    runs: list[results.StrategyRun] = []
    fatal: str | None = None
    with Interrupts() as interrupts:
        for strategy in options.strategies:
            if interrupts.count:
                break
            flight = StrategyFlight(mission, strategy, options, fs, out, key_file, key, interrupts, printer, live)
            try:
                runs.append(flight.execute())
            except (RunError, ProcessError, NoFreePorts, OSError, ValueError) as exc:
                fatal = str(exc) if not isinstance(exc, OSError) else f"{exc.strerror or exc}"
                runs.append(flight.result)
                flight.result.errors.append(fatal)
                break
            except BaseException:  # a bug: keep what was collected, then let it show
                runs.append(flight.result)
                write_outputs(mission, runs, out, fs, maps=False, vehicles=options.vehicles)
                raise
            printer.finish()
            write_outputs(mission, runs, out, fs, maps=False, vehicles=options.vehicles)  # partial results survive
        doc = write_outputs(mission, runs, out, fs, options.maps, vehicles=options.vehicles)
    printer.finish()
    table = results.table_one(doc)
    (out / "table1.txt").write_text(table + "\n", encoding="utf-8")
    if on_table is not None:
        on_table(table)
    else:
        options.stream.write("\n" + table + "\n")
        maps = f", maps: {out / 'maps.png'}" if options.maps else ""
        options.stream.write(f"\nresults: {out / 'results.json'}" + maps
                             + "\n")
        options.stream.flush()
    if fatal is not None:
        raise RunError(fatal)
    if interrupts.count:
        return ExitCode.INTERRUPTED
    return ExitCode.OK if doc["complete"] else ExitCode.INCOMPLETE


__all__ = ["StrategyFlight", "run_all", "write_outputs"]
