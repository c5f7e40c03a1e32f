"""Cells, the mission frame and each vehicle's own local NED frame.

Axis convention (the paper's): cell (i, j) has i counting east (the paper's x) and j counting
north (the paper's y), both from 0 at the south-west corner of the area. In metres, the
mission frame puts x east and y north with its origin at that corner; in NED terms a point
(x, y) is north = y, east = x. Cell (i, j) covers x in [i*c, (i+1)*c), y in [j*c, (j+1)*c)
and its centre is ((i + 0.5) c, (j + 0.5) c).

A vehicle's LOCAL_POSITION_NED is measured from its own EKF origin (GPS_GLOBAL_ORIGIN),
usually where it booted, not from the mission origin. `VehicleFrame` maps cells to that
frame through the geodetic position of the cell centre, with ArduPilot's own flat-earth
formulas (`swarm_common.geo`), so that the same cell is the same place on the ground for
every vehicle whatever its origin. For an area of a few km this is the constant offset
between the two origins; over the paper's 100 km a plain offset would be ~250 m wrong at
the far side (meridians converge), which the geodetic route avoids.

Arrays over the grid are indexed [i, j] (shape (cols, rows)).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from swarm_common.geo import LatLon, latlon_to_ne, ne_to_latlon
from swarm_common.mission import Grid, Origin

__all__ = ["Cell", "GridFrame", "VehicleFrame", "footprint_offsets"]

Cell = tuple[int, int]

_EPS = 1e-9


@functools.lru_cache(maxsize=64)
def footprint_offsets(radius: float, cell_size: float) -> tuple[np.ndarray, np.ndarray]:
    """(di, dj) of every cell whose centre is within `radius` of a cell centre.

    The sensor footprint and the pheromone update both use this set; order is by dj, then di,
    so both sides of a link can agree on it. The arrays are shared: read-only.
    """
    r = radius / cell_size
    n = int(math.floor(r + _EPS))
    dj, di = np.mgrid[-n : n + 1, -n : n + 1]
    keep = di * di + dj * dj <= r * r + _EPS
    di, dj = di[keep].astype(np.int64), dj[keep].astype(np.int64)
    di.flags.writeable = False
    dj.flags.writeable = False
    return di, dj


class GridFrame:
    """The mission grid placed on the ground at the mission origin."""

    def __init__(self, grid: Grid, origin: Origin):
        self.cols = grid.cols
        self.rows = grid.rows
        self.cell_size = float(grid.cell_size)
        self.origin = LatLon(origin.lat, origin.lon)
        self.origin_alt = origin.alt

    @property
    def shape(self) -> tuple[int, int]:
        return (self.cols, self.rows)

    @property
    def n_cells(self) -> int:
        return self.cols * self.rows

    def contains(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.cols and 0 <= cell[1] < self.rows

    def center_xy(self, cell: Cell) -> tuple[float, float]:
        """Mission-frame (x east, y north) metres of the cell's centre."""
        return ((cell[0] + 0.5) * self.cell_size, (cell[1] + 0.5) * self.cell_size)

    def cell_of_xy(self, x: float, y: float) -> Cell | None:
        """The cell holding mission-frame point (x, y), or None outside the area."""
        i = math.floor(x / self.cell_size)
        j = math.floor(y / self.cell_size)
        return (i, j) if self.contains((i, j)) else None

    def latlon_of_xy(self, x: float, y: float) -> LatLon:
        return ne_to_latlon(self.origin, y, x)

    def xy_of_latlon(self, point: LatLon) -> tuple[float, float]:
        north, east = latlon_to_ne(self.origin, point)
        return east, north

    def latlon_of_cell(self, cell: Cell) -> LatLon:
        return self.latlon_of_xy(*self.center_xy(cell))

    def cell_of_latlon(self, point: LatLon) -> Cell | None:
        return self.cell_of_xy(*self.xy_of_latlon(point))

    def footprint(self, cell: Cell, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """(i, j) arrays of the footprint cells around `cell` that lie inside the grid."""
        di, dj = footprint_offsets(radius, self.cell_size)
        i, j = di + cell[0], dj + cell[1]
        keep = (i >= 0) & (i < self.cols) & (j >= 0) & (j < self.rows)
        return i[keep], j[keep]


class VehicleFrame:
    """One vehicle's local NED frame, anchored at its EKF origin."""

    def __init__(self, grid: GridFrame, ekf_origin: LatLon):
        self.grid = grid
        self.origin = ekf_origin

    def local_of_xy(self, x: float, y: float) -> tuple[float, float]:
        """Mission-frame (x, y) to this vehicle's local (north, east)."""
        return latlon_to_ne(self.origin, self.grid.latlon_of_xy(x, y))

    def xy_of_local(self, north: float, east: float) -> tuple[float, float]:
        """This vehicle's local (north, east) to mission-frame (x, y)."""
        return self.grid.xy_of_latlon(ne_to_latlon(self.origin, north, east))

    def local_of_cell(self, cell: Cell) -> tuple[float, float]:
        return self.local_of_xy(*self.grid.center_xy(cell))

    def cell_of_local(self, north: float, east: float) -> Cell | None:
        return self.grid.cell_of_xy(*self.xy_of_local(north, east))
