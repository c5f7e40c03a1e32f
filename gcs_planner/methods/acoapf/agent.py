"""One ACOAPF ant: a UAV's own maps and its decision rule. Pure numpy, no I/O.

How it works, per decision step k (the caller keeps this order; `gcs_planner.offline.headless` and
the live runtime both do):

1. `observe(obs)` for the UAV's own scan at step k, then for each neighbour's scan (when the
   mission shares observations): Eq. 6 on the footprint's cells, the cells marked searched,
   newly seen threats remembered, confirmations collected.
2. `decide(k, neighbours)`: Eq. 10-11 lowers the pheromone around the UAV and each neighbour
   within communication range, Eq. 12 raises every cell every `global_interval` steps; the
   candidate cells are the neighbours of the current cell within theta_max of the heading,
   minus any whose path comes within d_0 of a known threat or within d_min of a neighbour's
   position or claimed path. Then:
   - deterministic rule (Eq. 13) when the potential force at the UAV (attraction to the
     strongest unconfirmed target-like cell within d_T, Eq. 7, plus repulsion from known
     threats, Eq. 8) exceeds the threshold: the candidate at the smallest angle to it;
   - otherwise, in Case 2, the N_T rule: after N_T steps in which the UAV's own scans added
     no searched cell, head for the nearest cell not known to be searched;
   - otherwise the heuristic rule (Eq. 14): argmax of tau^alpha eta^beta, eta the coverage
     gain of the candidate's footprint (Case 1: tau^alpha alone); ties broken by the agent's
     own seeded generator.
   If no candidate is admissible the turn limit is widened 45 degrees at a time; if none at
   all, the UAV holds its cell.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from gcs_planner.methods.acoapf.equations import (
    DIRECTIONS,
    candidate_directions,
    deterministic_choice,
    global_increment,
    heuristic_scores,
    local_decrement,
    point_segment_distance,
    repulsion,
    segment_distance,
)
from gcs_planner.methods.acoapf.maps import PheromoneMap, SearchedMap, TargetMap
from swarm_common.grid import Cell, footprint_offsets
from swarm_common.mission import Acoapf, Mission

__all__ = ["Agent", "AgentConfig", "Decision", "KnownThreat", "Neighbour", "Observation", "Rule",
           "footprint_of", "heading_index"]


class Rule(enum.IntEnum):
    """Which rule made a decision (values match the dialect's SEARCH_RULE).

    LOST and END are never decisions: they mark journal entries of the live planner.
    """

    HEURISTIC = 0
    DETERMINISTIC = 1
    ESCAPE = 2
    HOLD = 3
    LOST = 4
    END = 5


@dataclass(frozen=True, kw_only=True)
class KnownThreat:
    """A threat as the planner learned it from a sensor report (mission-frame metres)."""

    ident: int
    x: float
    y: float
    radius: float


@dataclass(frozen=True, kw_only=True)
class Observation:
    """One scan as reported: where, how far it looked, which cells detected, threats seen."""

    sysid: int
    cell: Cell
    radius: float
    detections: frozenset[Cell] = frozenset()
    threats: tuple[KnownThreat, ...] = ()
    # (i, j, detected) over the footprint clipped to the grid, filled by `footprint_of` once so
    # that ten agents hearing one scan do not each recompute it
    arrays: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(
        default=None, compare=False, repr=False)


def footprint_of(obs: Observation, cols: int, rows: int, cell_size: float) -> Observation:
    """`obs` with its footprint arrays filled in (cells on the grid, and which detected)."""
    if obs.arrays is not None:
        return obs
    oi, oj = footprint_offsets(obs.radius, cell_size)
    i, j = oi + obs.cell[0], oj + obs.cell[1]
    keep = (i >= 0) & (i < cols) & (j >= 0) & (j < rows)
    i, j = i[keep], j[keep]
    if obs.detections:
        hits = np.array([a * rows + b for a, b in obs.detections], dtype=np.int64)
        det = np.isin(i * rows + j, hits)
    else:
        det = np.zeros(i.size, dtype=bool)
    object.__setattr__(obs, "arrays", (i, j, det))
    return obs


@dataclass(frozen=True)
class Neighbour:
    """Another UAV within communication range: its cell and, if it decided already, its claim."""

    sysid: int
    cell: Cell
    claim: Cell | None = None


@dataclass(frozen=True)
class Decision:
    cell: Cell
    rule: Rule


@dataclass(frozen=True, kw_only=True)
class AgentConfig:
    """What an agent needs from the mission, distances converted to cells."""

    cols: int
    rows: int
    cell_size: float
    sensor_radius: float  # metres
    p_detect: float
    p_false: float
    params: Acoapf
    case: int

    @classmethod
    def from_mission(cls, mission: Mission) -> AgentConfig:
        return cls(cols=mission.grid.cols, rows=mission.grid.rows,
                   cell_size=mission.grid.cell_size, sensor_radius=mission.sensor.radius,
                   p_detect=mission.sensor.p_detect, p_false=mission.sensor.p_false,
                   params=mission.acoapf, case=mission.case)

    def cells(self, metres: float) -> float:
        return metres / self.cell_size


def heading_index(degrees: float) -> int:
    """Nearest of the eight move directions (0 = north, clockwise) to a compass heading."""
    return int(round((degrees % 360.0) / 45.0)) % 8


_MOVES = np.array(DIRECTIONS, dtype=float)
# Threat positions arrive as 1e-7 degree integers (about a centimetre off). A path that runs
# exactly along a threat's margin must not be decided by that rounding, so margins are
# compared with this slack (in cells): the same mission at another scale decides the same.
THREAT_SLACK = 1e-3


class Agent:
    """One UAV's ant. `observe` what was sensed, then `decide` the next cell."""

    def __init__(self, config: AgentConfig, sysid: int, cell: Cell, heading_deg: float,
                 rng: np.random.Generator):
        self.config = config
        self.sysid = sysid
        self.cell: Cell = (int(cell[0]), int(cell[1]))
        self.heading = heading_index(heading_deg)
        self.rng = rng
        a = config.params
        shape = (config.cols, config.rows)
        self.tpm = TargetMap(shape, prior=a.prior, tau=a.tau, p_detect=config.p_detect,
                             p_false=config.p_false, confirm_threshold=a.confirm_threshold)
        self.pheromone = PheromoneMap(shape, initial=a.pheromone_initial, lo=a.pheromone_min,
                                      hi=a.pheromone_max)
        self.searched = SearchedMap(shape)
        self.threats: dict[int, KnownThreat] = {}
        self.confirmed: list[tuple[int, Cell]] = []  # (step, cell), in order
        self._new_confirmed: list[Cell] = []
        self._own_gain = 0
        self.stall = 0
        self.goal: Cell | None = None
        # footprints in cells, as offset arrays
        r_cells = config.cells(config.sensor_radius)
        self._fp_i, self._fp_j = footprint_offsets(config.sensor_radius, config.cell_size)
        self._fp_size = self._fp_i.size
        d = np.hypot(self._fp_i, self._fp_j)
        self._fp_decrement = local_decrement(d, r_cells, a.local_decrement)
        self._att_i, self._att_j = footprint_offsets(a.d_t, config.cell_size)
        keep = (self._att_i != 0) | (self._att_j != 0)
        self._att_i, self._att_j = self._att_i[keep], self._att_j[keep]
        self._att_d = np.hypot(self._att_i, self._att_j)
        self._d0 = config.cells(a.d_0)
        self._dm = config.cells(a.d_m)
        self._dmin = config.cells(a.d_min)

    # ------------------------------------------------------------------ observing
    def _clip(self, ci: int, cj: int, oi: np.ndarray, oj: np.ndarray):
        i, j = oi + ci, oj + cj
        keep = (i >= 0) & (i < self.config.cols) & (j >= 0) & (j < self.config.rows)
        return i[keep], j[keep]

    def observe(self, step: int, obs: Observation) -> None:
        """Take in one scan (this UAV's own, or a neighbour's) made at `step`."""
        c = self.config
        i, j, det = footprint_of(obs, c.cols, c.rows, c.cell_size).arrays
        for k in self.tpm.apply(step, i, j, det):
            cell = (int(i[k]), int(j[k]))
            self._new_confirmed.append(cell)
            self.confirmed.append((step, cell))
        gained = self.searched.mark(i, j)
        if obs.sysid == self.sysid:
            self.cell = (int(obs.cell[0]), int(obs.cell[1]))
            self._own_gain += gained
        for t in obs.threats:
            self.threats.setdefault(t.ident, t)

    def update_roster(self, step: int, alive: Sequence[int]) -> None:
        """The system ids still in the search at `step` (sorted), told before every decision.

        The paper's ant ignores it; methods that divide the area among the UAVs re-divide
        when someone drops out.
        """

    def take_confirmed(self) -> list[Cell]:
        """Cells confirmed since the last call (own or shared observations)."""
        out, self._new_confirmed = self._new_confirmed, []
        return out

    # ------------------------------------------------------------------ forces
    def force(self, step: int) -> tuple[np.ndarray, float]:
        """Potential force at the UAV (Eq. 7 + Eq. 8) as a vector in cells, and its size."""
        a = self.config.params
        ci, cj = self.cell
        f = np.zeros(2)
        i, j = self._att_i + ci, self._att_j + cj
        keep = (i >= 0) & (i < self.config.cols) & (j >= 0) & (j < self.config.rows)
        i, j, dist = i[keep], j[keep], self._att_d[keep]
        if i.size and a.k_a > 0:
            p = self.tpm.probability(i, j, step)
            attract = np.where(self.tpm.confirmed[i, j], 0.0,
                               np.maximum(p - a.prior, 0.0) / (1.0 - a.prior))
            best = float(attract.max())
            if best > 0:
                # strongest cell; among equals the nearest, then the first in footprint order
                cand = np.flatnonzero(attract >= best - 1e-12)
                k = cand[np.argmin(dist[cand])]
                f += a.k_a * best * np.array([i[k] - ci, j[k] - cj], dtype=float) / dist[k]
        if self.threats and a.k_r > 0:
            cx, cy = ci + 0.5, cj + 0.5
            for t in self.threats.values():
                tx, ty = self.config.cells(t.x), self.config.cells(t.y)
                dx, dy = cx - tx, cy - ty
                dc = math.hypot(dx, dy)
                mag = float(repulsion(dc - self.config.cells(t.radius), a.k_r, self._d0,
                                      self._dm))
                if mag > 0 and dc > 0:
                    f += mag * np.array([dx / dc, dy / dc])
        return f, float(np.hypot(*f))

    # ------------------------------------------------------------------ constraints
    def _blocked_by_threat(self, p, q) -> bool:
        for t in self.threats.values():
            c = (self.config.cells(t.x), self.config.cells(t.y))
            limit = self.config.cells(t.radius) + self._d0
            if point_segment_distance(c, p, q) < limit - THREAT_SLACK:
                dp, dq = math.dist(p, c), math.dist(q, c)
                if not (dp < limit and dq > dp):  # only moving away is allowed inside
                    return True
        return False

    def _blocked_by_neighbour(self, p, q, others) -> bool:
        for pj, qj in others:
            if segment_distance(p, q, pj, qj) < self._dmin - 1e-9:
                if not (math.dist(p, pj) < self._dmin and math.dist(q, qj) > math.dist(p, pj)):
                    return True
        return False

    def _admissible(self, directions: list[int], others) -> list[int]:
        ci, cj = self.cell
        p = (ci + 0.5, cj + 0.5)
        out = []
        for d in directions:
            di, dj = DIRECTIONS[d]
            qi, qj = ci + di, cj + dj
            if not (0 <= qi < self.config.cols and 0 <= qj < self.config.rows):
                continue
            q = (qi + 0.5, qj + 0.5)
            if self._blocked_by_threat(p, q) or self._blocked_by_neighbour(p, q, others):
                continue
            out.append(d)
        return out

    # ------------------------------------------------------------------ pheromone
    def _local_update(self, positions: Sequence[Cell]) -> None:
        """Eq. 10-11 for the ants at `positions` (this UAV and its neighbours)."""
        cols, rows = self.config.cols, self.config.rows
        idx, amount = [], []
        for ci, cj in positions:
            i, j = self._fp_i + ci, self._fp_j + cj
            keep = (i >= 0) & (i < cols) & (j >= 0) & (j < rows)
            idx.append(i[keep] * rows + j[keep])
            amount.append(self._fp_decrement[keep])
        flat = np.concatenate(idx)
        weights = np.concatenate(amount)
        if len(positions) > 1:
            flat, inverse = np.unique(flat, return_inverse=True)
            weights = np.bincount(inverse, weights=weights)
        self.pheromone.subtract(flat // rows, flat % rows, weights)

    # ------------------------------------------------------------------ deciding
    def _coverage_gain(self, dirs: list[int]) -> np.ndarray:
        ci, cj = self.cell
        gains = np.empty(len(dirs))
        for n, d in enumerate(dirs):
            di, dj = DIRECTIONS[d]
            i, j = self._clip(ci + di, cj + dj, self._fp_i, self._fp_j)
            gains[n] = np.count_nonzero(~self.searched.mask[i, j]) / self._fp_size
        return gains

    def _target_gain(self, dirs: list[int], step: int) -> np.ndarray:
        ci, cj = self.cell
        prior = self.config.params.prior
        gains = np.empty(len(dirs))
        for n, d in enumerate(dirs):
            di, dj = DIRECTIONS[d]
            i, j = self._clip(ci + di, cj + dj, self._fp_i, self._fp_j)
            p = self.tpm.probability(i, j, step)
            p = np.where(self.tpm.confirmed[i, j], 0.0, np.maximum(p - prior, 0.0))
            gains[n] = p.sum() / ((1.0 - prior) * self._fp_size)
        return gains

    def _nearest_unsearched(self) -> Cell | None:
        """The nearest cell not known to be searched and not inside a known threat's margin."""
        ci, cj = self.cell
        cols, rows = self.config.cols, self.config.rows
        reach = 4
        while True:
            i0, i1 = max(ci - reach, 0), min(ci + reach + 1, cols)
            j0, j1 = max(cj - reach, 0), min(cj + reach + 1, rows)
            ii, jj = np.nonzero(~self.searched.mask[i0:i1, j0:j1])
            ii, jj = ii + i0, jj + j0
            if ii.size and self.threats:
                ok = np.ones(ii.size, dtype=bool)
                for t in self.threats.values():
                    lim = self.config.cells(t.radius) + self._d0
                    ok &= np.hypot(ii + 0.5 - self.config.cells(t.x),
                                   jj + 0.5 - self.config.cells(t.y)) >= lim - THREAT_SLACK
                ii, jj = ii[ok], jj[ok]
            if ii.size:
                d2 = (ii - ci) ** 2 + (jj - cj) ** 2
                # only trust the window out to the distance it fully covers
                best = int(np.argmin(d2))
                if d2[best] <= reach * reach or (i0 == 0 and j0 == 0 and i1 == cols
                                                 and j1 == rows):
                    m = d2 == d2[best]
                    cand = np.flatnonzero(m)
                    k = cand[0] if cand.size == 1 else cand[self.rng.integers(cand.size)]
                    return (int(ii[k]), int(jj[k]))
            if i0 == 0 and j0 == 0 and i1 == cols and j1 == rows:
                return None
            reach *= 2

    def _pick_max(self, scores: np.ndarray) -> int:
        best = scores.max()
        ties = np.flatnonzero(scores >= best * (1.0 - 1e-9))
        if ties.size == 1:
            return int(ties[0])
        return int(ties[self.rng.integers(ties.size)])

    def decide(self, step: int, neighbours: Sequence[Neighbour] = ()) -> Decision:
        """The next cell after this step's observations. Updates heading and position."""
        dirs = self._prepare(step, neighbours)
        if not dirs:
            return Decision(self.cell, Rule.HOLD)
        rule, pick = self._choose(step, dirs, _MOVES[dirs])
        d = dirs[pick]
        self.heading = d
        self.cell = (self.cell[0] + DIRECTIONS[d][0], self.cell[1] + DIRECTIONS[d][1])
        return Decision(self.cell, rule)

    def _prepare(self, step: int, neighbours: Sequence[Neighbour]) -> list[int]:
        """Map upkeep before a decision, then the admissible directions (maybe widened)."""
        a = self.config.params
        # pheromone: Eq. 10-11 around every ant in range, Eq. 12 every global_interval steps
        self._local_update([self.cell] + [n.cell for n in neighbours])
        if step > 0 and step % a.global_interval == 0:
            self.pheromone.add_everywhere(global_increment(a.uncertainty, a.global_increment))
        # N_T bookkeeping: did this UAV's own scan add searched cells?
        self.stall = 0 if self._own_gain > 0 else self.stall + 1
        self._own_gain = 0
        if self.stall == 0:
            self.goal = None
        others = []
        for n in neighbours:
            pj = (n.cell[0] + 0.5, n.cell[1] + 0.5)
            qj = pj if n.claim is None else (n.claim[0] + 0.5, n.claim[1] + 0.5)
            others.append((pj, qj))
        widen = a.theta_max
        while True:
            dirs = self._admissible(candidate_directions(self.heading, widen), others)
            if dirs or widen >= 180.0:
                return dirs
            widen = min(45.0 * (math.floor(widen / 45.0 + 1e-9) + 1), 180.0)

    def _choose(self, step: int, dirs: list[int], moves: np.ndarray) -> tuple[Rule, int]:
        """ACOAPF's rule selection over the admissible moves: (rule, index into dirs)."""
        a = self.config.params
        force, size = self.force(step)
        if size > a.force_threshold:
            return Rule.DETERMINISTIC, deterministic_choice(force, moves)
        if self.config.case == 2 and self.stall >= a.n_t and self._escape_goal() is not None:
            ci, cj = self.cell
            gi, gj = self.goal
            return Rule.ESCAPE, deterministic_choice(np.array([gi - ci, gj - cj], float), moves)
        ci, cj = self.cell
        tau = self.pheromone.values(np.array([ci + DIRECTIONS[d][0] for d in dirs]),
                                    np.array([cj + DIRECTIONS[d][1] for d in dirs]))
        eta = None
        if self.config.case == 2:
            eta = (1.0 - a.omega) * self._coverage_gain(dirs)
            if a.omega > 0:
                eta = eta + a.omega * self._target_gain(dirs, step)
            eta = eta + a.eta_floor
        scores = heuristic_scores(tau, eta, a.alpha, a.beta, use_eta=eta is not None)
        return Rule.HEURISTIC, self._pick_max(scores)

    def _escape_goal(self) -> Cell | None:
        if self.goal is None or self.searched.mask[self.goal]:
            self.goal = self._nearest_unsearched()
        return self.goal

    # ------------------------------------------------------------------ reporting
    def known_coverage(self) -> float:
        return self.searched.fraction()

    def nbytes(self) -> int:
        """Memory held by this agent's maps."""
        arrays = [self.tpm.logodds, self.tpm.confirmed, self.pheromone.stored,
                  self.searched.mask]
        if self.tpm.stamp is not None:
            arrays.append(self.tpm.stamp)
        return int(sum(x.nbytes for x in arrays))
