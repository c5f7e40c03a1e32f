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
- the budget: the agents' maps within `MAP_BUDGET_BYTES` of memory and the decisions
  (steps x UAVs) within `DECISION_BUDGET`, i.e. about an hour of a headless run at the
  measured ~0.25 ms per UAV step (`benchmarks/RESULTS.md`).

Pure: no I/O here except reading the file, bounded, in `read_bounded`.
"""

from __future__ import annotations

import os
import reprlib
import stat
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "BYTES_PER_CELL_PER_UAV",
    "DECISION_BUDGET",
    "MAP_BUDGET_BYTES",
    "MAX_CELLS_A_SIDE",
    "MAX_DEPTH",
    "MAX_EXTENT_M",
    "MAX_FILE_BYTES",
    "MAX_FOOTPRINT_CELLS",
    "MAX_INT",
    "MAX_MAGNITUDE",
    "MAX_NODES",
    "LimitError",
    "budget_problem",
    "load_yaml",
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
# each agent keeps a float32 log-odds map, an int32 stamp map (tau < 1), a bool confirmed
# map, a float32 pheromone map and a bool searched map (14 bytes a cell); the vectorised
# updates make temporaries of the same size, so budget twice that and a bit
BYTES_PER_CELL_PER_UAV = 32
MAP_BUDGET_BYTES = 4 * 1024**3
DECISION_BUDGET = 10_000_000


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


def budget_problem(*, cols: int, rows: int, cell_size: float, radius: float, d_t: float,
                   uavs: int, steps: int) -> tuple[str, str] | None:
    """(field, complaint) for a mission beyond what can be flown here, or None."""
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
    need = cols * rows * (uavs * BYTES_PER_CELL_PER_UAV + 8)
    if need > MAP_BUDGET_BYTES:
        return "grid", (f"{cols} x {rows} cells for {uavs} UAVs need about "
                        f"{_bytes(need)} of maps; the budget is {_bytes(MAP_BUDGET_BYTES)}")
    if steps * uavs > DECISION_BUDGET:
        return "steps", (f"{steps} steps x {uavs} UAVs = {steps * uavs:.3g} decisions; the "
                         f"budget is {DECISION_BUDGET:.0e} (about an hour headless)")
    return None


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    raise AssertionError("unreachable")
