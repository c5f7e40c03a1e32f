"""The frontier route: the mop-up of valuable cells the look-ahead cannot see.

When no path within the horizon finds enough value (after the zig-zag passes, or between
the holes they left), the UAV heads for the nearest valuable cell clear of known threats
(`Frontier.towards`): a goal picked on the value of a look at every cell, reached along the
shortest 8-connected route over cells outside the threats' margins, one move downhill at a
time, until a path finds value again. A goal that no route reaches is set aside for good.

The same routes take a zig-zag leg round a known threat that cuts it (`line_clear` says
when one does), so the route cache is one per agent, shared by both.

Pure numpy; the caller passes the cell, the blocked map, the value of looks and the
generator that breaks ties.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from gcs_planner.methods.acoapf.equations import DIRECTIONS
from swarm_common.grid import Cell

__all__ = ["Frontier", "Values", "downhill", "line_clear"]

# (cells i, cells j) -> (coverage value, target value) of a look at those cells
Values = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def line_clear(a: Cell, b: Cell, blocked: np.ndarray) -> bool:
    """No blocked cell on the straight line between two cells."""
    n = int(2 * max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 1
    t = np.linspace(0.0, 1.0, n + 1)
    i = np.floor(a[0] + 0.5 + t * (b[0] - a[0])).astype(np.int64)
    j = np.floor(a[1] + 0.5 + t * (b[1] - a[1])).astype(np.int64)
    return not bool(blocked[i, j].any())


def downhill(route: np.ndarray, cell: Cell, dirs: list[int]) -> int | None:
    """The admissible move from `cell` (index into dirs) that most shortens the route; among
    equals the least turn (dirs list straight ahead first). None: no move onto the route."""
    ci, cj = cell
    cols, rows = route.shape
    best, pick = math.inf, None
    for n, d in enumerate(dirs):
        qi, qj = ci + DIRECTIONS[d][0], cj + DIRECTIONS[d][1]
        if 0 <= qi < cols and 0 <= qj < rows and route[qi, qj] < best:
            best, pick = float(route[qi, qj]), n
    return pick


class Frontier:
    """One UAV's frontier goal, the goals no route reaches, and its last route."""

    def __init__(self) -> None:
        self.goal: Cell | None = None  # the goal being flown to, None between routes
        self.unreachable: set[Cell] = set()
        self._route: np.ndarray | None = None
        self._route_key: tuple | None = None

    def route_from(self, goal: Cell, cell: Cell, blocked: np.ndarray,
                   n_threats: int) -> np.ndarray:
        """8-connected step counts to `goal` over cells not `blocked` (inf: none), grown from
        the goal until it reaches `cell`. The last route is kept while the goal and the
        number of known threats stay and it reaches the cell."""
        key = (goal, n_threats)
        if self._route is not None and self._route_key == key and \
                np.isfinite(self._route[cell]):
            return self._route
        free = ~blocked
        free[goal] = True
        free[cell] = True
        dist = np.full(free.shape, np.inf, dtype=np.float32)
        front = np.zeros(free.shape, dtype=bool)
        front[goal] = True
        seen = front.copy()
        dist[goal] = 0.0
        k = 0
        while front.any() and not seen[cell]:
            k += 1
            grown = front.copy()
            grown[1:, :] |= front[:-1, :]
            grown[:-1, :] |= front[1:, :]
            g2 = grown.copy()
            g2[:, 1:] |= grown[:, :-1]
            g2[:, :-1] |= grown[:, 1:]
            new = g2 & free & ~seen
            dist[new] = k
            seen |= new
            front = new
        self._route, self._route_key = dist, key
        return dist

    def pick_goal(self, cell: Cell, values: Values, blocked: np.ndarray,
                  rng: np.random.Generator) -> Cell | None:
        """The nearest cell (Chebyshev distance) worth at least half the best look (at most
        0.5) outside `blocked` and not unreachable, ties drawn by `rng`; None: no value."""
        ii, jj = np.indices(blocked.shape)
        cover, target = values(ii, jj)
        value = cover + target
        value[blocked] = 0.0
        for c in self.unreachable:
            value[c] = 0.0
        top = float(value.max())
        if top <= 0.0:
            return None
        floor = min(0.5, 0.5 * top)
        ci, cj = cell
        cand_i, cand_j = np.nonzero(value >= floor)
        d = np.maximum(np.abs(cand_i - ci), np.abs(cand_j - cj))
        near = np.flatnonzero(d == d.min())
        k = near[0] if near.size == 1 else near[rng.integers(near.size)]
        return (int(cand_i[k]), int(cand_j[k]))

    def towards(self, cell: Cell, dirs: list[int], values: Values, blocked: np.ndarray,
                n_threats: int, rng: np.random.Generator) -> int | None:
        """The move (index into dirs) along the route to the goal: the current one while it
        is worth a look (0.25) and not reached, else a new one (up to three tries, a goal no
        route reaches set aside). None, and no goal: nothing valuable is reachable."""
        goal = self.goal
        if goal is not None:
            cover, target = values(np.array([goal[0]]), np.array([goal[1]]))
            if goal == cell or float(cover[0] + target[0]) < 0.25:
                goal = None
        for _ in range(3):
            if goal is None:
                goal = self.pick_goal(cell, values, blocked, rng)
                if goal is None:
                    self.goal = None
                    return None
            route = self.route_from(goal, cell, blocked, n_threats)
            if np.isfinite(route[cell]):
                break
            self.unreachable.add(goal)
            goal = None
        else:
            self.goal = None
            return None
        self.goal = goal
        return downhill(route, cell, dirs)
