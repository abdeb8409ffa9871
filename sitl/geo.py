"""Geodetic <-> local East-North-Up conversion around the fleet home (pure).

The simulator owns its frame so that it stands alone: it must not import the companion
library it is used to test (the dependency points one way, runner -> sitl). Missions span a
few kilometres, so a local tangent plane on the WGS-84 ellipsoid (meridian and prime-vertical
radii of curvature at the home latitude) is accurate to centimetres and trivially invertible.
The companion's own frame (``swarmot.geo``) is the same code, so "100 m east" agrees on both
sides of the MAVLink link, across the antimeridian too; ``tests/sitl/test_sitl_standalone.py``
checks that the two modules keep the same public names and give the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


@dataclass(frozen=True)
class GeoPoint:
    """Latitude and longitude in degrees, altitude in metres above mean sea level."""

    lat: float
    lon: float
    alt: float = 0.0


@dataclass(frozen=True)
class LocalFrame:
    """A local ENU frame whose origin is ``home``."""

    home: GeoPoint

    @property
    def _radii(self) -> tuple[float, float]:
        phi = math.radians(self.home.lat)
        s = 1.0 - WGS84_E2 * math.sin(phi) ** 2
        meridian = WGS84_A * (1.0 - WGS84_E2) / s**1.5
        prime_vertical = WGS84_A / math.sqrt(s)
        return meridian, prime_vertical * math.cos(phi)

    def to_enu(self, point: GeoPoint) -> tuple[float, float, float]:
        """Metres east, north and up of ``point`` relative to home."""
        r_north, r_east = self._radii
        east = math.radians(wrap_longitude(point.lon - self.home.lon)) * r_east
        north = math.radians(point.lat - self.home.lat) * r_north
        return east, north, point.alt - self.home.alt

    def to_geo(self, east: float, north: float, up: float = 0.0) -> GeoPoint:
        """The geodetic point ``east``, ``north``, ``up`` metres from home."""
        r_north, r_east = self._radii
        return GeoPoint(
            lat=self.home.lat + math.degrees(north / r_north),
            lon=wrap_longitude(self.home.lon + math.degrees(east / r_east)),
            alt=self.home.alt + up,
        )


def wrap_longitude(lon: float) -> float:
    """``lon`` in -180..180 degrees: a field across the antimeridian is a few metres wide, not
    40,000 km (values already in range, 180 included, are returned unchanged)."""
    if -180.0 <= lon <= 180.0:
        return lon
    return (lon + 180.0) % 360.0 - 180.0
