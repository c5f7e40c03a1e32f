"""World.threats_at, the simulator's per-tick incursion check, against a brute-force count."""

from __future__ import annotations

import math

import numpy as np

from swarm_common.grid import GridFrame
from swarm_common.world import World
from vehicle_sim.testing import small_mission


def test_threats_at_matches_every_disc_checked_by_hand():
    mission = small_mission(truth={"targets": [], "threats": [
        {"x": 60.0, "y": 60.0, "radius": 80.0},      # spills over the grid's edge
        {"x": 120.0, "y": 90.0, "radius": 45.0},     # overlaps the first
        {"x": 480.0, "y": 470.0, "radius": 10.0},
    ]}, uavs=[{"sysid": 1, "cell": [9, 0], "heading": 0.0},  # not launched inside a threat
              {"sysid": 2, "cell": [7, 6], "heading": 90.0}])
    world = World(GridFrame(mission.grid, mission.origin), mission.sensor, mission.truth)
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(-100.0, 600.0, size=(20000, 2)):
        want = tuple(k for k, t in enumerate(mission.truth.threats)
                     if math.hypot(t.x - x, t.y - y) < t.radius)
        assert world.threats_at(float(x), float(y)) == want
    assert world.threats_at(100.0, 80.0) == (0, 1)
