"""Headless run: the agents against the simulator's world in one process, no MAVLink.

The step loop below is the reference order that the live runtime reproduces round by round:
at step k every live UAV scans its cell; each agent takes its own scan, then (when the
mission shares observations) the scans of the UAVs within communication range; then the
agents decide in system-id order, each seeing the claims of the neighbours in range that
decided before it; then every UAV moves to its claim. Step 0 is the launch scan; the last
scan is at step `steps`, after the last move.

Deterministic for a seed: sensor noise comes from one stream per vehicle
(`swarm_common.world.sensor_rng`), tie-breaking from one stream per agent
(`gcs_planner.methods.registry.agent_rng`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from gcs_planner.methods.acoapf.agent import Agent, Observation
from gcs_planner.methods.batch import share_and_decide
from gcs_planner.methods.registry import make_agents
from gcs_planner.methods.reports import observation, threat_from_report
from gcs_planner.report.record import MissionRecord, ScanRecord
from gcs_planner.report.summary import summarize
from swarm_common.events import lost_at, silent_at
from swarm_common.grid import GridFrame
from swarm_common.mission import Mission, MissionError
from swarm_common.world import World, f32, sensor_rng, threat_report

__all__ = ["HeadlessResult", "simulate"]


@dataclass
class HeadlessResult:
    record: MissionRecord
    summary: dict
    agents: list[Agent]
    agent_seconds: float = 0.0  # time spent inside the agents, when a clock was given
    agent_steps: int = 0  # UAV decision steps taken (observations + decision)


def simulate(mission: Mission, seed: int, *, case: int | None = None, steps: int | None = None,
             method: str | None = None,
             progress: Callable[[int, int], None] | None = None,
             clock: Callable[[], float] | None = None) -> HeadlessResult:
    """Run one seeded mission headless; returns the record, its summary and the agents.

    `clock` (e.g. time.perf_counter), if given, times the agents' own work (observing and
    deciding) for the speed benchmark; it changes nothing else.
    """
    if mission.truth is None:
        raise MissionError(f"mission {mission.name!r} has no truth section to simulate against")
    if case is not None:
        mission = dataclasses.replace(mission, case=case)
    if steps is not None:
        mission = dataclasses.replace(mission, steps=steps)
    if method is not None:
        mission = dataclasses.replace(mission, method=method)
    grid = GridFrame(mission.grid, mission.origin)
    world = World(grid, mission.sensor, mission.truth, mission.events)
    agents = make_agents(mission, seed)
    sensors = {a.sysid: sensor_rng(seed, a.sysid) for a in agents}
    record = MissionRecord.for_mission(mission, seed)
    radius = f32(mission.sensor.radius)
    known = [threat_from_report(grid, k, *threat_report(grid, t))
             for k, t in enumerate(world.threats)]
    comm = mission.acoapf.comm_range / mission.grid.cell_size
    share = mission.acoapf.share == "observations"
    alive = {a.sysid: a for a in agents}
    spent, agent_steps = 0.0, 0

    for step in range(mission.steps + 1):
        for s in sorted(lost_at(mission.events, step) & set(alive)):
            record.vehicles[s].lost_step = step  # lost on its way here: it falls silent
            del alive[s]
        world.reached(step)
        obs: dict[int, Observation] = {}
        for s, a in alive.items():
            scan = world.scan(a.cell, sensors[s], step)
            detections, threats = scan.detections, tuple(known[k] for k in scan.threats)
            obs[s] = observation(s, a.cell, radius, detections, threats)
            record.vehicles[s].path.append(a.cell)
            record.scans.append(ScanRecord(step, s, a.cell, radius, tuple(detections),
                                           threats))
        t0 = clock() if clock else 0.0
        result = share_and_decide(
            agents=alive, steps=dict.fromkeys(alive, step), cells={s: a.cell for s, a in
                                                                   alive.items()},
            claims={}, scans=obs, last_step=mission.steps, comm_range_cells=comm, share=share,
            silent=silent_at(mission.events, step))
        if clock:
            spent += clock() - t0
        agent_steps += len(alive)
        for k, s, cell, _ in result.confirmations:
            record.confirmations.append((k, s, cell))
        if progress is not None:
            progress(step, mission.steps)
        for s, d in result.decisions.items():
            record.vehicles[s].rules.append(int(d.rule))
        if mission.truth.lethal:
            for s, d in result.decisions.items():
                x, y = grid.center_xy(d.cell)
                if world.threat_at(x, y, step + 1) is not None:
                    record.vehicles[s].lost_step = step + 1
                    del alive[s]
    return HeadlessResult(record=record,
                          summary=summarize(record, mission.truth, events=mission.events),
                          agents=agents, agent_seconds=spent, agent_steps=agent_steps)
