"""`SweepAgent`: one UAV's agent for the "sweep" method, joining its three parts.

The agent keeps the ACOAPF ant's maps and constraints (it subclasses `Agent`) and reads
them as the value of a look at each cell (`_values`: coverage and target, weighted by the
UAV's strip) and as the cells inside known threats' margins (`_blocked_map`). Per decision
(`_choose`) it steers for the zig-zag's next waypoint (`passes.ZigZag`), else takes the
first move of the best look-ahead path (`lookahead`), else follows the frontier route to
the nearest valuable cell (`frontier.Frontier`); the package docstring says how it works.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gcs_planner.methods.acoapf.agent import THREAT_SLACK, Agent, AgentConfig, Rule
from gcs_planner.methods.acoapf.equations import deterministic_choice
from gcs_planner.methods.sweep import lookahead
from gcs_planner.methods.sweep.frontier import Frontier, downhill, line_clear
from gcs_planner.methods.sweep.passes import (
    ZigZag,
    diagonal_swath,
    first_strips,
    lane_groups,
    split_strips,
    strip_axis,
    strip_lanes,
)
from swarm_common.grid import Cell
from swarm_common.mission import Sweep

__all__ = ["SweepAgent"]


class SweepAgent(Agent):
    """One UAV's agent for the "sweep" method (see the package docstring)."""

    def __init__(self, config: AgentConfig, sysid: int, cell: Cell, heading_deg: float,
                 rng: np.random.Generator, *, launches: dict[int, Cell], params: Sweep):
        super().__init__(config, sysid, cell, heading_deg, rng)
        self.sweep = params
        self._paths = lookahead.paths_for(params.horizon, config.params.theta_max,
                                          config.sensor_radius, config.cell_size,
                                          params.discount)
        self._axis = strip_axis(launches, config.cols, config.rows)
        lines = config.cols if self._axis == 0 else config.rows
        self._order, self._strips = first_strips(launches, self._axis, lines)
        n = len(self._order)
        self._own_strip = self._strips[sysid]  # its group's lanes hold only on it
        shifts = lane_groups(n, lines / n, diagonal_swath(config.sensor_radius,
                                                          config.cell_size),
                             params.lane_group)
        self._lane_shift = shifts[self._order.index(sysid)]
        self._region_w: np.ndarray | None = None
        self._helping = False
        self._helping_w = np.ones((config.cols, config.rows), dtype=np.float32)
        self._l_prior = math.log(params.target_density / (1.0 - params.target_density))
        self._blocked: np.ndarray | None = None
        self._blocked_for = -1
        self._frontier = Frontier()
        c = config
        self._zigzag = ZigZag(
            axis=self._axis, length=c.rows if self._axis == 0 else c.cols,
            end_margin=max(int(math.floor(c.cells(c.sensor_radius) + 1e-9)) - 1, 0),
            lane_reach=params.lane_reach, passes=params.guided_passes)

    # ------------------------------------------------------------------ the area
    def update_roster(self, step: int, alive: Sequence[int]) -> None:
        gone = [s for s in self._order if s in self._strips and s not in set(alive)]
        if not gone or self.sysid not in alive:
            return
        unsearched = (~self.searched.mask).sum(axis=1 - self._axis)
        before = self._strips[self.sysid]
        for s in gone:
            self._strips = split_strips(self._strips, self._order, s, unsearched)
        self._region_w = None
        if self._strips[self.sysid] != before:  # a new strip: sweep it from where we are
            self._zigzag.guide = []

    def strip(self) -> tuple[int, int]:
        """This UAV's strip, [lo, hi) columns (or rows, when the UAVs launch in a column)."""
        return self._strips[self.sysid]

    def _strip_slice(self) -> tuple[slice, slice]:
        lo, hi = self._strips[self.sysid]
        return (slice(lo, hi), slice(None)) if self._axis == 0 else (slice(None), slice(lo, hi))

    def _strip_done(self) -> bool:
        """No cell of this UAV's strip is left unsearched outside the threats' margins."""
        sl = self._strip_slice()
        return not bool(np.any(~self.searched.mask[sl] & ~self._blocked_map()[sl]))

    def _region(self) -> np.ndarray:
        """Weight of looks per cell: 1 in the UAV's own strip, `outside_weight` elsewhere;
        1 everywhere once its strip is done, so it helps where ground is left."""
        if self._region_w is None:
            w = np.full((self.config.cols, self.config.rows), self.sweep.outside_weight,
                        dtype=np.float32)
            w[self._strip_slice()] = 1.0
            self._region_w = w
        return self._helping_w if self._helping else self._region_w

    def _blocked_map(self) -> np.ndarray:
        """Cells whose centre lies inside a known threat's margin (radius + d_0)."""
        if self._blocked is None or self._blocked_for != len(self.threats):
            c = self.config
            ii, jj = np.indices((c.cols, c.rows))
            blocked = np.zeros((c.cols, c.rows), dtype=bool)
            for t in self.threats.values():
                lim = c.cells(t.radius) + self._d0 - THREAT_SLACK
                blocked |= np.hypot(ii + 0.5 - c.cells(t.x), jj + 0.5 - c.cells(t.y)) < lim
            self._blocked, self._blocked_for = blocked, len(self.threats)
        return self._blocked

    # ------------------------------------------------------------------ values
    def _values(self, i, j, step: int) -> tuple[np.ndarray, np.ndarray]:
        """(coverage value, target value) of a look at cells (i, j), region-weighted."""
        w = self._region()[i, j]
        cover = np.where(self.searched.mask[i, j], 0.0, 1.0) * w
        z = self._l_prior + self.tpm.evidence(i, j, step)
        p = 1.0 / (1.0 + np.exp(-np.clip(z, -60.0, 60.0)))
        target = np.where(self.tpm.confirmed[i, j], 0.0, self.sweep.target_weight * p) * w
        return cover, target

    def _window(self, step: int):
        """The value windows and blocked window around the UAV (off-grid: no value, blocked)."""
        c = self.config
        half = self._paths.half
        side = 2 * half + 1
        ci, cj = self.cell
        i0, i1 = max(ci - half, 0), min(ci + half + 1, c.cols)
        j0, j1 = max(cj - half, 0), min(cj + half + 1, c.rows)
        cover = np.zeros((side, side), dtype=np.float32)
        target = np.zeros((side, side), dtype=np.float32)
        blocked = np.ones((side, side), dtype=bool)
        ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
        cv, tv = self._values(ii, jj, step)
        si, sj = slice(i0 - ci + half, i1 - ci + half), slice(j0 - cj + half, j1 - cj + half)
        cover[si, sj] = cv
        target[si, sj] = tv
        blocked[si, sj] = self._blocked_map()[i0:i1, j0:j1]
        return cover.ravel(), target.ravel(), blocked.ravel()

    # ------------------------------------------------------------------ the zig-zag
    def _lanes(self) -> tuple[int, int]:
        """The two lanes (columns, or rows) the zig-zag bounces between in this strip."""
        lines = self.config.cols if self._axis == 0 else self.config.rows
        return strip_lanes(self._strips[self.sysid], self._own_strip, self.sweep.lane_margin,
                           self._lane_shift, lines)

    # ------------------------------------------------------------------ deciding
    def _choose(self, step: int, dirs: list[int], moves: np.ndarray) -> tuple[Rule, int]:
        guide = self._zigzag.waypoint(self.cell, self._blocked_map(), self._lanes())
        self._helping = guide is None and self._strip_done()
        cover, target, blocked = self._window(step)  # once a step: steering and look-ahead
        safe = self._open_moves(dirs, blocked)
        if guide is not None:  # a zig-zag pass: towards its next waypoint
            if not self.threats or line_clear(self.cell, guide, self._blocked_map()):
                k = deterministic_choice(
                    np.array([guide[0] - self.cell[0], guide[1] - self.cell[1]], float),
                    moves[safe])
                return Rule.HEURISTIC, safe[k]
            # a known threat in the way: around it
            route = self._frontier.route_from(guide, self.cell, self._blocked_map(),
                                              len(self.threats))
            if np.isfinite(route[self.cell]):
                pick = downhill(route, self.cell, [dirs[n] for n in safe])
                if pick is not None:
                    return Rule.HEURISTIC, safe[pick]
            self._zigzag.guide.pop(0)  # a waypoint cut off by threats is left out
        best = lookahead.best_first_moves(self._paths, dirs, cover, target, blocked, safe)
        top = float(best.max())
        threshold = self.sweep.goal_gain * (2.0 if self._frontier.goal is not None else 1.0)
        if top >= threshold:
            self._frontier.goal = None
            return Rule.HEURISTIC, lookahead.pick_best(best, self.rng)
        pick = self._frontier.towards(self.cell, [dirs[n] for n in safe],
                                      lambda i, j: self._values(i, j, step),
                                      self._blocked_map(), len(self.threats), self.rng)
        if pick is None:
            return Rule.HEURISTIC, lookahead.pick_best(best, self.rng)
        return Rule.ESCAPE, safe[pick]

    def _open_moves(self, dirs: list[int], blocked: np.ndarray) -> list[int]:
        """The admissible moves (indices into dirs) that keep a turn-limited way out
        (`lookahead.open_moves`); `blocked` is the window `_window` gives."""
        return lookahead.open_moves(self._paths, dirs, blocked)
