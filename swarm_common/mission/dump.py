"""Writing a mission: back to plain data, and to the YAML file of the mission as flown."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    from swarm_common.mission.schema import Mission

__all__ = ["dump_mission", "mission_to_dict"]


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def mission_to_dict(mission: Mission) -> dict:
    """Plain data that `mission_from_dict` turns back into an equal Mission."""
    data = _plain(mission)
    if data["truth"] is None:
        del data["truth"]
    if data["events"]:  # only the fields each event uses
        data["events"] = [{k: v for k, v in e.items() if v is not None and v != []}
                          for e in data["events"]]
    else:
        del data["events"]
    return data


def dump_mission(mission: Mission, path: str | Path) -> None:
    """Write the mission exactly as it will be flown (every default made explicit)."""
    text = "# written by acoapf-swarm: the exact mission flown\n" + yaml.safe_dump(
        mission_to_dict(mission), sort_keys=False)
    Path(path).write_text(text, encoding="utf-8")

