"""ArduCopter's geofence, as `AC_Fence` and `AC_PolyFence_loader` define it: pure geometry.

What the FENCE mission type stores (MAV_CMD_NAV_FENCE_*): inclusion and exclusion polygons
(one item per vertex, param1 = the polygon's vertex count, consecutive), inclusion and
exclusion circles (param1 = radius in metres) and one return point. `parse_fence` checks
an upload as `AC_PolyFence_loader::validate_fence` does (at least three vertices, a vertex
count that holds for the whole polygon, positive radii, valid coordinates, at most one
return point) and gives a `Fence` in the vehicle's local frame.

The checks (`Fence.breaches`), with FENCE_TYPE's bits: 1 maximum altitude (FENCE_ALT_MAX
above home), 2 the circle of FENCE_RADIUS around home, 4 the polygon fences: outside any
inclusion polygon or circle, or inside any exclusion polygon or circle, is a breach.
What the vehicle does about a breach (FENCE_ENABLE, FENCE_ACTION) is in `autopilot.py`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarm_common.geo import LatLon, latlon_to_ne

__all__ = ["ALT_MAX", "CIRCLE", "CIRCLE_EXCLUSION", "CIRCLE_INCLUSION", "FenceError", "Fence",
           "POLYGON", "POLYGON_EXCLUSION", "POLYGON_INCLUSION", "RETURN_POINT", "parse_fence"]

# MAV_CMD_NAV_FENCE_*
RETURN_POINT, POLYGON_INCLUSION, POLYGON_EXCLUSION = 5000, 5001, 5002
CIRCLE_INCLUSION, CIRCLE_EXCLUSION = 5003, 5004
FENCE_COMMANDS = frozenset({RETURN_POINT, POLYGON_INCLUSION, POLYGON_EXCLUSION,
                            CIRCLE_INCLUSION, CIRCLE_EXCLUSION})
# FENCE_TYPE bits (AC_FENCE_TYPE_*)
ALT_MAX, CIRCLE, POLYGON = 1, 2, 4


class FenceError(ValueError):
    """An upload ArduPilot's loader refuses; the message says which item and why."""


Point = tuple[float, float]  # north, east in metres of the vehicle's EKF origin


@dataclass(frozen=True)
class Fence:
    """The stored polygon fences in the local frame (north, east metres)."""

    inclusion_polygons: tuple[tuple[Point, ...], ...] = ()
    exclusion_polygons: tuple[tuple[Point, ...], ...] = ()
    inclusion_circles: tuple[tuple[Point, float], ...] = ()
    exclusion_circles: tuple[tuple[Point, float], ...] = ()
    return_point: Point | None = None

    @property
    def empty(self) -> bool:
        return not (self.inclusion_polygons or self.exclusion_polygons
                    or self.inclusion_circles or self.exclusion_circles)

    def polygon_breached(self, n: float, e: float) -> bool:
        """Outside an inclusion fence or inside an exclusion fence (FENCE_TYPE bit 4)."""
        p = (n, e)
        if any(not _inside(p, poly) for poly in self.inclusion_polygons):
            return True
        if any(math.dist(p, c) > r for c, r in self.inclusion_circles):
            return True
        if any(_inside(p, poly) for poly in self.exclusion_polygons):
            return True
        return any(math.dist(p, c) < r for c, r in self.exclusion_circles)

    def breaches(self, fence_type: int, n: float, e: float, alt: float, home: Point,
                 alt_max: float, radius: float) -> int:
        """FENCE_TYPE bits breached at (n, e) and `alt` metres above home."""
        out = 0
        if fence_type & ALT_MAX and alt > alt_max:
            out |= ALT_MAX
        if fence_type & CIRCLE and math.dist((n, e), home) > radius:
            out |= CIRCLE
        if fence_type & POLYGON and self.polygon_breached(n, e):
            out |= POLYGON
        return out


def _inside(p: Point, poly: tuple[Point, ...]) -> bool:
    """Even-odd rule (ArduPilot's `Polygon_outside`, inverted)."""
    n, e = p
    inside = False
    j = len(poly) - 1
    for i in range(len(poly)):
        ni, ei = poly[i]
        nj, ej = poly[j]
        if (ei > e) != (ej > e) and n < (nj - ni) * (e - ei) / (ej - ei) + ni:
            inside = not inside
        j = i
    return inside


def _point(origin: LatLon, x: int, y: int, seq: int) -> Point:
    if not (-900000000 <= x <= 900000000 and -1800000000 <= y <= 1800000000):
        raise FenceError(f"item {seq}: invalid latitude/longitude ({x}, {y})")
    return latlon_to_ne(origin, LatLon(x * 1e-7, y * 1e-7))


def parse_fence(items: list, origin: LatLon) -> Fence:
    """Fence items (objects with seq, command, param1, x, y as MISSION_ITEM_INT) -> Fence."""
    incl_p: list[tuple[Point, ...]] = []
    excl_p: list[tuple[Point, ...]] = []
    incl_c: list[tuple[Point, float]] = []
    excl_c: list[tuple[Point, float]] = []
    ret: Point | None = None
    k = 0
    while k < len(items):
        it = items[k]
        cmd = it.command
        if cmd in (POLYGON_INCLUSION, POLYGON_EXCLUSION):
            count = int(it.param1) if math.isfinite(it.param1) else 0
            if count < 3:
                raise FenceError(f"item {it.seq}: a polygon needs 3 or more vertices, "
                                 f"param1 says {it.param1:g}")
            vertices = items[k:k + count]
            if len(vertices) < count or any(v.command != cmd or int(v.param1) != count
                                            for v in vertices):
                raise FenceError(f"item {it.seq}: polygon of {count} vertices is cut short")
            poly = tuple(_point(origin, v.x, v.y, v.seq) for v in vertices)
            (incl_p if cmd == POLYGON_INCLUSION else excl_p).append(poly)
            k += count
            continue
        if cmd in (CIRCLE_INCLUSION, CIRCLE_EXCLUSION):
            if not (math.isfinite(it.param1) and it.param1 > 0):
                raise FenceError(f"item {it.seq}: circle radius must be > 0, got "
                                 f"{it.param1:g}")
            c = (_point(origin, it.x, it.y, it.seq), float(it.param1))
            (incl_c if cmd == CIRCLE_INCLUSION else excl_c).append(c)
        elif cmd == RETURN_POINT:
            if ret is not None:
                raise FenceError(f"item {it.seq}: a second return point")
            ret = _point(origin, it.x, it.y, it.seq)
        else:
            raise FenceError(f"item {it.seq}: command {cmd} is not a fence item")
        k += 1
    return Fence(tuple(incl_p), tuple(excl_p), tuple(incl_c), tuple(excl_c), ret)
