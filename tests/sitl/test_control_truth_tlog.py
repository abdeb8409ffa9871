"""Fault injection (control socket + client + CLI form), ground truth files, tlogs, CLI shell."""

from __future__ import annotations

import asyncio
import itertools
import json
import math
import signal
import socket
import subprocess
import sys
import time

import pytest

from sitl import truth
from sitl.config import VehicleConfig
from sitl.control import send_command
from sitl.fleet import Fleet, FleetConfig
from sitl.geo import GeoPoint

from .mav_client import Client, mavlink, mavutil
from .sitl_support import FAST, REPO, free_port_block


def drain(client: Client) -> None:
    while client.conn.recv_match(blocking=False) is not None:
        pass


@pytest.mark.realtime
def test_control_battery_drain_and_errors(sim_factory):
    sim = sim_factory(FAST, vehicles=2)
    client = Client(f"udpin:127.0.0.1:{sim.port(2)}")
    try:
        assert send_command(sim.control_port, None, "list") == {"ok": True, "vehicles": [1, 2]}
        reply = send_command(sim.control_port, 2, "battery", percent=15)
        assert reply["ok"] and reply["state"]["battery_pct"] == pytest.approx(15.0)
        client.recv("SYS_STATUS", 3, lambda m: m.battery_remaining == 15)
        client.recv("BATTERY_STATUS", 3, lambda m: m.battery_remaining == 15)
        assert send_command(sim.control_port, 1, "status")["state"]["battery_pct"] == 100.0  # others untouched
        # drain multiplier: armed on the ground draws idle current; 5000x empties 15 % fast
        assert send_command(sim.control_port, 2, "drain", multiplier=5000)["ok"]
        ack = client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=2)
        assert ack.result == mavlink.MAV_RESULT_ACCEPTED
        client.recv("SYS_STATUS", 5, lambda m: m.battery_remaining <= 5)
        # errors are replies, not crashes
        assert not send_command(sim.control_port, 9, "status")["ok"]
        assert "unknown action" in send_command(sim.control_port, 1, "explode")["error"]
        assert not send_command(sim.control_port, 1, "battery", percent=150)["ok"]
        assert not send_command(sim.control_port, 1, "battery")["ok"]
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.settimeout(2)
        s.sendto(b"\x00\xffnot json", ("127.0.0.1", sim.control_port))
        assert json.loads(s.recv(4096))["ok"] is False
        s.close()
        assert send_command(sim.control_port, None, "ping")["ok"]
    finally:
        client.close()


@pytest.mark.realtime
def test_link_cut_then_kill(sim_factory):
    sim = sim_factory(FAST)
    client = Client(f"udpin:127.0.0.1:{sim.port(1)}")
    try:
        client.recv("HEARTBEAT", 3)
        reply = send_command(sim.control_port, 1, "link_cut", seconds=1.5)
        assert reply["ok"] and reply["link_up"] is False and reply["local_port"] == sim.vehicle_local_port(1)
        time.sleep(0.05)
        drain(client)
        t0 = time.monotonic()
        client.mav.command_long_send(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        msg = client.recv("GLOBAL_POSITION_INT", 5)  # first message after the outage
        assert time.monotonic() - t0 > 1.3
        assert send_command(sim.control_port, 1, "status")["state"]["armed"] is False  # the arm was lost
        assert msg is not None
        assert send_command(sim.control_port, 1, "kill")["ok"]
        time.sleep(0.05)
        drain(client)
        with pytest.raises(TimeoutError):
            client.recv("HEARTBEAT", 2.5)
        state = send_command(sim.control_port, 1, "status")["state"]
        assert state["killed"] is True and state["armed"] is False
    finally:
        client.close()


@pytest.mark.realtime
def test_battery_swap_only_landed_and_disarmed(sim_factory):
    sim = sim_factory([*FAST, "--battery-start", "30", "--param", "COM_LOW_BAT_ACT=0", "--param", "NAV_ACC_RAD=3"])
    client = Client(f"udpin:127.0.0.1:{sim.port(1)}")
    try:
        client.recv("HEARTBEAT", 3)
        client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        reply = send_command(sim.control_port, 1, "battery_swap")
        assert not reply["ok"] and "landed and disarmed" in reply["error"]
        client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
        reply = send_command(sim.control_port, 1, "battery_swap")
        assert reply["ok"] and reply["state"]["battery_pct"] == 100.0
        client.mav.param_request_read_send(1, 1, b"NAV_ACC_RAD", -1)
        assert client.recv("PARAM_VALUE", 2, lambda m: m.param_id == "NAV_ACC_RAD").param_value == 3.0  # --param
    finally:
        client.close()


@pytest.mark.realtime
def test_ctl_cli_form(sim_factory):
    sim = sim_factory(FAST)
    out = subprocess.run([sys.executable, "-m", "sitl", "ctl", "--port", str(sim.control_port), "--vehicle", "1",
                          "battery", "42"], cwd=REPO, capture_output=True, text=True, timeout=10)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["state"]["battery_pct"] == pytest.approx(42.0)
    out = subprocess.run([sys.executable, "-m", "sitl", "ctl", "--port", str(sim.control_port), "--vehicle", "1",
                          "battery"], cwd=REPO, capture_output=True, text=True, timeout=10)
    assert out.returncode == 2 and "needs a value" in out.stderr


@pytest.mark.realtime
def test_sigterm_and_sigint_exit_cleanly_with_truth_and_tlog(tmp_path):
    for sig in (signal.SIGTERM, signal.SIGINT):
        base = free_port_block(2)
        truth_dir, tlog_dir = tmp_path / f"truth{sig}", tmp_path / f"tlog{sig}"
        proc = subprocess.Popen(
            [sys.executable, "-m", "sitl", "--base-port", str(base), *FAST, "--truth-dir", str(truth_dir),
             "--tlog-dir", str(tlog_dir), "--truth-rate", "10"],
            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        client = Client(f"udpin:127.0.0.1:{base + 1}")
        try:
            client.recv("HEARTBEAT", 5)
            assert client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
            client.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)
            client.recv("GLOBAL_POSITION_INT", 5, lambda m: m.relative_alt > 9_000)
        finally:
            client.close()
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=10)
        assert proc.returncode == 0 and "Traceback" not in stderr
        records = truth.load(truth_dir / "vehicle_1.jsonl")
        assert len(records) >= 5
        assert set(records[0]) >= {"t", "east", "north", "up", "lat", "lon", "alt", "mode", "armed", "in_air",
                                   "battery_pct"}
        assert records[-1]["in_air"] is True and records[-1]["up"] > 8.5  # final record written at shutdown
        assert all(b["t"] > a["t"] for a, b in itertools.pairwise(records))
        # the tlog holds both directions and pymavlink reads it
        log = mavutil.mavlink_connection(str(tlog_dir / "vehicle_1.tlog"))
        senders, kinds, stamps = set(), set(), []
        while True:
            m = log.recv_match()
            if m is None:
                break
            senders.add(m.get_srcSystem())
            kinds.add(m.get_type())
            stamps.append(m._timestamp)
        assert {1, 250} <= senders
        assert {"HEARTBEAT", "GLOBAL_POSITION_INT", "COMMAND_LONG", "COMMAND_ACK"} <= kinds
        assert abs(stamps[-1] - time.time()) < 60 and stamps == sorted(stamps)


@pytest.mark.parametrize(
    "args,message",
    [
        (["--vehicles", "0"], "--vehicles must be within"),
        (["--home", "abc"], "home must be LAT,LON,ALT"),
        (["--home", "95,8,0"], "out of range"),
        (["--speed", "fast"], "--speed must be a number"),
        (["--scenario", "/nonexistent/s.toml"], "cannot read"),
        (["--first-id", "250", "--vehicles", "10"], "system ids"),
        (["--no-such-flag"], "unrecognized arguments"),
        (["--param", "NOPE=1"], "no such px4 parameter"),
        (["--param", "COM_LOW_BAT_ACT=9"], "must be within 0..3"),
    ],
)
def test_bad_arguments_give_one_clear_line(args, message):
    out = subprocess.run([sys.executable, "-m", "sitl", *args], cwd=REPO, capture_output=True, text=True, timeout=10)
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_bad_scenario_file_is_reported(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[sensor]\nname = "WAYTOOLONGNAME"\n')
    out = subprocess.run([sys.executable, "-m", "sitl", "--scenario", str(bad)], cwd=REPO, capture_output=True,
                         text=True, timeout=10)
    assert out.returncode == 2 and "name must be 1-10" in out.stderr and "Traceback" not in out.stderr


@pytest.mark.realtime
def test_in_process_fleet_python_api(tmp_path):
    """Start N vehicles from Python, in this process's asyncio loop."""
    base = free_port_block(4)

    async def scenario():
        listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        listener.bind(("127.0.0.1", base + 3))
        listener.setblocking(False)
        cfg = FleetConfig(vehicles=3, base_port=base, spacing=10.0, home=GeoPoint(46.0, 7.0, 500.0),
                          vehicle=VehicleConfig(cruise_speed=25.0), truth_dir=tmp_path)
        loop = asyncio.get_running_loop()
        async with Fleet(cfg) as fleet:
            assert fleet.vehicle_ids == [1, 2, 3]
            assert fleet.vehicle(3).east == 20.0 and fleet.vehicle(3).params["MPC_XY_CRUISE"] == 25.0
            data = await asyncio.wait_for(loop.sock_recv(listener, 2048), 3)
            parser = mavlink.MAVLink(None)
            msgs = parser.parse_buffer(data)
            assert msgs and msgs[0].get_srcSystem() == 3
            await asyncio.sleep(0.3)
        listener.close()

    asyncio.run(asyncio.wait_for(scenario(), 10))
    recs = truth.load(tmp_path / "vehicle_3.jsonl")
    assert recs and recs[0]["east"] == 20.0


def test_flown_distance_and_torn_lines(tmp_path):
    path = tmp_path / "t.jsonl"
    lines = [json.dumps({"t": i, "east": 3.0 * i, "north": 4.0 * i, "up": 10}) for i in range(5)]
    path.write_text("\n".join(lines) + '\n{"t": 5, "east": ')  # killed mid-write
    assert len(truth.load(path)) == 5
    assert truth.flown_distance(path) == pytest.approx(20.0)
    assert truth.flown_distance([]) == 0.0
