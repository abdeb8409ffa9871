"""The ArduCopter personality over real TCP, through pymavlink (independent of MAVSDK).

Boot delays are shortened (GPS fix 1 s, EKF 3 s) but every test still meets the boot timeline.
"""

from __future__ import annotations

import math
import time

import pytest

from .mav_client import Client, mavlink
from .sitl_support import FAST

pytestmark = pytest.mark.realtime

QUICK = [*FAST, "--home", "47.0,8.0,400", "--gps-fix-s", "1", "--ekf-ready-s", "3", "--param", "RTL_LOIT_TIME=0"]
GUIDED, LOITER, RTL, LAND = 4, 5, 6, 9


@pytest.fixture
def sim(sim_factory):
    return sim_factory(QUICK, autopilot="ardupilot")


@pytest.fixture
def client(sim):
    c = Client(f"tcp:127.0.0.1:{sim.tcp_port(1)}", sysid=245, compid=190)
    c.recv("HEARTBEAT", 5)
    yield c
    c.close()


def collect(client: Client, seconds: float) -> list:
    out = []
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        m = client.conn.recv_match(blocking=True, timeout=0.1)
        if m is not None:
            out.append(m)
    return out


def wait_ekf(client: Client, timeout: float = 8.0) -> None:
    """Until home is set (HOME_POSITION answers a request), as MAVSDK waits for it."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        client.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
        try:
            client.recv("HOME_POSITION", 0.5)
            return
        except TimeoutError:
            pass
    raise TimeoutError("home never set")


def test_each_system_id_listens_on_5760_plus_10_instance(sim_factory):
    sim = sim_factory(QUICK, vehicles=2, autopilot="ardupilot")
    for sysid in (1, 2):
        c = Client(f"tcp:127.0.0.1:{sim.tcp_port(sysid)}")
        try:
            hb = c.recv("HEARTBEAT", 5)
            assert hb.get_srcSystem() == sysid and hb.get_srcComponent() == 1
            assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA and hb.type == mavlink.MAV_TYPE_QUADROTOR
            assert hb.custom_mode == 0  # STABILIZE at boot
            flags = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
            assert hb.base_mode & flags == flags and not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            c.mav.param_request_read_send(sysid, 1, b"MAV_SYSID", -1)
            assert c.recv("PARAM_VALUE", 3, lambda m: m.param_id == "MAV_SYSID").param_value == float(sysid)
        finally:
            c.close()
    assert sim.tcp_port(2) == sim.tcp_port(1) + 10


def test_nothing_but_heartbeat_is_streamed_until_a_client_asks(client):
    kinds = {m.get_type() for m in collect(client, 2.5)}
    assert kinds <= {"HEARTBEAT", "STATUSTEXT", "NAMED_VALUE_FLOAT"}, kinds  # the payload sensor is not the autopilot
    client.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_POSITION, 5, 1)  # no ACK: it has none
    client.recv("GLOBAL_POSITION_INT", 2)
    got = collect(client, 2.0)
    positions = [m for m in got if m.get_type() == "GLOBAL_POSITION_INT"]
    assert 8 <= len(positions) <= 12  # 5 Hz
    assert not [m for m in got if m.get_type() == "SYS_STATUS"]  # EXTENDED_STATUS is another group
    client.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_EXTENDED_STATUS, 2, 1)
    status = client.recv("SYS_STATUS", 2)
    assert status.onboard_control_sensors_present & mavlink.MAV_SYS_STATUS_SENSOR_GPS
    client.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_ALL, 0, 0)  # stop everything
    collect(client, 0.5)  # drain what was already on its way
    unasked = {"HEARTBEAT", "STATUSTEXT", "NAMED_VALUE_FLOAT", "HOME_POSITION"}
    assert {m.get_type() for m in collect(client, 1.5)} <= unasked


def test_set_message_interval_and_request_message(client):
    ack = client.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 200_000)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("EXTENDED_SYS_STATE", 2)
    ack = client.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 100_000)
    assert ack.result == mavlink.MAV_RESULT_DENIED
    assert client.recv("STATUSTEXT", 2, lambda m: "9999" in m.text).text == "No ap_message for mavlink id (9999)"
    ack = client.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_SYS_STATUS, 100_000, 1)
    assert ack.result == mavlink.MAV_RESULT_DENIED  # param3 must be 0
    assert client.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, 12345).result == mavlink.MAV_RESULT_FAILED
    assert client.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION).result == 0
    version = client.recv("AUTOPILOT_VERSION", 2)
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    assert not version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert version.flight_sw_version >> 16 == (4 << 8) | 7  # 4.7


def test_the_firmware_boots_when_the_first_client_connects(sim):
    time.sleep(2.5)  # longer than the 1 s AHRS alignment and GPS fix: nothing runs before a client comes
    c = Client(f"tcp:127.0.0.1:{sim.tcp_port(1)}")
    try:
        c.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_EXTENDED_STATUS, 10, 1)
        first = c.recv("GPS_RAW_INT", 3)
        assert first.fix_type == mavlink.GPS_FIX_TYPE_NO_FIX
        assert c.recv("STATUSTEXT", 3, lambda m: "tilt alignment" in m.text).severity == mavlink.MAV_SEVERITY_INFO
        assert c.recv("GPS_RAW_INT", 3, lambda m: m.fix_type == mavlink.GPS_FIX_TYPE_3D_FIX).lat == 470000000
    finally:
        c.close()


def test_prearm_path_then_guided_takeoff_reposition_rtl(client):
    client.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_ALL, 4, 1)
    client.mav.request_data_stream_send(1, 1, mavlink.MAV_DATA_STREAM_POSITION, 10, 1)
    client.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 200_000)
    assert client.command_long(mavlink.MAV_CMD_DO_SET_MODE, 1, GUIDED).result == mavlink.MAV_RESULT_ACCEPTED
    ack = client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack.result == mavlink.MAV_RESULT_FAILED  # before the EKF uses GPS
    text = client.recv("STATUSTEXT", 2, lambda m: m.text.startswith("Arm: "))
    assert text.severity == mavlink.MAV_SEVERITY_CRITICAL
    assert text.text in ("Arm: GPS 1: Bad fix", "Arm: Need Position Estimate", "Arm: AHRS: EKF3 still initialising")
    assert not client.recv("SYS_STATUS", 2).onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK
    wait_ekf(client)
    assert client.recv("SYS_STATUS", 2).onboard_control_sensors_health & mavlink.MAV_SYS_STATUS_PREARM_CHECK
    assert client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("HEARTBEAT", 3, lambda m: m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    ack = client.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0)  # param7: m above home
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert client.recv("EXTENDED_SYS_STATE", 3, lambda m: True).landed_state in (
        mavlink.MAV_LANDED_STATE_TAKEOFF, mavlink.MAV_LANDED_STATE_IN_AIR)
    client.recv("GLOBAL_POSITION_INT", 10, lambda m: m.relative_alt > 9_900)
    # a location in COMMAND_LONG has no frame: ArduPilot refuses it
    ack = client.command_long(mavlink.MAV_CMD_DO_REPOSITION, 0, 1, 0, 0, 47.0004, 8.0, 420.0)
    assert ack.result == mavlink.MAV_RESULT_UNSUPPORTED
    # COMMAND_INT in MAV_FRAME_GLOBAL (what MAVSDK 4.1 sends) and in MAV_FRAME_GLOBAL_INT both work
    ack = client.command_int(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL, 0, 1, 0, 0,
                             470004000, 80000000, 415.0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("GLOBAL_POSITION_INT", 8, lambda m: abs(m.lat - 470004000) < 30 and abs(m.relative_alt - 15_000) < 300)
    ack = client.command_int(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL_INT, 0, 1, 0, 0,
                             470008000, 80000000, 420.0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("GLOBAL_POSITION_INT", 8, lambda m: abs(m.lat - 470008000) < 30 and abs(m.relative_alt - 20_000) < 300)
    assert client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == mavlink.MAV_RESULT_FAILED  # flying
    assert client.command_long(mavlink.MAV_CMD_DO_SET_MODE, 1, RTL).result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("HEARTBEAT", 3, lambda m: m.custom_mode == RTL)
    client.recv("EXTENDED_SYS_STATE", 20, lambda m: m.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND)
    client.recv("HEARTBEAT", 3, lambda m: not m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)  # disarmed at touchdown
    pos = client.recv("GLOBAL_POSITION_INT")
    assert abs(pos.lat - 470000000) < 30 and pos.relative_alt == 0


def test_takeoff_and_reposition_rules_outside_guided(client):
    wait_ekf(client)
    assert client.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    assert client.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0).result == mavlink.MAV_RESULT_FAILED
    ack = client.command_int(mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_FRAME_GLOBAL_INT, z=10.0)
    assert ack.result == mavlink.MAV_RESULT_DENIED  # COMMAND_INT take-off wants GLOBAL_RELATIVE_ALT
    ack = client.command_int(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL_INT, 0, 0, 0, 0,
                             470004000, 80000000, 415.0)
    assert ack.result == mavlink.MAV_RESULT_DENIED  # STABILIZE, no CHANGE_MODE flag
    ack = client.command_int(mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_FRAME_GLOBAL_INT, 0, 1, 0, 0,
                             470004000, 80000000, 415.0)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    client.recv("HEARTBEAT", 3, lambda m: m.custom_mode == GUIDED)  # the flag switched it
    assert client.command_long(mavlink.MAV_CMD_DO_SET_MODE, 1, 8).result == mavlink.MAV_RESULT_FAILED
    assert client.recv("STATUSTEXT", 2, lambda m: m.text.startswith("No such")).text == "No such mode 8"
    assert client.command_long(mavlink.MAV_CMD_DO_SET_MODE, 0, LOITER).result == mavlink.MAV_RESULT_DENIED


def test_parameter_protocol(client):
    client.mav.param_request_list_send(1, 1)
    first = client.recv("PARAM_VALUE", 3)
    seen = {first.param_id: first}
    while len(seen) < first.param_count:
        m = client.recv("PARAM_VALUE", 2)
        seen[m.param_id] = m
    assert {"MAV_SYSID", "RTL_ALT_M", "WP_SPD", "DISARM_DELAY", "MAV1_POSITION"} <= set(seen)
    assert seen["WP_SPD"].param_value == pytest.approx(40.0)  # --speed 40
    assert seen["DISARM_DELAY"].param_type == mavlink.MAV_PARAM_TYPE_INT8
    assert seen["DISARM_DELAY"].param_value == 10.0  # integers as a C cast, not bytewise
    client.mav.param_request_read_send(1, 1, b"RTL_ALT_M", -1)
    read = client.recv("PARAM_VALUE", 2, lambda m: m.param_id == "RTL_ALT_M")
    assert read.param_value == pytest.approx(20.0) and read.param_index == 65535  # --rtl-alt 20
    client.mav.param_set_send(1, 1, b"RTL_ALT_M", 1234.5, mavlink.MAV_PARAM_TYPE_REAL32)  # beyond the doc range
    echo = client.recv("PARAM_VALUE", 2, lambda m: m.param_id == "RTL_ALT_M")
    assert echo.param_value == pytest.approx(1234.5) and echo.param_index == 65535
    client.mav.param_set_send(1, 1, b"DISARM_DELAY", 4.7, mavlink.MAV_PARAM_TYPE_INT8)
    assert client.recv("PARAM_VALUE", 2, lambda m: m.param_id == "DISARM_DELAY").param_value == 4.0
    client.mav.param_set_send(1, 1, b"RTL_ALT", 3000, mavlink.MAV_PARAM_TYPE_INT32)  # the pre-4.7 name
    client.mav.param_set_send(1, 1, b"WP_SPD", math.nan, mavlink.MAV_PARAM_TYPE_REAL32)
    with pytest.raises(TimeoutError):
        client.recv("PARAM_VALUE", 1.0)  # both silently ignored


def test_one_client_at_a_time(sim):
    first = Client(f"tcp:127.0.0.1:{sim.tcp_port(1)}")
    first.recv("HEARTBEAT", 5)
    second = Client(f"tcp:127.0.0.1:{sim.tcp_port(1)}", sysid=246)
    try:
        with pytest.raises(TimeoutError):
            second.recv("HEARTBEAT", 1.5)  # waits in the backlog
        first.close()
        assert second.recv("HEARTBEAT", 5).get_srcSystem() == 1
        assert second.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, 148).target_system == 246
    finally:
        second.close()
