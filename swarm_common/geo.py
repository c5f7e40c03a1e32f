"""Geodetic <-> local north/east, the way ArduPilot does it.

ArduPilot's `Location::get_distance_NE` and `Location::offset` use a flat earth around the
reference point: 1e-7 degree of latitude is LOCATION_SCALING_FACTOR metres, and longitude is
scaled by the cosine of the mean latitude of the two points. A vehicle's LOCAL_POSITION_NED is
that distance from its EKF origin. Using the same formulas here makes the planner's targets
land where an ArduCopter would put them, and lets the simulator report what one would.

All functions are plain floats (degrees, metres); no rounding to 1e-7 degree integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["LatLon", "ne_to_latlon", "latlon_to_ne"]

# metres per degree: 1e7 * LOCATION_SCALING_FACTOR (0.011131884502145034 m per 1e-7 degree)
_M_PER_DEG = 0.011131884502145034 * 1e7


def _lon_scale(lat_deg: float) -> float:
    return max(math.cos(math.radians(lat_deg)), 0.01)


@dataclass(frozen=True)
class LatLon:
    lat: float
    lon: float


def latlon_to_ne(ref: LatLon, point: LatLon) -> tuple[float, float]:
    """Metres north and east of `ref` to `point` (ArduPilot `get_distance_NE`)."""
    dlon = (point.lon - ref.lon + 180.0) % 360.0 - 180.0
    north = (point.lat - ref.lat) * _M_PER_DEG
    east = dlon * _M_PER_DEG * _lon_scale((ref.lat + point.lat) / 2.0)
    return north, east


def ne_to_latlon(ref: LatLon, north: float, east: float) -> LatLon:
    """The point `north`, `east` metres from `ref` (ArduPilot `Location::offset`).

    Exact inverse of `latlon_to_ne`: latitude first, then longitude at the mean latitude.
    """
    dlat = north / _M_PER_DEG
    dlon = east / (_M_PER_DEG * _lon_scale(ref.lat + dlat / 2.0))
    lon = (ref.lon + dlon + 180.0) % 360.0 - 180.0
    return LatLon(ref.lat + dlat, lon)
