"""Helpers for simulator tests: free ports, a simulator subprocess, quiet MAVSDK.

(Kept out of conftest.py so that `import` never picks up another folder's conftest.)
"""

from __future__ import annotations

import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from swarmot.ports import free_block

REPO = Path(__file__).resolve().parents[2]


def free_ports(count: int, stride: int = 1, kind: int = socket.SOCK_DGRAM) -> int:
    """A base port B such that B + stride * k (k < count) are free, away from 5760 and 14540-14560."""
    return free_block(count, stride, kind=kind)


def free_port_block(count: int) -> int:
    """A base port B such that B .. B+count are free UDP ports."""
    return free_ports(count + 1)


class SimProcess:
    """``python -m sitl`` as a subprocess; waits for its 'ready' line.

    ``autopilot="ardupilot"`` serves TCP on a free block: system id s on :meth:`tcp_port` (s)."""

    def __init__(self, args: list[str], vehicles: int = 1, autopilot: str = "px4") -> None:
        self.base_port = free_port_block(vehicles + 2)
        self.control_port = self.base_port + vehicles + 1
        self.tcp_base = free_ports(vehicles, 10, socket.SOCK_STREAM)
        cmd = [sys.executable, "-m", "sitl", "--vehicles", str(vehicles), "--base-port", str(self.base_port),
               "--control-port", str(self.control_port), "--autopilot", autopilot,
               "--tcp-base-port", str(self.tcp_base), *args]
        self.proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        lines: queue.Queue = queue.Queue()
        threading.Thread(target=lambda: [lines.put(x) for x in self.proc.stdout], daemon=True).start()
        deadline = time.monotonic() + 30  # generous: the machine may be busy with other suites
        while time.monotonic() < deadline:
            try:
                line = lines.get(timeout=0.2)
            except queue.Empty:
                if self.proc.poll() is not None:
                    break
                continue
            self.lines.append(line)
            if line.strip() == "swarmot-sitl: ready":
                return
        self.stop()
        raise RuntimeError(f"simulator did not start: {self.lines} {self.proc.stderr.read()}")

    def port(self, vehicle_id: int) -> int:
        return self.base_port + vehicle_id

    def tcp_port(self, vehicle_id: int) -> int:
        return self.tcp_base + 10 * (vehicle_id - 1)

    def vehicle_local_port(self, vehicle_id: int) -> int:
        for line in self.lines:
            if line.startswith(f"swarmot-sitl: vehicle {vehicle_id}:"):
                return int(line.split(" from udp ", 1)[1].split(":", 1)[1].split(";", 1)[0])
        raise KeyError(vehicle_id)

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode


# Fast but physical: 100 m takes 100/40 + 40/40 = 3.5 s.
FAST = ["--speed", "40", "--accel", "40", "--climb-rate", "20", "--descent-rate", "20",
        "--land-speed", "10", "--rtl-alt", "20", "--takeoff-alt", "10", "--disarm-after-land", "0.5"]


def quiet_mavsdk() -> None:
    """MAVSDK's C++ core logs to stdout unless a subscriber swallows it."""
    from mavsdk import log_subscribe

    log_subscribe(lambda level, message, file, line: True)
