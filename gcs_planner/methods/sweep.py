"""The default search method, "sweep": the ACOAPF ant, made to out-search a survey.

Every UAV still decides on its own, every step, from its own maps (the same target
probability map, searched map and known threats as the paper's ant, fed by its own scans and
those its neighbours within communication range share) which neighbouring cell to fly to
next, over the same MAVLink loop. What changes is how it chooses. Measured on the paper's
map, the paper's one-step rules leave half of each move's new footprint edge on ground
already searched, a third of the moves add no cell at all, and confirmations depend on luck
(a target seen at the footprint's edge is seen once or twice and never confirmed).

How it works, per decision (after the scans of the step are in, as for the paper's ant):

1. **Value of a look at each cell.** A cell never searched is worth 1 (Eq. 2's coverage);
   every cell is also worth `target_weight` x the probability that it holds a target not yet
   confirmed, from the agent's own map (Eq. 6, in log-odds) read under a sparse prior
   (`target_density`, 1 in 100 cells) rather than the map's 0.5: one false alarm (net +1
   detection) is worth little, net +2 is worth more than new ground, net +4 almost three new
   cells. So the UAV goes back to a suspicious cell and keeps it in view until the evidence
   decides it: confirmed at the map's threshold (net +5, p >= 0.9999, as for the paper's
   ant) or dismissed (net <= 0, the value falls back to that of searched ground): a
   sequential test that stops as soon as the cell is decided, at the cost of the looks it
   needs. Whatever the strategy, an empty cell reaches net +5 with odds at most
   (P_F / P_D)^5 (a likelihood-ratio martingale), so revisits cannot inflate false targets.
2. **The area divided.** The area is cut into one strip per UAV (along the axis on which the
   launch points are spread, in launch order, as a survey would), computed by every agent
   alike from the mission's UAV list. Looks at cells outside the UAV's own strip are worth
   `outside_weight` of the value, so neighbours do not sweep the same ground. When a UAV
   drops out of the roster its strip is split between its nearest surviving strip
   neighbours, at the point that gives each half its unsearched cells (re-division).
   **Groups.** The first pass zig-zags between the strip's edges (see `_plan_pass`): a
   diagonal leg sweeps a band one diagonal swath wide (`diagonal_swath`, 9 cells a row for
   R = 3 cells), and side by side, in phase, the zig-zags of strips one slack wider than
   that (10 cells on the paper's map) leave a thin diagonal hole between every two strips,
   which a later pass can fill only a cell or two a step. So the strips are taken in
   groups (`lane_group`, automatically about half a swath of slack per group: 5 strips
   on the paper's map) whose lanes close up to one swath apart, towards the group's first
   strip; the slack of a group's strips is then one gap between groups (5 cells on the
   paper's map), which a later pass fills several cells a step. A strip changed by a
   re-division is swept between its own edges.
3. **Look-ahead.** Every turn-limited path of `horizon` moves is scored by the value of the
   cells its footprints see, discounted by `discount` per step (a cell's coverage counts at
   its first look along the path, its target value at every look); a path is scored only
   up to its first cell off the grid or inside a known threat's margin. The first move of
   the best path is taken, among the moves the paper's constraints admit (grid, threats'
   margins d_0, d_min from other UAVs' positions and claims, turn limit widened only when
   nothing else is left). With 45-degree turns and diagonal moves worth as much time as
   straight ones, the best paths are diagonal zig-zags that sweep a band wider than the
   footprint.
4. **Frontier.** When no path within the horizon finds `goal_gain` of value, the UAV heads
   for the nearest valuable cell outside a threat (its own strip first, then any), along the
   shortest 8-connected route clear of known threats, until a path finds value again.
5. **A way out.** The zig-zag and the frontier route steer, they do not look ahead: they
   take only moves after which some turn-limited path stays on the grid and clear of known
   threats for three moves (`_open_moves`), so they never lead the UAV into a corner it
   could leave only by turning beyond the limit. The look-ahead's first move is one of
   those too: a path is scored only up to its first cell off the grid, so a move into a
   corner can win on the value of its first look alone.

All of it is pure numpy; ties are broken by the agent's own seeded generator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from gcs_planner.methods.acoapf.agent import THREAT_SLACK, Agent, AgentConfig, Rule
from gcs_planner.methods.acoapf.equations import (
    DIRECTIONS,
    candidate_directions,
    deterministic_choice,
)
from swarm_common.grid import Cell, footprint_offsets
from swarm_common.mission import Sweep

__all__ = ["SweepAgent", "diagonal_swath", "lane_groups", "split_strips"]

_MAX_PATHS = 800  # per first move; the horizon is shortened for wide turn limits


@dataclass(frozen=True)
class _Paths:
    """Every turn-limited path of `h` moves, by first move, over a square window."""

    h: int
    half: int  # window half-width in cells
    first: np.ndarray  # (P,) first move of each path
    at: np.ndarray  # (P, h) window index of the cell after each move
    first_look: np.ndarray  # (h, P, S*S): discount^t where move t first sees the cell
    look: np.ndarray  # (h, P, S*S): discount^t where move t sees the cell


@lru_cache(maxsize=16)
def _paths(h: int, theta_max: float, fp_radius: float, cell_size: float,
           discount: float) -> _Paths:
    fi, fj = footprint_offsets(fp_radius, cell_size)
    r = int(np.abs(fi).max()) if fi.size else 0
    half = h + r
    side = 2 * half + 1
    seqs: list[list[int]] = [[d] for d in range(8)]
    for _ in range(h - 1):
        seqs = [s + [n] for s in seqs for n in candidate_directions(s[-1], theta_max)]
    n = len(seqs)
    first = np.array([s[0] for s in seqs], dtype=np.int64)
    at = np.empty((n, h), dtype=np.int64)
    first_look = np.zeros((h, n, side * side), dtype=np.float32)
    look = np.zeros((h, n, side * side), dtype=np.float32)
    for p, s in enumerate(seqs):
        i = j = 0
        seen = np.zeros(side * side, dtype=bool)
        for t, d in enumerate(s):
            i, j = i + DIRECTIONS[d][0], j + DIRECTIONS[d][1]
            at[p, t] = (i + half) * side + (j + half)
            idx = (fi + i + half) * side + (fj + j + half)
            w = discount ** t
            look[t, p, idx] = w
            new = idx[~seen[idx]]
            first_look[t, p, new] = w
            seen[idx] = True
    return _Paths(h=h, half=half, first=first, at=at, first_look=first_look, look=look)


@lru_cache(maxsize=16)
def diagonal_swath(fp_radius: float, cell_size: float) -> int:
    """Cells of one row (or column) that the footprint covers along a diagonal path: the
    width of the band a zig-zag leg sweeps (9 cells for R = 3 cells, against 7 straight)."""
    fi, fj = footprint_offsets(fp_radius, cell_size)
    r = int(np.abs(fi).max()) if fi.size else 0
    covered = {int(t + a) for t in range(-r, r + 1)
               for a, b in zip(fi, fj, strict=True) if t + b == 0}
    return max(len(covered), 1)


def lane_groups(n: int, strip_width: float, swath: int, group: int) -> list[int]:
    """Per strip in launch order: how many lines its zig-zag's lanes move towards its
    group's first strip (towards lower lines).

    Side by side, zig-zags in phase leave `strip_width - swath` lines of every row unseen
    between each strip and the next (one line a row on the paper's map): thin diagonal
    holes that a later pass fills at a line a step. Within a group of `group` strips the
    lanes close up to one swath apart, so the group's slack is one gap between groups,
    `group` x slack lines wide, that a later pass fills that many lines a step. `group` 0
    picks the
    groups whose gap is about half a swath: ceil(swath / (2 slack)) strips when the
    slack is positive and under half a swath, otherwise no groups (a strip wider than that
    is not covered by one pass anyway)."""
    slack = strip_width - swath
    if group == 0:
        group = math.ceil(swath / (2.0 * slack)) if 0 < slack < swath / 2.0 else 1
    if group <= 1 or slack <= 0:
        return [0] * n
    return [math.floor(slack * (k % group) + 0.5) for k in range(n)]


def split_strips(strips: dict[int, tuple[int, int]], order: Sequence[int], gone: int,
                 unsearched_per_line: np.ndarray) -> dict[int, tuple[int, int]]:
    """`strips` (sysid -> [lo, hi) lines) without `gone`: its lines go to its nearest strip
    neighbours in `order`, split where each side gets half of the unsearched cells."""
    out = dict(strips)
    lo, hi = out.pop(gone)
    alive = [s for s in order if s in out]
    pos = order.index(gone)
    left = next((s for s in reversed(order[:pos]) if s in out), None)
    right = next((s for s in order[pos + 1:] if s in out), None)
    if not alive:
        return out
    if left is None or right is None:
        heir = left if right is None else right
        a, b = out[heir]
        out[heir] = (min(a, lo), max(b, hi))
        return out
    counts = np.asarray(unsearched_per_line[lo:hi], dtype=float)
    total = counts.sum()
    if total <= 0:
        mid = (lo + hi) // 2
    else:
        mid = lo + int(np.searchsorted(np.cumsum(counts), total / 2.0))
        mid = min(max(mid, lo), hi)
    # strips are adjacent: the left one ends at lo, the right one starts at hi
    out[left] = (out[left][0], mid)
    out[right] = (mid, out[right][1])
    return out


class SweepAgent(Agent):
    """One UAV's agent for the "sweep" method (see the module docstring)."""

    def __init__(self, config: AgentConfig, sysid: int, cell: Cell, heading_deg: float,
                 rng: np.random.Generator, *, launches: dict[int, Cell], params: Sweep):
        super().__init__(config, sysid, cell, heading_deg, rng)
        self.sweep = params
        k = len(candidate_directions(0, config.params.theta_max))
        h = params.horizon
        while h > 1 and k ** (h - 1) > _MAX_PATHS:
            h -= 1
        self._paths = _paths(h, config.params.theta_max, config.sensor_radius,
                             config.cell_size, params.discount)
        spread_i = np.ptp([c[0] for c in launches.values()])
        spread_j = np.ptp([c[1] for c in launches.values()])
        if spread_i == spread_j:
            self._axis = 0 if config.cols >= config.rows else 1
        else:
            self._axis = 0 if spread_i > spread_j else 1
        lines = config.cols if self._axis == 0 else config.rows
        self._order = sorted(launches, key=lambda s: (launches[s][self._axis], s))
        n = len(self._order)
        self._strips = {s: (int(round(k * lines / n)), int(round((k + 1) * lines / n)))
                        for k, s in enumerate(self._order)}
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
        self._route_goal: Cell | None = None
        self._route: np.ndarray | None = None
        self._route_key: tuple | None = None
        self._unreachable: set[Cell] = set()
        self._guide: list[Cell] = []
        self._pass = 0
        self._pass_up = True
        self._guide_dir = 1
        self._turns: list[tuple[int, int]] = []  # (lane, row) where this pass turned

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
            self._guide = []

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

    # ------------------------------------------------------------------ the guide
    def _lanes(self) -> tuple[int, int]:
        """The two lanes (columns, or rows) the zig-zag bounces between in this strip."""
        lo, hi = self._strips[self.sysid]
        m = self.sweep.lane_margin
        a, b = lo + m, hi - 1 - m
        if a >= b:
            a = b = (lo + hi - 1) // 2
        if self._strips[self.sysid] == self._own_strip:
            last = (self.config.cols if self._axis == 0 else self.config.rows) - 1
            a = min(max(a - self._lane_shift, 0), last)
            b = min(max(b - self._lane_shift, 0), last)
        return a, b

    def _plan_pass(self) -> None:
        """Waypoints of the next pass along the strip: diagonal legs between the two lanes,
        up or down the strip, every other pass with the lanes swapped so that its legs
        cross the last pass's and fill the gaps it left at the strip's edges."""
        c = self.config
        axis = self._axis
        length = c.rows if axis == 0 else c.cols
        m = max(int(math.floor(c.cells(c.sensor_radius) + 1e-9)) - 1, 0)  # ends of the strip
        a, b = self._lanes()
        here = self.cell[axis ^ 1]
        if not self._guide and self._pass == 0:
            # first pass: away from the nearer end of the strip
            self._pass_up = here < length / 2
        ends = (min(m, length - 1), max(length - 1 - m, 0))
        step = 1 if self._pass_up else -1
        span = max(b - a, 1)
        # waypoints on a fixed lattice of rows (every `span` from the strip's first), on
        # lane a or b by the row's parity, swapped on odd passes
        first = ends[0]
        k = (here - first) // span + (1 if step > 0 else 0)
        if step < 0 and (here - first) % span == 0:
            k -= 1
        pts: list[Cell] = []
        while True:
            pos = first + k * span
            if (pos - ends[1]) * step > 0 or (pos - ends[0]) * step < 0:
                pos = ends[1] if step > 0 else ends[0]
                lane = (a, b)[(k + self._pass) % 2]
                pts.append((lane, pos) if axis == 0 else (pos, lane))
                break
            lane = (a, b)[(k + self._pass) % 2]
            pts.append((lane, pos) if axis == 0 else (pos, lane))
            k += step
        if self._pass % 2 == 1 and self._turns:
            # where the last pass turned, on the other lane: its legs cross the last pass's
            # and its turns fall on the gaps the last pass left at the strip's edges
            turns = [((b if lane == a else a), row) for lane, row in reversed(self._turns)
                     if (row - here) * step > 0]
            pts = [(lane, row) if axis == 0 else (row, lane) for lane, row in turns] + pts[-1:]
        self._turns = []
        self._guide = pts
        self._guide_dir = step
        self._pass += 1
        self._pass_up = not self._pass_up

    def _guide_point(self) -> Cell | None:
        blocked = self._blocked_map()
        for _ in range(3):
            ax, along = self._axis, self._axis ^ 1
            while self._guide and (
                    math.dist(self.cell, self._guide[0]) <= 1.5 or blocked[self._guide[0]]
                    # on its lane level with it or past it, or far past it
                    or (abs(self.cell[ax] - self._guide[0][ax]) <= self.sweep.lane_reach
                        and (self.cell[along] - self._guide[0][along]) * self._guide_dir
                        >= -1)
                    or (self.cell[along] - self._guide[0][along]) * self._guide_dir > 3):
                wp = self._guide.pop(0)
                self._turns.append((wp[ax], self.cell[along]))
            if self._guide:
                return self._guide[0]
            if self._pass >= self.sweep.guided_passes:
                return None
            self._plan_pass()
        return None

    # ------------------------------------------------------------------ deciding
    def _choose(self, step: int, dirs: list[int], moves: np.ndarray) -> tuple[Rule, int]:
        guide = self._guide_point()
        self._helping = guide is None and self._strip_done()
        cover, target, blocked = self._window(step)  # once a step: steering and look-ahead
        safe = self._open_moves(dirs, blocked)
        if guide is not None:  # a zig-zag pass: towards its next waypoint
            if self._line_clear(self.cell, guide):
                k = deterministic_choice(
                    np.array([guide[0] - self.cell[0], guide[1] - self.cell[1]], float),
                    moves[safe])
                return Rule.HEURISTIC, safe[k]
            route = self._route_from(guide)  # a known threat in the way: around it
            if np.isfinite(route[self.cell]):
                pick = self._downhill(route, [dirs[n] for n in safe])
                if pick is not None:
                    return Rule.HEURISTIC, safe[pick]
            self._guide.pop(0)  # a waypoint cut off by threats is left out
        paths = self._paths
        sel = np.flatnonzero(np.isin(paths.first, dirs))
        ok = np.cumprod(~blocked[paths.at[sel]], axis=1).astype(bool)  # (P, h)
        first = paths.first[sel]
        gain = np.zeros(sel.size)
        for t in range(paths.h):
            g = paths.first_look[t][sel] @ cover + paths.look[t][sel] @ target
            gain += np.where(ok[:, t], g, 0.0)
        best = self._best_by_first(gain, first, dirs)
        best[[n for n in range(len(dirs)) if n not in safe]] = -np.inf  # no corners
        top = float(best.max())
        threshold = self.sweep.goal_gain * (2.0 if self._route_goal is not None else 1.0)
        if top >= threshold:
            self._route_goal = None
            return Rule.HEURISTIC, self._pick_best(best)
        pick = self._towards_goal(step, [dirs[n] for n in safe])
        if pick is None:
            return Rule.HEURISTIC, self._pick_best(best)
        return Rule.ESCAPE, safe[pick]

    def _open_moves(self, dirs: list[int], blocked: np.ndarray) -> list[int]:
        """The admissible moves (indices into dirs) after which some turn-limited path stays
        clear of known threats and on the grid for three moves (all of them, if none
        does): a move into a corner is one the UAV can only leave by turning beyond the
        limit."""
        paths = self._paths
        sel = np.flatnonzero(np.isin(paths.first, dirs))
        run = np.cumprod(~blocked[paths.at[sel]], axis=1).sum(axis=1)
        need = min(3, paths.h)
        first = paths.first[sel]
        safe = [n for n, d in enumerate(dirs) if np.any(run[first == d] >= need)]
        return safe or list(range(len(dirs)))

    @staticmethod
    def _best_by_first(gain: np.ndarray, first: np.ndarray, dirs: list[int]) -> np.ndarray:
        """The best path's score for each admissible first move (-inf: none)."""
        best = np.full(len(dirs), -np.inf)
        for n, d in enumerate(dirs):
            mine = gain[first == d]
            if mine.size:
                best[n] = float(mine.max())
        return best

    def _pick_best(self, scores: np.ndarray) -> int:
        top = float(scores.max())
        ties = np.flatnonzero(scores >= top - 1e-9 * max(1.0, abs(top)))
        return int(ties[0]) if ties.size == 1 else int(ties[self.rng.integers(ties.size)])

    def _pick_goal(self, step: int) -> Cell | None:
        c = self.config
        ii, jj = np.indices((c.cols, c.rows))
        cover, target = self._values(ii, jj, step)
        value = cover + target
        value[self._blocked_map()] = 0.0
        for cell in self._unreachable:
            value[cell] = 0.0
        top = float(value.max())
        if top <= 0.0:
            return None
        floor = min(0.5, 0.5 * top)
        ci, cj = self.cell
        cand_i, cand_j = np.nonzero(value >= floor)
        d = np.maximum(np.abs(cand_i - ci), np.abs(cand_j - cj))
        near = np.flatnonzero(d == d.min())
        k = near[0] if near.size == 1 else near[self.rng.integers(near.size)]
        return (int(cand_i[k]), int(cand_j[k]))

    def _towards_goal(self, step: int, dirs: list[int]) -> int | None:
        goal = self._route_goal
        if goal is not None:
            cover, target = self._values(np.array([goal[0]]), np.array([goal[1]]), step)
            if goal == self.cell or float(cover[0] + target[0]) < 0.25:
                goal = None
        for _ in range(3):
            if goal is None:
                goal = self._pick_goal(step)
                if goal is None:
                    self._route_goal = None
                    return None
            route = self._route_from(goal)
            if np.isfinite(route[self.cell]):
                break
            self._unreachable.add(goal)
            goal = None
        else:
            self._route_goal = None
            return None
        self._route_goal = goal
        return self._downhill(route, dirs)

    def _downhill(self, route: np.ndarray, dirs: list[int]) -> int | None:
        """The admissible move (index into dirs) that most shortens the route; among equals
        the least turn (dirs list straight ahead first)."""
        ci, cj = self.cell
        c = self.config
        best, pick = math.inf, None
        for n, d in enumerate(dirs):
            qi, qj = ci + DIRECTIONS[d][0], cj + DIRECTIONS[d][1]
            if 0 <= qi < c.cols and 0 <= qj < c.rows and route[qi, qj] < best:
                best, pick = float(route[qi, qj]), n
        return pick

    def _line_clear(self, a: Cell, b: Cell) -> bool:
        """No cell inside a known threat's margin on the straight line between two cells."""
        if not self.threats:
            return True
        n = int(2 * max(abs(b[0] - a[0]), abs(b[1] - a[1]))) + 1
        t = np.linspace(0.0, 1.0, n + 1)
        i = np.floor(a[0] + 0.5 + t * (b[0] - a[0])).astype(np.int64)
        j = np.floor(a[1] + 0.5 + t * (b[1] - a[1])).astype(np.int64)
        return not bool(self._blocked_map()[i, j].any())

    def _route_from(self, goal: Cell) -> np.ndarray:
        """8-connected step counts to `goal` over cells clear of known threats (inf: none),
        grown from the goal until it reaches this UAV."""
        key = (goal, len(self.threats))
        if self._route is not None and self._route_key == key and \
                np.isfinite(self._route[self.cell]):
            return self._route
        free = ~self._blocked_map()
        free[goal] = True
        free[self.cell] = True
        dist = np.full(free.shape, np.inf, dtype=np.float32)
        front = np.zeros(free.shape, dtype=bool)
        front[goal] = True
        seen = front.copy()
        dist[goal] = 0.0
        k = 0
        while front.any() and not seen[self.cell]:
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
