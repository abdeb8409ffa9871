"""A minimal valid mission file, shared by the validation tests (a uniquely named module,
so it cannot clash with other test folders' conftest.py)."""

KEY_HEX = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff"

VALID = """\
[mission]
name = "t"
id = 7

[home]
lat = 41.39
lon = -73.95
alt = 50.0

[drones]
count = 2

[[waypoints]]
east = 10.0
north = 20.0

[[waypoints]]
lat = 41.3905
lon = -73.9505
name = "corner"
importance = 2.5

[[waypoints]]
east = -30.0
north = 40.0

[world.sensor]
name = "CHEM"

[[world.sources]]
east = 10.0
north = 22.0
radius_m = 5.0

[swarm]
key_file = "k.key"
"""
