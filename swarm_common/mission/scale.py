"""`scaled`: the same mission at another scale (every horizontal length times a factor)."""

from __future__ import annotations

import dataclasses
from typing import Any

from swarm_common.mission.methods import Acoapf
from swarm_common.mission.schema import (
    Event,
    Grid,
    Mission,
    MissionError,
    Planner,
    Sensor,
    Target,
    Threat,
)

__all__ = ["scaled"]


_LENGTHS = {
    Grid: ("cell_size",),
    Sensor: ("radius", "trigger_radius"),
    Acoapf: ("d_t", "d_0", "d_m", "d_min", "comm_range"),
    Planner: ("arrive_radius",),
    Target: ("x", "y"),
    Threat: ("x", "y", "radius"),
    Event: ("x", "y", "radius"),
}


def scaled(mission: Mission, factor: float) -> Mission:
    """The same mission with every horizontal length multiplied by `factor`.

    In cell units nothing changes, so the search makes the same decisions; what changes is
    how long each step takes to fly. Altitude, speeds and timeouts are left alone.
    """
    if not factor > 0:
        raise MissionError(f"scale factor must be > 0, got {factor!r}")

    def walk(value: Any) -> Any:
        if dataclasses.is_dataclass(value):
            changes = {}
            for f in dataclasses.fields(value):
                v = getattr(value, f.name)
                if f.name in _LENGTHS.get(type(value), ()) and v is not None:
                    changes[f.name] = v * factor
                elif dataclasses.is_dataclass(v) or isinstance(v, tuple):
                    changes[f.name] = walk(v)
            return dataclasses.replace(value, **changes)
        if isinstance(value, tuple) and value and dataclasses.is_dataclass(value[0]):
            return tuple(walk(v) for v in value)
        return value

    return walk(mission)
