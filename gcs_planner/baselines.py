"""Baselines for the benchmark, flown under the same constraints as ACOAPF.

Both keep an agent's maps (so targets are confirmed by the same rule and threats are
learned the same way) and the same admissible-move filter (grid, known threats, other
UAVs, turn limit); only the choice among admissible moves differs.

- `Lawnmower`: the area is cut into one vertical strip per UAV; each UAV sweeps its strip in
  lanes 2R apart (up one lane, across, down the next), detouring around threats once seen
  by the filter and skipping lane points inside them.
- `RandomWalk`: a uniformly random admissible move each step (turn-limited by the filter).
"""

from __future__ import annotations

import math

import numpy as np

from gcs_planner.acoapf.agent import THREAT_SLACK, Agent, AgentConfig, Rule
from gcs_planner.acoapf.equations import deterministic_choice
from swarm_common.grid import Cell

__all__ = ["Lawnmower", "RandomWalk", "lawnmower_route"]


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


class RandomWalk(Agent):
    def _choose(self, step: int, dirs: list[int], moves: np.ndarray) -> tuple[Rule, int]:
        return Rule.HEURISTIC, int(self.rng.integers(len(dirs)))
