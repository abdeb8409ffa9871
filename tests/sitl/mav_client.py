"""A tiny pymavlink client for tests: the simulator's second, independent implementation check."""

from __future__ import annotations

import math
import os
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

mavlink = mavutil.mavlink


class Client:
    def __init__(self, url: str, sysid: int = 250, compid: int = 190) -> None:
        self.conn = mavutil.mavlink_connection(url, source_system=sysid, source_component=compid, dialect="common")
        self.mav = self.conn.mav

    def recv(self, kind: str, timeout: float = 5.0, cond=lambda m: True):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.conn.recv_match(type=kind, blocking=True, timeout=max(0.01, deadline - time.monotonic()))
            if msg is not None and cond(msg):
                return msg
        raise TimeoutError(f"no {kind} within {timeout}s")

    def heartbeat(self):
        self.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def command_long(self, command: int, *params: float, target: int = 1, timeout: float = 3.0):
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(target, 1, command, 0, *p)
        return self.recv("COMMAND_ACK", timeout, lambda m: m.command == command)

    def command_int(self, command: int, frame: int, p1=0.0, p2=0.0, p3=0.0, p4=math.nan, x=0, y=0, z=0.0,
                    target: int = 1, timeout: float = 3.0):
        self.mav.command_int_send(target, 1, frame, command, 0, 0, p1, p2, p3, p4, x, y, z)
        return self.recv("COMMAND_ACK", timeout, lambda m: m.command == command)

    def close(self) -> None:
        self.conn.close()
