"""The live page's model (pure): real signed packets through the runner's observer, truth-like
positions and companion records in; plain JSON out, full or incremental."""

from __future__ import annotations

import json
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from swarmot.live.model import TRACK_MAX_POINTS, LiveModel
from swarmot.log_kinds import LogKind
from swarmot.mission import load_mission
from swarmot.runner.bundled import resolve_mission
from swarmot.swarm import Arrived, DropCause, Dropout, Heading, Join, encode, reading_to_raw
from swarmot.swarm.replay import COUNTER_BITS
from swarmot.swarm.reports import Motion, Position

KEY = bytes(range(32))
MISSION = load_mission(resolve_mission("default"))  # 3 drones, 12 waypoints
SEQ = [0]


def packet(report, sender=None, key=KEY, mission=MISSION.id) -> bytes:
    SEQ[0] += 1  # stamped 100 s: the tests' datagrams arrive within the companions' clock skew of it
    return encode(report, key=key, mission=mission, sender=sender if sender is not None else report.payload()[0],
                  seq=(100_000 << COUNTER_BITS) + SEQ[0])


def model() -> LiveModel:
    return LiveModel(MISSION, key=KEY, strategy="ot", t0=100.0)


def kinds(m: LiveModel) -> list[tuple]:
    return [(e["kind"], e.get("drone"), e.get("waypoint")) for e in m.events]


def plain(doc) -> dict:
    """What a browser would get: strict JSON (no NaN) that reads back equal."""
    text = json.dumps(doc, allow_nan=False)
    return json.loads(text)


def test_claims_arrivals_dropouts_and_rejoins_come_from_admitted_packets():
    m = model()
    m.on_datagram(packet(Join(1, 1)), 101.0)
    m.on_datagram(packet(Heading(1, 4, 2)), 101.5)
    m.on_datagram(packet(Heading(2, 4, 1)), 101.6)  # a conflict: the lower id keeps WP4
    m.on_datagram(packet(Heading(2, 6, 2)), 101.7)
    m.on_datagram(packet(Arrived(1, 4, reading_to_raw(1.0))), 110.0)
    m.on_datagram(packet(Arrived(1, 4, reading_to_raw(1.0))), 110.1)  # a duplicate: no second event
    m.on_datagram(packet(Dropout(2, 3, DropCause.LOW_BATTERY)), 111.0)
    m.on_datagram(packet(Join(2, 4)), 150.0)
    m.on_datagram(packet(Dropout(3, 1, DropCause.MISSION_COMPLETE)), 151.0)
    assert kinds(m) == [("claim", 1, 4), ("claim", 2, 6), ("arrival", 1, 4), ("dropout", 2, None),
                        ("rejoin", 2, None), ("finished", 3, None)]
    assert m.events[2]["reading"] == 1.0 and m.events[3]["cause"] == "low battery"
    snap = plain(m.snapshot(152.0))
    wps = {w["id"]: w for w in snap["waypoints"]}
    assert wps[4]["state"] == "visited" and wps[4]["visited"] == [{"drone": 1, "t": 110.0, "reading": 1.0}]
    assert wps[4]["reading"] == 1.0
    assert wps[6]["state"] == "free"  # drone 2 dropped out: its claim was released
    assert all(w["state"] == "free" for i, w in wps.items() if i != 4)
    assert snap["visited"] == 1 and snap["total"] == 12 and snap["elapsed_s"] == 52.0


def test_a_refused_packet_is_counted_by_reason_and_changes_nothing():
    m = model()
    m.on_datagram(packet(Heading(1, 4, 1), key=bytes(32)), 101.0)  # forged: wrong key
    m.on_datagram(packet(Heading(9, 4, 1)), 101.0)  # not a drone of the mission
    m.on_datagram(b"\x00" * 5, 101.0)
    snap = m.snapshot(102.0)
    assert snap["channel"]["rejected"] == {"sender": 1, "short": 1, "tag": 1}
    assert snap["channel"]["datagrams"] == 3 and snap["channel"]["accepted"] == 0
    assert m.events == [] and all(w["state"] == "free" for w in snap["waypoints"])


def test_claimed_waypoint_names_its_holder_and_the_drone_its_target():
    m = model()
    m.on_datagram(packet(Heading(3, 7, 1)), 101.0)
    snap = m.snapshot(101.2)
    wp7 = next(w for w in snap["waypoints"] if w["id"] == 7)
    assert wp7["state"] == "claimed" and wp7["claimed_by"] == [3]
    assert next(d for d in snap["drones"] if d["id"] == 3)["target"] == 7


def test_packets_fed_to_the_observer_directly_still_reach_the_timeline():
    m = model()
    m.observer.feed(packet(Heading(1, 5, 1)), 101.0)
    m.snapshot(102.0)
    m.observer.feed(packet(Arrived(1, 5, reading_to_raw(None))), 103.0)
    m.snapshot(104.0)
    assert kinds(m) == [("claim", 1, 5), ("arrival", 1, 5)]


def test_datagram_rate_is_over_the_last_half_minute_and_bursts_do_not_inflate_it():
    m = model()
    for k in range(50):
        m.on_datagram(packet(Join(1, k + 1)), 100.0 + k * 0.1)  # 10 per second for 5 s
    assert m.snapshot(105.0)["channel"]["datagrams_per_s"] == 10.0  # since the first datagram
    for k in range(80):  # a listener 8 s behind drains 8 s of traffic at once
        m.on_datagram(packet(Join(2, k + 1)), 113.0)
    channel = m.snapshot(113.0)["channel"]
    assert channel["datagrams_per_s"] == 10.0 and channel["heard_age_s"] == 0.0
    later = m.snapshot(150.0)["channel"]  # nothing since: the rate falls, and the newest is 37 s old
    assert later["datagrams_per_s"] == 0.0 and later["heard_age_s"] == 37.0


def test_a_drone_is_quiet_against_the_newest_datagram_not_the_clock():
    m = model()
    m.on_datagram(packet(Join(1, 1)), 100.0)
    m.on_datagram(packet(Join(2, 1)), 106.0)
    m.on_datagram(packet(Join(3, 1)), 106.5)
    quiet = {d["id"]: d["radio_quiet"] for d in m.snapshot(130.0)["drones"]}  # the listener is 24 s behind
    assert quiet == {1: True, 2: False, 3: False}


def test_positions_make_tracks_takeoffs_landings_and_the_closest_approach():
    m = model()
    for k in range(20):  # drone 1 climbs then flies east, drone 2 hovers 30 m north
        t = 100.0 + k
        m.on_position(1, t, east=float(k), north=0.0, up=min(20.0, 5.0 * k), in_air=k > 0)
        m.on_position(2, t, east=10.0, north=30.0, up=20.0, in_air=True)
    m.on_position(1, 121.0, 19.0, 0.0, 0.0, in_air=False)
    assert ("takeoff", 1, None) in kinds(m) and ("takeoff", 2, None) in kinds(m)
    assert kinds(m)[-1] == ("landed", 1, None)
    snap = m.snapshot(121.0)
    d1 = next(d for d in snap["drones"] if d["id"] == 1)
    # one point per 2 m flown: east 1, 3, 5, ... 19 (the grounded first fix adds none)
    assert d1["track"] == [[float(e), 0.0] for e in range(1, 20, 2)]
    assert (d1["east"], d1["up"], d1["in_air"]) == (19.0, 0.0, False)
    d2 = next(d for d in snap["drones"] if d["id"] == 2)
    assert d2["track"] == [[10.0, 30.0]]  # hovering adds no points
    closest = snap["channel"]["closest"]
    assert closest["drones"] == [1, 2] and math.isclose(closest["distance_m"], 30.0, abs_tol=0.01)


def test_the_closest_approach_compares_fixes_of_the_same_moment():
    """Drone 2 passes where drone 1 was a second earlier: 1 m apart in space, never in time."""
    m = model()
    m.on_position(1, 100.0, 0.0, 0.0, 20.0, in_air=True)
    m.on_position(2, 100.0, 40.0, 0.0, 20.0, in_air=True)
    m.on_position(1, 101.0, 10.0, 0.0, 20.0, in_air=True)
    m.on_position(2, 101.9, 1.0, 0.0, 20.0, in_air=True)  # 0.9 s after drone 1's last fix: not compared
    m.on_position(1, 102.0, 20.0, 0.0, 20.0, in_air=True)
    closest = m.snapshot(102.0)["channel"]["closest"]
    assert closest["distance_m"] == 19.0 and closest["t"] == 102.0  # drone 1 at 20 m, drone 2 at 1 m


def test_an_older_fix_and_a_bad_number_are_ignored():
    m = model()
    m.on_position(1, 110.0, 5.0, 5.0, 20.0, in_air=True)
    m.on_position(1, 109.0, 50.0, 50.0, 20.0, in_air=True)  # older than what is shown
    m.on_position(1, 111.0, float("nan"), 5.0, 20.0)
    m.on_position(42, 111.0, 1.0, 1.0, 1.0)  # not a drone of the mission
    m.on_truth(1, {"t": "soon", "east": 1}, 100.0)
    m.on_record(1, {"kind": LogKind.STATE})  # no time
    m.on_record(99, {"t": 1.0, "kind": LogKind.STATE, "phase": "flying"})
    d1 = next(d for d in plain(m.snapshot(112.0))["drones"] if d["id"] == 1)
    assert (d1["east"], d1["north"]) == (5.0, 5.0) and d1["position_age_s"] == 2.0


def test_swarm_position_packets_place_drones_without_a_simulator():
    m = model()
    m.on_datagram(packet(Position.of(12.5, -3.0, 20.0, (1.0, 0.0, 0.0), Motion.CRUISE), sender=2), 101.0)
    d2 = next(d for d in m.snapshot(101.0)["drones"] if d["id"] == 2)
    assert (d2["east"], d2["north"], d2["up"], d2["in_air"]) == (12.5, -3.0, 20.0, True)


def test_truth_records_are_placed_on_the_wall_clock():
    m = model()
    m.on_truth(3, {"t": 2.5, "east": 1.0, "north": 2.0, "up": 0.0, "in_air": False, "battery_pct": 99.5,
                   "mode": "HOLD"}, t0_unix=1000.0)
    d3 = next(d for d in m.snapshot(1003.0)["drones"] if d["id"] == 3)
    assert (d3["battery_pct"], d3["mode"], d3["position_age_s"]) == (99.5, "HOLD", 0.5)


def test_companion_records_set_phase_battery_link_and_put_incidents_on_the_timeline():
    m = model()
    rec = [(1, {"t": 101.0, "kind": LogKind.VEHICLE_CONNECTED}),
           (1, {"t": 102.0, "kind": LogKind.STATE, "phase": "flying", "target": 4, "battery_percent": 81.5}),
           (1, {"t": 103.0, "kind": LogKind.VEHICLE_LINK, "state": "lost", "silent_s": 3.1}),
           (2, {"t": 104.0, "kind": LogKind.PEER_SILENT, "drone": 3}),
           (1, {"t": 104.5, "kind": LogKind.PEER_SILENT, "drone": 3}),  # a second peer: one event
           (2, {"t": 105.0, "kind": LogKind.FENCE_BREACH, "east": 1}),
           (2, {"t": 106.0, "kind": LogKind.EXIT, "code": 0, "reason": "mission complete"})]
    for drone, r in rec:
        m.on_record(drone, r)
    snap = m.snapshot(107.0)
    d1, d2 = snap["drones"][0], snap["drones"][1]
    assert (d1["phase"], d1["battery_pct"], d1["link"]) == ("flying", 81.5, "lost")
    assert d2["companion"] == "exit 0 (mission complete)"
    assert snap["channel"]["silent"] == [3]
    assert [e["kind"] for e in m.events] == ["link", "silent", "fence", "exit"]
    m.on_record(2, {"t": 108.0, "kind": LogKind.SILENCE_REFUTED, "drone": 3})
    assert m.snapshot(108.0)["channel"]["silent"] == [3]  # drone 1 still thinks so
    m.on_record(1, {"t": 108.5, "kind": LogKind.SILENCE_REFUTED, "drone": 3})
    assert m.snapshot(109.0)["channel"]["silent"] == []
    m.on_exit(2, 0, 110.0)  # the EXIT record already said so
    m.on_exit(3, -9, 110.0)  # a crash leaves no record
    assert [e["kind"] for e in m.events][-1:] == ["exit"] and m.events[-1]["drone"] == 3
    assert m.snapshot(110.0)["drones"][2]["companion"] == "exit -9"


def test_report_latency_is_measured_from_the_logs():
    m = model()
    m.on_record(1, {"t": 200.0, "kind": LogKind.REPORT_SENT, "report": "Heading", "drone": 1, "waypoint": 4,
                    "version": 2})
    m.on_record(2, {"t": 200.05, "kind": LogKind.REPORT_RECEIVED, "sender": 1, "report": "Heading", "drone": 1,
                    "waypoint": 4, "version": 2})
    lat = m.snapshot(201.0)["channel"]["latency"]
    assert lat["deliveries"] == 1 and math.isclose(lat["p50_s"], 0.05, abs_tol=1e-3)


def test_full_snapshot_has_the_mission_and_an_increment_only_what_is_new():
    m = model()
    m.on_datagram(packet(Heading(1, 4, 1)), 101.0)
    for k in range(5):
        m.on_position(1, 101.0 + k, 3.0 * k, 0.0, 20.0, in_air=True)
    full = plain(m.snapshot(106.0))
    assert full["full"] and {"fence", "waypoints", "launch"} <= set(full["mission"])
    assert len(full["mission"]["waypoints"]) == 12 and full["mission"]["fence"]["zones"][0]["points"]
    assert len(full["events"]) == 2 and len(full["drones"][0]["track"]) == 5
    same = plain(m.snapshot(106.5, full["cursor"]))
    assert not same["full"] and "mission" not in same and same["events"] == [] and same["drones"][0]["track"] == []
    m.on_position(1, 107.0, 30.0, 0.0, 20.0, in_air=True)
    m.on_datagram(packet(Arrived(1, 4, 0)), 107.0)
    inc = plain(m.snapshot(107.5, same["cursor"]))
    assert [e["kind"] for e in inc["events"]] == ["arrival"]
    assert inc["drones"][0]["track"] == [[30.0, 0.0]] and inc["drones"][0]["track_start"] == 5


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(st.tuples(st.just("move"), st.floats(-500, 500), st.floats(-500, 500)),
                          st.tuples(st.just("look"), st.booleans(), st.just(0.0))), max_size=900))
def test_a_client_adding_up_increments_sees_the_models_track(steps):
    """Whatever the mix of moves and (full or incremental) snapshots, a viewer that appends each
    increment and keeps the last TRACK_MAX_POINTS has exactly the track the model keeps."""
    m = model()
    client: list = []
    cursor = None
    t = 100.0
    for step in steps:
        t += 0.2
        if step[0] == "move":
            m.on_position(1, t, step[1], step[2], 20.0, in_air=True)
            continue
        snap = m.snapshot(t, None if step[1] else cursor)
        track = snap["drones"][0]["track"]
        client = track if snap["full"] else (client + track)[-TRACK_MAX_POINTS:]
        cursor = snap["cursor"]
    snap = m.snapshot(t + 1, cursor)
    client = (client + snap["drones"][0]["track"])[-TRACK_MAX_POINTS:] if cursor else snap["drones"][0]["track"]
    assert client == [list(p) for p in m.drones[1].track]
    assert len(client) <= TRACK_MAX_POINTS


def test_swarm50_snapshots_are_small_enough_for_two_a_second():
    """Measured: a full snapshot and an increment of the 50-drone mission mid-flight, in bytes
    (the stream sends one increment per viewer twice a second)."""
    big = load_mission(resolve_mission("swarm50"))
    m = LiveModel(big, key=KEY, t0=0.0)
    for k in range(600):  # ten minutes of truth at 1 Hz for 50 drones, all flying
        for d in big.drones:
            m.on_position(d.id, float(k), 3.0 * (k % 200) + d.id, 2.0 * d.id + (k // 200) * 5.0, 20.0, in_air=True)
    full = m.snapshot(600.0)
    inc = m.snapshot(600.5, full["cursor"])
    full_bytes = len(json.dumps(full, separators=(",", ":")))
    inc_bytes = len(json.dumps(inc, separators=(",", ":")))
    print(f"swarm50: full snapshot {full_bytes} B, increment {inc_bytes} B")
    assert inc_bytes < 60_000 and full_bytes < 1_200_000


def test_the_model_is_pure():
    """model.py and controls.py import no sockets, event loop, threads, clock or web stack (the
    replay feeds the model at any speed; the runner's lock lives in shared.py)."""
    from pathlib import Path

    from tests.import_graph import IO_MODULES, imports

    live = Path(__file__).resolve().parents[2] / "swarmot" / "live"
    for name in ("model.py", "controls.py"):
        roots = {n.split(".")[0] for n in imports(live / name)}
        assert not roots & (IO_MODULES | {"aiohttp", "time"}), (name, roots & (IO_MODULES | {"aiohttp", "time"}))
