"""The mission schema's field helpers: a default, a one-line reason and a check per field.

A check takes the value and returns None when it is fine, or the complaint (`must be > 0`).
The loader (`swarm_common.mission.load`) runs it on every value it builds and adds the file,
the field and the value: `missions/x.yaml: truth.threats[2].radius: must be > 0, got -5.0`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import field
from typing import Any

__all__ = ["Check", "between", "ge", "gt", "one_of", "opt", "req"]

Check = Callable[[Any], str | None]
"""Takes a field's value; None when it is fine, else the complaint."""


def gt(lo: float) -> Check:
    """The value must be > `lo`."""
    return lambda v: None if v > lo else f"must be > {lo:g}"


def ge(lo: float) -> Check:
    """The value must be >= `lo`."""
    return lambda v: None if v >= lo else f"must be >= {lo:g}"


def between(lo: float, hi: float, *, open_lo: bool = False, open_hi: bool = False) -> Check:
    """The value must lie in [lo, hi], either end open on request."""

    def check(v):
        ok_lo = v > lo if open_lo else v >= lo
        ok_hi = v < hi if open_hi else v <= hi
        if ok_lo and ok_hi:
            return None
        left = "(" if open_lo else "["
        right = ")" if open_hi else "]"
        return f"must be in {left}{lo:g}, {hi:g}{right}"

    return check


def one_of(*choices: Any) -> Check:
    """The value must be one of `choices`."""
    return lambda v: None if v in choices else f"must be one of {', '.join(map(str, choices))}"


def opt(default: Any, doc: str, check: Check | None = None) -> Any:
    """A field with a default, a one-line reason and an optional check."""
    return field(default=default, metadata={"doc": doc, "check": check})


def req(doc: str, check: Check | None = None) -> Any:
    """A required field."""
    return field(metadata={"doc": doc, "check": check})
