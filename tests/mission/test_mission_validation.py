"""Broken mission files: each error is one MissionError naming the file and the field."""

from __future__ import annotations

import pytest

from swarmot.mission import MissionError, load_mission

from .mission_texts import VALID


def test_valid_mission_loads_with_defaults(write_mission) -> None:
    m = load_mission(write_mission(VALID))
    assert m.name == "t" and m.id == 7
    assert (m.altitude_m, m.cruise_speed_m_s, m.acceptance_radius_m, m.dwell_s) == (20.0, 5.0, 2.0, 2.0)
    assert m.strategy == "ot"
    assert [w.name for w in m.waypoints] == ["WP1", "corner", "WP3"]
    assert [w.importance for w in m.waypoints] == [1.0, 2.5, 1.0]
    assert m.waypoints[1].geo.lat == 41.3905 and m.waypoints[1].geo.alt == 70.0
    assert m.waypoints[0].enu == (10.0, 20.0, 20.0)
    assert m.drones[0].start_percent == 100.0 and m.drones[0].dropout_percent == 25.0
    assert m.drones[0].reserve_percent is None
    assert m.world.sensor.rate_hz == 2.0 and m.world.sources[0].strength == 1.0
    assert m.swarm.address == "127.255.255.255" and m.swarm.port == 14900
    assert m.swarm.key == bytes.fromhex("00112233445566778899aabbccddeeff" * 2)


CASES = [
    # (description, old, new, field, problem)
    ("missing name", 'name = "t"\nid = 7', "id = 7", "mission.name", "missing (required)"),
    ("missing home table", "[home]\nlat = 41.39\nlon = -73.95\nalt = 50.0\n", "", "home", "missing"),
    ("missing lon", "lon = -73.95\n", "", "home.lon", "missing"),
    ("wrong type", "id = 7", 'id = "seven"', "mission.id",
     "expected an integer between 0 and 65535, got string 'seven'"),
    ("bool is not a number", "alt = 50.0", "alt = true", "home.alt", "got boolean True"),
    ("id out of range", "id = 7", "id = 70000", "mission.id", "got 70000"),
    ("lat out of range", "lat = 41.3905", "lat = 123.0", "waypoints[2].lat",
     "expected a number between -90 and 90, got 123.0"),
    ("negative altitude", "id = 7", "id = 7\naltitude_m = -5", "mission.altitude_m", "greater than 0"),
    ("unknown key", "importance = 2.5", "importanse = 2.5", "waypoints[2].importanse",
     "unknown key (did you mean 'importance'?"),
    ("unknown top-level table", "[drones]", "[dronez]\ncount = 1\n[drones]", "dronez", "unknown key"),
    ("duplicate drone ids", "count = 2", "ids = [1, 2, 1]", "drones.ids", "drone id 1 appears more than once"),
    ("count and ids", "count = 2", "count = 2\nids = [1, 2]", "drones", "either count or ids"),
    ("no drones given", "count = 2", "start_percent = 90.0", "drones", "give count = N"),
    ("drone id out of range", "count = 2", "ids = [0, 1]", "drones.ids[0]", "between 1 and 255"),
    ("more drones than waypoints", "count = 2", "count = 4", "drones", "4 drones but only 3 waypoints"),
    ("start below dropout", "count = 2", "count = 2\nstart_percent = 20.0", "drones.start_percent",
     "must be above dropout_percent (25)"),
    ("override of unknown drone", "count = 2", "count = 2\n[[drones.overrides]]\nid = 9\nstart_percent = 50.0",
     "drones.overrides[1].id", "no drone with id 9"),
    ("both position forms", "east = 10.0\nnorth = 20.0", "east = 10.0\nnorth = 20.0\nlat = 41.0",
     "waypoints[1]", "either lat/lon or east/north"),
    ("half a position", "east = -30.0\nnorth = 40.0", "east = -30.0", "waypoints[3].north", "missing"),
    ("no position", "east = -30.0\nnorth = 40.0", 'name = "x"', "waypoints[3]", "missing position"),
    ("too far from home", "east = -30.0", "east = -30000.0", "waypoints[3].east", "km from home"),
    ("overlapping waypoints", "east = -30.0\nnorth = 40.0", "east = 11.0\nnorth = 20.5", "waypoints[3]",
     "is 1.12 m from waypoints[1] ('WP1'), within acceptance_radius_m (2)"),
    ("duplicate names", 'name = "corner"', 'name = "WP1"', "waypoints[2].name", "already the name of waypoints[1]"),
    ("negative importance", "importance = 2.5", "importance = -1", "waypoints[2].importance", "between 0 and 1000"),
    ("overflowing importance", "importance = 2.5", "importance = 1e308", "waypoints[2].importance",
     "between 0 and 1000, got 1e+308"),
    ("integer of 400 digits", "id = 7", "id = 7\naltitude_m = " + "9" * 400, "mission.altitude_m",
     "got an integer of 400 digits"),
    ("home latitude of 400 digits", "lat = 41.39", "lat = " + "4" * 400, "home.lat", "an integer of 400 digits"),
    ("east of 400 digits", "east = 10.0", "east = -" + "1" * 400, "waypoints[1].east", "an integer of 400 digits"),
    ("integer id of 400 digits", "id = 7", "id = " + "7" * 400, "mission.id", "got an integer of 400 digits"),
    ("home at a pole", "lat = 41.39", "lat = 89.9", "home.lat", "within 1 degree of a pole"),
    ("IPv6 swarm address", 'key_file = "k.key"', 'key_file = "k.key"\naddress = "::1"', "swarm.address",
     "IPv4 only"),
    ("sensor name too long", 'name = "CHEM"', 'name = "CHEMICALSENS"', "world.sensor.name", "1 to 10"),
    ("bad sensor model", 'name = "CHEM"', 'name = "CHEM"\nmodel = "analog"', "world.sensor.model",
     "expected 'binary' or 'concentration', got 'analog'"),
    ("source without radius", "radius_m = 5.0", "", "world.sources[1].radius_m", "missing (required)"),
    ("nonexistent key file", 'key_file = "k.key"', 'key_file = "nope.key"', "swarm.key_file", "file not found"),
    ("bad address", 'key_file = "k.key"', 'key_file = "k.key"\naddress = "swarm.local"', "swarm.address",
     "expected an IPv4 address"),
    ("timeout shorter than heartbeat", 'key_file = "k.key"',
     'key_file = "k.key"\nheartbeat_s = 5.0\nsilence_timeout_s = 2.0',
     "swarm.silence_timeout_s", "longer than heartbeat_s"),
]


@pytest.mark.parametrize(("old", "new", "field", "problem"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_broken_mission_names_file_and_field(write_mission, old: str, new: str, field: str, problem: str) -> None:
    assert old in VALID, "test case does not apply to VALID"
    path = write_mission(VALID.replace(old, new, 1))
    with pytest.raises(MissionError) as info:
        load_mission(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {field}: "), message
    assert problem in message
    assert "\n" not in message


def test_zero_waypoints(write_mission) -> None:
    head = VALID.split("[[waypoints]]")[0]
    path = write_mission(head.replace("count = 2", "count = 1"))
    with pytest.raises(MissionError, match=r"m\.toml: waypoints: no waypoints"):
        load_mission(path)


def test_bad_toml_syntax_reports_line(write_mission) -> None:
    path = write_mission(VALID.replace("id = 7", "id = = 7"))
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert str(info.value).startswith(f"{path}: invalid TOML: ")
    assert "line 3" in str(info.value)


def test_key_file_with_too_short_key(write_mission, tmp_path) -> None:
    (tmp_path / "short.key").write_text("abcd\n")
    path = write_mission(VALID.replace('"k.key"', '"short.key"'))
    with pytest.raises(MissionError, match=r"swarm\.key_file: key in .* is 2 bytes"):
        load_mission(path)


def test_key_file_not_hex(write_mission, tmp_path) -> None:
    (tmp_path / "text.key").write_text("correct horse battery staple\n")
    path = write_mission(VALID.replace('"k.key"', '"text.key"'))
    with pytest.raises(MissionError, match=r"swarm\.key_file: .* hexadecimal"):
        load_mission(path)


def test_key_file_resolves_relative_to_mission_file(write_mission, tmp_path, monkeypatch) -> None:
    path = write_mission(VALID)
    monkeypatch.chdir("/")
    assert load_mission(path).swarm.key_file == (tmp_path / "k.key").resolve()


def test_missing_file(tmp_path) -> None:
    with pytest.raises(MissionError, match=r"nope\.toml: file not found"):
        load_mission(tmp_path / "nope.toml")


def test_per_drone_override(write_mission) -> None:
    text = VALID.replace("count = 2", "ids = [1, 5]\ndropout_percent = 30.0\n"
                         "[[drones.overrides]]\nid = 5\nstart_percent = 60.0\nreserve_percent = 10")
    m = load_mission(write_mission(text))
    assert [(d.id, d.start_percent, d.dropout_percent, d.reserve_percent) for d in m.drones] == [
        (1, 100.0, 30.0, None), (5, 60.0, 30.0, 10.0)]
    assert m.drone(5).start_percent == 60.0


def test_waypoints_must_be_tables(write_mission) -> None:
    head = VALID.split("[[waypoints]]")[0]
    path = write_mission("waypoints = [1, 2]\n" + head)
    with pytest.raises(MissionError, match=r"m\.toml: waypoints: expected an array of tables"):
        load_mission(path)


def test_mission_must_be_a_table(write_mission) -> None:
    path = write_mission('mission = "x"\n')
    with pytest.raises(MissionError, match=r"m\.toml: mission: expected a table, got string 'x'"):
        load_mission(path)


def test_a_field_across_the_antimeridian_is_metres_wide_not_the_whole_earth(write_mission) -> None:
    text = (VALID.replace("lon = -73.95\n", "lon = 180.0\n")
            .replace("lat = 41.3905\nlon = -73.9505", "lat = 41.39\nlon = -179.9999"))
    mission = load_mission(write_mission(text))
    corner = mission.waypoints[1]
    assert corner.geo.lon == -179.9999 and 8.0 < corner.east < 9.0 and abs(corner.north) < 1e-6
    west = mission.waypoints[2]  # given as east = -30 m: just west of the antimeridian, at lon < 180
    assert 179.999 < west.geo.lon < 180.0


def test_a_byte_order_mark_is_not_part_of_the_file(write_mission) -> None:
    path = write_mission(VALID)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    mission = load_mission(path)
    assert mission.name == "t" and len(mission.source_sha256) == 64


def test_source_hash_is_of_the_file_bytes(write_mission) -> None:
    import hashlib

    path = write_mission(VALID)
    assert load_mission(path).source_sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    path.write_text(VALID + "\n# edited\n")
    assert load_mission(path).source_sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
