"""Which agent flies a method: one agent per UAV, built from the mission and a seed.

Every method (the paper's ACOAPF ant, `sweep`, the lawnmowers, the random walk) is an
`Agent`: `observe(...)` takes what a UAV's sensor reported, `decide(...)` returns its next
cell. `make_agents` is the one place a method name becomes agents, for the headless run,
the live runtime and the replay alike.
"""

from __future__ import annotations

import numpy as np

from gcs_planner.methods.acoapf.agent import Agent, AgentConfig
from gcs_planner.methods.baselines import LaneLawnmower, Lawnmower, RandomWalk, ReplanLawnmower
from gcs_planner.methods.sweep import SweepAgent
from swarm_common.mission import METHODS, Mission, MissionError

__all__ = ["agent_rng", "make_agents"]


def agent_rng(seed: int, sysid: int) -> np.random.Generator:
    """The tie-breaking stream of one UAV's agent in a seeded run."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), 0xAC0A, int(sysid)]))


def make_agents(mission: Mission, seed: int, method: str | None = None) -> list[Agent]:
    """One agent per UAV, in system-id order, running `method` (default the mission's)."""
    method = method or mission.method
    config = AgentConfig.from_mission(mission)
    uavs = sorted(mission.uavs, key=lambda u: u.sysid)
    agents: list[Agent] = []
    # strips ordered west to east by launch column
    west_east = sorted(uavs, key=lambda v: (v.cell[0], v.sysid))
    launches = {v.sysid: (west_east.index(v), v.cell) for v in uavs}
    for u in uavs:
        rng = agent_rng(seed, u.sysid)
        if method == "acoapf":
            agents.append(Agent(config, u.sysid, u.cell, u.heading, rng))
        elif method == "lawnmower":
            # strips ordered west to east by launch column
            order = sorted(uavs, key=lambda v: (v.cell[0], v.sysid)).index(u)
            agents.append(Lawnmower(config, u.sysid, u.cell, u.heading, rng, strip=order,
                                    strips=len(uavs)))
        elif method == "lawnmower-lanes":
            agents.append(LaneLawnmower(config, u.sysid, u.cell, u.heading, rng,
                                        strip=launches[u.sysid][0], strips=len(uavs)))
        elif method == "lawnmower-replan":
            agents.append(ReplanLawnmower(config, u.sysid, u.cell, u.heading, rng,
                                          strip=launches[u.sysid][0], strips=len(uavs),
                                          launches=launches))
        elif method == "sweep":
            agents.append(SweepAgent(config, u.sysid, u.cell, u.heading, rng,
                                     launches={v.sysid: v.cell for v in uavs},
                                     params=mission.sweep))
        elif method == "random":
            agents.append(RandomWalk(config, u.sysid, u.cell, u.heading, rng))
        else:
            raise MissionError(f"unknown method {method!r} (one of {', '.join(METHODS)})")
    return agents
