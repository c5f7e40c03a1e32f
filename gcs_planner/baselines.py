"""Baselines for the benchmark, flown under the same constraints as ACOAPF.

Both keep an agent's maps (so targets are confirmed by the same rule and threats are
learned the same way) and the same admissible-move filter (grid, known threats, other
UAVs, turn limit); only the choice among admissible moves differs.

- `Lawnmower`: the area is cut into one vertical strip per UAV; each UAV sweeps its strip in
  lanes 2R apart (up one lane, across, down the next), detouring around threats once seen
  by the filter and skipping lane points inside them.
- `LaneLawnmower` (`lawnmower-lanes`): the same strips and lanes, but the route is every cell
  of every lane (a boustrophedon per strip). Lane cells inside a known threat's margin are
  skipped; when the way to the next lane cell is blocked, the UAV flies a threat-free route
  (`gcs_planner.homing.safe_route`) to it and takes up its lane again there.
- `ReplanLawnmower` (`lawnmower-replan`): a `LaneLawnmower` that, when a UAV drops out of the
  search (`Agent.update_roster`), re-divides the work still to do among the survivors. To stay
  decentralised and consistent without any exchange beyond the roster, every survivor computes
  the same division from what all of them know: the plan (every strip's lane route) and each
  UAV's nominal progress along it (one lane cell per step once it reached its first lane).
  The lane cells still to fly, in west-to-east lane order, are cut into equal shares, one per
  survivor in strip order; each survivor sweeps its share as a boustrophedon, skipping lane
  cells its own map shows searched already.
- `RandomWalk`: a uniformly random admissible move each step (turn-limited by the filter).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gcs_planner.acoapf.agent import THREAT_SLACK, Agent, AgentConfig, Rule
from gcs_planner.acoapf.equations import deterministic_choice, point_segment_distance
from gcs_planner.homing import safe_route
from swarm_common.grid import Cell

__all__ = ["LaneLawnmower", "Lawnmower", "RandomWalk", "ReplanLawnmower", "lane_route",
           "lawnmower_route"]


def lawnmower_route(config: AgentConfig, strip: int, strips: int) -> list[Cell]:
    """Lane end points of strip `strip` of `strips`: lanes 2R apart, boustrophedon."""
    r = max(int(math.floor(config.sensor_radius / config.cell_size + 1e-9)), 0)
    x0 = int(round(strip * config.cols / strips))
    x1 = int(round((strip + 1) * config.cols / strips))  # exclusive
    lanes = list(range(x0 + min(r, (x1 - x0 - 1) // 2), x1, max(2 * r, 1)))
    low, high = min(r, config.rows - 1), max(config.rows - 1 - r, 0)
    route: list[Cell] = []
    for n, x in enumerate(lanes):
        ends = [(x, low), (x, high)]
        route.extend(ends if n % 2 == 0 else ends[::-1])
    return route


class Lawnmower(Agent):
    def __init__(self, config: AgentConfig, sysid: int, cell: Cell, heading_deg: float,
                 rng: np.random.Generator, *, strip: int, strips: int):
        super().__init__(config, sysid, cell, heading_deg, rng)
        self.route = lawnmower_route(config, strip, strips)
        self.leg = 0

    def _blocked_point(self, cell: Cell) -> bool:
        p = (cell[0] + 0.5, cell[1] + 0.5)
        for t in self.threats.values():
            c = (self.config.cells(t.x), self.config.cells(t.y))
            if math.dist(p, c) < self.config.cells(t.radius) + self._d0 - THREAT_SLACK:
                return True
        return False

    def _choose(self, step: int, dirs: list[int], moves: np.ndarray) -> tuple[Rule, int]:
        while self.leg < len(self.route) and (
                math.dist(self.cell, self.route[self.leg]) <= 1.0
                or self._blocked_point(self.route[self.leg])):
            self.leg += 1
        if self.leg >= len(self.route):  # strip done: sweep it again
            self.leg = 0
        gx, gy = self.route[self.leg]
        return Rule.HEURISTIC, deterministic_choice(
            np.array([gx - self.cell[0], gy - self.cell[1]], dtype=float), moves)


def _lanes(config: AgentConfig, strip: int, strips: int) -> tuple[list[int], int, int]:
    """(lane columns, lowest lane row, highest lane row) of one strip, as `lawnmower_route`."""
    r = max(int(math.floor(config.sensor_radius / config.cell_size + 1e-9)), 0)
    x0 = int(round(strip * config.cols / strips))
    x1 = int(round((strip + 1) * config.cols / strips))  # exclusive
    lanes = list(range(x0 + min(r, (x1 - x0 - 1) // 2), x1, max(2 * r, 1)))
    low, high = min(r, config.rows - 1), max(config.rows - 1 - r, 0)
    return lanes, low, high


def lane_route(config: AgentConfig, strip: int, strips: int) -> list[Cell]:
    """Every cell of every lane of strip `strip` of `strips`, in boustrophedon order."""
    lanes, low, high = _lanes(config, strip, strips)
    route: list[Cell] = []
    for n, x in enumerate(lanes):
        ys = range(low, high + 1) if n % 2 == 0 else range(high, low - 1, -1)
        route.extend((x, y) for y in ys)
    return route


def _sweep(segments: list[tuple[int, int, int]], start: Cell) -> list[Cell]:
    """A boustrophedon over lane segments (x, y_lo, y_hi), from the end nearest `start`."""
    if not segments:
        return []
    if abs(segments[-1][0] - start[0]) < abs(segments[0][0] - start[0]):
        segments = segments[::-1]
    route: list[Cell] = []
    y = start[1]
    for x, lo, hi in segments:
        ys = range(lo, hi + 1) if abs(lo - y) <= abs(hi - y) else range(hi, lo - 1, -1)
        route.extend((x, v) for v in ys)
        y = route[-1][1]
    return route


class LaneLawnmower(Agent):
    """Boustrophedon over every lane cell of its strip; back to the lane after a detour."""

    def __init__(self, config: AgentConfig, sysid: int, cell: Cell, heading_deg: float,
                 rng: np.random.Generator, *, strip: int, strips: int):
        super().__init__(config, sysid, cell, heading_deg, rng)
        self.strip, self.strips = strip, strips
        self._set_route(lane_route(config, strip, strips))
        self._detour: list[Cell] = []
        self._detour_key: tuple | None = None

    def _set_route(self, route: list[Cell]) -> None:
        self.route = route
        self.leg = 0
        self._index = {c: n for n, c in enumerate(route)}

    def _blocked_point(self, cell: Cell) -> bool:
        p = (cell[0] + 0.5, cell[1] + 0.5)
        for t in self.threats.values():
            c = (self.config.cells(t.x), self.config.cells(t.y))
            if math.dist(p, c) < self.config.cells(t.radius) + self._d0 - THREAT_SLACK:
                return True
        return False

    def _clear(self, a: Cell, b: Cell) -> bool:
        p, q = (a[0] + 0.5, a[1] + 0.5), (b[0] + 0.5, b[1] + 0.5)
        for t in self.threats.values():
            c = (self.config.cells(t.x), self.config.cells(t.y))
            if point_segment_distance(c, p, q) < self.config.cells(t.radius) + self._d0:
                return False
        return True

    def _skip(self, cell: Cell) -> bool:
        """Lane cells not worth flying to: inside a threat's margin."""
        return self._blocked_point(cell)

    def _goal(self) -> Cell | None:
        here = self._index.get(self.cell)
        if here is not None and here >= self.leg:  # on the lane (maybe further along)
            self.leg = here + 1
        while self.leg < len(self.route) and (self.route[self.leg] == self.cell
                                              or self._skip(self.route[self.leg])):
            self.leg += 1
        if self.leg >= len(self.route):
            return None
        return self.route[self.leg]

    def _choose(self, step: int, dirs: list[int], moves: np.ndarray) -> tuple[Rule, int]:
        goal = self._goal()
        if goal is None:  # strip done: sweep it again
            self.leg = 0
            goal = self._goal() or self.route[0]
        aim = goal
        if not self._clear(self.cell, goal):  # threat in the way: a threat-free detour
            key = (goal, len(self.threats))
            if key != self._detour_key:
                c = self.config
                self._detour = safe_route(self.cell, goal, self.threats.values(), cols=c.cols,
                                          rows=c.rows, cell_size=c.cell_size,
                                          margin=c.params.d_0)
                self._detour_key = key
            while self._detour and (self._detour[0] == self.cell
                                    or math.dist(self._detour[0], self.cell) < 1.0):
                self._detour.pop(0)
            if self._detour:
                aim = self._detour[0]
        return Rule.HEURISTIC, deterministic_choice(
            np.array([aim[0] - self.cell[0], aim[1] - self.cell[1]], dtype=float), moves)


class ReplanLawnmower(LaneLawnmower):
    """A `LaneLawnmower` that re-divides the work left among the survivors of a loss."""

    def __init__(self, config: AgentConfig, sysid: int, cell: Cell, heading_deg: float,
                 rng: np.random.Generator, *, strip: int, strips: int,
                 launches: dict[int, tuple[int, Cell]]):
        super().__init__(config, sysid, cell, heading_deg, rng, strip=strip, strips=strips)
        # the plan every survivor can model: per UAV (its route, step it began, where from)
        self.order = {s: k for k, s in enumerate(sorted(launches, key=lambda s: launches[s]))}
        self.plans: dict[int, tuple[list[Cell], int, Cell]] = {
            s: (lane_route(config, strip_s, strips), 0, launch)
            for s, (strip_s, launch) in launches.items()}
        self.roster: tuple[int, ...] = tuple(sorted(launches))
        self.replans = 0

    def _skip(self, cell: Cell) -> bool:
        return self._blocked_point(cell) or (self.replans > 0 and bool(self.searched.mask[cell]))

    def _nominal(self, sysid: int, step: int) -> tuple[list[Cell], Cell]:
        """(lane cells left, where it is) for UAV `sysid` at `step`, flying its plan at one
        lane cell per step once it reached the first."""
        route, begun, start = self.plans[sysid]
        if not route:
            return [], start
        reach = max(abs(route[0][0] - start[0]), abs(route[0][1] - start[1]))
        done = min(max(0, step - begun - reach), len(route))
        return route[done:], (route[done - 1] if done else start)

    def update_roster(self, step: int, alive: Sequence[int]) -> None:
        alive = tuple(sorted(alive))
        if not (set(alive) < set(self.roster)) or self.sysid not in alive:
            return
        self.roster = alive
        self.replans += 1
        left: dict[int, set[int]] = {}
        where: dict[int, Cell] = {}
        for s in sorted(self.plans):
            cells, where[s] = self._nominal(s, step)
            for x, y in cells:
                left.setdefault(x, set()).add(y)
        cells = [(x, y) for x in sorted(left) for y in sorted(left[x])]
        order = sorted(alive, key=lambda s: self.order[s])
        m = len(order)
        plans: dict[int, tuple[list[Cell], int, Cell]] = {}
        for k, s in enumerate(order):
            share = cells[round(k * len(cells) / m): round((k + 1) * len(cells) / m)]
            segments: list[tuple[int, int, int]] = []
            for x, y in share:
                if segments and segments[-1][0] == x and segments[-1][2] == y - 1:
                    segments[-1] = (x, segments[-1][1], y)
                else:
                    segments.append((x, y, y))
            plans[s] = (_sweep(segments, where[s]), step, where[s])
        self.plans = plans
        self._set_route(plans[self.sysid][0] or self.route)
        self._detour, self._detour_key = [], None


class RandomWalk(Agent):
    def _choose(self, step: int, dirs: list[int], moves: np.ndarray) -> tuple[Rule, int]:
        return Rule.HEURISTIC, int(self.rng.integers(len(dirs)))
