"""`swarmot run --gcs PORT` with pymavlink standing in for QGroundControl.

A real run of the bundled default mission (OT only, --speed-up 6); the "GCS" binds the port
first, as QGC does on 14550, and sends its own heartbeat as system 255. While the companions
fly it must see every drone's HEARTBEAT and GLOBAL_POSITION_INT on that one port (told apart by
system id) with the positions moving, read a parameter from one drone, and download that drone's
geofence (the companion uploaded it) and mission; the run must still complete.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from swarmot.ports import free_port

from .runner_support import REPO, processes_mentioning, run_env

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

mavlink = mavutil.mavlink
pytestmark = pytest.mark.realtime  # a whole `swarmot run` in real time (~45 s)

DRONES = {1, 2, 3}
GCS_SYSID, GCS_COMPID = 255, 190  # QGroundControl's own ids


class Gcs:
    """The ground station: every message it heard, and one request at a time."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=GCS_SYSID,
                                               source_component=GCS_COMPID, dialect="common")
        self.heartbeats: dict[int, int] = {}
        self.positions: dict[int, list[tuple[int, int, int]]] = {}
        self.next_heartbeat = 0.0

    def pump(self, seconds: float, until=lambda m: False):
        """Read for up to ``seconds``; return the first message ``until`` accepts (or None)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if time.monotonic() >= self.next_heartbeat and self.conn.clients:
                self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                self.next_heartbeat = time.monotonic() + 1.0
            m = self.conn.recv_match(blocking=True, timeout=0.1)
            if m is None:
                continue
            kind, src = m.get_type(), m.get_srcSystem()
            if kind == "HEARTBEAT":
                self.heartbeats[src] = self.heartbeats.get(src, 0) + 1
            elif kind == "GLOBAL_POSITION_INT":
                self.positions.setdefault(src, []).append((m.lat, m.lon, m.relative_alt))
            if until(m):
                return m
        return None

    def airborne(self) -> set[int]:
        return {s for s, p in self.positions.items() if p and p[-1][2] > 5000}

    def download(self, sysid: int, mission_type: int) -> list:
        """MISSION_REQUEST_LIST -> COUNT -> each item -> our ACK, retrying lost steps."""
        mav = self.conn.mav

        def mine(kind):
            return lambda m: (m.get_type() == kind and m.get_srcSystem() == sysid
                              and m.target_system == GCS_SYSID and m.mission_type == mission_type)

        count = None
        for _ in range(5):
            mav.mission_request_list_send(sysid, 1, mission_type)
            count = self.pump(1.0, mine("MISSION_COUNT"))
            if count is not None:
                break
        assert count is not None, f"no MISSION_COUNT from drone {sysid}"
        items = []
        for seq in range(count.count):
            item = None
            for _ in range(5):
                mav.mission_request_int_send(sysid, 1, seq, mission_type)
                item = self.pump(1.0, lambda m, seq=seq: mine("MISSION_ITEM_INT")(m) and m.seq == seq)
                if item is not None:
                    break
            assert item is not None, f"no item {seq} from drone {sysid}"
            items.append(item)
        mav.mission_ack_send(sysid, 1, mavlink.MAV_MISSION_ACCEPTED, mission_type)
        return items


def test_a_ground_station_watches_and_queries_the_flight(tmp_path):
    port = free_port()
    gcs = Gcs(port)  # bound before the run starts, as QGC already listens on 14550
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "swarmot", "run", "--strategy", "ot", "--speed-up", "6",
                             "--gcs", str(port), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO, env=run_env())
    try:
        # every drone on the one port, its own system id; then in the air
        gcs.pump(60.0, lambda m: len(gcs.airborne()) == len(DRONES))
        assert set(gcs.heartbeats) == DRONES, gcs.heartbeats
        assert gcs.airborne() == DRONES, {s: p[-1] for s, p in gcs.positions.items()}
        # a parameter from one drone, answered to us
        cruise = None
        for _ in range(5):
            gcs.conn.mav.param_request_read_send(2, 1, b"MPC_XY_CRUISE", -1)
            cruise = gcs.pump(1.0, lambda m: m.get_type() == "PARAM_VALUE" and m.get_srcSystem() == 2
                              and m.param_id == "MPC_XY_CRUISE")
            if cruise is not None:
                break
        assert cruise is not None and cruise.param_value > 10  # --speed-up 6 raised the mission's cruise
        fence = gcs.download(2, mavlink.MAV_MISSION_TYPE_FENCE)
        assert len(fence) >= 3 and all(i.command in (mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                                     mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                                                     mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                                                     mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION) for i in fence)
        gcs.download(2, mavlink.MAV_MISSION_TYPE_MISSION)  # the companion flies by reposition: none, answered
        def spread_m(sysid: int) -> float:  # how far apart the fixes we saw are, north + east
            lats, lons = zip(*((lat, lon) for lat, lon, _ in gcs.positions[sysid]), strict=True)
            return (max(lats) - min(lats)) * 0.0111 + (max(lons) - min(lons)) * 0.0083

        gcs.pump(30.0, lambda m: all(spread_m(d) > 20 for d in DRONES))
        assert all(spread_m(d) > 20 for d in DRONES), {d: spread_m(d) for d in DRONES}  # they fly as we watch
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        gcs.conn.close()
    assert proc.returncode == 0, f"stdout:\n{stdout[-3000:]}\nstderr:\n{stderr[-3000:]}"
    assert "Traceback" not in stdout + stderr
    lines = stdout.splitlines()
    assert any("ground station: open QGroundControl" in line and str(port) in line for line in lines[:4]), lines[:4]
    assert any(f"stream to udp 127.0.0.1:{port}" in line for line in lines)
    doc = json.loads((out / "results.json").read_text())
    s = doc["strategies"]["ot"]
    assert doc["complete"] and s["complete"] and s["unvisited"] == []
    assert s["settings"]["gcs"]["port"] == port
    assert processes_mentioning(str(out)) == []
