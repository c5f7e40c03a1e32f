"""The pieces every browser-view frame is built of, whichever source fills it (`state`).

Masks go out as base64 of their packed bits, maps as base64 bytes 0..255 between a low and a
high value; a heading is taken from a trail's last move; confirmed cells are scored against
the truth where it is known; the coverage mask and curve grow scan by scan, as `summary`
counts them. Pure: no socket, clock or thread.
"""

from __future__ import annotations

import base64
import math

import numpy as np

from gcs_planner.methods.acoapf.agent import Rule
from swarm_common.grid import footprint_offsets
from swarm_common.limits import printable
from swarm_common.mission import Truth

__all__ = ["RULE_NAMES", "TRAIL", "Coverage", "heading_of", "mission_info", "packed_bits",
           "scaled_bytes", "scored", "target_cells"]

RULE_NAMES = {int(Rule.HEURISTIC): "heuristic", int(Rule.DETERMINISTIC): "deterministic",
              int(Rule.ESCAPE): "escape", int(Rule.HOLD): "hold"}
TRAIL = 80  # trail points per vehicle


def packed_bits(mask: np.ndarray) -> str:
    """A boolean mask as base64 of its packed bits (a frame's `searched`)."""
    return base64.b64encode(np.packbits(mask.ravel())).decode()


def scaled_bytes(values: np.ndarray, lo: float, hi: float) -> str:
    """A map as base64 bytes 0..255, `lo` to `hi` (a frame's `maps`)."""
    scaled = np.clip((values - lo) / (hi - lo if hi > lo else 1.0), 0.0, 1.0) * 255.0
    return base64.b64encode(np.rint(scaled).astype(np.uint8).ravel()).decode()


def heading_of(trail) -> float | None:
    """Direction of the last move along a trail, degrees clockwise from north."""
    n = len(trail)
    if n < 2:
        return None
    x1, y1 = trail[-1]
    for k in range(2, min(n, 8) + 1):  # a deque is cheap to index at its ends only
        x0, y0 = trail[-k]
        if math.hypot(x1 - x0, y1 - y0) > 1.0:
            return math.degrees(math.atan2(x1 - x0, y1 - y0)) % 360.0
    return None


def target_cells(truth: Truth | None, cell_size: float) -> set | None:
    """The cells holding a true target, or None without the truth."""
    if truth is None:
        return None
    return {(math.floor(t.x / cell_size), math.floor(t.y / cell_size)) for t in truth.targets}


def scored(cells, targets: set | None) -> list:
    """A frame's `confirmed`: [i, j, true | false | null: not scored], each cell once."""
    return [[int(c[0]), int(c[1]), None if targets is None else tuple(c) in targets]
            for c in sorted({tuple(c) for c in cells})]


def mission_info(name: str, cols: int, rows: int, cell_size: float, steps: int, case: int,
                 uavs, method: str) -> dict:
    """A frame's `mission` field."""
    return {"name": printable(name, 120), "cols": cols, "rows": rows, "cell_size": cell_size,
            "steps": steps, "case": case, "method": method, "uavs": sorted(int(u) for u in uavs)}


class Coverage:
    """The searched mask and coverage curve, grown scan by scan (as `summary` counts them)."""

    def __init__(self, cols: int, rows: int, cell_size: float):
        self.cols, self.rows, self.cell_size = cols, rows, cell_size
        self.seen = np.zeros((cols, rows), dtype=bool)
        self.count = 0
        self.curve: list[float] = []
        self._offsets: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def add(self, step: int, cell, radius: float) -> None:
        if radius not in self._offsets:
            self._offsets[radius] = footprint_offsets(radius, self.cell_size)
        oi, oj = self._offsets[radius]
        i, j = oi + cell[0], oj + cell[1]
        keep = (i >= 0) & (i < self.cols) & (j >= 0) & (j < self.rows)
        i, j = i[keep], j[keep]
        new = ~self.seen[i, j]
        self.count += int(np.count_nonzero(new))
        self.seen[i[new], j[new]] = True
        while len(self.curve) <= step:
            self.curve.append(self.curve[-1] if self.curve else 0.0)
        value = self.count / self.seen.size
        for k in range(step, len(self.curve)):
            self.curve[k] = value

