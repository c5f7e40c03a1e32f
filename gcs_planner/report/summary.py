"""The one summary of a search mission, shared by headless runs, live runs and replays.

`summarize(record, truth)` turns a `MissionRecord` into a flat, JSON-ready dict. Figures:

- coverage: fraction of cells inside the footprint of at least one scan by the last step
  (Eq. 2); coverage_curve[k] the same after step k, for k = 0 (launch scans) .. steps.
- targets_total / targets_found / false_targets: true targets lying in a cell some UAV's
  agent confirmed, and confirmed cells holding none. Needs the truth.
- threat_incursions: entries of a UAV's path into a threat disc (one per entry, per UAV and
  threat). Needs the truth.
- min_separation_m / collisions: closest approach of any two UAVs flying their steps as
  straight lines at the same time, and how many times a pair came closer than d_min (the
  G_c constraint of Eq. 4).
- targets_confirmed: the same count as targets_found (the name says what it counts);
  targets_sighted: true targets that lay inside the footprint of at least one scan (taken
  once the target existed), i.e. that some UAV could have confirmed; target_confirm_steps:
  per target, in truth order (pop-up targets after the truth's own), the step at which some
  agent first confirmed its cell, or None. Need the truth.
- turns_beyond_limit: moves that turned more than the mission's theta_max from the UAV's
  previous move (or its launch heading), which the agents do only when nothing else is
  admissible; holds: decisions that kept the UAV on its cell.
- paths: every UAV's cell at each step ({sysid: [[i, j], ...]}, index = step) and
  lost_steps ({sysid: step or None}), so a run can be scored without this code.
- stopped_at_step (only for a run stopped before its end: a Ctrl-C'd demo or run): the last
  step any UAV scanned; coverage and its curve then end there, claiming nothing after it.
Pop-up targets and threats (`events`, the mission's) count from the step they appear.
Truth-based figures are None when no truth is given. Nothing here reads a clock, so the
same record gives the same summary, to the bit.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence

import numpy as np

from gcs_planner.report.record import MissionRecord
from swarm_common.grid import footprint_offsets
from swarm_common.limits import printable
from swarm_common.mission import Event, Target, Threat, Truth

__all__ = ["SUMMARY_KEYS", "coverage_curve", "format_summary", "method_label", "stopped_step",
           "summarize"]

SUMMARY_KEYS = (
    "mission", "coverage", "coverage_curve", "targets_total", "targets_found",
    "false_targets", "threat_incursions", "collisions", "min_separation_m", "steps",
    "vehicles", "vehicles_lost", "seed", "case", "method", "decisions", "confirmed_cells",
    "targets_confirmed", "targets_sighted", "target_confirm_steps", "turns_beyond_limit",
    "holds", "paths", "lost_steps",
)

_RULE_NAMES = {0: "heuristic", 1: "deterministic", 2: "escape", 3: "hold"}


def coverage_curve(record: MissionRecord) -> list[float]:
    """Fraction of cells searched after each step 0..steps (Eq. 2)."""
    seen = np.zeros((record.cols, record.rows), dtype=bool)
    by_step: dict[int, list] = {}
    for s in record.scans:
        by_step.setdefault(s.step, []).append(s)
    offsets: dict[float, tuple[np.ndarray, np.ndarray]] = {}
    curve = []
    count = 0
    for k in range(record.steps + 1):
        for s in by_step.get(k, ()):
            if s.radius not in offsets:
                offsets[s.radius] = footprint_offsets(s.radius, record.cell_size)
            oi, oj = offsets[s.radius]
            i, j = oi + s.cell[0], oj + s.cell[1]
            keep = (i >= 0) & (i < record.cols) & (j >= 0) & (j < record.rows)
            i, j = i[keep], j[keep]
            new = ~seen[i, j]
            count += int(np.count_nonzero(new))
            seen[i[new], j[new]] = True
        curve.append(count / seen.size)
    return curve


def stopped_step(record: MissionRecord) -> int | None:
    """For a run stopped before its end, the last step any UAV scanned (0 if none did): the
    summary's curve ends there. None for a run that went to its end."""
    if not record.stopped:
        return None
    last = max((s.step for s in record.scans), default=0)
    return last if last < record.steps else None


def _positions(record: MissionRecord) -> tuple[list[int], np.ndarray]:
    """(sysids, array [steps+1, n, 2] of cell-centre metres, NaN where a UAV was not)."""
    sysids = sorted(record.vehicles)
    pos = np.full((record.steps + 1, len(sysids), 2), np.nan)
    for n, s in enumerate(sysids):
        for k, cell in enumerate(record.vehicles[s].path[: record.steps + 1]):
            pos[k, n] = ((cell[0] + 0.5) * record.cell_size, (cell[1] + 0.5) * record.cell_size)
    return sysids, pos


def _separation(record: MissionRecord, pos: np.ndarray) -> tuple[float | None, int]:
    n = pos.shape[1]
    if n < 2:
        return None, 0
    a, b = np.triu_indices(n, 1)
    best = math.inf
    violating = np.zeros(a.size, dtype=bool)
    collisions = 0
    for k in range(pos.shape[0]):
        r0 = pos[k, a] - pos[k, b]
        if k + 1 < pos.shape[0]:
            nxt = pos[k + 1, a] - pos[k + 1, b]
            # a UAV that stops (lost, or the end) is held at its last place for that step
            nxt = np.where(np.isnan(nxt), r0, nxt)
        else:
            nxt = r0
        v = nxt - r0
        vv = np.einsum("ij,ij->i", v, v)
        t = np.where(vv > 0, np.clip(-np.einsum("ij,ij->i", r0, v) / np.where(vv > 0, vv, 1),
                                     0.0, 1.0), 0.0)
        d = np.hypot(*(r0 + t[:, None] * v).T)
        alive = ~np.isnan(d)
        if alive.any():
            best = min(best, float(d[alive].min()))
        close = alive & (d < record.d_min - 1e-9)
        collisions += int(np.count_nonzero(close & ~violating))
        violating = close
    return (None if best == math.inf else best), collisions


def _incursions(pos: np.ndarray, truth: Truth, since: Sequence[int] = ()) -> int:
    """Entries into threat discs along the straight segments between steps; threat k counts
    from step since[k] on (a pop-up threat; 0 when not given)."""
    if pos.shape[0] > 1:
        p, q = pos[:-1], pos[1:]
        q = np.where(np.isnan(q), p, q)
    else:
        p = q = pos
    seg = q - p
    ss = np.einsum("knd,knd->kn", seg, seg)
    count = 0
    for k, t in enumerate(truth.threats):
        c = np.array([t.x, t.y])
        with np.errstate(invalid="ignore"):
            u = np.einsum("knd,knd->kn", c - p, seg) / np.where(ss > 0, ss, 1.0)
        u = np.clip(np.nan_to_num(u), 0.0, 1.0)
        closest = p + u[..., None] * seg
        d = np.hypot(closest[..., 0] - c[0], closest[..., 1] - c[1])
        inside = np.nan_to_num(d, nan=np.inf) < t.radius
        entered = inside & ~np.vstack([np.zeros((1, inside.shape[1]), bool), inside[:-1]])
        if k < len(since) and since[k] > 0:
            # segment k runs from step k to k + 1; a UAV a threat pops up on has not entered it
            entered[: since[k]] = False
        count += int(np.count_nonzero(entered))
    return count


def _with_popups(truth: Truth, events: Sequence[Event]) -> tuple[Truth, list[int], list[int]]:
    """The truth with the pop-up targets and threats appended, and from which step each
    target and each threat exists."""
    targets = [(t, 0) for t in truth.targets] + [
        (Target(x=e.x, y=e.y), e.step) for e in events if e.kind == "target"]
    threats = [(t, 0) for t in truth.threats] + [
        (Threat(x=e.x, y=e.y, radius=e.radius), e.step) for e in events if e.kind == "threat"]
    full = Truth(targets=tuple(t for t, _ in targets), threats=tuple(t for t, _ in threats),
                 lethal=truth.lethal)
    return full, [k for _, k in targets], [k for _, k in threats]


def _sighted(record: MissionRecord, cells: list[tuple[int, int]], since: list[int]) -> int:
    """How many of the target cells lay inside some scan's footprint, taken once they existed."""
    if not cells or not record.scans:
        return 0
    tc = np.array(cells, dtype=np.int64)
    seen = np.zeros(len(cells), dtype=bool)
    by_radius: dict[float, list] = {}
    for s in record.scans:
        by_radius.setdefault(s.radius, []).append(s)
    start = np.array(since, dtype=np.int64)
    for radius, scans in by_radius.items():
        oi, oj = footprint_offsets(radius, record.cell_size)
        n = int(max(np.abs(oi).max(), np.abs(oj).max()))
        mask = np.zeros((2 * n + 1, 2 * n + 1), dtype=bool)
        mask[oi + n, oj + n] = True
        # scans x targets pairs, in chunks of about a million (a long mission with many
        # targets must not make one array of every pair)
        chunk = max(1, (1 << 20) // len(cells))
        for k in range(0, len(scans), chunk):
            part = scans[k: k + chunk]
            sc = np.array([s.cell for s in part], dtype=np.int64)
            st = np.array([s.step for s in part], dtype=np.int64)
            d = tc[None, :, :] - sc[:, None, :]  # [scans, targets, 2]
            near = (np.abs(d[..., 0]) <= n) & (np.abs(d[..., 1]) <= n)
            inside = np.zeros(near.shape, dtype=bool)
            inside[near] = mask[d[..., 0][near] + n, d[..., 1][near] + n]
            inside &= st[:, None] >= start[None, :]
            seen |= inside.any(axis=0)
    return int(np.count_nonzero(seen))


def _turns_and_holds(record: MissionRecord) -> tuple[int, int]:
    """Moves turning more than theta_max from the previous move; decisions to stay put."""
    turns = holds = 0
    limit = record.theta_max + 1e-6
    for v in record.vehicles.values():
        heading = None if v.heading is None else math.radians(v.heading)
        moves = len(v.rules)  # decisions made; path[k + 1] is where decision k led
        for k in range(min(moves, len(v.path) - 1)):
            (a, b), (c, d) = v.path[k], v.path[k + 1]
            if (a, b) == (c, d):
                holds += 1
                continue
            h = math.atan2(c - a, d - b)  # clockwise from north, as headings are
            if heading is not None:
                turn = abs((math.degrees(h - heading) + 180.0) % 360.0 - 180.0)
                if turn > limit:
                    turns += 1
            heading = h
    return turns, holds


def summarize(record: MissionRecord, truth: Truth | None = None,
              tracks: dict | None = None, events: Sequence[Event] = ()) -> dict:
    """The summary of one mission (see the module docstring for each figure).

    `tracks` (live run and replay: each vehicle's reported positions) adds a `flight` block
    of figures about what was flown rather than decided (`gcs_planner.report.flight`). `events`
    (the mission's) adds its pop-up targets and threats to the truth, from their step on.
    """
    curve = coverage_curve(record)
    stopped_at = stopped_step(record)
    if stopped_at is not None:
        curve = curve[: stopped_at + 1]
    _, pos = _positions(record)
    min_sep, collisions = _separation(record, pos)
    confirmed = sorted({tuple(c) for _, _, c in record.confirmations})
    decisions = Counter()
    for v in record.vehicles.values():
        decisions.update(_RULE_NAMES.get(r, str(r)) for r in v.rules)
    out = {
        "mission": record.name,
        "coverage": curve[-1],
        "coverage_curve": curve,
        "targets_total": None,
        "targets_found": None,
        "false_targets": None,
        "threat_incursions": None,
        "collisions": collisions,
        "min_separation_m": min_sep,
        "steps": record.steps,
        "vehicles": len(record.vehicles),
        "vehicles_lost": sum(1 for v in record.vehicles.values() if v.lost_step is not None),
        "seed": record.seed,
        "case": record.case,
        "method": record.method,
        "decisions": {name: decisions.get(name, 0) for name in _RULE_NAMES.values()},
        "confirmed_cells": [list(c) for c in confirmed],
    }
    if stopped_at is not None:
        out["stopped_at_step"] = stopped_at
    turns, holds = _turns_and_holds(record)
    out.update({
        "targets_confirmed": None,
        "targets_sighted": None,
        "target_confirm_steps": None,
        "turns_beyond_limit": turns,
        "holds": holds,
        "paths": {str(s): [list(c) for c in v.path] for s, v in sorted(record.vehicles.items())},
        "lost_steps": {str(s): v.lost_step for s, v in sorted(record.vehicles.items())},
    })
    if truth is not None:
        truth, target_since, threat_since = _with_popups(truth, events)
        cs = record.cell_size
        cells = [(math.floor(t.x / cs), math.floor(t.y / cs)) for t in truth.targets]
        target_cells = Counter(cells)
        conf = set(confirmed)
        out["targets_total"] = len(truth.targets)
        out["targets_found"] = sum(n for c, n in target_cells.items() if c in conf)
        out["false_targets"] = sum(1 for c in conf if c not in target_cells)
        out["threat_incursions"] = _incursions(pos, truth, threat_since)
        first: dict[tuple[int, int], int] = {}
        for step, _, c in record.confirmations:
            c = tuple(c)
            first[c] = min(step, first.get(c, step))
        out["targets_confirmed"] = out["targets_found"]
        out["targets_sighted"] = _sighted(record, cells, target_since)
        out["target_confirm_steps"] = [first.get(c) for c in cells]
    if tracks is not None:
        from gcs_planner.report.flight import flight_figures

        out["flight"] = flight_figures(tracks, truth, record.d_min)
    return out


def method_label(summary: dict) -> str:
    """The method flown, as figures and exports name it: `sweep`, `ACOAPF case 2`, ..."""
    method = summary.get("method", "acoapf")
    return f"ACOAPF case {summary['case']}" if method == "acoapf" else method


def format_summary(summary: dict) -> str:
    """A few readable lines of a summary (the JSON holds everything)."""

    def pct(v):
        return "n/a" if v is None else f"{100.0 * v:.2f} %"

    curve = summary["coverage_curve"]
    marks = [k for k in (50, 100, 200) if k < len(curve)]
    stopped = summary.get("stopped_at_step")
    lines = [
        f"mission {printable(str(summary['mission']))}: {method_label(summary)}, "
        f"seed {summary['seed']}, "
        f"{summary['vehicles']} UAVs, {summary['steps']} steps"
        + ("" if stopped is None else f", STOPPED at step {stopped} (nothing after it)"),
        f"  coverage        {pct(summary['coverage'])}"
        + ("  (" + ", ".join(f"step {k}: {pct(curve[k])}" for k in marks) + ")" if marks else ""),
    ]
    if summary.get("targets_total") is not None:
        lines.append(f"  targets found   {summary['targets_found']} of {summary['targets_total']}"
                     f"   false targets {summary['false_targets']}"
                     + (f"   sighted {summary['targets_sighted']}"
                        if summary.get("targets_sighted") is not None else ""))
        lines.append(f"  incursions      {summary['threat_incursions']}")
    else:
        lines.append(f"  confirmed cells {len(summary['confirmed_cells'])} (no truth to score)")
    sep = summary["min_separation_m"]
    lines.append(f"  collisions      {summary['collisions']}   min separation "
                 + ("n/a" if sep is None else f"{sep:.0f} m"))
    d = summary["decisions"]
    lines.append("  decisions       " + ", ".join(f"{k} {v}" for k, v in d.items()))
    if "turns_beyond_limit" in summary:
        lines.append(f"  turns > limit   {summary['turns_beyond_limit']}   holds "
                     f"{summary['holds']}")
    if summary.get("vehicles_lost"):
        lines.append(f"  vehicles lost   {summary['vehicles_lost']}")
    f = summary.get("flight")
    if f:
        sep = f["flown_min_separation_m"]
        inc = f["flown_threat_incursions"]
        moving = f.get("flown_moving_s")
        lines.append(f"  flown           {f['flown_distance_km']:.1f} km"
                     + ("" if moving is None else f" in {moving:.0f} s moving")
                     + ", closest approach "
                     + ("n/a" if sep is None else f"{sep:.1f} m")
                     + f", separation losses {f['flown_separation_violations']}"
                     + ("" if inc is None else f", threat entries {inc}"))
    return "\n".join(lines)
