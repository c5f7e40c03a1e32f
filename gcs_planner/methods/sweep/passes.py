"""The pass planner: the strips, their lanes and groups, and the zig-zag of the first pass.

- `strip_axis` and `first_strips`: the area cut into one strip per UAV, along the axis on
  which the launch points are spread, in launch order, computed by every agent alike;
  `split_strips` re-divides them when a UAV drops out of the roster.
- `diagonal_swath` and `lane_groups`: how wide a band a diagonal leg sweeps, and how far
  each strip's lanes move towards its group's first strip so that the strips' slack is
  gathered into one gap between groups.
- `strip_lanes`: the two lanes a strip's zig-zag bounces between.
- `ZigZag`: one UAV's passes along its strip, as waypoints on the lanes, and the next one to
  steer for.

Pure numpy and plain Python; no randomness.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from swarm_common.grid import Cell, footprint_offsets

__all__ = ["ZigZag", "diagonal_swath", "first_strips", "lane_groups", "split_strips",
           "strip_axis", "strip_lanes"]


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


def strip_axis(launches: dict[int, Cell], cols: int, rows: int) -> int:
    """The axis the strips are cut across: 0 (strips of columns) when the launch points are
    spread more along i, 1 (strips of rows) when more along j; on a tie, across the grid's
    longer side."""
    spread_i = np.ptp([c[0] for c in launches.values()])
    spread_j = np.ptp([c[1] for c in launches.values()])
    if spread_i == spread_j:
        return 0 if cols >= rows else 1
    return 0 if spread_i > spread_j else 1


def first_strips(launches: dict[int, Cell], axis: int,
                 lines: int) -> tuple[list[int], dict[int, tuple[int, int]]]:
    """(the UAVs in launch order along `axis`, sysid -> its strip [lo, hi) of the `lines`
    lines), one strip per UAV, as wide as can be in whole lines."""
    order = sorted(launches, key=lambda s: (launches[s][axis], s))
    n = len(order)
    strips = {s: (int(round(k * lines / n)), int(round((k + 1) * lines / n)))
              for k, s in enumerate(order)}
    return order, strips


def strip_lanes(strip: tuple[int, int], own_strip: tuple[int, int], margin: int,
                lane_shift: int, lines: int) -> tuple[int, int]:
    """The two lanes (columns, or rows) the zig-zag bounces between in `strip`: `margin`
    lines inside its edges (its middle, if that leaves none between), moved `lane_shift`
    lines towards the group's first strip (within the grid's `lines`) only while the strip
    is still the UAV's `own_strip`."""
    lo, hi = strip
    a, b = lo + margin, hi - 1 - margin
    if a >= b:
        a = b = (lo + hi - 1) // 2
    if strip == own_strip:
        last = lines - 1
        a = min(max(a - lane_shift, 0), last)
        b = min(max(b - lane_shift, 0), last)
    return a, b


@dataclass(kw_only=True, eq=False)
class ZigZag:
    """One UAV's zig-zag passes along its strip: waypoints on the strip's two lanes, up or
    down the strip, and the next one to steer for.

    Args:
        axis: the strips' axis (`strip_axis`): the lanes are lines of i when 0, of j when 1.
        length: cells along the strip.
        end_margin: cells between the strip's ends and its first and last waypoints.
        lane_reach: a waypoint counts as reached this many cells from its lane.
        passes: zig-zag passes to plan before the UAV is left to the look-ahead.
    """

    axis: int
    length: int
    end_margin: int
    lane_reach: int
    passes: int
    # the state of the passes
    guide: list[Cell] = field(default_factory=list, init=False)  # waypoints left, next first
    done: int = field(default=0, init=False)  # passes planned so far
    _up: bool = field(default=True, init=False)
    _dir: int = field(default=1, init=False)  # +1 up the strip, -1 down
    _turns: list[tuple[int, int]] = field(default_factory=list, init=False)  # (lane, row)

    def plan(self, cell: Cell, lanes: tuple[int, int]) -> None:
        """Waypoints of the next pass along the strip: diagonal legs between the two lanes,
        up or down the strip, every other pass with the lanes swapped so that its legs
        cross the last pass's and fill the gaps it left at the strip's edges."""
        axis = self.axis
        length = self.length
        m = self.end_margin  # ends of the strip
        a, b = lanes
        here = cell[axis ^ 1]
        if not self.guide and self.done == 0:
            # first pass: away from the nearer end of the strip
            self._up = here < length / 2
        ends = (min(m, length - 1), max(length - 1 - m, 0))
        step = 1 if self._up else -1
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
                lane = (a, b)[(k + self.done) % 2]
                pts.append((lane, pos) if axis == 0 else (pos, lane))
                break
            lane = (a, b)[(k + self.done) % 2]
            pts.append((lane, pos) if axis == 0 else (pos, lane))
            k += step
        if self.done % 2 == 1 and self._turns:
            # where the last pass turned, on the other lane: its legs cross the last pass's
            # and its turns fall on the gaps the last pass left at the strip's edges
            turns = [((b if lane == a else a), row) for lane, row in reversed(self._turns)
                     if (row - here) * step > 0]
            pts = [(lane, row) if axis == 0 else (row, lane) for lane, row in turns] + pts[-1:]
        self._turns = []
        self.guide = pts
        self._dir = step
        self.done += 1
        self._up = not self._up

    def waypoint(self, cell: Cell, blocked: np.ndarray, lanes: tuple[int, int]) -> Cell | None:
        """The waypoint to steer for from `cell`, after dropping those reached, passed or
        `blocked` (a new pass planned between `lanes` when none is left); None once the
        passes are done."""
        for _ in range(3):
            ax, along = self.axis, self.axis ^ 1
            while self.guide and (
                    math.dist(cell, self.guide[0]) <= 1.5 or blocked[self.guide[0]]
                    # on its lane level with it or past it, or far past it
                    or (abs(cell[ax] - self.guide[0][ax]) <= self.lane_reach
                        and (cell[along] - self.guide[0][along]) * self._dir
                        >= -1)
                    or (cell[along] - self.guide[0][along]) * self._dir > 3):
                wp = self.guide.pop(0)
                self._turns.append((wp[ax], cell[along]))
            if self.guide:
                return self.guide[0]
            if self.done >= self.passes:
                return None
            self.plan(cell, lanes)
        return None
