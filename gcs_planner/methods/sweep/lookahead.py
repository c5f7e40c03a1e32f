"""The look-ahead: every turn-limited path of a few moves, scored by what its footprints see.

`paths_for` enumerates, once per (horizon, turn limit, footprint, discount), every path of
`h` moves that keeps to the turn limit, over a square window centred on the UAV: the window
cell after each move and, per move, the window cells its footprint sees (and those it sees
for the first time along the path), weighted by the discount. A decision then needs only
the value windows around the UAV:

- `best_first_moves` scores every path by the coverage of its first looks and the target
  value of all its looks, up to its first cell off the grid or in a threat's margin, and
  keeps the best path's score per first move;
- `open_moves` keeps the moves after which some path stays on the grid and clear of known
  threats for three moves, so that nothing leads the UAV into a corner it could leave only
  by turning beyond the limit;
- `pick_best` takes the best move, ties broken by the agent's generator.

Pure numpy; the paths are cached per parameters and shared by every agent.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from gcs_planner.methods.acoapf.equations import DIRECTIONS, candidate_directions
from swarm_common.grid import footprint_offsets

__all__ = ["MAX_PATHS", "Paths", "best_by_first", "best_first_moves", "open_moves",
           "paths_for", "pick_best"]

MAX_PATHS = 800  # per first move; the horizon is shortened for wide turn limits


@dataclass(frozen=True)
class Paths:
    """Every turn-limited path of `h` moves, by first move, over a square window."""

    h: int
    half: int  # window half-width in cells
    first: np.ndarray  # (P,) first move of each path
    at: np.ndarray  # (P, h) window index of the cell after each move
    first_look: np.ndarray  # (h, P, S*S): discount^t where move t first sees the cell
    look: np.ndarray  # (h, P, S*S): discount^t where move t sees the cell


def paths_for(horizon: int, theta_max: float, fp_radius: float, cell_size: float,
              discount: float) -> Paths:
    """The paths of `horizon` moves, or fewer when a wide turn limit would make more than
    `MAX_PATHS` of them per first move."""
    k = len(candidate_directions(0, theta_max))
    h = horizon
    while h > 1 and k ** (h - 1) > MAX_PATHS:
        h -= 1
    return _paths(h, theta_max, fp_radius, cell_size, discount)


@lru_cache(maxsize=16)
def _paths(h: int, theta_max: float, fp_radius: float, cell_size: float,
           discount: float) -> Paths:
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
    return Paths(h=h, half=half, first=first, at=at, first_look=first_look, look=look)


def open_moves(paths: Paths, dirs: list[int], blocked: np.ndarray) -> list[int]:
    """The admissible moves (indices into dirs) after which some turn-limited path stays
    clear of known threats and on the grid for three moves (all of them, if none
    does): a move into a corner is one the UAV can only leave by turning beyond the
    limit. `blocked` is the raveled window around the UAV (off-grid cells blocked)."""
    sel = np.flatnonzero(np.isin(paths.first, dirs))
    run = np.cumprod(~blocked[paths.at[sel]], axis=1).sum(axis=1)
    need = min(3, paths.h)
    first = paths.first[sel]
    safe = [n for n, d in enumerate(dirs) if np.any(run[first == d] >= need)]
    return safe or list(range(len(dirs)))


def best_first_moves(paths: Paths, dirs: list[int], cover: np.ndarray, target: np.ndarray,
                     blocked: np.ndarray, safe: list[int]) -> np.ndarray:
    """Per admissible move (index into dirs), the score of the best path that starts with
    it; -inf for a move that is not among the `safe` ones. A path's score is the discounted
    coverage value of the cells it looks at first and the target value of every look, up
    to its first blocked cell. The windows are raveled, as `open_moves` takes them."""
    sel = np.flatnonzero(np.isin(paths.first, dirs))
    ok = np.cumprod(~blocked[paths.at[sel]], axis=1).astype(bool)  # (P, h)
    first = paths.first[sel]
    gain = np.zeros(sel.size)
    for t in range(paths.h):
        g = paths.first_look[t][sel] @ cover + paths.look[t][sel] @ target
        gain += np.where(ok[:, t], g, 0.0)
    best = best_by_first(gain, first, dirs)
    best[[n for n in range(len(dirs)) if n not in safe]] = -np.inf  # no corners
    return best


def best_by_first(gain: np.ndarray, first: np.ndarray, dirs: list[int]) -> np.ndarray:
    """The best path's score for each admissible first move (-inf: none)."""
    best = np.full(len(dirs), -np.inf)
    for n, d in enumerate(dirs):
        mine = gain[first == d]
        if mine.size:
            best[n] = float(mine.max())
    return best


def pick_best(scores: np.ndarray, rng: np.random.Generator) -> int:
    """The index of the best score; among equal ones (to 1e-9, relative) one drawn by `rng`
    (no draw when there is a single best)."""
    top = float(scores.max())
    ties = np.flatnonzero(scores >= top - 1e-9 * max(1.0, abs(top)))
    return int(ties[0]) if ties.size == 1 else int(ties[rng.integers(ties.size)])
