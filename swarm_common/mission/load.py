"""Reading a mission: YAML or plain data to a validated `Mission`, all or nothing.

The file is parsed and checked in full before a `Mission` exists, and any problem raises
one `MissionError` line naming the file and the field:
`missions/x.yaml: truth.threats[2].radius: must be > 0, got -5.0`. Three layers of checks:
each value against its field's type and check (`_build`, driven by the dataclasses of
`swarm_common.mission.schema`), the rules between fields (`_check_mission`,
`_check_events`), and the machine's budget (`check_budget`, `swarm_common.limits`).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any

import yaml

from swarm_common.limits import (
    MAX_INT,
    MAX_MAGNITUDE,
    LimitError,
    budget_problem,
    load_yaml,
    read_bounded,
    short,
)
from swarm_common.mission.schema import (
    DEFAULT_SECTIONS,
    EVENT_FIELDS,
    Grid,
    Mission,
    MissionError,
)
from swarm_common.mission.shipped import missing_mission_hint, resolve_mission_path

__all__ = ["check_budget", "load_mission", "mission_from_dict"]


class _Fail(Exception):
    def __init__(self, path: str, message: str):
        super().__init__(f"{path}: {message}" if path else message)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _number(value: Any, path: str, kind: type) -> Any:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _Fail(path, f"must be {'an integer' if kind is int else 'a number'}, "
                    f"got {type(value).__name__} {short(value)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise _Fail(path, f"must be finite, got {value!r}")
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise _Fail(path, f"must be an integer, got {value!r}")
        if abs(value) > MAX_INT:
            raise _Fail(path, f"must be at most 2^53 in magnitude, got {short(value)}")
        return int(value)
    if abs(value) > MAX_MAGNITUDE:
        raise _Fail(path, f"must be at most {MAX_MAGNITUDE:g} in magnitude, got {short(value)}")
    return float(value)


def _convert(tp: Any, value: Any, path: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(args[0], value, path)
    if dataclasses.is_dataclass(tp):
        return _build(tp, value, path)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise _Fail(path, f"must be a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{path}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise _Fail(path, f"must be a list of {len(args)} values, got {len(value)}")
        pairs = enumerate(zip(args, value, strict=True))
        return tuple(_convert(a, v, f"{path}[{i}]") for i, (a, v) in pairs)
    if tp is bool:
        if not isinstance(value, bool):
            raise _Fail(path, f"must be true or false, got {short(value)}")
        return value
    if tp in (int, float):
        return _number(value, path, tp)
    if tp is str:
        if not isinstance(value, str):
            raise _Fail(path, f"must be a string, got {type(value).__name__}")
        return value
    raise TypeError(f"mission schema has an unsupported type {tp!r} at {path}")


def _build(cls: type, data: Any, path: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise _Fail(path, f"must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(map(str, data)) - names)
    if unknown:
        raise _Fail(_join(path, unknown[0][:40] + ('...' if len(unknown[0]) > 40 else '')),
                    f"unknown field (known: {', '.join(sorted(names))})")
    values = {}
    for f in dataclasses.fields(cls):
        fpath = _join(path, f.name)
        if f.name in data:
            value = _convert(hints[f.name], data[f.name], fpath)
        elif f.default is dataclasses.MISSING:
            raise _Fail(fpath, "missing")
        else:
            value = f.default
        check = f.metadata.get("check")
        if check is not None and value is not None:
            problem = check(value)
            if problem:
                raise _Fail(fpath, f"{problem}, got {short(value)}")
        values[f.name] = value
    return cls(**values)


def _default_uavs(count: int, grid: Grid) -> list[dict]:
    """N UAVs spread evenly along the southern edge, heading north, system ids 1..N.

    The paper does not give its start points; a launch line along one edge is what a field
    team would lay out, and it starts every UAV on unsearched ground.
    """
    return [
        {"sysid": k + 1, "cell": [int((k + 0.5) * grid.cols / count), 0], "heading": 0.0}
        for k in range(count)
    ]


def _check_mission(m: Mission) -> None:
    g = m.grid
    width, height = g.cols * g.cell_size, g.rows * g.cell_size
    seen: dict[int, int] = {}
    cells: dict[tuple[int, int], int] = {}
    launches: list[tuple[float, float]] = []  # where each UAV stands, mission-frame metres
    for k, u in enumerate(m.uavs):
        if u.sysid in seen:
            raise _Fail(f"uavs[{k}].sysid", f"{u.sysid} is already used by uavs[{seen[u.sysid]}]")
        seen[u.sysid] = k
        i, j = u.cell
        if not (0 <= i < g.cols and 0 <= j < g.rows):
            raise _Fail(f"uavs[{k}].cell",
                        f"{list(u.cell)} is outside the {g.cols} x {g.rows} grid")
        if u.cell in cells:
            raise _Fail(f"uavs[{k}].cell",
                        f"{list(u.cell)} is already taken by uavs[{cells[u.cell]}]")
        cells[u.cell] = k
        if u.home is not None:
            from swarm_common.geo import LatLon, latlon_to_ne

            north, east = latlon_to_ne(LatLon(m.origin.lat, m.origin.lon),
                                       LatLon(u.home.lat, u.home.lon))
            at = [math.floor(east / g.cell_size), math.floor(north / g.cell_size)]
            if at != list(u.cell):
                raise _Fail(f"uavs[{k}].home", f"({u.home.lat:g}, {u.home.lon:g}) lies in cell "
                            f"{at}, not in the launch cell {list(u.cell)}")
            launches.append((east, north))
        else:
            launches.append(((i + 0.5) * g.cell_size, (j + 0.5) * g.cell_size))
    if not m.uavs:
        raise _Fail("uavs", "must list at least one UAV")
    a = m.acoapf
    if a.pheromone_min > a.pheromone_max:
        raise _Fail("acoapf.pheromone_min", f"must be <= pheromone_max ({a.pheromone_max:g})")
    if not a.pheromone_min <= a.pheromone_initial <= a.pheromone_max:
        raise _Fail("acoapf.pheromone_initial", "must lie within [pheromone_min, pheromone_max]")
    if a.d_0 >= a.d_m:
        raise _Fail("acoapf.d_0", f"must be < d_m ({a.d_m:g})")
    if m.sensor.p_false >= m.sensor.p_detect:
        raise _Fail("sensor.p_false", f"must be < p_detect ({m.sensor.p_detect:g})")
    if m.truth is not None:
        for kind, items in (("targets", m.truth.targets), ("threats", m.truth.threats)):
            for k, t in enumerate(items):
                for axis, v, limit in (("x", t.x, width), ("y", t.y, height)):
                    if not 0 <= v < limit:
                        raise _Fail(f"truth.{kind}[{k}].{axis}",
                                    f"{v:g} is outside the area [0, {limit:g})")
        for k, t in enumerate(m.truth.threats):
            _check_threat(m, f"truth.threats[{k}]", t.x, t.y, t.radius, launches)
    for k, e in enumerate(m.events):
        if e.kind == "threat" and None not in (e.x, e.y, e.radius):
            # a pop-up threat meets the UAVs on the ground only at step 0
            _check_threat(m, f"events[{k}]", e.x, e.y, e.radius, launches if e.step == 0 else [])


def _check_threat(m: Mission, path: str, x: float, y: float, radius: float,
                  launches: list[tuple[float, float]]) -> None:
    """A threat disc may cover neither the whole area (nowhere left to search) nor the place a
    UAV stands at launch (it would start inside the threat)."""
    g = m.grid
    width, height = g.cols * g.cell_size, g.rows * g.cell_size
    if all(math.hypot(cx - x, cy - y) <= radius for cx in (0.0, width) for cy in (0.0, height)):
        raise _Fail(f"{path}.radius", f"the threat at ({x:g}, {y:g}) m of radius {radius:g} m "
                    f"covers the whole {width:g} x {height:g} m area")
    for k, (lx, ly) in enumerate(launches):
        if math.hypot(lx - x, ly - y) < radius:
            u = m.uavs[k]
            raise _Fail(f"{path}", f"the threat at ({x:g}, {y:g}) m of radius {radius:g} m "
                        f"covers UAV {u.sysid}'s launch point ({lx:.0f}, {ly:.0f}) m in cell "
                        f"{list(u.cell)} (uavs[{k}])")


def _check_events(m: Mission) -> None:
    g = m.grid
    limits = {"x": g.cols * g.cell_size, "y": g.rows * g.cell_size}
    sysids = {u.sysid for u in m.uavs}
    lost: dict[int, int] = {}
    for k, e in enumerate(m.events):
        path = f"events[{k}]"
        need = EVENT_FIELDS[e.kind]
        for name in ("uavs", "x", "y", "radius", "until"):
            value = getattr(e, name)
            given = value != () if name == "uavs" else value is not None
            if name in need and not given:
                raise _Fail(f"{path}.{name}", f"missing (a {e.kind} event needs "
                            f"{', '.join(need)})")
            if name not in need and given:
                raise _Fail(f"{path}.{name}", f"not used by a {e.kind} event (it takes "
                            f"{', '.join(need)})")
        if e.step > m.steps:
            raise _Fail(f"{path}.step", f"must be <= steps ({m.steps}), got {e.step}")
        if e.kind == "lost" and e.step < 1:
            raise _Fail(f"{path}.step", "must be >= 1 (step 0 is the launch scan), got 0")
        for n, s in enumerate(e.uavs):
            if s not in sysids:
                raise _Fail(f"{path}.uavs[{n}]", f"no UAV has system id {s}")
            if e.kind == "lost":
                if s in lost:
                    raise _Fail(f"{path}.uavs[{n}]", f"UAV {s} is already lost by "
                                f"events[{lost[s]}]")
                lost[s] = k
        if e.until is not None and e.until <= e.step:
            raise _Fail(f"{path}.until", f"must be > step ({e.step}), got {e.until}")
        for axis in ("x", "y"):
            v = getattr(e, axis)
            if v is not None and not 0 <= v < limits[axis]:
                raise _Fail(f"{path}.{axis}", f"{v:g} is outside the area [0, {limits[axis]:g})")


def mission_from_dict(data: Any, source: str = "<mission>") -> Mission:
    """Build and validate a Mission from plain data; errors are prefixed with `source`."""
    try:
        if not isinstance(data, dict):
            raise _Fail("", f"must be a mapping at the top level, got {type(data).__name__}")
        data = dict(data)
        grid = _build(Grid, data.get("grid"), "grid") if "grid" in data else None
        uavs = data.get("uavs")
        if isinstance(uavs, dict):
            extra = sorted(set(uavs) - {"count"})
            if extra:
                raise _Fail(f"uavs.{extra[0]}", "unknown field (a UAV list, or {count: N})")
            count = _number(uavs.get("count"), "uavs.count", int) if "count" in uavs else None
            if count is None:
                raise _Fail("uavs.count", "missing")
            if count < 1 or count > 250:
                raise _Fail("uavs.count", f"must be in [1, 250], got {count}")
            if grid is None:
                raise _Fail("grid", "missing")
            data["uavs"] = _default_uavs(count, grid)
        for key in DEFAULT_SECTIONS:
            if data.get(key) is None:
                data[key] = {}
        mission = _build(Mission, data, "")
        if not mission.name:
            mission = dataclasses.replace(mission, name=Path(source).stem)
        _check_mission(mission)
        _check_events(mission)
        check_budget(mission, source)
        return mission
    except _Fail as exc:
        raise MissionError(f"{source}: {exc}") from None



def check_budget(mission: Mission, source: str = "<mission>",
                 methods: tuple[str, ...] | None = None) -> None:
    """MissionError if flying the mission (with each of `methods`, default its own) is beyond
    this machine's memory or time budget (`swarm_common.limits`, estimated before anything is
    allocated): call again after overriding steps, grid, UAVs or the method."""
    g = mission.grid
    threats = (len(mission.truth.threats) if mission.truth is not None else 0) + sum(
        1 for e in mission.events if e.kind == "threat")
    problem = budget_problem(cols=g.cols, rows=g.rows, cell_size=g.cell_size,
                             radius=mission.sensor.radius, d_t=mission.acoapf.d_t,
                             uavs=len(mission.uavs), steps=mission.steps,
                             methods=methods or (mission.method,), threats=threats,
                             share=mission.acoapf.share == "observations",
                             p_false=mission.sensor.p_false)
    if problem is not None:
        raise MissionError(f"{source}: {problem[0]}: {problem[1]}")


def load_mission(path: str | Path) -> Mission:
    """Read a mission file (or a shipped one by name, see `resolve_mission_path`).

    Raises MissionError naming the file and the field. The file is untrusted: its size,
    nesting, alias expansion and numbers are bounded (`swarm_common.limits`), so any file
    fails fast with one line, never a traceback."""
    path = resolve_mission_path(path)
    try:
        data = load_yaml(read_bounded(path))
    except FileNotFoundError as exc:
        raise MissionError(f"{path}: cannot read: {exc.strerror or exc}"
                           f"{missing_mission_hint(path)}") from None
    except OSError as exc:
        raise MissionError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except LimitError as exc:
        raise MissionError(f"{path}: {exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        first = (str(getattr(exc, "problem", None) or exc).splitlines() or [""])[0]
        raise MissionError(f"{path}: {where}not valid YAML: {first[:120]}") from None
    except RecursionError:
        raise MissionError(f"{path}: nested too deeply") from None
    return mission_from_dict(data, str(path))

