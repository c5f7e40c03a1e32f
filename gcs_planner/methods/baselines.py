"""Baselines for the benchmark, flown under the same constraints as ACOAPF.

Both keep an agent's maps (so targets are confirmed by the same rule and threats are
learned the same way) and the same admissible-move filter (grid, known threats, other
UAVs, turn limit); only the choice among admissible moves differs.

- `Lawnmower`: the area is cut into one vertical strip per UAV; each UAV sweeps its strip in
  lanes 2R apart (up one lane, across, down the next), detouring around threats once seen
  by the filter and skipping lane points inside them.
- `LaneLawnmower` (`lawnmower-lanes`): the same strips and lanes, but it flies every cell of
  every lane of its strip in boustrophedon order; lane cells inside a known threat's margin
  are dropped, and when a threat lies between the UAV and its next lane cell it flies the
  threat-free way there (`gcs_planner.methods.homing.safe_route`) and takes up its lane again. Only
  when that way is much longer than the crow flies (a wall of threats) does it fly the
  nearest lane cell left instead, along its lane, and come back for the rest later.
- `ReplanLawnmower` (`lawnmower-replan`): a `LaneLawnmower` that, when a UAV drops out of the
  search (`Agent.update_roster`), hands the lost UAV's lane cells still to fly to its nearest
  survivors (the western half to the nearest survivor west of it, the rest to the nearest
  east; all to one if it has neighbours on one side only). To stay decentralised and
  consistent without any message beyond the roster, every survivor computes the same
  division from what all of them know: the plan (every strip's lane route) and each UAV's
  nominal progress along it (one lane cell per step once it reached its first lane). A
  survivor flies its own cells first and the taken-over ones after (skipping those its map
  shows searched), so it never does worse than the lane-keeping lawnmower.
- `RandomWalk`: a uniformly random admissible move each step (turn-limited by the filter).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gcs_planner.methods.acoapf.agent import THREAT_SLACK, Agent, AgentConfig, Rule
from gcs_planner.methods.acoapf.equations import deterministic_choice, point_segment_distance
from gcs_planner.methods.homing import safe_route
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


def in_threat_margin(agent: Agent, cell: Cell) -> bool:
    """The cell's centre lies within d_0 of a threat the agent knows (its lane skips it)."""
    p = (cell[0] + 0.5, cell[1] + 0.5)
    for t in agent.threats.values():
        c = (agent.config.cells(t.x), agent.config.cells(t.y))
        if math.dist(p, c) < agent.config.cells(t.radius) + agent._d0 - THREAT_SLACK:
            return True
    return False


class Lawnmower(Agent):
    def __init__(self, config: AgentConfig, sysid: int, cell: Cell, heading_deg: float,
                 rng: np.random.Generator, *, strip: int, strips: int):
        super().__init__(config, sysid, cell, heading_deg, rng)
        self.route = lawnmower_route(config, strip, strips)
        self.leg = 0

    def _blocked_point(self, cell: Cell) -> bool:
        return in_threat_margin(self, cell)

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


class LaneLawnmower(Agent):
    """Every lane cell of its strip, lane by lane; back to a lane after each detour."""

    def __init__(self, config: AgentConfig, sysid: int, cell: Cell, heading_deg: float,
                 rng: np.random.Generator, *, strip: int, strips: int):
        super().__init__(config, sysid, cell, heading_deg, rng)
        self.strip, self.strips = strip, strips
        self.route = lane_route(config, strip, strips)
        self.todo: set[Cell] = set(self.route)  # lane cells still to fly
        self._next = 0  # first cell of `route` that may still be in `todo`
        self.extra: set[Cell] = set()  # taken over from lost UAVs: flown once todo is done
        self.lane_goal: Cell | None = None
        self._dir = 0  # along the goal's lane: +1 north, -1 south
        self._detour: list[Cell] = []
        self._detour_key: tuple | None = None

    def _blocked_point(self, cell: Cell) -> bool:
        return in_threat_margin(self, cell)

    def _clear(self, a: Cell, b: Cell) -> bool:
        p, q = (a[0] + 0.5, a[1] + 0.5), (b[0] + 0.5, b[1] + 0.5)
        for t in self.threats.values():
            c = (self.config.cells(t.x), self.config.cells(t.y))
            if point_segment_distance(c, p, q) < self.config.cells(t.radius) + self._d0:
                return False
        return True

    def _route(self, goal: Cell) -> list[Cell]:
        c = self.config
        return safe_route(self.cell, goal, self.threats.values(), cols=c.cols, rows=c.rows,
                          cell_size=c.cell_size, margin=c.params.d_0)

    def _cost(self, goal: Cell) -> float:
        """Length of the threat-free way to `goal`, in cells."""
        if self._clear(self.cell, goal):
            return math.dist(self.cell, goal)
        points = [self.cell] + self._route(goal)
        return sum(math.dist(a, b) for a, b in zip(points, points[1:], strict=False))

    def _tidy(self, cells: set[Cell]) -> None:
        """Drop what is flown (within a cell of the UAV) or cannot be flown (in a margin)."""
        ci, cj = self.cell
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                cells.discard((ci + di, cj + dj))
        if self.threats:
            for c in [c for c in cells if self._blocked_point(c)]:
                cells.discard(c)

    def _pick(self, cells: set[Cell]) -> Cell:
        """The lane cell to head for next: the nearest by threat-free way (of the few nearest
        as the crow flies), then along its lane towards the nearer end of what is left."""
        ci, cj = self.cell
        near = sorted(cells, key=lambda c: ((c[0] - ci) ** 2 + (c[1] - cj) ** 2, c))[:8]
        best, best_cost = near[0], math.inf
        for c in near:
            if math.dist(self.cell, c) >= best_cost:
                break
            cost = self._cost(c)
            if cost < best_cost - 1e-9:
                best, best_cost = c, cost
        x, y = best
        up = down = 0
        while (x, y + up + 1) in cells:
            up += 1
        while (x, y - down - 1) in cells:
            down += 1
        self._dir = 0 if up == down == 0 else (1 if (up and (not down or up <= down)) else -1)
        return best

    def _next_goal(self) -> Cell:
        cells = self.todo if self.todo else self.extra
        if self.lane_goal is not None and self.lane_goal in cells:
            return self.lane_goal
        if self.lane_goal is not None and self._dir:
            ahead = (self.lane_goal[0], self.lane_goal[1] + self._dir)
            if ahead in cells:
                return ahead
        if not cells:  # everything flown: sweep the strip again
            self.todo = set(self.route)
            self._tidy(self.todo)
            self._next = 0
            cells = self.todo or {self.route[0]}
        if cells is self.todo:
            # the next lane cell in boustrophedon order, unless a threat makes the way there
            # much longer than the crow flies (a wall): then the nearest one left instead
            while self._next < len(self.route) and self.route[self._next] not in self.todo:
                self._next += 1
            if self._next < len(self.route):
                nxt = self.route[self._next]
                if self._clear(self.cell, nxt) or (
                        self._cost(nxt) <= 1.5 * math.dist(self.cell, nxt) + 6.0):
                    after = self.route[self._next + 1] if self._next + 1 < len(self.route) \
                        else nxt
                    self._dir = (after[1] > nxt[1]) - (after[1] < nxt[1]) \
                        if after[0] == nxt[0] else 0
                    return nxt
        return self._pick(cells)

    def _choose(self, step: int, dirs: list[int], moves: np.ndarray) -> tuple[Rule, int]:
        self._tidy(self.todo)
        self._tidy(self.extra)
        self.lane_goal = goal = self._next_goal()
        aim = goal
        if not self._clear(self.cell, goal):  # threat in the way: a threat-free detour
            key = (goal, len(self.threats))
            if key != self._detour_key:
                self._detour = self._route(goal)
                self._detour_key = key
            while self._detour and math.dist(self._detour[0], self.cell) < 1.0:
                self._detour.pop(0)
            if self._detour:
                aim = self._detour[0]
        return Rule.HEURISTIC, deterministic_choice(
            np.array([aim[0] - self.cell[0], aim[1] - self.cell[1]], dtype=float), moves)


class ReplanLawnmower(LaneLawnmower):
    """A `LaneLawnmower` that takes over lane cells of lost neighbours once its own are flown."""

    def __init__(self, config: AgentConfig, sysid: int, cell: Cell, heading_deg: float,
                 rng: np.random.Generator, *, strip: int, strips: int,
                 launches: dict[int, tuple[int, Cell]]):
        super().__init__(config, sysid, cell, heading_deg, rng, strip=strip, strips=strips)
        self.launches = dict(launches)  # every UAV's (strip, launch cell): the shared plan
        self.roster: tuple[int, ...] = tuple(sorted(launches))
        self.orphans: dict[int, set[Cell]] = {s: set() for s in launches}  # by who took them
        self.replans = 0

    def _left_of(self, sysid: int, step: int) -> set[Cell]:
        """Lane cells UAV `sysid` has nominally not flown by `step`: its own route at one lane
        cell per step once it reached the first, and everything it took over."""
        strip, launch = self.launches[sysid]
        route = lane_route(self.config, strip, self.strips)
        left = set(self.orphans[sysid])
        if route:
            reach = max(abs(route[0][0] - launch[0]), abs(route[0][1] - launch[1]))
            left |= set(route[min(max(0, step - reach), len(route)):])
        return left

    def update_roster(self, step: int, alive: Sequence[int]) -> None:
        alive = tuple(sorted(alive))
        if not (set(alive) < set(self.roster)) or self.sysid not in alive:
            return
        lost = sorted(set(self.roster) - set(alive), key=lambda s: self.launches[s][0])
        self.roster = alive
        self.replans += 1
        order = sorted(alive, key=lambda s: self.launches[s][0])
        for s in lost:
            left = sorted(self._left_of(s, step))
            self.orphans[s] = set()
            k = self.launches[s][0]
            west = [v for v in order if self.launches[v][0] < k]
            east = [v for v in order if self.launches[v][0] > k]
            if west and east:  # the western half to the west neighbour, the rest east
                half = len(left) // 2
                parts = ((west[-1], left[:half]), (east[0], left[half:]))
            else:
                parts = (((west or east)[-1 if west else 0], left),)
            for v, cells in parts:
                self.orphans[v] |= set(cells)
        mine = {c for c in self.orphans[self.sysid] if not self.searched.mask[c]}
        self.extra = mine - self.todo


class RandomWalk(Agent):
    def _choose(self, step: int, dirs: list[int], moves: np.ndarray) -> tuple[Rule, int]:
        return Rule.HEURISTIC, int(self.rng.integers(len(dirs)))
