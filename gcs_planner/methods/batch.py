"""One decision batch: scans shared, then decisions in system-id order. Pure.

The headless run makes one batch per step with every UAV in it; the live decision loop makes
one per round (or a batch of one for a late UAV); the replay re-decides the logged batches.
All three call this function, so they make the same decisions from the same observations.

Order matters to the last bit (the maps are float32 sums): every agent takes its own scan
first, then the scans of the batch's UAVs within communication range in system-id order;
then each member decides in system-id order, seeing every neighbour in range at its cell,
with the claim it made earlier in this batch or, for one not in the batch, the cell it is
flying to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gcs_planner.methods.acoapf.agent import Agent, Decision, Neighbour, Observation
from swarm_common.grid import Cell

__all__ = ["BatchResult", "neighbours_in_range", "share_and_decide"]


def neighbours_in_range(cells: dict[int, Cell], sysid: int, comm_range_cells: float,
                        silent: frozenset[int] = frozenset()) -> list[int]:
    """System ids of the other UAVs whose cell is within communication range, sorted.

    A UAV in `silent` (a communication blackout) has no neighbours and is no one's.
    """
    if sysid in silent:
        return []
    ci, cj = cells[sysid]
    return [s for s, (i, j) in sorted(cells.items())
            if s != sysid and s not in silent
            and math.hypot(i - ci, j - cj) <= comm_range_cells + 1e-9]


@dataclass
class BatchResult:
    decisions: dict[int, Decision]  # by sysid, for members that decided
    ended: list[int]  # members whose last step this was (no decision)
    confirmations: list[tuple[int, int, Cell, float]]  # step, sysid, cell, probability


def share_and_decide(*, agents: dict[int, Agent], steps: dict[int, int],
                     cells: dict[int, Cell], claims: dict[int, Cell | None],
                     scans: dict[int, Observation], last_step: int, comm_range_cells: float,
                     share: bool, silent: frozenset[int] = frozenset(),
                     blind: frozenset[int] = frozenset()) -> BatchResult:
    """Run one batch.

    agents/steps/cells/claims cover every UAV still in the search (cells already moved to
    the members' scanned cells); `scans` holds the members' scans; `blind` the members that
    decide without one (the live planner's scan never came); a member at `last_step`
    takes its scan in but decides nothing. UAVs in `silent` (a blackout) share nothing and
    hear nothing: neither scans nor positions and claims.
    """
    in_range = {s: neighbours_in_range(cells, s, comm_range_cells, silent)
                for s in sorted(agents)}
    confirmations: list[tuple[int, int, Cell, float]] = []
    for s in sorted(agents):
        a = agents[s]
        if s in scans:
            a.observe(steps[s], scans[s])
        if share:
            for n in in_range[s]:
                if n in scans:
                    a.observe(steps[s], scans[n])
        for cell in a.take_confirmed():
            p = float(a.tpm.probability(cell[0], cell[1], steps[s]))
            confirmations.append((steps[s], s, cell, p))
    decisions: dict[int, Decision] = {}
    ended: list[int] = []
    roster = sorted(agents)
    for s in sorted(scans):
        agents[s].update_roster(steps[s], roster)
    for s in sorted(set(scans) | set(blind)):
        if steps[s] >= last_step:
            ended.append(s)
            continue
        nbrs = [Neighbour(n, cells[n], decisions[n].cell if n in decisions else claims.get(n))
                for n in in_range[s]]
        decisions[s] = agents[s].decide(steps[s], nbrs)
    return BatchResult(decisions=decisions, ended=ended, confirmations=confirmations)
