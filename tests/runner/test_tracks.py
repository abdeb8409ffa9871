"""Tracks from a vehicle's tlog (what `swarmot run --vehicles` measures instead of ground truth)."""

from __future__ import annotations

import json

import pytest

from swarmot.companion.tlog import TlogWriter
from swarmot.geo import GeoPoint, LocalFrame
from swarmot.mission import load_mission
from swarmot.runner.options import RunError, RunOptions, check_vehicles, parse_vehicles
from swarmot.runner.tracks import track_from_tlog

HOME = GeoPoint(41.3905, -73.957, 55.0)
FRAME = LocalFrame(HOME)


def _write(w: TlogWriter, name: str, t: float, **fields) -> None:
    assert w.write(name, 1, 1, json.dumps(fields), t)


def test_a_tlog_becomes_a_track_in_the_mission_frame(tmp_path):
    path = tmp_path / "vehicle_1.tlog"
    w = TlogWriter(path)
    _write(w, "GLOBAL_POSITION_INT", 100.0, time_boot_ms=1, lat=0, lon=0, alt=0, relative_alt=0, vx=0, vy=0, vz=0,
           hdg=0)  # ArduPilot before its GPS fix: skipped
    _write(w, "HEARTBEAT", 100.5, type=2, autopilot=3, base_mode=1, custom_mode=4, system_status=3, mavlink_version=3)
    _write(w, "BATTERY_STATUS", 100.6, id=0, battery_function=0, type=0, temperature=0, voltages=[16000] + [65535] * 9,
           current_battery=-1, current_consumed=-1, energy_consumed=-1, battery_remaining=87)
    for k, (east, up, landed, armed) in enumerate([(0, 0, 1, 0), (0, 5, 3, 128), (30, 10, 2, 128), (40, 0, 1, 0)]):
        g = FRAME.to_geo(east, 0.0, up)
        _write(w, "HEARTBEAT", 101.0 + k, type=2, autopilot=3, base_mode=1 | armed, custom_mode=4, system_status=4,
               mavlink_version=3)
        _write(w, "EXTENDED_SYS_STATE", 101.1 + k, vtol_state=0, landed_state=landed)
        _write(w, "GLOBAL_POSITION_INT", 101.2 + k, time_boot_ms=k, lat=round(g.lat * 1e7), lon=round(g.lon * 1e7),
               alt=round(g.alt * 1000), relative_alt=round(up * 1000), vx=0, vy=0, vz=0, hdg=0)
    w.close()
    track = track_from_tlog(path, FRAME, 100.0)
    assert [r["in_air"] for r in track] == [False, True, True, False]
    assert [round(r["east"]) for r in track] == [0, 0, 30, 40]
    assert track[2]["up"] == 10.0 and track[2]["armed"] and track[2]["battery_pct"] == 87.0
    assert track[0]["t"] == 1.2 and track[0]["mode"] == 4 and track[0]["mode_name"] == "GUIDED"
    from sitl.truth import flown_distance

    assert round(flown_distance(track)) == 40


def test_up_is_measured_from_the_ground_not_from_px4s_moving_home(tmp_path):
    # a real PX4 SIH hover at WP5 (tlog): AMSL steady at 89.5 m while PX4 re-estimated its home
    # (54.5-56.6 m) and its relative altitude jumped 33.8 -> 35.0 -> 33.0 -> 34.4 m
    path = tmp_path / "vehicle_2.tlog"
    w = TlogWriter(path)
    g = FRAME.to_geo(0.0, 0.0, 0.0)
    _write(w, "EXTENDED_SYS_STATE", 100.0, vtol_state=0, landed_state=1)
    _write(w, "GLOBAL_POSITION_INT", 100.1, time_boot_ms=1, lat=round(g.lat * 1e7), lon=round(g.lon * 1e7),
           alt=55_700, relative_alt=0, vx=0, vy=0, vz=0, hdg=0)  # on the ground: home 55.7 m AMSL
    _write(w, "EXTENDED_SYS_STATE", 101.0, vtol_state=0, landed_state=2)
    for k, (alt, relative) in enumerate([(89.510, 33.840), (89.498, 35.033), (89.472, 32.956), (89.519, 34.353)]):
        _write(w, "GLOBAL_POSITION_INT", 102.0 + k, time_boot_ms=2 + k, lat=round(g.lat * 1e7),
               lon=round(g.lon * 1e7), alt=round(alt * 1000), relative_alt=round(relative * 1000), vx=0, vy=0, vz=0,
               hdg=0)
    w.close()
    ups = [r["up"] for r in track_from_tlog(path, FRAME, 100.0)]
    assert ups[0] == 0.0
    assert max(ups[1:]) - min(ups[1:]) < 0.05 and abs(ups[1] - 33.81) < 0.01


def test_missing_or_torn_tlogs_give_empty_or_partial_tracks(tmp_path):
    assert track_from_tlog(tmp_path / "none.tlog", FRAME, 0.0) == []
    (tmp_path / "junk.tlog").write_bytes(b"\x00\x01garbage" * 50)
    assert track_from_tlog(tmp_path / "junk.tlog", FRAME, 0.0) == []


def test_vehicle_urls_are_checked_before_anything_flies(tmp_path, small_mission):
    assert parse_vehicles("udpin://0.0.0.0:14541, tcpout://127.0.0.1:5760") == (
        "udpin://0.0.0.0:14541", "tcpout://127.0.0.1:5760")
    for bad, message in [("", "at least one"), ("localhost:14540", "is not a MAVSDK connection URL"),
                         ("udpin://:1,udpin://:1", "listed twice")]:
        with pytest.raises(ValueError, match=message):
            parse_vehicles(bad)
    mission = load_mission(small_mission)
    with pytest.raises(RunError, match=r"lists 1 vehicle.*has 2 drone"):
        check_vehicles(mission, RunOptions(small_mission, vehicles=("udpin://:1",)))
    with pytest.raises(RunError, match="--speed-up scales our simulator"):
        check_vehicles(mission, RunOptions(small_mission, vehicles=("udpin://:1", "udpin://:2"), speed_up=2.0))


@pytest.mark.parametrize(("autopilot", "base_mode", "custom_mode", "name"), [
    (3, 1, 6, "RTL"), (3, 1, 9, "LAND"),  # ArduCopter: mode numbers (mode_mapping_acm)
    (12, 29, (4 << 16) | (5 << 24), "RTL"), (12, 29, (4 << 16) | (4 << 24), "MISSION"),  # PX4: main 4 AUTO, sub
])
def test_tlog_tracks_name_the_autopilots_mode(tmp_path, autopilot, base_mode, custom_mode, name):
    path = tmp_path / "vehicle_1.tlog"
    w = TlogWriter(path)
    _write(w, "HEARTBEAT", 100.5, type=2, autopilot=autopilot, base_mode=base_mode | 128, custom_mode=custom_mode,
           system_status=4, mavlink_version=3)
    g = FRAME.to_geo(0.0, 0.0, 10.0)
    _write(w, "GLOBAL_POSITION_INT", 101.0, time_boot_ms=1, lat=round(g.lat * 1e7), lon=round(g.lon * 1e7),
           alt=round(g.alt * 1000), relative_alt=10_000, vx=0, vy=0, vz=0, hdg=0)
    w.close()
    [record] = track_from_tlog(path, FRAME, 100.0)
    assert record["mode"] == custom_mode and record["mode_name"] == name


def test_the_fence_audit_reads_a_tlog_track_and_its_mode_names(tmp_path):
    # ArduCopter in GUIDED flies 30 m past a 100 m square's edge, switches to RTL 0.5 s later, lands at home
    from swarmot.audit.fence import fence_breaches
    from swarmot.mission.fence import FenceZone, Geofence

    fence = Geofence((FenceZone(True, ((-100.0, -100.0), (-100.0, 100.0), (100.0, 100.0), (100.0, -100.0))),), 60.0)
    path = tmp_path / "vehicle_5.tlog"
    w = TlogWriter(path)
    steps = [(0, 0, 1, 4), (0, 10, 2, 4), (90, 10, 2, 4), (130, 10, 2, 4), (130, 10, 2, 6), (60, 10, 2, 6),
             (0, 0, 1, 6)]
    for k, (east, up, landed, mode) in enumerate(steps):
        g = FRAME.to_geo(float(east), 0.0, float(up))
        t = 101.0 + 0.5 * k
        _write(w, "HEARTBEAT", t, type=2, autopilot=3, base_mode=1 | 128, custom_mode=mode, system_status=4,
               mavlink_version=3)
        _write(w, "EXTENDED_SYS_STATE", t + 0.1, vtol_state=0, landed_state=landed)
        _write(w, "GLOBAL_POSITION_INT", t + 0.2, time_boot_ms=k, lat=round(g.lat * 1e7), lon=round(g.lon * 1e7),
               alt=round(g.alt * 1000), relative_alt=round(up * 1000), vx=0, vy=0, vz=0, hdg=0)
    w.close()
    [b] = fence_breaches({5: track_from_tlog(path, FRAME, 100.0)}, fence)
    assert b.drone == 5 and b.outside_m == pytest.approx(30.0, abs=0.1)
    assert b.mode_at_start == "GUIDED" and b.response_mode == "RTL" and b.response_delay_s == pytest.approx(0.5)
    assert b.landed_from_launch_m == pytest.approx(0.0, abs=0.1) and b.autopilot_flag is None
