"""Re-decide a mission log: today's agents against the decisions it shows were sent.

`redecide(timeline, mission)` feeds fresh agents the logged scans batch by batch through the
same `batch.share_and_decide` the planner used, and compares every decision with the target
the log shows was sent. `Rerun` is that feeding, one batch at a time (the browser view reads
the agents' maps at any batch). The timeline is `replay.read_log`'s.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from gcs_planner.methods.acoapf.agent import Rule
from gcs_planner.methods.batch import share_and_decide
from gcs_planner.methods.registry import make_agents
from gcs_planner.methods.reports import observation, threat_from_report
from gcs_planner.offline.replay import LogError, Timeline, effective_header
from swarm_common.events import silent_at
from swarm_common.grid import Cell, GridFrame, VehicleFrame
from swarm_common.mission import Mission

__all__ = ["Divergence", "RedecideResult", "Rerun", "redecide"]


@dataclass(frozen=True)
class Divergence:
    sysid: int
    step: int
    expected: Cell  # what today's agents decide
    logged: Cell  # what the log shows was sent
    what: str = "target"

    def __str__(self) -> str:
        return (f"first divergence: UAV {self.sysid} at step {self.step}: today's agent "
                f"chooses cell {self.expected}, the log's {self.what} is cell {self.logged}")


@dataclass
class RedecideResult:
    decisions: int
    divergence: Divergence | None


def _sent_cell(tl: Timeline, grid: GridFrame, sysid: int, after: int) -> Cell | None:
    """The cell of the first position target sent to `sysid` after log message `after`."""
    origin = tl.origins.get(sysid)
    if origin is None:
        return None
    frame = VehicleFrame(grid, origin)
    for index, north, east, _ in tl.targets.get(sysid, ()):
        if index > after:
            return frame.cell_of_local(north, east)
    return None


class Rerun:
    """Fresh agents fed a log's scans batch by batch, as the planner fed its own.

    `step()` applies the next logged batch through `batch.share_and_decide` (the members'
    decisions become their claims) and returns (members, result), or None for a batch with
    no member left; `reset()` starts again from fresh agents. `redecide` compares each
    decision with the log; the browser view reads the agents' maps at any batch.
    """

    def __init__(self, tl: Timeline, mission: Mission, *, seed: int | None = None):
        if not tl.journal:
            raise LogError(f"{tl.path}: no decision journal (SEARCH_DECISION) to re-decide")
        self.tl, self.mission = tl, mission
        self.h = effective_header(tl, mission)
        self.seed = self.h.seed if seed is None else seed
        self.grid = GridFrame(mission.grid, mission.origin)
        # the method and case the log says it flew
        self.flown = dataclasses.replace(mission, method=self.h.method, case=self.h.case)
        self.comm = mission.acoapf.comm_range / mission.grid.cell_size
        self.share = mission.acoapf.share == "observations"
        self.batches: list[list[tuple[int, object]]] = []
        for entry in tl.journal:
            if self.batches and self.batches[-1][0][1].batch == entry[1].batch:
                self.batches[-1].append(entry)
            else:
                self.batches.append([entry])
        self.reset()

    def reset(self) -> None:
        self.agents = {a.sysid: a for a in make_agents(self.flown, self.seed)}
        self.cells = {u.sysid: u.cell for u in self.mission.uavs}
        self.claims: dict[int, Cell | None] = dict.fromkeys(self.cells)
        self.steps = dict.fromkeys(self.cells, 0)
        self.active = set(self.cells)
        self.done = 0  # batches applied

    def step(self):
        """Apply the next batch; (members, result), or None if it has no member left."""
        batch = self.batches[self.done]
        self.done += 1
        tl, active, cells, claims, steps = self.tl, self.active, self.cells, self.claims, \
            self.steps
        for m in (m for _, m in batch if m.rule == Rule.LOST):
            active.discard(m.uav_sysid)
        members = [(t, m) for t, m in batch if m.rule != Rule.LOST and m.uav_sysid in active]
        if not members:
            return None
        scans = {}
        for _, m in members:
            scan = tl.scans.get((m.uav_sysid, m.scan_seq))
            if scan is None:
                raise LogError(f"{tl.path}: UAV {m.uav_sysid}'s scan {m.scan_seq} used at step "
                               f"{m.step} is not in the log")
            threats = tuple(threat_from_report(self.grid, *th) for th in scan.threats)
            scans[m.uav_sysid] = observation(m.uav_sysid, scan.cell, scan.radius,
                                             scan.detections, threats)
            cells[m.uav_sysid], claims[m.uav_sysid] = scan.cell, None
            steps[m.uav_sysid] = m.step
        result = share_and_decide(
            agents={s: self.agents[s] for s in sorted(active)},
            steps={s: steps[s] for s in active}, cells={s: cells[s] for s in active},
            claims={s: claims[s] for s in active}, scans=scans, last_step=self.h.steps,
            comm_range_cells=self.comm, share=self.share,
            silent=silent_at(self.mission.events, members[0][1].step))
        for _, m in members:
            d = result.decisions.get(m.uav_sysid)
            if d is not None:
                claims[m.uav_sysid] = d.cell
                steps[m.uav_sysid] = m.step + 1
        return members, result


def redecide(tl: Timeline, mission: Mission, *, seed: int | None = None) -> RedecideResult:
    """Re-run fresh agents on the logged scans; compare with the logged targets."""
    rerun = Rerun(tl, mission, seed=seed)
    count = 0
    while rerun.done < len(rerun.batches):
        out = rerun.step()
        if out is None:
            continue
        members, result = out
        for t, m in members:
            d = result.decisions.get(m.uav_sysid)
            if d is None:
                if m.rule != Rule.END:
                    return RedecideResult(count, Divergence(m.uav_sysid, m.step, rerun.cells[
                        m.uav_sysid], (m.to_x, m.to_y), "journal decision (agent ended)"))
                continue
            count += 1
            sent = _sent_cell(tl, rerun.grid, m.uav_sysid, t)
            logged = sent if sent is not None else (m.to_x, m.to_y)
            if d.cell != logged:
                return RedecideResult(count, Divergence(m.uav_sysid, m.step, d.cell, logged,
                                                        "target" if sent else "journal entry"))
    return RedecideResult(count, None)
