"""What the planner knew about every cell at the end of a run: looks, detections, posterior.

`fuse(record, p_detect, p_false, prior)` fuses every scan of the record (each UAV's, as the
ground station took them in: the headless run's draws, the live run's SEARCH_SCANs, a
replay's logged ones) with the paper's Bayes update (Eq. 6,
`gcs_planner.methods.acoapf.equations`), once per scan whose footprint holds the cell:

    detected:  p' = P_D p / (P_F + (P_D - P_F) p)
    not:       p' = (1 - P_D) p / (1 - P_F + (P_F - P_D) p)

from the mission's prior, summed in log-odds (`log_odds_steps`, the same update as sums),
so the order of the scans does not matter: after n looks with d detections,

    log(p / (1 - p)) = log(prior / (1 - prior)) + d log(P_D / P_F)
                       + (n - d) log((1 - P_D) / (1 - P_F)).

That is every agent's own map when all scans are shared and nothing is forgotten (tau = 1,
the missions' default): the fused view of the whole swarm, not one agent's. A scan whose
detections the record does not hold (a log's decision made without a fresh scan) is no
look. Pure numpy, vectorised over the footprints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gcs_planner.methods.acoapf.equations import log_odds_steps
from gcs_planner.report.record import MissionRecord
from swarm_common.grid import footprint_offsets

__all__ = ["Evidence", "footprint_cells", "fuse"]

_NEVER = np.iinfo(np.int64).max


@dataclass(frozen=True, eq=False)
class Evidence:
    """Per cell (arrays indexed [i, j], shape (cols, rows)).

    looks: scans whose footprint held the cell; detections: how many of them detected it;
    posterior: the fused probability that it holds a target; first_detection: index in
    `record.scans` of the first scan that detected it, -1 if none did.
    """

    looks: np.ndarray
    detections: np.ndarray
    posterior: np.ndarray
    first_detection: np.ndarray


def footprint_cells(record: MissionRecord, by_radius: dict[float, list]):
    """For each sensor radius, the (i, j) index arrays of every in-grid cell inside the
    footprints of the scans taken at the cells listed for it (a cell once per look)."""
    for radius, cells in by_radius.items():
        oi, oj = footprint_offsets(radius, record.cell_size)
        c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        i = (c[:, 0:1] + oi[None, :]).ravel()
        j = (c[:, 1:2] + oj[None, :]).ravel()
        keep = (i >= 0) & (i < record.cols) & (j >= 0) & (j < record.rows)
        yield i[keep], j[keep]


def fuse(record: MissionRecord, p_detect: float, p_false: float, prior: float) -> Evidence:
    """Every scan of `record` with detections, fused per cell (see the module docstring)."""
    shape = (record.cols, record.rows)
    looks = np.zeros(shape, dtype=np.int64)
    hits = np.zeros(shape, dtype=np.int64)
    first = np.full(shape, _NEVER, dtype=np.int64)
    by_radius: dict[float, list[tuple[int, int]]] = {}
    det_i: list[int] = []
    det_j: list[int] = []
    det_k: list[int] = []
    for k, s in enumerate(record.scans):
        if s.detections is None:
            continue
        by_radius.setdefault(s.radius, []).append(s.cell)
        for i, j in s.detections:
            det_i.append(i)
            det_j.append(j)
            det_k.append(k)
    for i, j in footprint_cells(record, by_radius):
        np.add.at(looks, (i, j), 1)
    if det_i:
        i, j, k = (np.asarray(a, dtype=np.int64) for a in (det_i, det_j, det_k))
        keep = (i >= 0) & (i < record.cols) & (j >= 0) & (j < record.rows)
        np.add.at(hits, (i[keep], j[keep]), 1)
        np.minimum.at(first, (i[keep], j[keep]), k[keep])
    hit, miss = log_odds_steps(p_detect, p_false)
    log_odds = np.log(prior / (1.0 - prior)) + hits * hit + (looks - hits) * miss
    posterior = np.exp(-np.logaddexp(0.0, -log_odds))
    first[first == _NEVER] = -1
    return Evidence(looks=looks, detections=hits, posterior=posterior, first_detection=first)
