"""The mission protocol over real links, through pymavlink: a 4-vertex inclusion fence and a
circle go up to `python -m sitl` in each personality and come back as the autopilot keeps them."""

from __future__ import annotations

import time

import pytest

from .mav_client import Client, mavlink
from .sitl_support import FAST

pytestmark = pytest.mark.realtime

HOME = (47.0, 8.0, 400.0)
SQUARE = [(47.0, 8.0), (47.0, 8.001), (47.001, 8.001), (47.001, 8.0)]
FENCE = mavlink.MAV_MISSION_TYPE_FENCE
QUICK_AP = [*FAST, "--home", "47.0,8.0,400", "--gps-fix-s", "1", "--ekf-ready-s", "3"]


def fence_items(target: int) -> list:
    items = [mavlink.MAVLink_mission_item_int_message(
        target, 1, i, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        0, 1, 4.0, 0, 0, 0, int(lat * 1e7), int(lon * 1e7), 0.0, FENCE) for i, (lat, lon) in enumerate(SQUARE)]
    items.append(mavlink.MAVLink_mission_item_int_message(
        target, 1, 4, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
        0, 1, 80.0, 0, 0, 0, int(47.0005e7), int(8.0005e7), 0.0, FENCE))
    return items


def upload(client: Client, items: list, request_kinds: set[str]) -> object:
    client.mav.mission_count_send(1, 1, len(items), FENCE)
    while True:
        msg = client.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], 5)
        if msg.get_type() == "MISSION_ACK":
            return msg
        request_kinds.add(msg.get_type())
        assert msg.mission_type == FENCE
        client.mav.send(items[msg.seq])


def download(client: Client) -> list:
    client.mav.mission_request_list_send(1, 1, FENCE)
    count = client.recv("MISSION_COUNT", 5, lambda m: m.mission_type == FENCE).count
    got = []
    for seq in range(count):
        client.mav.mission_request_int_send(1, 1, seq, FENCE)
        got.append(client.recv("MISSION_ITEM_INT", 5, lambda m, s=seq: m.seq == s))
    client.mav.mission_ack_send(1, 1, mavlink.MAV_MISSION_ACCEPTED, FENCE)
    return got


def check_readback(got: list, frame: int) -> None:
    assert [m.command for m in got] == [5001] * 4 + [5003]
    assert [m.param1 for m in got] == [4.0] * 4 + [80.0]
    assert [(m.x, m.y) for m in got[:4]] == [(int(la * 1e7), int(lo * 1e7)) for la, lo in SQUARE]
    assert {m.frame for m in got} == {frame}


def test_px4_fence_upload_and_readback(sim_factory):
    sim = sim_factory([*FAST, "--home", "47.0,8.0,400"])
    c = Client(f"udpin:127.0.0.1:{sim.port(1)}")
    try:
        c.recv("HEARTBEAT", 5)
        kinds: set[str] = set()
        ack = upload(c, fence_items(1), kinds)
        assert ack.type == mavlink.MAV_MISSION_ACCEPTED and ack.mission_type == FENCE
        assert kinds == {"MISSION_REQUEST_INT"}
        check_readback(download(c), mavlink.MAV_FRAME_GLOBAL_INT)  # PX4 keeps no relative flag for fence points
        c.mav.mission_clear_all_send(1, 1, FENCE)
        assert c.recv("MISSION_ACK", 5).type == mavlink.MAV_MISSION_ACCEPTED
        c.mav.mission_request_list_send(1, 1, FENCE)
        assert c.recv("MISSION_COUNT", 5).count == 0
    finally:
        c.close()


def test_ardupilot_fence_upload_and_readback(sim_factory):
    sim = sim_factory(QUICK_AP, autopilot="ardupilot")
    c = Client(f"tcp:127.0.0.1:{sim.tcp_port(1)}", sysid=245, compid=190)
    try:
        c.recv("HEARTBEAT", 5)
        kinds: set[str] = set()
        ack = upload(c, fence_items(1), kinds)
        assert ack.type == mavlink.MAV_MISSION_ACCEPTED and ack.mission_type == FENCE
        assert kinds == {"MISSION_REQUEST"}  # ArduPilot requests with the legacy message
        check_readback(download(c), mavlink.MAV_FRAME_GLOBAL)
        c.mav.param_request_read_send(1, 1, b"FENCE_ENABLE", -1)
        assert c.recv("PARAM_VALUE", 5, lambda m: m.param_id == "FENCE_ENABLE").param_value == 0
    finally:
        c.close()


def test_ardupilot_abandoned_upload_is_cancelled_after_8_s(sim_factory):
    sim = sim_factory(QUICK_AP, autopilot="ardupilot")
    c = Client(f"tcp:127.0.0.1:{sim.tcp_port(1)}", sysid=245, compid=190)
    try:
        c.recv("HEARTBEAT", 5)
        c.mav.mission_count_send(1, 1, 5, FENCE)
        start = time.monotonic()
        requests = 0
        while True:
            msg = c.recv(["MISSION_REQUEST", "MISSION_ACK"], 12)
            if msg.get_type() == "MISSION_ACK":
                break
            requests += 1
        assert msg.type == mavlink.MAV_MISSION_OPERATION_CANCELLED
        assert 7.5 < time.monotonic() - start < 10 and 7 <= requests <= 10
        assert c.recv("STATUSTEXT", 3, lambda m: "upload timeout" in m.text).text == "Fence upload timeout"
    finally:
        c.close()
