"""The MAVLink side through pymavlink, independent of MAVSDK: messages, commands, params."""

from __future__ import annotations

import math
import socket
import time

import pytest

from sitl.px4.modes import FlightMode

from .mav_client import Client, mavlink
from .sitl_support import FAST

pytestmark = pytest.mark.realtime  # simulator subprocesses, real-time flights


@pytest.fixture
def sim(sim_factory):
    return sim_factory([*FAST, "--home", "47.0,8.0,400"])


@pytest.fixture
def client(sim):
    c = Client(f"udpin:127.0.0.1:{sim.port(1)}")
    c.recv("HEARTBEAT", 5)
    yield c
    c.close()


def test_heartbeat_and_telemetry_fields(client):
    hb = client.recv("HEARTBEAT")
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.type == mavlink.MAV_TYPE_QUADROTOR and hb.autopilot == mavlink.MAV_AUTOPILOT_PX4
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == FlightMode.HOLD.custom_mode
    assert hb.get_msgbuf()[0] == 0xFD  # MAVLink 2 framing
    pos = client.recv("GLOBAL_POSITION_INT")
    assert (pos.lat, pos.lon, pos.alt, pos.relative_alt) == (470000000, 80000000, 400000, 0)
    status = client.recv("SYS_STATUS")
    assert status.onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK
    assert status.battery_remaining == 100
    assert client.recv("EXTENDED_SYS_STATE").landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
    batt = client.recv("BATTERY_STATUS")
    assert batt.battery_remaining == 100 and batt.voltages[0] > 4000
    assert client.recv("GPS_RAW_INT").fix_type >= 3
    assert client.recv("HOME_POSITION").latitude == 470000000
    assert client.recv("NAMED_VALUE_FLOAT").name == "CHEM"


def test_request_message_and_set_interval(client):
    ack = client.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert ack.target_system == 250 and ack.target_component == 190  # back to the sender
    version = client.recv("AUTOPILOT_VERSION")
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    ack = client.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, 12345)
    assert ack.result == mavlink.MAV_RESULT_DENIED  # PX4 has no stream for it
    ack = client.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, math.nan)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED  # (uint16_t)roundf(NaN) is 0: HEARTBEAT
    # 50 Hz GLOBAL_POSITION_INT
    ack = client.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 20_000)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("GLOBAL_POSITION_INT")
    t0 = time.monotonic()
    for _ in range(25):
        client.recv("GLOBAL_POSITION_INT")
    assert time.monotonic() - t0 < 1.0
    # disable it
    client.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, -1)
    time.sleep(0.1)
    while client.conn.recv_match(blocking=False):
        pass
    with pytest.raises(TimeoutError):
        client.recv("GLOBAL_POSITION_INT", 0.5)
    ack = client.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000)
    assert ack.result == mavlink.MAV_RESULT_FAILED  # get_stream_name knows no such stream


def test_unsupported_and_denied_commands(client):
    assert client.command_long(31999).result == mavlink.MAV_RESULT_UNSUPPORTED
    assert client.command_long(mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1).result == mavlink.MAV_RESULT_UNSUPPORTED
    with pytest.raises(TimeoutError):  # an unknown arming action: Commander does not answer
        client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 7, timeout=0.5)
    # take-off while disarmed: PX4 accepts (Commander's AUTO_TAKEOFF intention; the fixture agrees), then Hold
    assert client.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7).result == mavlink.MAV_RESULT_ACCEPTED
    assert client.command_long(mavlink.MAV_CMD_DO_SET_MODE, 1, 4, 3).result == mavlink.MAV_RESULT_ACCEPTED
    # custom-mode flag missing / unknown mode: the MAVLink receiver acks ACCEPTED, nothing changes
    assert client.command_long(mavlink.MAV_CMD_DO_SET_MODE, 0, 4, 3).result == mavlink.MAV_RESULT_ACCEPTED
    assert client.command_long(mavlink.MAV_CMD_DO_SET_MODE, 1, 6, 0).result == mavlink.MAV_RESULT_ACCEPTED
    assert client.recv("HEARTBEAT", 3).custom_mode == FlightMode.HOLD.custom_mode
    # reposition while landed and disarmed: accepted (Hold), nothing moves; without the mode flag: unsupported
    ack = client.command_int(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL_INT, -1, 1, 0, math.nan,
                             470001000, 80000000, 420.0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    ack = client.command_int(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL_INT, -1, 0, 0, math.nan,
                             470001000, 80000000, 420.0)
    assert ack.result == mavlink.MAV_RESULT_UNSUPPORTED
    # commands for another system are ignored, as PX4 does
    client.mav.command_long_send(7, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    with pytest.raises(TimeoutError):
        client.recv("COMMAND_ACK", 0.5)


def test_flight_with_command_long_and_int(client):
    assert client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("HEARTBEAT", 3, lambda m: m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    ack = client.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, math.nan, 0, 0, math.nan, math.nan, math.nan, 415.0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("HEARTBEAT", 3, lambda m: m.custom_mode == FlightMode.TAKEOFF.custom_mode)
    client.recv("GLOBAL_POSITION_INT", 5, lambda m: m.relative_alt > 14_800)
    assert client.recv("EXTENDED_SYS_STATE", 3, lambda m: True).landed_state in (
        mavlink.MAV_LANDED_STATE_IN_AIR, mavlink.MAV_LANDED_STATE_TAKEOFF)
    assert client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    disarm = client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    assert disarm.result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED  # Commander::disarm: not landed
    # reposition 50 m north, 25 m above the 400 m home (AMSL: the only frame PX4 main accepts), yaw 90 deg
    ack = client.command_int(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL_INT, -1, 1, 0,
                             math.pi / 2, 470004500, 80000000, 425.0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    pos = client.recv("GLOBAL_POSITION_INT", 6,
                      lambda m: abs(m.lat - 470004500) < 20 and abs(m.relative_alt - 25_000) < 200)
    assert pos.alt == pytest.approx(425_000, abs=200)
    # DO_SET_MODE AUTO.RTL goes home and lands
    ack = client.command_long(mavlink.MAV_CMD_DO_SET_MODE, 1, 4, 5)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("HEARTBEAT", 3, lambda m: m.custom_mode == FlightMode.RTL.custom_mode)
    client.recv("EXTENDED_SYS_STATE", 15, lambda m: m.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND)
    client.recv("HEARTBEAT", 5, lambda m: not m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    pos = client.recv("GLOBAL_POSITION_INT")
    assert abs(pos.lat - 470000000) < 20 and pos.relative_alt == 0


def test_land_command(client):
    client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    client.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)
    client.recv("GLOBAL_POSITION_INT", 5, lambda m: m.relative_alt > 9_000)
    assert client.command_long(mavlink.MAV_CMD_NAV_LAND).result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("HEARTBEAT", 3, lambda m: m.custom_mode == FlightMode.LAND.custom_mode)
    client.recv("EXTENDED_SYS_STATE", 10, lambda m: m.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND)
    client.recv("HEARTBEAT", 5, lambda m: not m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


def test_parameter_protocol(client):
    client.mav.param_request_list_send(1, 1)
    seen = {}
    first = client.recv("PARAM_VALUE", 3)
    seen[first.param_id] = first
    while len(seen) < first.param_count:
        m = client.recv("PARAM_VALUE", 2)
        seen[m.param_id] = m
    assert {"MIS_TAKEOFF_ALT", "MPC_XY_CRUISE", "RTL_RETURN_ALT", "MAV_SYS_ID"} <= set(seen)
    assert sorted(m.param_index for m in seen.values()) == list(range(first.param_count))
    assert seen["MPC_XY_CRUISE"].param_value == pytest.approx(40.0)
    client.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 33.0, mavlink.MAV_PARAM_TYPE_REAL32)
    echo = client.recv("PARAM_VALUE", 2, lambda m: m.param_id == "MIS_TAKEOFF_ALT")
    assert echo.param_value == pytest.approx(33.0)
    client.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
    assert client.recv("PARAM_VALUE", 2, lambda m: m.param_id == "MIS_TAKEOFF_ALT").param_value == pytest.approx(33.0)
    client.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", -5.0, mavlink.MAV_PARAM_TYPE_REAL32)  # out of range: stored
    assert client.recv("PARAM_VALUE", 2, lambda m: m.param_id == "MIS_TAKEOFF_ALT").param_value == pytest.approx(-5.0)
    client.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 33.0, mavlink.MAV_PARAM_TYPE_REAL32)
    assert client.recv("PARAM_VALUE", 2, lambda m: m.param_id == "MIS_TAKEOFF_ALT").param_value == pytest.approx(33.0)
    # ints are encoded bytewise, as PX4 does
    client.mav.param_request_read_send(1, 1, b"", seen["MAV_SYS_ID"].param_index)
    m = client.recv("PARAM_VALUE", 2, lambda m: m.param_id == "MAV_SYS_ID")
    import struct

    assert struct.unpack("<i", struct.pack("<f", m.param_value))[0] == 1
    # the new take-off altitude is used by a NaN take-off
    client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    client.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)
    client.recv("GLOBAL_POSITION_INT", 6, lambda m: m.relative_alt > 32_800)


def test_garbage_never_crashes(sim, client):
    target = ("127.0.0.1", sim.vehicle_local_port(1))
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rng = __import__("random").Random(3)
    for k in range(300):
        blob = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
        if k % 3 == 0:
            blob = b"\xfd" + blob  # looks like a MAVLink 2 start
        s.sendto(blob, target)
    # a valid frame with absurd field values
    bad = client.mav.command_long_encode(1, 1, mavlink.MAV_CMD_DO_REPOSITION, 0,
                                         1e30, -1e30, math.inf, math.nan, 1e9, -1e9, 1e38)
    s.sendto(bad.pack(client.mav), target)
    s.close()
    assert client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("HEARTBEAT", 3)
    assert sim.proc.poll() is None


def test_second_client_via_gcs_port_alongside_first(sim_factory):
    from .sitl_support import free_port_block

    gcs = free_port_block(1)
    local = free_port_block(3)
    sim = sim_factory([*FAST, "--gcs-port", str(gcs), "--gcs-local-base", str(local)], vehicles=2)
    primary = Client(f"udpin:127.0.0.1:{sim.port(2)}")
    watcher = Client(f"udpin:127.0.0.1:{gcs}", sysid=251)
    try:
        ids = set()
        deadline = time.monotonic() + 5
        while len(ids) < 2 and time.monotonic() < deadline:
            ids.add(watcher.recv("HEARTBEAT", 3).get_srcSystem())
        assert ids == {1, 2}  # the GCS port sees the whole fleet
        # PX4 SITL's GCS link: vehicle i sends from its own port, base + i (18570 + i by default)
        assert {port for _, port in watcher.conn.clients} == {local + 1, local + 2}
        primary.recv("HEARTBEAT", 3)
        ack = watcher.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=2)
        assert ack.result == mavlink.MAV_RESULT_ACCEPTED and ack.target_system == 251
        primary.recv("HEARTBEAT", 3, lambda m: m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    finally:
        primary.close()
        watcher.close()


def test_any_peer_that_talks_gets_telemetry(sim):
    client = Client(f"udpout:127.0.0.1:{sim.vehicle_local_port(1)}", sysid=252)
    try:
        client.heartbeat()
        assert client.recv("HEARTBEAT", 3).get_srcSystem() == 1
        # disarmed on the ground PX4 accepts LAND (recorded from real PX4 SIH): the answer is what matters here
        assert client.command_long(mavlink.MAV_CMD_NAV_LAND).result == mavlink.MAV_RESULT_ACCEPTED
    finally:
        client.close()
