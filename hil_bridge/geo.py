"""Geodetic <-> local NED around a home point, shared by the plant (truth -> GPS) and the FCC (GPS -> NED).

Azimuthal equidistant projection on a sphere of the WGS-84 mean radius, the one PX4's MapProjection uses: at the
ranges a small helicopter flies (a few km) its error is far below GPS noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6_371_000.0  # mean radius; PX4 CONSTANTS_RADIUS_OF_EARTH


@dataclass(frozen=True, slots=True)
class GeoPoint:
    lat_deg: float
    lon_deg: float
    alt_msl_m: float


@dataclass(frozen=True, slots=True)
class LocalFrame:
    """The NED frame whose origin is ``home`` (down is negative altitude above home)."""

    home: GeoPoint

    def to_geodetic(self, north_m: float, east_m: float, down_m: float) -> GeoPoint:
        lat0 = math.radians(self.home.lat_deg)
        lon0 = math.radians(self.home.lon_deg)
        x = north_m / EARTH_RADIUS_M
        y = east_m / EARTH_RADIUS_M
        c = math.hypot(x, y)
        if c < 1e-15:
            return GeoPoint(self.home.lat_deg, self.home.lon_deg, self.home.alt_msl_m - down_m)
        sin_c, cos_c = math.sin(c), math.cos(c)
        lat = math.asin(cos_c * math.sin(lat0) + x * sin_c * math.cos(lat0) / c)
        lon = lon0 + math.atan2(y * sin_c, c * math.cos(lat0) * cos_c - x * math.sin(lat0) * sin_c)
        return GeoPoint(math.degrees(lat), _wrap_deg(math.degrees(lon)), self.home.alt_msl_m - down_m)

    def to_ned(self, point: GeoPoint) -> tuple[float, float, float]:
        lat0 = math.radians(self.home.lat_deg)
        lon0 = math.radians(self.home.lon_deg)
        lat = math.radians(point.lat_deg)
        dlon = math.radians(point.lon_deg) - lon0
        cos_c = math.sin(lat0) * math.sin(lat) + math.cos(lat0) * math.cos(lat) * math.cos(dlon)
        cos_c = min(max(cos_c, -1.0), 1.0)
        c = math.acos(cos_c)
        k = c / math.sin(c) if c > 1e-12 else 1.0
        north = k * (math.cos(lat0) * math.sin(lat) - math.sin(lat0) * math.cos(lat) * math.cos(dlon))
        east = k * math.cos(lat) * math.sin(dlon)
        return north * EARTH_RADIUS_M, east * EARTH_RADIUS_M, self.home.alt_msl_m - point.alt_msl_m


def _wrap_deg(lon_deg: float) -> float:
    return (lon_deg + 180.0) % 360.0 - 180.0
