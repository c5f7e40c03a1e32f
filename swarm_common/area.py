"""The searched area of a mission: its outline on the ground and the cells that belong to it.

One function, `search_area(mission)`, says what the area is, for everything that shows or
exports it (the exports' coverage polygons, geofence and KML outline). Today a mission's
area is the rectangle of its grid: the outline is the grid's four corners in lat/lon
(through `GridFrame`, ArduPilot's flat-earth formulas of `swarm_common.geo`, the corners the
live geofence upload sends too) and every cell belongs to it. An area given as a polygon
plugs in here: its outline, and the cells whose centres lie inside it.

Between the corners the outline is straight in lat/lon, where the grid's east and west
edges follow the meridians' convergence: over the paper's 100 km the two part by about
10 m, a hundredth of a cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_common.geo import LatLon
from swarm_common.grid import GridFrame
from swarm_common.mission import Mission

__all__ = ["SearchArea", "search_area"]


@dataclass(frozen=True, eq=False)
class SearchArea:
    """The area on the ground.

    outline: the boundary, counter-clockwise seen from above (GeoJSON's rule for an
        exterior ring), first point not repeated.
    cells: bool array (cols, rows): the cells of the grid that belong to the area.
    """

    outline: tuple[LatLon, ...]
    cells: np.ndarray

    @property
    def n_cells(self) -> int:
        return int(np.count_nonzero(self.cells))


def search_area(mission: Mission) -> SearchArea:
    """The mission's searched area (today the grid's rectangle, every cell in it)."""
    grid = GridFrame(mission.grid, mission.origin)
    w = grid.cols * grid.cell_size
    h = grid.rows * grid.cell_size
    outline = tuple(grid.latlon_of_xy(x, y) for x, y in ((0.0, 0.0), (w, 0.0), (w, h), (0.0, h)))
    cells = np.ones(grid.shape, dtype=bool)
    cells.flags.writeable = False
    return SearchArea(outline=outline, cells=cells)
