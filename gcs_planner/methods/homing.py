"""The way home after the search: a path over the grid that keeps clear of known threats.

ArduCopter's RTL flies a straight line home, through any threat in the way. So when a UAV's
search is over, the planner first flies it home along a route that keeps the same margin
from every threat it knows as the search did (radius + d_0), then hands over to RTL (or
LAND) for the landing. Pure: cells in, cells out.

The route is the straight line when that is clear; otherwise A* over the 8-connected cells,
every leg checked against the threats, shortened to the corners that matter.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable

from gcs_planner.methods.acoapf.agent import KnownThreat
from gcs_planner.methods.acoapf.equations import DIRECTIONS, point_segment_distance
from swarm_common.grid import Cell

__all__ = ["safe_route"]


def _clear(a: Cell, b: Cell, discs: list[tuple[float, float, float]]) -> bool:
    p, q = (a[0] + 0.5, a[1] + 0.5), (b[0] + 0.5, b[1] + 0.5)
    for x, y, r in discs:
        if point_segment_distance((x, y), p, q) < r:
            # leaving a disc one is already in is allowed (moving away only)
            if math.dist(p, (x, y)) < r and math.dist(q, (x, y)) > math.dist(p, (x, y)):
                continue
            return False
    return True


def safe_route(start: Cell, goal: Cell, threats: Iterable[KnownThreat], *, cols: int,
               rows: int, cell_size: float, margin: float, max_nodes: int = 200_000
               ) -> list[Cell]:
    """Waypoint cells from `start` (excluded) to `goal` (included), clear of the threats.

    Falls back to the straight line if no clear route exists (goal walled in).
    """
    discs = [(t.x / cell_size, t.y / cell_size, (t.radius + margin) / cell_size)
             for t in threats]
    if start == goal:
        return [goal]
    if _clear(start, goal, discs):
        return [goal]
    came: dict[Cell, Cell] = {}
    best = {start: 0.0}
    frontier = [(math.dist(start, goal), 0.0, start)]
    found = False
    while frontier and len(best) < max_nodes:
        _, g, cell = heapq.heappop(frontier)
        if cell == goal:
            found = True
            break
        if g > best.get(cell, math.inf):
            continue
        for di, dj in DIRECTIONS:
            nxt = (cell[0] + di, cell[1] + dj)
            if not (0 <= nxt[0] < cols and 0 <= nxt[1] < rows):
                continue
            cost = g + math.hypot(di, dj)
            if cost >= best.get(nxt, math.inf) or not _clear(cell, nxt, discs):
                continue
            best[nxt] = cost
            came[nxt] = cell
            heapq.heappush(frontier, (cost + math.dist(nxt, goal), cost, nxt))
    if not found:
        return [goal]
    path = [goal]
    while path[-1] != start:
        path.append(came[path[-1]])
    path.reverse()
    # keep only the corners: skip ahead as far as the line of sight is clear
    out: list[Cell] = []
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not _clear(path[i], path[j], discs):
            j -= 1
        out.append(path[j])
        i = j
    return out
