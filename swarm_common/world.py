"""The world model: ground truth, the seeded search sensor, threat discovery, incursions.

Shared by the simulator (its vehicles' sensors) and the planner's headless run (which flies
its agents against the same world without MAVLink); the live planner never reads it. Pure:
no I/O, no clock; randomness comes in as a numpy Generator. It imports only
`swarm_common`.

Sensor model (the paper's, Section 2.1): a scan taken at cell s looks at every cell whose
centre lies within R of s's centre (`swarm_common.grid.footprint_offsets`); each such cell
reports a detection with probability P_D if it holds a target and P_F if not, independently.
Draws are made in the footprint's canonical order from the scanning vehicle's own random
stream (`sensor_rng`), so a vehicle's detections do not depend on how its scans interleave
with other vehicles' scans.

Threats are discs. A scan sees a threat as soon as any part of its disc is within R of the
scan point (so a UAV sees a threat before it can enter it); a position inside a disc is an
incursion.

Pop-up targets and threats (the mission's `events`) join the truth at their step: a scan
made at step k (a vehicle counts its scans as its steps) sees those of step <= k; the
incursion check sees a pop-up threat once any vehicle has scanned at its step
(`reached`). Pop-up threats are numbered after the truth's own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarm_common.grid import Cell, GridFrame, footprint_offsets
from swarm_common.mission import Event, Sensor, Threat, Truth

__all__ = ["ScanResult", "World", "f32", "sensor_rng", "threat_report"]


def sensor_rng(seed: int, sysid: int) -> np.random.Generator:
    """The sensor's random stream for one vehicle of a seeded run."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), 0x5E05, int(sysid)]))


@dataclass(frozen=True)
class ScanResult:
    """What one scan saw: the footprint cells, which of them detected, the threats in view."""

    cell: Cell
    radius: float
    cells_i: np.ndarray
    cells_j: np.ndarray
    detected: np.ndarray  # bool, one per footprint cell
    threats: tuple[int, ...]  # indices into the world's threats

    @property
    def detections(self) -> list[Cell]:
        return [(int(i), int(j)) for i, j in
                zip(self.cells_i[self.detected], self.cells_j[self.detected], strict=True)]


class World:
    """Ground truth on the mission grid, and the sensor that observes it."""

    def __init__(self, grid: GridFrame, sensor: Sensor, truth: Truth,
                 events: Sequence[Event] = ()):
        self.grid = grid
        self.sensor = sensor
        self.truth = truth
        self.has_target = np.zeros(grid.shape, dtype=bool)
        for t in truth.targets:
            cell = grid.cell_of_xy(t.x, t.y)
            if cell is not None:
                self.has_target[cell] = True
        # pop-ups: target cells and threats, each with the step it appears at
        self._popup_targets = [(grid.cell_of_xy(e.x, e.y), e.step) for e in events
                               if e.kind == "target"]
        popups = [(Threat(x=e.x, y=e.y, radius=e.radius), e.step) for e in events
                  if e.kind == "threat"]
        self._all_threats = tuple(truth.threats) + tuple(t for t, _ in popups)
        self._threat_since = np.array([0] * len(truth.threats) + [k for _, k in popups],
                                      dtype=np.int64)
        self.step = 0  # the furthest step any vehicle has scanned at (`reached`)
        self._threat_xyr = np.array([(t.x, t.y, t.radius) for t in self._all_threats],
                                    dtype=float).reshape(-1, 3)
        self._threat_list = tuple((float(t.x), float(t.y), float(t.radius))
                                  for t in self._all_threats)
        # which threats could hold a point of each cell (their bounding squares), so that
        # the per-tick incursion check looks at one short list instead of every disc
        self._threats_by_cell: dict[Cell, tuple[int, ...]] = {}
        c = grid.cell_size
        for k, (tx, ty, r) in enumerate(self._threat_list):
            for i in range(max(0, math.floor((tx - r) / c)),
                           min(grid.cols - 1, math.floor((tx + r) / c)) + 1):
                for j in range(max(0, math.floor((ty - r) / c)),
                               min(grid.rows - 1, math.floor((ty + r) / c)) + 1):
                    self._threats_by_cell[(i, j)] = self._threats_by_cell.get((i, j), ()) + (k,)
        self._off_i, self._off_j = footprint_offsets(sensor.radius, grid.cell_size)

    @property
    def threats(self):
        """Every threat disc, pop-ups included (after the truth's own)."""
        return self._all_threats

    def reached(self, step: int) -> None:
        """Some vehicle scans at `step`: pop-up threats of that step are there from now on."""
        self.step = max(self.step, step)

    def _exists(self, k: int, step: int | None) -> bool:
        return self._threat_since[k] <= (self.step if step is None else step)

    def scan(self, cell: Cell, rng: np.random.Generator, step: int | None = None) -> ScanResult:
        """One scan centred on `cell`'s centre, made at `step` (None: the world's step)."""
        i = self._off_i + cell[0]
        j = self._off_j + cell[1]
        inside = (i >= 0) & (i < self.grid.cols) & (j >= 0) & (j < self.grid.rows)
        # Draw for the whole disc, off-grid cells included, so the stream's use per scan is
        # fixed and cells off the grid never shift the draws of cells on it.
        u = rng.random(self._off_i.size)
        i, j, u = i[inside], j[inside], u[inside]
        target = self.has_target[i, j]
        if self._popup_targets:
            now = self.step if step is None else step
            for c, since in self._popup_targets:
                if since <= now:
                    target = target | ((i == c[0]) & (j == c[1]))
        p = np.where(target, self.sensor.p_detect, self.sensor.p_false)
        x, y = self.grid.center_xy(cell)
        return ScanResult(cell=cell, radius=self.sensor.radius, cells_i=i, cells_j=j,
                          detected=u < p, threats=self.threats_in_view(x, y, step))

    def threats_in_view(self, x: float, y: float, step: int | None = None) -> tuple[int, ...]:
        """Threats with any part of their disc within R of mission-frame point (x, y)."""
        if not len(self._threat_xyr):
            return ()
        d = np.hypot(self._threat_xyr[:, 0] - x, self._threat_xyr[:, 1] - y)
        seen = d - self._threat_xyr[:, 2] <= self.sensor.radius + 1e-9
        seen &= self._threat_since <= (self.step if step is None else step)
        return tuple(int(k) for k in np.flatnonzero(seen))

    def threats_at(self, x: float, y: float) -> tuple[int, ...]:
        """Every threat whose disc holds (x, y), in index order. Plain Python over the
        threats near the point's cell: the simulator calls this every tick of every vehicle."""
        c = self.grid.cell_size
        i, j = math.floor(x / c), math.floor(y / c)
        if 0 <= i < self.grid.cols and 0 <= j < self.grid.rows:
            near = self._threats_by_cell.get((i, j), ())
        else:
            near = range(len(self._threat_list))   # off the grid: look at every disc
        out = ()
        for k in near:
            tx, ty, r = self._threat_list[k]
            if (tx - x) * (tx - x) + (ty - y) * (ty - y) < r * r and self._exists(k, None):
                out += (k,)
        return out

    def threat_at(self, x: float, y: float, step: int | None = None) -> int | None:
        """The first threat whose disc holds (x, y) (at `step`; None: the world's), or None."""
        for k, (tx, ty, r) in enumerate(self._threat_xyr):
            if math.hypot(tx - x, ty - y) < r and self._exists(k, step):
                return k
        return None


def f32(value: float) -> float:
    """A float as it survives a MAVLink float field."""
    return float(np.float32(value))


def threat_report(grid: GridFrame, threat) -> tuple[int, int, float]:
    """(lat degE7, lon degE7, radius) of a threat as the sensor reports it over MAVLink."""
    ll = grid.latlon_of_xy(threat.x, threat.y)
    return int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7)), f32(threat.radius)
