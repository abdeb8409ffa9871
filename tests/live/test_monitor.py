"""`swarmot monitor`'s pure part (MAVLink messages -> positions in the mission frame), its URL
rules, the shell's swarm socket with real datagrams, and its bad input (one line, exit 2)."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink

from swarmot.exit_codes import ExitCode
from swarmot.geo import GeoPoint, LocalFrame
from swarmot.live.monitor import Monitor
from swarmot.live.vehicles import VehicleFeed, pymavlink_address
from swarmot.mission.loader import load_mission
from swarmot.ports import free_port
from swarmot.swarm.flight import flight_key, new_flight_id
from swarmot.swarm.packet import encode
from swarmot.swarm.radio import TransportConfig
from swarmot.swarm.reports import Arrived, Heading, Join

ROOT = Path(__file__).resolve().parents[2]
HOME = GeoPoint(41.3905, -73.957, 55.0)


def _msg(sysid: int, build, compid: int = 1):
    """A message as pymavlink hands it over: packed and parsed back, with its source ids."""
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    parser = mavlink.MAVLink(None)
    return parser.decode(bytearray(build(mav).pack(mav)))


def test_positions_are_put_in_the_mission_frame_with_the_vehicle_state() -> None:
    frame = LocalFrame(HOME)
    feed = VehicleFeed(frame, [1, 2])
    point = frame.to_geo(30.0, -12.0, 20.0)
    gpi = lambda m: m.global_position_int_encode(1000, int(point.lat * 1e7), int(point.lon * 1e7),  # noqa: E731
                                                 int(point.alt * 1000), 20_000, 0, 0, 0, 0)
    hb = lambda m: m.heartbeat_encode(2, 12, 128 | 1, 0x04040000, 4)  # noqa: E731 - armed
    assert feed.on_message(_msg(1, hb), 1.0) is None
    assert feed.on_message(_msg(1, lambda m: m.sys_status_encode(0, 0, 0, 0, 12000, -1, 87, 0, 0, 0, 0, 0, 0)),
                           1.0) is None
    p = feed.on_message(_msg(1, gpi), 2.0)
    assert p is not None and p.drone == 1 and p.t == 2.0
    assert abs(p.east - 30.0) < 0.05 and abs(p.north + 12.0) < 0.05 and p.up == 20.0
    assert p.in_air and p.battery_pct == 87.0 and p.mode
    other = feed.on_message(_msg(2, gpi), 2.0)  # drone 2 never sent a heartbeat: not armed, not in the air
    assert other is not None and not other.in_air and other.battery_pct is None
    assert feed.on_message(_msg(7, gpi), 2.0) is None and feed.ignored == 1  # not a drone of the mission
    no_fix = lambda m: m.global_position_int_encode(0, 0, 0, 0, 0, 0, 0, 0, 0)  # noqa: E731
    assert feed.on_message(_msg(1, no_fix), 3.0) is None
    camera = feed.on_message(_msg(1, lambda m: m.heartbeat_encode(2, 12, 0, 0, 4), compid=100), 3.0)
    assert camera is None and feed.on_message(_msg(1, gpi), 4.0).in_air  # a camera's heartbeat is not the vehicle's


def test_vehicle_urls() -> None:
    assert pymavlink_address("udpin://0.0.0.0:14550") == ("udpin:0.0.0.0:14550", None)
    assert pymavlink_address("udp://:14550") == ("udpin:0.0.0.0:14550", None)
    assert pymavlink_address("tcpout://10.0.0.2:5760") == ("tcp:10.0.0.2:5760", None)
    assert pymavlink_address("serial:///dev/ttyUSB0:57600") == ("/dev/ttyUSB0", 57600)
    with pytest.raises(ValueError, match="only listens"):
        pymavlink_address("udpout://10.0.0.2:14550")
    with pytest.raises(ValueError):
        pymavlink_address("udpin://0.0.0.0:99999")


def test_the_monitor_admits_the_flights_datagrams_and_counts_the_others() -> None:
    mission = load_mission(ROOT / "missions" / "default.toml")
    assert mission.swarm.key is not None
    flight = new_flight_id()
    port = free_port()
    now = time.time()
    monitor = Monitor(mission, mission.swarm.key, flight, TransportConfig(address="127.255.255.255", port=port),
                      clock=lambda: now)
    key = flight_key(mission.swarm.key, flight, mission_id=mission.id)
    other = flight_key(mission.swarm.key, new_flight_id(), mission_id=mission.id)
    seq = int(now * 1000) << 20
    sent = [encode(Join(1, 1), key=key, mission=mission.id, sender=1, seq=seq + 1),
            encode(Heading(1, 4, 2), key=key, mission=mission.id, sender=1, seq=seq + 2),
            encode(Arrived(1, 4, 1000), key=key, mission=mission.id, sender=1, seq=seq + 3),
            encode(Arrived(2, 5, 0), key=other, mission=mission.id, sender=2, seq=seq + 1)]  # another flight
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
    try:
        for data in sent:
            tx.sendto(data, ("127.255.255.255", port))
        deadline = time.monotonic() + 5
        while monitor.stats.datagrams < len(sent) and time.monotonic() < deadline:
            monitor.poll()
            time.sleep(0.01)
    finally:
        tx.close()
        monitor.close()
    snap = monitor.shared.snapshot(now)
    assert snap["channel"]["accepted"] == 3 and snap["channel"]["rejected"] == {"tag": 1}
    visited = {w["id"]: w["visited"] for w in snap["waypoints"] if w["visited"]}
    assert visited == {4: [{"drone": 1, "t": round(now, 3), "reading": 1.0}]}


def _monitor(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "swarmot", "monitor", *args], capture_output=True, text=True,
                          timeout=60, cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


FLIGHT = "01a2ace777d0408d8fd4b01e045d5b74"


@pytest.mark.parametrize(("args", "words"), [
    (["--mission", "missions/default.toml", "--flight", "xyz"], ["--flight"]),
    (["--mission", "missions/default.toml", "--flight", FLIGHT, "--vehicle", "udpout://10.0.0.2:14550"],
     ["--vehicle", "only listens"]),
    (["--mission", "missions/default.toml", "--flight", FLIGHT, "--swarm", "10.0.0.255"], ["--swarm"]),
    (["--mission", "missions/default.toml", "--flight", FLIGHT, "--live", "nowhere"], ["--live"]),
    (["--mission", "missions/nope.toml", "--flight", FLIGHT], ["nope.toml"]),
    (["--mission", "missions/default.toml", "--flight", FLIGHT, "--duration", "-1"], ["--duration"]),
    (["--mission", "missions/default.toml", "--flight", FLIGHT, "--final", "/proc/nope/x.json"], ["--final"]),
])
def test_bad_input_is_one_line_and_exit_2(args: list[str], words: list[str]) -> None:
    r = _monitor(*args)
    assert r.returncode == ExitCode.BAD_INPUT, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert all(w in lines[0] for w in words), lines[0]


def test_a_short_monitor_writes_its_final_snapshot(tmp_path: Path) -> None:
    final = tmp_path / "final.json"
    r = _monitor("--mission", "missions/default.toml", "--flight", FLIGHT, "--swarm", f"127.255.255.255:{free_port()}",
                 "--duration", "0.5", "--final", str(final))
    assert r.returncode == 0, r.stderr
    assert "http://127.0.0.1:" in r.stdout
    snap = json.loads(final.read_text())
    assert snap["full"] and snap["total"] == 12 and snap["channel"]["accepted"] == 0
