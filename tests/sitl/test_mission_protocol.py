"""The mission protocol's state machines (sitl.mission_protocol), fast and pure: upload, read-back,
clear and every error answer, for PX4 and ArduCopter, against the rules read in their sources."""

from __future__ import annotations

import math

import pytest

from sitl import mission_protocol as mp
from sitl.ardupilot import params as ap_params
from sitl.fence import Circle, LatLon, fence_from_items, rally_from_items
from sitl.px4 import params as px4_params

GCS = (245, 190)
OTHER = (246, 190)
US = (1, 1)
LAT, LON = 47.0, 8.0
SQUARE = [(LAT, LON), (LAT, LON + 0.001), (LAT + 0.001, LON + 0.001), (LAT + 0.001, LON)]


def e7(v: float) -> float:
    return float(round(v * 1e7))


def fence_items(frame: int = mp.FRAME_GLOBAL_INT, is_int: bool = True) -> list[mp.Item]:
    items = [mp.Item(i, frame, 5001, mp.FENCE, param1=4.0, x=e7(la) if is_int else la, y=e7(lo) if is_int else lo,
                     z=0.0, is_int=is_int) for i, (la, lo) in enumerate(SQUARE)]
    items.append(mp.Item(4, frame, 5003, mp.FENCE, param1=50.0, x=e7(LAT) if is_int else LAT,
                         y=e7(LON) if is_int else LON, is_int=is_int))
    return items


def sends(out: list[mp.Output]) -> list[mp.Message]:
    return [o.message for o in out if isinstance(o, mp.Send)]


def texts(out: list[mp.Output]) -> list[str]:
    return [o.text for o in out if isinstance(o, mp.Say)]


def upload(m, items: list[mp.Item], mission_type: int = mp.FENCE, t0: float = 1.0) -> list[mp.Output]:
    """MISSION_COUNT then each item as the vehicle asks; returns everything after the last item."""
    out = m.handle(mp.Count(len(items), mission_type), GCS, US, t0)
    for k, item in enumerate(items):
        req = sends(out)[-1]
        assert isinstance(req, mp.Request) and req.seq == item.seq, (req, item)
        out = m.handle(item, GCS, US, t0 + 0.01 * (k + 1))
    return out


def download(m, mission_type: int = mp.FENCE, is_int: bool = True) -> list[mp.Item]:
    (count,) = sends(m.handle(mp.RequestList(mission_type), GCS, US, 10.0))
    assert isinstance(count, mp.Count)
    got = []
    for seq in range(count.count):
        (item,) = sends(m.handle(mp.Request(seq, mission_type, is_int), GCS, US, 10.0))
        assert isinstance(item, mp.Item)
        got.append(item)
    m.handle(mp.Ack(mp.ACCEPTED, mission_type), GCS, US, 10.0)
    return got


# ----- PX4 ---------------------------------------------------------------------------------------

def test_px4_fence_upload_and_readback():
    m = mp.Px4MissionManager(1)
    out = m.handle(mp.Count(5, mp.FENCE), GCS, US, 1.0)
    assert sends(out) == [mp.Request(0, mp.FENCE, True)]  # MISSION_REQUEST_INT
    out = upload(m, fence_items(mp.FRAME_GLOBAL_RELATIVE_ALT_INT))
    (ack,) = sends(out)
    assert isinstance(ack, mp.Ack) and ack.result == mp.ACCEPTED and ack.mission_type == mp.FENCE
    assert m.state == "idle" and len(m.items(mp.FENCE)) == 5
    back = download(m)
    assert [i.command for i in back] == [5001] * 4 + [5003]
    assert {i.frame for i in back} == {mp.FRAME_GLOBAL_INT}  # relative altitude is not kept for fence points
    assert [i.param1 for i in back] == [4.0] * 4 + [50.0]
    assert (back[1].x, back[1].y) == (e7(SQUARE[1][0]), e7(SQUARE[1][1]))
    assert {i.autocontinue for i in back} == {0}
    fence = fence_from_items(mp.fence_items(m.items(mp.FENCE)))
    assert len(fence.polygons) == 1 and fence.polygons[0].inclusion and len(fence.polygons[0].vertices) == 4
    assert fence.circles == (Circle(LatLon(LAT, LON), 50.0, True),)


def test_px4_legacy_items_switch_to_legacy_requests_and_readback():
    m = mp.Px4MissionManager(1)
    items = fence_items(mp.FRAME_GLOBAL, is_int=False)
    out = m.handle(mp.Count(5, mp.FENCE), GCS, US, 1.0)
    assert sends(out)[0] == mp.Request(0, mp.FENCE, True)
    out = m.handle(items[0], GCS, US, 1.1)
    assert sends(out) == [mp.Request(1, mp.FENCE, False)]  # MISSION_REQUEST after a MISSION_ITEM
    for item in items[1:]:
        out = m.handle(item, GCS, US, 1.2)
    assert sends(out)[-1] == mp.Ack(mp.ACCEPTED, mp.FENCE, m.crc[mp.FENCE])
    back = download(m, is_int=False)
    assert back[0].frame == mp.FRAME_GLOBAL and not back[0].is_int
    assert back[0].x == pytest.approx(LAT) and back[0].y == pytest.approx(LON)


def test_px4_clear_count_zero_and_no_space():
    m = mp.Px4MissionManager(1)
    upload(m, fence_items())
    assert sends(m.handle(mp.ClearAll(mp.FENCE), GCS, US, 2.0)) == [mp.Ack(mp.ACCEPTED, mp.FENCE)]
    assert m.items(mp.FENCE) == ()
    upload(m, fence_items())
    assert sends(m.handle(mp.Count(0, mp.FENCE), GCS, US, 3.0)) == [mp.Ack(mp.ACCEPTED, mp.FENCE)]
    assert m.items(mp.FENCE) == ()
    assert sends(m.handle(mp.Count(65, mp.FENCE), GCS, US, 4.0)) == [mp.Ack(mp.NO_SPACE, mp.FENCE)]
    assert sends(m.handle(mp.Count(33, mp.RALLY), GCS, US, 4.0)) == [mp.Ack(mp.NO_SPACE, mp.RALLY)]
    assert sends(m.handle(mp.Count(10001, mp.MISSION), GCS, US, 4.0)) == [mp.Ack(mp.NO_SPACE, mp.MISSION)]
    upload(m, fence_items())
    assert sends(m.handle(mp.ClearAll(mp.ALL), GCS, US, 5.0)) == [mp.Ack(mp.ACCEPTED, mp.ALL)]
    assert m.items(mp.FENCE) == ()


def test_px4_out_of_sequence_item_is_ignored_then_retries_then_times_out():
    m = mp.Px4MissionManager(1)
    items = fence_items()
    m.handle(mp.Count(5, mp.FENCE), GCS, US, 1.0)
    assert sends(m.handle(items[0], GCS, US, 1.0)) == [mp.Request(1, mp.FENCE, True)]
    assert m.handle(items[2], GCS, US, 1.05) == []  # seq 2 while 1 is awaited: ignored
    assert m.tick(1.2) == []
    assert sends(m.tick(1.31)) == [mp.Request(1, mp.FENCE, True)]  # re-requested after 250 ms
    resent = [t for t in (1.31 + 0.26 * k for k in range(1, 40)) if t < 6.05 and sends(m.tick(t))]
    assert len(resent) >= 15
    out = m.tick(6.1)  # 5 s after the last message of the transfer
    assert texts(out) == ["Operation timeout"] and sends(out) == []  # no MISSION_ACK
    assert m.state == "idle" and m.items(mp.FENCE) == ()
    assert m.tick(6.5) == []


def test_px4_item_errors():
    m = mp.Px4MissionManager(1)
    m.handle(mp.Count(1, mp.FENCE), GCS, US, 1.0)
    out = m.handle(mp.Item(0, 10, 5001, mp.FENCE, param1=4), GCS, US, 1.1)  # terrain frame
    assert sends(out) == [mp.Ack(mp.UNSUPPORTED_FRAME, mp.FENCE)] and "IGN MISSION_ITEM: Invalid item" in texts(out)
    m.handle(mp.Count(1, mp.FENCE), GCS, US, 2.0)
    assert sends(m.handle(mp.Item(0, 5, 999, mp.FENCE), GCS, US, 2.1)) == [mp.Ack(mp.UNSUPPORTED, mp.FENCE)]
    m.handle(mp.Count(3, mp.FENCE), GCS, US, 3.0)
    out = m.handle(mp.Item(0, 5, 5001, mp.FENCE, param1=2, x=e7(LAT), y=e7(LON)), GCS, US, 3.1)
    assert sends(out) == [mp.Ack(mp.ERROR, mp.FENCE)] and "Fence: too few vertices" in m.console
    m.handle(mp.Count(1, mp.MISSION), GCS, US, 4.0)
    out = m.handle(mp.Item(0, 5, 5001, mp.MISSION, param1=4, x=e7(LAT), y=e7(LON)), GCS, US, 4.1)
    assert sends(out) == [mp.Ack(mp.ERROR, mp.MISSION)]  # a fence vertex in a mission
    m.handle(mp.Count(1, mp.FENCE), GCS, US, 5.0)
    assert sends(m.handle(mp.Item(0, 5, 5001, mp.RALLY, param1=4), GCS, US, 5.1)) == [mp.Ack(mp.ERROR, mp.FENCE)]
    assert m.state == "getlist"  # a wrong mission type is refused but does not end the upload
    # a NaN latitude in a legacy MISSION_ITEM: PX4 does not check it
    m = mp.Px4MissionManager(1)
    m.handle(mp.Count(1, mp.RALLY), GCS, US, 6.0)
    out = m.handle(mp.Item(0, 0, 5100, mp.RALLY, x=math.nan, y=LON, z=30, is_int=False), GCS, US, 6.1)
    assert sends(out)[0] == mp.Ack(mp.ACCEPTED, mp.RALLY, m.crc[mp.RALLY])


def test_px4_addressing_partner_and_busy():
    m = mp.Px4MissionManager(1)
    assert m.handle(mp.Count(5, mp.FENCE), GCS, (0, 0), 1.0) == []  # target_system 0: not for us
    assert m.handle(mp.Count(5, mp.FENCE), GCS, (1, 50), 1.0) == []
    m.handle(mp.Count(5, mp.FENCE), GCS, (1, 0), 1.0)
    assert sends(m.handle(mp.Count(5, mp.FENCE), OTHER, US, 1.1)) == [mp.Ack(mp.ERROR, mp.FENCE)]
    assert texts(m.handle(fence_items()[0], OTHER, US, 1.1)) == ["REJ. MIS ITEM: partner id mismatch"]
    assert texts(m.handle(mp.ClearAll(mp.FENCE), GCS, US, 1.2)) == ["WPM: IGN CLEAR CMD: Busy"]
    assert sends(m.handle(mp.Count(5, mp.FENCE), GCS, US, 1.3)) == [mp.Request(0, mp.FENCE, True)]  # "again"
    m.handle(fence_items()[0], GCS, US, 1.4)
    out = m.handle(mp.Count(5, mp.FENCE), GCS, US, 1.5)
    assert texts(out) == ["WPM: REJ. CMD: Busy"] and sends(out) == [mp.Ack(mp.ERROR, mp.FENCE)]


def test_px4_download_errors_and_duplicate_last_item():
    m = mp.Px4MissionManager(1)
    items = fence_items()
    upload(m, items)
    assert sends(m.handle(items[-1], GCS, US, 2.0))[0].result == mp.ACCEPTED  # the GCS missed our ack
    assert sends(m.handle(mp.RequestList(mp.FENCE), GCS, US, 3.0))[0] == mp.Count(5, mp.FENCE, m.crc[mp.FENCE])
    out = m.handle(mp.Request(3, mp.FENCE), GCS, US, 3.1)
    assert sends(out) == [mp.Ack(mp.ERROR, mp.FENCE)] and texts(out) == ["WPM: REJ. CMD: Req. WP was unexpected"]
    m.handle(mp.RequestList(mp.FENCE), GCS, US, 4.0)
    m.handle(mp.Request(0, mp.FENCE), GCS, US, 4.0)
    assert texts(m.tick(9.1)) == ["Operation timeout"]  # a download the GCS never acks


def test_px4_mission_upload_keeps_frames_and_current():
    m = mp.Px4MissionManager(1)
    items = [mp.Item(0, 6, 22, mp.MISSION, current=1, x=e7(LAT), y=e7(LON), z=10),
             mp.Item(1, 6, 16, mp.MISSION, param1=2, param4=-90, x=e7(LAT + 0.001), y=e7(LON), z=10),
             mp.Item(2, 2, 178, mp.MISSION, param1=1, param2=5, param3=-1),
             mp.Item(3, 3, 21, mp.MISSION, x=e7(LAT), y=e7(LON))]
    assert sends(upload(m, items, mp.MISSION))[-1].result == mp.ACCEPTED
    back = download(m, mp.MISSION)
    assert [i.frame for i in back] == [6, 6, 2, 6]  # a legacy-frame item (3) comes back in the int frame
    assert back[0].current == 1 and back[1].param4 == pytest.approx(270.0)
    assert back[2].param2 == 5.0


# ----- ArduCopter --------------------------------------------------------------------------------

def ap_manager() -> mp.ArduPilotMissionManager:
    m = mp.ArduPilotMissionManager(1, lambda: (LAT, LON, 400.0))
    m.tick(0.0)  # home is set: the mission has item 0
    return m


def test_ardupilot_fence_upload_with_legacy_requests_and_readback():
    m = ap_manager()
    out = m.handle(mp.Count(5, mp.FENCE), GCS, US, 1.0)
    assert sends(out) == [mp.Request(0, mp.FENCE, is_int=False)]  # always MISSION_REQUEST
    out = upload(m, fence_items(mp.FRAME_GLOBAL_RELATIVE_ALT_INT))
    assert sends(out) == [mp.Ack(mp.ACCEPTED, mp.FENCE)]
    back = download(m)
    assert [(i.command, i.param1, i.frame, i.z) for i in back] == [(5001, 4.0, 0, 0.0)] * 4 + [(5003, 50.0, 0, 0.0)]
    assert back[2].x == e7(SQUARE[2][0])
    # MISSION_REQUEST (legacy) gets a MISSION_ITEM in degrees, and a warning once
    out = m.handle(mp.Request(1, mp.FENCE, is_int=False), GCS, US, 11.0)
    assert texts(out) == ["got MISSION_REQUEST; use MISSION_REQUEST_INT!"]
    item = sends(out)[0]
    assert isinstance(item, mp.Item) and not item.is_int and item.y == pytest.approx(SQUARE[1][1])
    assert texts(m.handle(mp.Request(1, mp.FENCE, is_int=False), GCS, US, 11.0)) == []


def test_ardupilot_out_of_sequence_invalid_fence_and_params():
    m = ap_manager()
    items = fence_items()
    m.handle(mp.Count(5, mp.FENCE), GCS, US, 1.0)
    assert sends(m.handle(items[1], GCS, US, 1.1)) == [mp.Ack(mp.INVALID_SEQUENCE, mp.FENCE)]
    assert sends(m.handle(items[0], GCS, US, 1.2)) == [mp.Request(1, mp.FENCE, is_int=False)]  # goes on
    assert sends(m.handle(items[1], OTHER, US, 1.2)) == [mp.Ack(mp.DENIED, mp.FENCE)]
    # a polygon of two vertices: refused when the fence is complete
    m = ap_manager()
    two = [replace_p1(i, 2.0) for i in items[:2]]
    out = upload(m, two)
    assert sends(out) == [mp.Ack(mp.ERROR, mp.FENCE)]
    assert texts(out) == ["Invalid vertex count (2)", "Fence validation failed"]
    # a polygon cut short
    out = upload(m, items[:3])
    assert sends(out) == [mp.Ack(mp.ERROR, mp.FENCE)] and texts(out)[0] == "Incorrect item count"
    m.handle(mp.Count(1, mp.FENCE), GCS, US, 2.0)
    assert sends(m.handle(mp.Item(0, 2, 5001, mp.FENCE, param1=4), GCS, US, 2.1)) == [
        mp.Ack(mp.UNSUPPORTED_FRAME, mp.FENCE)]
    m.handle(mp.Count(1, mp.FENCE), GCS, US, 3.0)
    assert sends(m.handle(mp.Item(0, 5, 5001, mp.FENCE, param1=300), GCS, US, 3.1)) == [
        mp.Ack(mp.INVALID_PARAM1, mp.FENCE)]
    m.handle(mp.Count(1, mp.FENCE), GCS, US, 4.0)
    assert sends(m.handle(mp.Item(0, 5, 5100, mp.FENCE), GCS, US, 4.1)) == [mp.Ack(mp.UNSUPPORTED, mp.FENCE)]
    # NaN latitude in a legacy MISSION_ITEM
    m.handle(mp.Count(1, mp.FENCE), GCS, US, 5.0)
    out = m.handle(mp.Item(0, 0, 5001, mp.FENCE, param1=4, x=math.nan, y=LON, is_int=False), GCS, US, 5.1)
    assert sends(out) == [mp.Ack(mp.INVALID_PARAM5_X, mp.FENCE)]
    assert m.items(mp.FENCE) == ()


def replace_p1(item: mp.Item, p1: float) -> mp.Item:
    from dataclasses import replace

    return replace(item, param1=p1)


def test_ardupilot_resend_and_timeout():
    m = ap_manager()
    m.handle(mp.Count(5, mp.FENCE), GCS, US, 1.0)
    assert m.tick(1.9) == []
    assert sends(m.tick(2.01)) == [mp.Request(0, mp.FENCE, is_int=False)]  # every second
    assert sends(m.tick(3.02)) == [mp.Request(0, mp.FENCE, is_int=False)]
    out = m.tick(9.01)  # 8 s after the upload began
    assert texts(out) == ["Fence upload timeout"] and sends(out) == [mp.Ack(mp.OPERATION_CANCELLED, mp.FENCE)]
    assert sends(m.handle(fence_items()[0], GCS, US, 9.5)) == [mp.Ack(mp.ERROR, mp.FENCE)]  # no upload


def test_ardupilot_capacity_unsupported_types_and_clear():
    m = ap_manager()
    out = m.handle(mp.Count(71, mp.FENCE), GCS, US, 1.0)
    assert sends(out) == [mp.Ack(mp.NO_SPACE, mp.FENCE)] and texts(out) == ["Only 70 items are supported"]
    assert texts(m.handle(mp.Count(47, mp.RALLY), GCS, US, 1.0)) == ["Only 46 items are supported"]
    assert texts(m.handle(mp.Count(651, mp.MISSION), GCS, US, 1.0)) == ["Only 650 items are supported"]
    assert sends(m.handle(mp.ClearAll(mp.ALL), GCS, US, 1.0)) == [mp.Ack(mp.UNSUPPORTED, mp.ALL)]
    assert sends(m.handle(mp.RequestList(7), GCS, US, 1.0)) == [mp.Ack(mp.UNSUPPORTED, 7)]
    upload(m, fence_items())
    m.handle(mp.Count(5, mp.FENCE), GCS, US, 2.0)
    assert sends(m.handle(mp.RequestList(mp.FENCE), GCS, US, 2.0)) == [mp.Ack(mp.DENIED, mp.FENCE)]
    assert sends(m.handle(mp.ClearAll(mp.FENCE), OTHER, US, 2.0)) == [mp.Ack(mp.DENIED, mp.FENCE),
                                                                      mp.Ack(mp.ERROR, mp.FENCE)]
    assert sends(m.handle(mp.Count(5, mp.FENCE), OTHER, US, 2.0)) == [mp.Ack(mp.DENIED, mp.FENCE)]
    assert sends(m.handle(mp.ClearAll(mp.FENCE), GCS, US, 2.0)) == [mp.Ack(mp.ACCEPTED, mp.FENCE)]
    assert m.items(mp.FENCE) == ()


def test_ardupilot_rally_checks_and_storage():
    m = ap_manager()
    out = upload(m, [mp.Item(0, 6, 5100, mp.RALLY, x=e7(LAT), y=e7(LON), z=30.7),
                     mp.Item(1, 5, 5100, mp.RALLY, x=e7(LAT + 0.01), y=e7(LON), z=450.0)], mp.RALLY)
    assert sends(out) == [mp.Ack(mp.ACCEPTED, mp.RALLY)]
    back = download(m, mp.RALLY)
    assert [(i.frame, i.z) for i in back] == [(3, 30.0), (0, 450.0)]  # whole metres, non-int frame numbers
    points = rally_from_items(mp.fence_items(m.items(mp.RALLY)))
    assert points[0].position == LatLon(LAT, LON) and points[0].alt_m == 30.0
    m.handle(mp.Count(1, mp.RALLY), GCS, US, 2.0)
    assert sends(m.handle(mp.Item(0, 5, 5100, mp.RALLY, x=91e7, y=e7(LON)), GCS, US, 2.1)) == [
        mp.Ack(mp.INVALID_PARAM5_X, mp.RALLY)]
    m.handle(mp.Count(1, mp.RALLY), GCS, US, 3.0)
    assert sends(m.handle(mp.Item(0, 5, 5100, mp.RALLY, x=e7(LAT), y=e7(LON), z=40000), GCS, US, 3.1)) == [
        mp.Ack(mp.INVALID_PARAM7, mp.RALLY)]
    m.handle(mp.Count(1, mp.RALLY), GCS, US, 4.0)
    assert sends(m.handle(mp.Item(0, 5, 16, mp.RALLY), GCS, US, 4.1)) == [mp.Ack(mp.UNSUPPORTED, mp.RALLY)]


def test_ardupilot_mission_home_and_item_checks():
    m = ap_manager()
    assert sends(m.handle(mp.RequestList(mp.MISSION), GCS, US, 1.0)) == [mp.Count(1, mp.MISSION)]  # home
    items = [mp.Item(0, 0, 16, mp.MISSION, x=0, y=0, z=0),  # home's slot: ignored
             mp.Item(1, 3, 22, mp.MISSION, x=e7(LAT), y=e7(LON), z=10),
             mp.Item(2, 3, 16, mp.MISSION, param4=math.nan, x=e7(LAT + 0.001), y=e7(LON), z=10)]
    out = upload(m, items, mp.MISSION)
    assert texts(out) == ["Flight plan received"] and sends(out) == [mp.Ack(mp.ACCEPTED, mp.MISSION)]
    back = download(m, mp.MISSION)
    assert (back[0].x, back[0].y, back[0].z) == (e7(LAT), e7(LON), 400.0)  # home from the AHRS
    assert [i.command for i in back] == [16, 22, 16]
    m.handle(mp.Count(2, mp.MISSION), GCS, US, 2.0)
    m.handle(items[0], GCS, US, 2.1)
    assert sends(m.handle(mp.Item(1, 3, 16, mp.MISSION, param1=math.nan, x=e7(LAT), y=e7(LON)), GCS, US, 2.2)) == [
        mp.Ack(mp.INVALID_PARAM1, mp.MISSION)]
    m.handle(mp.Count(2, mp.MISSION), GCS, US, 3.0)
    m.handle(items[0], GCS, US, 3.1)
    assert sends(m.handle(mp.Item(1, 3, 5001, mp.MISSION, x=e7(LAT), y=e7(LON)), GCS, US, 3.2)) == [
        mp.Ack(mp.UNSUPPORTED, mp.MISSION)]
    m.handle(mp.Count(2, mp.MISSION), GCS, US, 4.0)
    m.handle(items[0], GCS, US, 4.1)
    assert sends(m.handle(mp.Item(1, 1, 16, mp.MISSION, x=e7(LAT), y=e7(LON)), GCS, US, 4.2)) == [
        mp.Ack(mp.UNSUPPORTED_FRAME, mp.MISSION)]
    out = m.handle(mp.Item(0, 0, 16, mp.MISSION, is_int=False), GCS, US, 5.0)
    assert "got MISSION_ITEM; GCS should send MISSION_ITEM_INT" in texts(out)


# ----- parameters --------------------------------------------------------------------------------

def test_geofence_parameter_defaults():
    px4 = px4_params.new_table()
    assert {n: px4[n] for n in ("GF_ACTION", "GF_SOURCE", "GF_MAX_HOR_DIST", "GF_MAX_VER_DIST", "GF_PREDICT")} == {
        "GF_ACTION": 2, "GF_SOURCE": 0, "GF_MAX_HOR_DIST": 0.0, "GF_MAX_VER_DIST": 0.0, "GF_PREDICT": 0}
    assert px4.get("GF_ACTION").param_type == 6 and px4.get("GF_MAX_HOR_DIST").param_type == 9
    # PARAM_SET is stored as sent, range or not (mavlink_parameters.cpp checks none; recorded from
    # real PX4 SIH: MPC_XY_CRUISE=1e6 echoed 1e6): the store keeps it, the flight code reads it through
    # its documented range (see test_px4_recorded_answers.py)
    assert px4.set("GF_ACTION", 6) and px4["GF_ACTION"] == 6
    ap = ap_params.new_table()
    expected = {"FENCE_ENABLE": (0, 2), "FENCE_TYPE": (7, 2), "FENCE_ACTION": (1, 2), "FENCE_ALT_MAX": (100.0, 9),
                "FENCE_ALT_MIN": (-10.0, 9), "FENCE_RADIUS": (300.0, 9), "FENCE_MARGIN": (2.0, 9),
                "FENCE_TOTAL": (0, 2), "FENCE_AUTOENABLE": (0, 2), "FENCE_OPTIONS": (0, 4),
                "FENCE_NTF_FREQ": (1.0, 9), "RALLY_TOTAL": (0, 2)}
    assert {n: (ap[n], ap.get(n).param_type) for n in expected} == expected
    assert "FENCE_RET_RALLY" not in ap and "FENCE_RET_ALT" not in ap  # Plane-only frames


# ----- command answers the conformance fixtures recorded (sitl/conformance/fixtures, branch conformance) --

def px4_command(v, command: int, **kw):
    from sitl import streams
    from sitl.commands import CommandRequest
    from sitl.px4 import commands
    from sitl.px4.streams import INTERVALS

    return commands.handle_command(v, streams.StreamSchedule(INTERVALS, 0.0), CommandRequest(command, **kw), 0.0).result


def test_px4_take_off_and_reposition_while_disarmed_are_accepted():
    from sitl.config import VehicleConfig
    from sitl.geo import GeoPoint, LocalFrame
    from sitl.multicopter import Result
    from sitl.px4.vehicle import Px4Vehicle

    v = Px4Vehicle(1, LocalFrame(GeoPoint(LAT, LON, 400.0)), VehicleConfig())
    assert px4_command(v, 22) is Result.ACCEPTED  # fixture: "take-off while disarmed" ACCEPTED
    assert px4_command(v, 192, p1=-1, p2=1, lat=LAT + 0.001, lon=LON, alt=420, frame=5, is_int=True) is Result.ACCEPTED
    assert px4_command(v, 192, p1=-1, p2=0, lat=LAT + 0.001, lon=LON, alt=420, frame=5, is_int=True) is (
        Result.UNSUPPORTED)  # Commander: no mode-switch flag
    assert px4_command(v, 192, p1=-1, p2=3, lat=LAT, lon=LON, alt=420, frame=5, is_int=True) is Result.UNSUPPORTED
    assert v.target is None and not v.armed


def test_ardupilot_reposition_on_the_ground_is_accepted():
    """The brief said FAILED; the recorded ArduCopter 4.7.0-dev answered ACCEPTED in frames 5, 6
    and 0 while disarmed on the ground (GCS_MAVLINK_Copter::handle_command_int_do_reposition has no
    armed check), so the simulator keeps ACCEPTED."""
    from sitl import streams
    from sitl.ardupilot import commands
    from sitl.ardupilot.vehicle import ArduCopter
    from sitl.commands import CommandRequest
    from sitl.config import VehicleConfig
    from sitl.geo import GeoPoint, LocalFrame
    from sitl.multicopter import Result

    v = ArduCopter(1, LocalFrame(GeoPoint(LAT, LON, 400.0)), VehicleConfig(autopilot="ardupilot", gps_fix_s=0,
                                                                            ekf_ready_s=0))
    v.step(0.1)
    schedule = streams.StreamSchedule({}, 0.0)
    for frame, alt in ((5, 420.0), (6, 20.0), (0, 420.0)):
        req = CommandRequest(192, -1, 1, 0, math.nan, LAT + 0.001, LON, alt, frame=frame, is_int=True)
        assert commands.handle_command(v, schedule, req, 0.0).result is Result.ACCEPTED
    assert not v.armed and not v.in_air
    assert v.disarm() is Result.ACCEPTED
