"""A whole swarm on loopback for end-to-end tests: one simulator process, one companion each.

Real processes, real MAVSDK, real UDP (TCP to the ArduPilot personality, as ArduPilot SITL
serves it). The mission is the bundled default with a shorter dwell and a faster simulator so
a full survey takes well under a minute. `autopilot="ardupilot"` flies the simulator's
ArduCopter personality with its stock parameters (silent links, GUIDED, RTL_ALT_M, ...); only
its boot is shortened (GPS fix and EKF in seconds, not ArduCopter SITL's ~40 s).
"""

from __future__ import annotations

import json
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from swarmot.log_kinds import LogKind
from swarmot.mission import load_mission
from swarmot.runner.settings import STRICT_PX4
from swarmot.swarm.flight import format_flight_id, new_flight_id
from tests.sitl.sitl_support import free_ports

REPO = Path(__file__).resolve().parents[2]
DEFAULT_MISSION = REPO / "missions" / "default.toml"
SPEED = 20.0


def free_tcp_ports(vehicles: int) -> int:
    """A base port with base + 10 k free for TCP, k < vehicles (ArduPilot SITL's spacing)."""
    return free_ports(vehicles, stride=10, kind=socket.SOCK_STREAM)


def fast_mission(tmp: Path, source: Path = DEFAULT_MISSION, **replace: str) -> Path:
    """A copy of `source` with a short dwell and low altitude, key path made absolute."""
    text = source.read_text()
    text = re.sub(r"(?m)^dwell_s = .*$", "dwell_s = 0.5", text)
    text = re.sub(r"(?m)^altitude_m = .*$", "altitude_m = 8.0", text)
    text = re.sub(r'(?m)^key_file = "(.*)"$', lambda m: f'key_file = "{(source.parent / m.group(1)).as_posix()}"', text)
    for key, value in replace.items():
        text = re.sub(rf"(?m)^{key} = .*$", f"{key} = {value}", text)
    path = tmp / "mission.toml"
    path.write_text(text)
    return path


class SwarmRun:
    """Start with `start()`, then `wait()`; `records(i)` reads companion i's log."""

    def __init__(self, tmp: Path, mission_path: Path, *, companion_args: tuple[str, ...] = (),
                 flight_id: bytes | None = None, autopilot: str = "px4", sim_args: tuple[str, ...] = ()) -> None:
        self.tmp = tmp
        self.mission_path = mission_path
        self.mission = load_mission(mission_path)
        self.ids = [d.id for d in self.mission.drones]
        n = max(self.ids)
        self.base = free_ports(n + 4)
        self.control_port = self.base + n + 1
        self.swarm_port = self.base + n + 2
        self.companion_args = companion_args
        self.autopilot = autopilot
        self.sim_args = sim_args
        self.tcp_base = free_tcp_ports(n) if autopilot == "ardupilot" else None
        self.flight_id = flight_id or new_flight_id()  # one flight: the same id for every companion
        self.sim: subprocess.Popen | None = None
        self.companions: dict[int, subprocess.Popen] = {}
        self.truth_dir = tmp / "truth"

    def start(self) -> SwarmRun:
        scenario = self.tmp / "scenario.toml"
        from swarmot.mission import world_scenario_toml

        scenario.write_text(world_scenario_toml(self.mission))
        home = self.mission.home
        self.sim = subprocess.Popen(
            [sys.executable, "-m", "sitl", "--vehicles", str(len(self.ids)), "--first-id", str(min(self.ids)),
             "--home", f"{home.lat},{home.lon},{home.alt}", "--base-port", str(self.base),
             "--control-port", str(self.control_port), "--speed", str(SPEED), "--accel", "20",
             "--climb-rate", "8", "--descent-rate", "8", "--land-speed", "5",
             "--scenario", str(scenario), "--truth-dir", str(self.truth_dir), "--quiet", *self._personality(),
             *self.sim_args],
            cwd=REPO, stdout=subprocess.DEVNULL, stderr=open(self.tmp / "sitl.err", "w"))
        for drone in self.ids:
            self.start_companion(drone)
        return self

    def _personality(self) -> list[str]:
        if self.autopilot == "ardupilot":
            return ["--autopilot", "ardupilot", "--tcp-base-port", str(self.tcp_base),
                    "--gps-fix-s", "2", "--ekf-ready-s", "6"]
        # The strictest PX4 the simulator models (COMMAND_INT in GLOBAL_INT only, PR #26408; no
        # unused param set, PR #27541), as `swarmot run` flies the companions.
        return ["--autopilot", self.autopilot, *STRICT_PX4]

    def connect_url(self, drone: int) -> str:
        if self.autopilot == "ardupilot":  # ArduPilot SITL: instance s - 1 on TCP 5760 + 10 (s - 1)
            return f"tcpout://127.0.0.1:{self.tcp_base + 10 * (drone - 1)}"
        return f"udpin://127.0.0.1:{self.base + drone}"

    def start_companion(self, drone: int) -> subprocess.Popen:
        err = open(self.tmp / f"companion{drone}.err", "a")
        proc = subprocess.Popen(
            [sys.executable, "-m", "swarmot", "companion", "--id", str(drone),
             "--connect", self.connect_url(drone), "--mission", str(self.mission_path),
             "--swarm", f"127.255.255.255:{self.swarm_port}", "--log", str(self.log_path(drone)),
             "--speed", str(SPEED), "--max-mission-time", "150", "--flight", format_flight_id(self.flight_id),
             *self.companion_args],
            cwd=REPO, stdout=subprocess.DEVNULL, stderr=err)
        self.companions[drone] = proc
        return proc

    def log_path(self, drone: int) -> Path:
        return self.tmp / f"drone{drone}.jsonl"

    def records(self, drone: int) -> list[dict]:
        path = self.log_path(drone)
        if not path.exists():
            return []
        out = []
        for line in path.read_text().splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                pass
        return out

    def wait_for(self, predicate, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.2)
        raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")

    def arrivals_sent(self, drone: int) -> list[int]:
        return [r["waypoint"] for r in self.records(drone)
                if r["kind"] == LogKind.REPORT_SENT and r.get("report") == "Arrived"]

    def control(self, vehicle: int, action: str, **kw) -> dict:
        from sitl.control import send_command

        return send_command(self.control_port, vehicle, action, **kw)

    def wait(self, timeout: float = 150.0) -> dict[int, int]:
        deadline = time.monotonic() + timeout
        codes = {}
        for drone, proc in self.companions.items():
            try:
                codes[drone] = proc.wait(max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                codes[drone] = None
        return codes

    def stop(self) -> None:
        for proc in list(self.companions.values()) + ([self.sim] if self.sim else []):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in list(self.companions.values()) + ([self.sim] if self.sim else []):
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()

    def stderr(self, drone: int) -> str:
        return (self.tmp / f"companion{drone}.err").read_text()

    def assert_mission_complete(self, codes: dict[int, int | None]) -> None:
        """Every waypoint visited exactly once; every surviving log knows every reading."""
        assert all(c == 0 for c in codes.values()), (codes, {d: self.stderr(d)[-2000:] for d in codes})
        waypoints = sorted(w.id for w in self.mission.waypoints)
        visits = sorted(w for d in self.ids for w in self.arrivals_sent(d))
        assert visits == waypoints, f"visits {visits}"
        readings = {}
        for d in self.ids:
            for r in self.records(d):
                if r["kind"] == LogKind.REPORT_SENT and r.get("report") == "Arrived":
                    readings[str(r["waypoint"])] = {str(d): r["reading"]}
        for d in self.ids:
            final = [r for r in self.records(d) if r["kind"] == LogKind.FINAL_STATE][-1]
            assert final["visited"] == waypoints
            for wp, by in readings.items():
                for drone, raw in by.items():
                    assert final["arrivals"][wp][drone] == raw, (d, wp, drone)
