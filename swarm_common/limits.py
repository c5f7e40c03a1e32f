"""What a mission file may ask for: the bounds the loader holds every input to.

A mission file is untrusted input (it may come from anyone, or be `/dev/zero`). Loading
must end in well under a second with little memory, and a mission that loads must be one
this machine can fly: every refusal is a `MissionError` naming the file and the field.

- the file: at most `MAX_FILE_BYTES`, a regular file, UTF-8 text;
- the YAML: at most `MAX_DEPTH` levels of nesting, at most `MAX_NODES` nodes once aliases
  are expanded (a "billion laughs" file is a few hundred bytes that expand to 10^9
  nodes), no alias that refers to itself;
- numbers: finite, floats within `MAX_MAGNITUDE`, integers within `MAX_INT`;
- the grid: at most 65535 cells a side (SEARCH_SCAN's cell_x/cell_y are uint16), the area
  at most `MAX_EXTENT_M` across (the flat-earth frame), a sensor radius and d_T of at most
  127 cells (SEARCH_SCAN's detection offsets are int8);
- the budget: what flying the mission would take here, estimated from the product of grid
  cells, UAVs, steps, footprint and threats before anything is allocated (`estimate`): at
  most `MEMORY_BUDGET_BYTES` of memory and `TIME_BUDGET_S` of a headless run. Each
  coefficient below was measured (tracemalloc, a timed headless run) and rounded up; the
  memory counts every grid-sized array a UAV's agent holds, the largest grid-wide scratch
  array a step makes, the record a run keeps per decision (with its scans' detections) and
  the exports made from it.

Pure: no I/O here except reading the file, bounded, in `read_bounded`.
"""

from __future__ import annotations

import math
import os
import reprlib
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "MAX_CELLS_A_SIDE",
    "MAX_DEPTH",
    "MAX_EXTENT_M",
    "MAX_FILE_BYTES",
    "MAX_FOOTPRINT_CELLS",
    "MAX_INT",
    "MAX_MAGNITUDE",
    "MAX_NODES",
    "MEMORY_BUDGET_BYTES",
    "TIME_BUDGET_S",
    "Estimate",
    "LimitError",
    "budget_problem",
    "estimate",
    "footprint_cells",
    "load_yaml",
    "printable",
    "read_bounded",
    "short",
]

MAX_FILE_BYTES = 256 * 1024  # paper.yaml, every field commented, is 6 KB
MAX_DEPTH = 32  # the schema nests 4 deep
MAX_NODES = 100_000  # a list of 10^4 targets is ~3 * 10^4 nodes
MAX_MAGNITUDE = 1e12  # no length, speed, time or gain of a mission comes near it
MAX_INT = 2**53  # exactly representable as a float, so sums and products stay exact
MAX_CELLS_A_SIDE = 65535  # SEARCH_SCAN cell_x / cell_y are uint16
MAX_EXTENT_M = 2_000_000.0  # the flat-earth frame of swarm_common.geo is meant for areas
MAX_FOOTPRINT_CELLS = 127  # SEARCH_SCAN detection offsets are int8

# ---- the budget (see `estimate`): what a mission may cost here
MEMORY_BUDGET_BYTES = 4 * 1024**3
TIME_BUDGET_S = 1800.0  # half an hour of a headless run
# Bytes a cell that each UAV's agent holds, by method (tracemalloc, a 1000 x 1000 grid). The
# ant's maps: float32 log-odds, int32 stamps (tau < 1), bool confirmed, float32 pheromone,
# bool searched (14 B); sweep adds float32 strip weights (two), a bool blocked map and a
# float32 route (23 B measured).
MAP_BYTES = {"sweep": 32}
MAP_BYTES_DEFAULT = 16
# The largest grid-wide scratch array a step makes, one agent at a time: sweep's frontier
# goal (int64 indices and float64 values: 76 B a cell measured), the view's maps.
SCRATCH_CELL_BYTES = 96
# Grid-sized arrays of the run itself: the world's targets, the coverage of the summary and
# of the live search, the view's int64 step map.
SHARED_CELL_BYTES = 16
# The lane baselines keep their lane cells as Python tuples in a list and a set (~140 B a
# lane cell measured); 'lawnmower-replan' may hold every lost strip's cells in each agent.
ROUTE_BYTES = 160
LANE_METHODS = ("lawnmower-lanes", "lawnmower-replan")
# The record of one decision (a UAV's step: cell, rule, scan; ~700 B measured) and the
# summary's per-step arrays.
DECISION_BYTES = 1024
# The record keeps each scan's detections (the exports read them): about p_false of its
# footprint, ~110 B a detected cell measured (a tuple of two ints in a tuple)
DETECTION_BYTES = 128
# The exports (demo always, the others with --export): each searched cell a polygon merged by
# shapely (~1.05 KB a searched cell measured, 160,000 cells 58 % searched), int64 evidence
# maps (24 B a cell), every scan's footprint at once (17 B a cell of it); ~40 us of CPU a
# searched cell. The searched cells are at most the cells, and at most the footprints flown.
EXPORT_SEARCHED_BYTES = 1280
EXPORT_CELL_BYTES = 24
EXPORT_FOOTPRINT_BYTES = 17
EXPORT_SEARCHED_S = 4.0e-5
# Seconds of one decision, by method: sweep 0.6 - 1.0 ms on the paper's mission, the paper's
# rules and the baselines 0.2 - 0.5 ms.
DECISION_S = {"sweep": 1.0e-3}
DECISION_S_DEFAULT = 0.5e-3
OBSERVED_CELL_S = 1.0e-7  # per footprint cell an agent takes in (its scan, its neighbours')
# per threat an agent knows, per decision: sweep 40 - 60 us (its routes and blocked map), the
# paper's rules 3 us (the admissible moves)
THREAT_S = {"sweep": 6.0e-5}
THREAT_S_DEFAULT = 5.0e-6
THREAT_CELL_S = 1.0e-8  # sweep's blocked map, redone over every cell for each threat learned
GRID_CELL_S = 5.0e-8  # per cell, per UAV: the maps made and filled (measured 4.5e-8 CPU s)
STRIP_CELL_S = 2.0e-9  # sweep, per cell per step: its strip read for what is left


class LimitError(ValueError):
    """An input beyond a bound: `path` is the field ('' for the whole file)."""

    def __init__(self, path: str, message: str):
        super().__init__(f"{path}: {message}" if path else message)
        self.path = path
        self.message = message


_REPR = reprlib.Repr()  # keyword arguments only from Python 3.12
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 6, 6, 4
_REPR.maxstring, _REPR.maxlong, _REPR.maxother = 50, 40, 50


def short(value: Any) -> str:
    """repr(value) cut short (reprlib), so an error message stays one short line."""
    return _REPR.repr(value)


def printable(text: str, limit: int = 80) -> str:
    """`text` as a terminal or a log may show it: every character Python does not count as
    printable (control characters, line separators, bidirectional marks...) escaped as
    \\xNN or \\uNNNN, and cut to `limit` characters, saying how long it was."""
    cut = len(text) > limit
    shown = "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                    for c in text[:limit])
    return f"{shown}... ({len(text)} characters)" if cut else shown


def read_bounded(path: Path) -> str:
    """The text of a regular file of at most MAX_FILE_BYTES; LimitError or OSError if not."""
    with open(path, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise LimitError("", "not a regular file")
        if st.st_size > MAX_FILE_BYTES:
            raise LimitError("", f"{st.st_size} bytes, more than the {MAX_FILE_BYTES} a "
                                 "mission file may have")
        data = f.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise LimitError("", f"more than the {MAX_FILE_BYTES} bytes a mission file may have")
    if b"\x00" in data:
        raise LimitError("", "not a text file (NUL bytes)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise LimitError("", f"not UTF-8 text (byte {exc.start})") from None


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader with a nesting limit; node counting happens after composing."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise LimitError("", f"line {mark.line + 1}: nested more than {MAX_DEPTH} "
                                     "levels deep")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def compose_mapping_node(self, anchor):
        """A mapping whose keys are unique, as YAML requires (PyYAML keeps the last): a key
        given twice is refused naming both lines. Checked as composed, before `<<` merges
        are flattened in: a merged key may be given again (that is what a merge is for)."""
        node = super().compose_mapping_node(anchor)
        first: dict[Any, Any] = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge" or \
                    not isinstance(key_node, yaml.ScalarNode):
                continue
            key = self.construct_object(key_node)
            earlier = first.setdefault(key, key_node)
            if earlier is not key_node:
                raise LimitError("", f"{short(key)} is given twice, at lines "
                                     f"{earlier.start_mark.line + 1} and "
                                     f"{key_node.start_mark.line + 1} (a key may be given "
                                     "once)")
        return node


def _expanded_size(root) -> int:
    """Nodes of the document with every alias expanded; LimitError past MAX_NODES or on a
    node that contains itself. Shared (aliased) nodes are sized once, so this is linear in
    the file, not in the expansion."""
    sizes: dict[int, int] = {}
    busy: set[int] = set()
    stack: list[tuple[Any, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if key in sizes:
            continue
        if isinstance(node, yaml.ScalarNode):
            sizes[key] = 1
            continue
        kids = ([c for pair in node.value for c in pair] if isinstance(node, yaml.MappingNode)
                else list(node.value))
        if not children_done:
            if key in busy:
                mark = node.start_mark
                raise LimitError("", f"line {mark.line + 1}: an alias refers to itself")
            busy.add(key)
            stack.append((node, True))
            for c in kids:
                if id(c) in busy and id(c) not in sizes:
                    mark = c.start_mark
                    raise LimitError("", f"line {mark.line + 1}: an alias refers to itself")
                stack.append((c, False))
            continue
        busy.discard(key)
        total = 1 + sum(sizes[id(c)] for c in kids)
        if total > MAX_NODES:
            raise LimitError("", f"line {node.start_mark.line + 1}: expands to more than "
                                 f"{MAX_NODES} YAML nodes (aliases)")
        sizes[key] = total
    return sizes[id(root)]


def load_yaml(text: str) -> Any:
    """yaml.safe_load with the bounds above. yaml.YAMLError for bad YAML, LimitError for
    YAML beyond the bounds."""
    loader = _BoundedLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_size(node)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def footprint_cells(radius_cells: float) -> int:
    """Cells whose centre lies within `radius_cells` of a cell's centre (the footprint of
    `swarm_common.grid.footprint_offsets`, counted without numpy)."""
    r2 = radius_cells * radius_cells + 1e-9
    n = int(math.floor(radius_cells + 1e-9))
    return sum(2 * math.isqrt(int(math.floor(r2 - i * i))) + 1 for i in range(-n, n + 1))


@dataclass(frozen=True)
class Estimate:
    """What one headless run of a mission takes here, before it starts: `memory` (bytes) and
    `seconds`, each with its parts as (amount, the fields it grows with, what it is)."""

    memory: float
    seconds: float
    memory_parts: tuple[tuple[float, str, str], ...]
    time_parts: tuple[tuple[float, str, str], ...]


def estimate(*, cols: int, rows: int, cell_size: float, radius: float, d_t: float, uavs: int,
             steps: int, method: str = "sweep", threats: int = 0, share: bool = True,
             p_false: float = 0.1) -> Estimate:
    """Memory and time of one run of `method`, from the product of grid cells, UAVs, steps,
    footprint and threats; no array is made (the coefficients are the constants above)."""
    cells = cols * rows
    decisions = (steps + 1) * uavs
    plural = "s" if uavs != 1 else ""
    per_uav = MAP_BYTES.get(method, MAP_BYTES_DEFAULT)
    per_run = SHARED_CELL_BYTES + SCRATCH_CELL_BYTES
    footprint = footprint_cells(radius / cell_size)
    detected = footprint * p_false
    searched = min(cells, decisions * footprint)
    memory = [
        (cells * (uavs * per_uav + per_run), "grid.cols, grid.rows, uavs",
         f"{cols} x {rows} cells for {uavs} UAV{plural} ({method}: {per_uav} B a cell for "
         f"each UAV's maps, {per_run} B a cell for the run's own and its scratch)"),
        (decisions * DECISION_BYTES, "steps, uavs",
         f"{steps} steps x {uavs} UAV{plural} = {decisions:.3g} decisions (about "
         f"{DECISION_BYTES} B of record each)"),
        (decisions * detected * DETECTION_BYTES, "steps, uavs, sensor.radius, sensor.p_false",
         f"{decisions:.3g} scans kept with about {detected:.3g} detections each ({footprint} "
         f"footprint cells at P_F {p_false:g})"),
        (searched * EXPORT_SEARCHED_BYTES + cells * EXPORT_CELL_BYTES
         + decisions * footprint * EXPORT_FOOTPRINT_BYTES, "grid.cols, grid.rows, steps, uavs",
         f"the exports: up to {searched:.3g} searched cells as polygons (about "
         f"{EXPORT_SEARCHED_BYTES} B each)"),
    ]
    if method in LANE_METHODS:
        lane_every = max(2 * int(math.floor(radius / cell_size + 1e-9)), 1)
        copies = 1 + (uavs if method == "lawnmower-replan" else 0)
        memory.append((cells / lane_every * ROUTE_BYTES * copies,
                       "grid.cols, grid.rows, sensor.radius",
                       f"{method}: {cols} x {rows} cells in lanes every {lane_every} cells "
                       f"(about {ROUTE_BYTES} B a lane cell, {copies} copies)"))
    reach = footprint_cells(d_t / cell_size)
    hearers = uavs if share else 1
    base = DECISION_S.get(method, DECISION_S_DEFAULT)
    per_threat = THREAT_S.get(method, THREAT_S_DEFAULT)
    time = [
        (decisions * base, "steps, uavs",
         f"{steps} steps x {uavs} UAV{plural} = {decisions:.3g} decisions at about "
         f"{base * 1e3:g} ms ({method})"),
        (decisions * OBSERVED_CELL_S * (footprint * hearers + reach),
         "steps, uavs, sensor.radius",
         f"{decisions:.3g} decisions, each taking in {footprint} footprint cells from "
         f"{hearers} UAV{'s' if hearers != 1 else ''} and looking over {reach}"),
        (cells * (uavs * GRID_CELL_S + (steps * STRIP_CELL_S if method == "sweep" else 0)),
         "grid.cols, grid.rows, uavs",
         f"the maps of {cols} x {rows} cells for {uavs} UAV{plural}"),
    ]
    time.append((searched * EXPORT_SEARCHED_S, "grid.cols, grid.rows, steps, uavs",
                 f"the exports: up to {searched:.3g} searched cells merged"))
    if threats:
        time.append((decisions * threats * per_threat, "truth.threats, steps, uavs",
                     f"{decisions:.3g} decisions x {threats} threats"))
        if method == "sweep":
            time.append((uavs * cells * threats * min(threats, steps + 1) * THREAT_CELL_S,
                         "truth.threats, grid.cols, grid.rows",
                         f"{threats} threats, each redrawn over {cols} x {rows} cells for "
                         f"{uavs} UAV{plural}"))
    return Estimate(memory=sum(m for m, _, _ in memory), seconds=sum(t for t, _, _ in time),
                    memory_parts=tuple(memory), time_parts=tuple(time))


def budget_problem(*, cols: int, rows: int, cell_size: float, radius: float, d_t: float,
                   uavs: int, steps: int, methods: tuple[str, ...] = ("sweep",),
                   threats: int = 0, share: bool = True,
                   p_false: float = 0.1) -> tuple[str, str] | None:
    """(fields, complaint) for a mission beyond what can be flown here, or None. Each of
    `methods` is estimated (a benchmark runs them all); the one furthest over the budget,
    memory or time, is reported, naming the fields its largest part grows with."""
    for name, n in (("grid.cols", cols), ("grid.rows", rows)):
        if n > MAX_CELLS_A_SIDE:
            return name, (f"must be <= {MAX_CELLS_A_SIDE} (SEARCH_SCAN cells are uint16), "
                          f"got {n}")
    for name, n in (("grid.cols", cols), ("grid.rows", rows)):
        if n * cell_size > MAX_EXTENT_M:
            return "grid.cell_size", (f"{n} cells of {cell_size:g} m make an area "
                                      f"{n * cell_size / 1000:.6g} km across; at most "
                                      f"{MAX_EXTENT_M / 1000:g} km ({name})")
    for name, r in (("sensor.radius", radius), ("acoapf.d_t", d_t)):
        if r / cell_size > MAX_FOOTPRINT_CELLS:
            return name, (f"{r:g} m is {r / cell_size:.3g} cells; at most "
                          f"{MAX_FOOTPRINT_CELLS} cells ({MAX_FOOTPRINT_CELLS * cell_size:g} m)")
    worst: tuple[float, str, str] | None = None
    for method in methods:
        e = estimate(cols=cols, rows=rows, cell_size=cell_size, radius=radius, d_t=d_t,
                     uavs=uavs, steps=steps, method=method, threats=threats, share=share,
                     p_false=p_false)
        for over, total, parts, unit, budget in (
                (e.memory / MEMORY_BUDGET_BYTES, e.memory, e.memory_parts, _bytes,
                 _bytes(MEMORY_BUDGET_BYTES) + " of memory"),
                (e.seconds / TIME_BUDGET_S, e.seconds, e.time_parts, _duration,
                 _duration(TIME_BUDGET_S) + " of a headless run")):
            if over > 1 and (worst is None or over > worst[0]):
                _, fields, what = max(parts)
                verb = "need" if unit is _bytes else "take"
                worst = (over, fields, f"{what}: {verb} about {unit(total)}; the budget is "
                                       f"{budget}")
    return None if worst is None else (worst[1], worst[2])


def _duration(s: float) -> str:
    for unit, size in (("d", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if s >= size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.2g} s"


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    raise AssertionError("unreachable")
