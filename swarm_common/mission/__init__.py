"""Mission files: frozen dataclasses and a loader whose errors name the file and the field.

A mission file is YAML. Every section and field is listed in `schema` (and the search
methods' own sections in `methods`) with its default and why that value;
`missions/paper.yaml` spells each one out with a comment. Loading is all or nothing: the
file is parsed and checked in full before a `Mission` exists, and any problem raises
`MissionError("missions/x.yaml: truth.threats[2].radius: must be > 0")`.

Frames (see `swarm_common.grid`): the mission frame has its origin at the south-west corner
of the search area, x pointing east and y pointing north, in metres, as in the paper.
Cell (i, j) covers x in [i*c, (i+1)*c) and y in [j*c, (j+1)*c).

The `truth` section (targets and threats) is read only by the simulator and by scoring;
the planner works on `mission.without_truth()`.

One module per job, every public name re-exported here (`from swarm_common.mission import
Mission, load_mission`):

- `fields`: a field's default, reason and check (`gt(0)`, `between(0, 1)`, ...);
- `schema`: the sections and `Mission`, frozen and keyword-only, and `MissionError`;
- `methods`: the search methods a mission may name and their sections (`acoapf:`, `sweep:`);
- `load`: YAML or plain data to a validated `Mission`, and the machine's budget;
- `dump`: a `Mission` back to plain data and to YAML;
- `scale`: the same mission with every horizontal length scaled;
- `shipped`: the missions shipped in the package, found by name.
"""

from __future__ import annotations

from swarm_common.mission.dump import dump_mission, mission_to_dict
from swarm_common.mission.load import check_budget, load_mission, mission_from_dict
from swarm_common.mission.methods import METHOD_IDS, METHODS, Acoapf, Sweep
from swarm_common.mission.scale import scaled
from swarm_common.mission.schema import (
    EVENT_KINDS,
    Event,
    Flight,
    Grid,
    Home,
    Mission,
    MissionError,
    Origin,
    Planner,
    Sensor,
    Target,
    Threat,
    Truth,
    Uav,
    VehicleModel,
)
from swarm_common.mission.shipped import MISSIONS_DIR, packaged_missions, resolve_mission_path

__all__ = [
    "METHODS",
    "METHOD_IDS",
    "EVENT_KINDS",
    "MISSIONS_DIR",
    "Acoapf",
    "Event",
    "Flight",
    "Grid",
    "Home",
    "Mission",
    "MissionError",
    "packaged_missions",
    "resolve_mission_path",
    "Origin",
    "Planner",
    "Sensor",
    "Sweep",
    "Target",
    "Threat",
    "Truth",
    "Uav",
    "VehicleModel",
    "check_budget",
    "dump_mission",
    "load_mission",
    "mission_from_dict",
    "mission_to_dict",
    "scaled",
]
