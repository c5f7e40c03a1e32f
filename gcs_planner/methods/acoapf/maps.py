"""An agent's maps: target probability (Eq. 5-6), pheromone (Eq. 9-12), searched cells (Eq. 2).

Every map is a plain numpy array indexed [i, j]. Updates touch only the cells a scan or an
ant's footprint covers; the two updates that the paper applies to the whole map on every
step (or interval) are made O(1) per step:

- Eq. 6's attenuation of unseen cells is applied lazily: each cell remembers the step of its
  last observation, and its value at step k is the stored one relaxed (k - s) times.
- Eq. 12's global increment is a running offset added on read, clipped at the upper bound.
"""

from __future__ import annotations

import math

import numpy as np

from gcs_planner.methods.acoapf.equations import log_odds_steps

__all__ = ["PheromoneMap", "SearchedMap", "TargetMap"]


def _logit(p: float) -> float:
    return math.log(p / (1.0 - p))


class TargetMap:
    """Eq. 5-6: one agent's target probability map, stored as log-odds.

    Log-odds make Eq. 6 a sum: each detection adds log(P_D/P_F), each miss adds
    log((1-P_D)/(1-P_F)), which is exactly the printed Bayes formula. `tau` (retention) relaxes
    an unseen cell's log-odds towards the prior's: l <- l0 + tau (l - l0) per step.
    A cell whose probability reaches `confirm_threshold` is confirmed once, for good.
    """

    def __init__(self, shape: tuple[int, int], *, prior: float, tau: float, p_detect: float,
                 p_false: float, confirm_threshold: float):
        self.l0 = _logit(prior)
        self.prior = prior
        self.tau = tau
        self.hit, self.miss = log_odds_steps(p_detect, p_false)
        self.l_confirm = _logit(confirm_threshold)
        self.logodds = np.full(shape, self.l0, dtype=np.float32)
        # step of each cell's last observation, only needed when tau forgets
        self.stamp = np.zeros(shape, dtype=np.int32) if tau < 1.0 else None
        self.confirmed = np.zeros(shape, dtype=bool)

    def _decayed(self, i, j, step: int, observing: bool) -> np.ndarray:
        stored = self.logodds[i, j]
        if self.stamp is None:
            return stored
        gap = step - self.stamp[i, j]
        if observing:  # not attenuated on the step it is observed
            gap = np.maximum(gap - 1, 0)
        return self.l0 + (stored - self.l0) * self.tau ** gap

    def apply(self, step: int, i: np.ndarray, j: np.ndarray, detected: np.ndarray) -> np.ndarray:
        """Eq. 6 over one scan's footprint; returns the indices (into i, j) newly confirmed."""
        value = self._decayed(i, j, step, observing=True)
        value = value + np.where(detected, self.hit, self.miss)
        self.logodds[i, j] = value
        if self.stamp is not None:
            self.stamp[i, j] = step
        new = (value >= self.l_confirm) & ~self.confirmed[i, j]
        idx = np.flatnonzero(new)
        if idx.size:
            self.confirmed[i[idx], j[idx]] = True
        return idx

    def evidence(self, i, j, step: int) -> np.ndarray:
        """Log-odds gathered on the given cells at `step`, beyond the prior's (0 = none)."""
        return self._decayed(i, j, step, observing=False) - self.l0

    def probability(self, i, j, step: int) -> np.ndarray:
        """p of the given cells at `step` (after that step's observations)."""
        return 1.0 / (1.0 + np.exp(-self._decayed(i, j, step, observing=False)))

    def full(self, step: int) -> np.ndarray:
        """The whole map at `step` (for figures; O(cells))."""
        i, j = np.indices(self.logodds.shape)
        return self.probability(i, j, step)


class PheromoneMap:
    """Eq. 9-12: one agent's pheromone map within [lo, hi].

    The stored array holds value minus the global offset; reads add the offset back and clip
    at hi, which equals adding F x Delta-tau_g0 to every cell and clipping, at each update.
    """

    def __init__(self, shape: tuple[int, int], *, initial: float, lo: float, hi: float):
        self.lo, self.hi = lo, hi
        self.offset = 0.0
        self.stored = np.full(shape, initial, dtype=np.float32)

    def values(self, i, j) -> np.ndarray:
        return np.minimum(self.stored[i, j] + self.offset, self.hi)

    def subtract(self, i: np.ndarray, j: np.ndarray, amount: np.ndarray) -> None:
        """Eq. 10: tau <- tau - sum of Delta-tau over the neighbour set (cells unique)."""
        value = np.maximum(self.values(i, j) - amount, self.lo)
        self.stored[i, j] = value - self.offset

    def add_everywhere(self, amount: float) -> None:
        """Eq. 12, in O(1)."""
        self.offset += amount

    def full(self) -> np.ndarray:
        return np.minimum(self.stored + self.offset, self.hi)


class SearchedMap:
    """Which cells this agent knows to have been searched (by itself or a neighbour)."""

    def __init__(self, shape: tuple[int, int]):
        self.mask = np.zeros(shape, dtype=bool)
        self.count = 0

    def mark(self, i: np.ndarray, j: np.ndarray) -> int:
        """Mark cells searched; return how many were new."""
        new = ~self.mask[i, j]
        n = int(np.count_nonzero(new))
        if n:
            self.mask[i[new], j[new]] = True
            self.count += n
        return n

    def fraction(self) -> float:
        return self.count / self.mask.size
