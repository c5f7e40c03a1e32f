"""Monte-Carlo comparison: Case 1, Case 2 and the baselines on the same worlds.

Every method flies the same mission (same ground truth) for seeds 1..N; a seed fixes the
sensor noise and the tie-breaking, so method X and method Y at seed s see the same noise
stream per vehicle. Runs are independent, so they are spread over the machine's cores
(a local process pool) or over a Dask cluster (`scheduler="tcp://HOST:PORT"`, the
`distributed` package); either way each run is the same pure function of (mission, method,
seed), so the figures are the same to the bit.

A study (`run_study`) is missions x parameter values (`sweep`) x methods x seeds; its rows
carry the mission's label, and `study_tables` gives one table per mission (and value).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcs_planner.offline.headless import simulate
from swarm_common.limits import printable
from swarm_common.mission import (
    Mission,
    MissionError,
    load_mission,
    mission_from_dict,
    mission_to_dict,
)

__all__ = ["METHODS", "PAPER", "bench_figure", "checkpoints", "load_missions", "markdown_table",
           "parse_sweep", "run_bench", "run_study", "study_tables"]


@dataclass(frozen=True)
class Method:
    label: str
    method: str
    case: int


# Every method a benchmark runs, in table order (one line each: a new method is one more).
METHODS = (
    Method("Sweep (ours, default)", "sweep", 2),
    Method("ACOAPF Case 1", "acoapf", 1),
    Method("ACOAPF Case 2", "acoapf", 2),
    Method("Lawnmower", "lawnmower", 2),
    Method("Lawnmower, lanes", "lawnmower-lanes", 2),
    Method("Lawnmower, re-plan", "lawnmower-replan", 2),
    Method("Random walk", "random", 2),
)

# The paper's Section 3: one run each, coverage after 200 steps and targets found.
PAPER = {
    "Paper Case 1": {"coverage@200": 0.7721, "targets_found": 16},
    "Paper Case 2": {"coverage@200": 0.8554, "targets_found": 18},
}


def checkpoints(steps: int) -> list[int]:
    marks = [k for k in (50, 100, 200) if k <= steps]
    return marks if steps in marks else marks + [steps]


_ROW_KEYS = ("targets_found", "targets_total", "false_targets", "threat_incursions",
             "collisions", "min_separation_m", "targets_sighted", "turns_beyond_limit", "holds",
             "vehicles_lost")


def _one(args) -> dict:
    """One run: a pure function of (mission, method, seed[, label]), so any worker anywhere
    gives the same row."""
    mission, m, seed = args[:3]
    s = simulate(mission, seed, case=m.case, method=m.method).summary
    row = {"method": m.label, "seed": seed}
    if len(args) > 3:
        row["mission"] = args[3]
    for k in checkpoints(mission.steps):
        row[f"coverage@{k}"] = s["coverage_curve"][k]
    for key in _ROW_KEYS:
        row[key] = s[key]
    row["coverage_curve"] = s["coverage_curve"]
    return row


def _run_jobs(jobs: list, *, workers: int | None = None, scheduler: str | None = None,
              progress=None) -> list[dict]:
    """Rows of `jobs`, in job order, on a local pool or a Dask cluster."""
    rows: list[dict] = []
    if scheduler is not None:
        from distributed import Client, as_completed

        try:
            client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError) as exc:
            raise MissionError(f"--scheduler {scheduler}: cannot reach the Dask scheduler "
                               f"({exc})") from None
        try:
            futures = client.map(_one, jobs, pure=False)
            index = {f.key: n for n, f in enumerate(futures)}
            out: list[dict | None] = [None] * len(jobs)
            for n, f in enumerate(as_completed(futures), 1):
                row = f.result()
                out[index[f.key]] = row
                if progress:
                    progress(n, len(jobs), row)
            return list(out)
        finally:
            client.close()
    workers = workers or min(os.cpu_count() or 1, 4)
    if workers == 1:
        results = map(_one, jobs)
        for n, row in enumerate(results, 1):
            rows.append(row)
            if progress:
                progress(n, len(jobs), row)
        return rows
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for n, row in enumerate(pool.map(_one, jobs, chunksize=1), 1):
            rows.append(row)
            if progress:
                progress(n, len(jobs), row)
    return rows


def run_bench(mission: Mission, seeds: int, *, workers: int | None = None,
              progress=None, scheduler: str | None = None,
              methods: Sequence[Method] = METHODS) -> list[dict]:
    """One row per (method, seed), in method then seed order."""
    jobs = [(mission, m, seed) for m in methods for seed in range(1, seeds + 1)]
    return _run_jobs(jobs, workers=workers, scheduler=scheduler, progress=progress)


def load_missions(path: str | Path) -> list[Mission]:
    """One mission file, or every *.yaml of a folder (sorted by name)."""
    path = Path(path)
    files = sorted(path.glob("*.yaml")) if path.is_dir() else [path]
    if not files:
        raise MissionError(f"{path}: no *.yaml mission in this folder")
    missions = []
    for f in files:
        m = load_mission(f)
        if m.truth is None:
            raise MissionError(f"{f}: truth: missing (the benchmark scores against it)")
        missions.append(m)
    return missions


def parse_sweep(text: str) -> tuple[str, list]:
    """`NAME=v1,v2,...` (NAME a mission field, dotted: `acoapf.omega`, `steps`) -> values."""
    name, eq, values = text.partition("=")
    if not eq or not name or not values:
        raise MissionError(f"--sweep {text!r}: must be NAME=v1,v2,... (e.g. acoapf.omega=0,0.1)")
    import yaml

    out = []
    for v in values.split(","):
        try:
            out.append(yaml.safe_load(v))
        except yaml.YAMLError:
            raise MissionError(f"--sweep {text!r}: {v!r} is not a value") from None
    return name.strip(), out


def swept(mission: Mission, name: str, value) -> Mission:
    """`mission` with field `name` (dotted) set to `value`, validated like a mission file."""
    data = mission_to_dict(mission)
    keys = name.split(".")
    node = data
    for k in keys[:-1]:
        if not isinstance(node.get(k), dict):
            raise MissionError(f"--sweep {name}: {k!r} is not a section of the mission")
        node = node[k]
    if keys[-1] not in node:
        raise MissionError(f"--sweep {name}: no such mission field")
    node[keys[-1]] = value
    return mission_from_dict(data, f"{mission.name} with --sweep {name}={value}")


def run_study(missions: Sequence[Mission], seeds: int, *, sweep: tuple[str, list] | None = None,
              methods: Sequence[Method] = METHODS, workers: int | None = None,
              scheduler: str | None = None, progress=None) -> list[dict]:
    """Rows of every (mission [x value], method, seed); `row["mission"]` names the mission
    (and the swept value)."""
    variants: list[tuple[str, Mission]] = []
    for m in missions:
        if sweep is None:
            variants.append((m.name, m))
        else:
            for v in sweep[1]:
                variants.append((f"{m.name} [{sweep[0]}={v}]", swept(m, sweep[0], v)))
    jobs = [(m, meth, seed, label) for label, m in variants for meth in methods
            for seed in range(1, seeds + 1)]
    return _run_jobs(jobs, workers=workers, scheduler=scheduler, progress=progress)


def study_tables(rows: list[dict], missions: Sequence[Mission]) -> str:
    """A markdown section per mission (and swept value): its table, mean ± sd (min)."""
    steps = {m.name: m.steps for m in missions}
    out = []
    labels = list(dict.fromkeys(r["mission"] for r in rows))
    for label in labels:
        mine = [r for r in rows if r["mission"] == label]
        name = label.split(" [")[0]
        m = next(x for x in missions if x.name == name)
        head = (f"### {printable(label, 120)}: {len(m.uavs)} UAVs, "
                f"{m.grid.cols} x {m.grid.rows} cells, "
                f"{m.steps} steps, {len(m.truth.targets)} targets, {len(m.truth.threats)} "
                f"threats" + (f", {len(m.events)} events" if m.events else ""))
        out += [head, "", markdown_table(mine, steps[name], paper=name == "paper"), ""]
    return "\n".join(out)


def _stats(values) -> tuple[float, float, float]:
    a = np.asarray(values, dtype=float)
    sd = float(a.std(ddof=1)) if a.size > 1 else 0.0
    return float(a.mean()), sd, float(a.min())


_EXTRA = (("targets_sighted", "targets sighted"), ("turns_beyond_limit", "turns > limit"),
          ("holds", "holds"))


def markdown_table(rows: list[dict], steps: int, paper: bool = True) -> str:
    """Mean ± standard deviation (minimum) per method, and the paper's figures as rows.

    Rows from before the honest-scoring fields (no targets_sighted ...) give the old table."""
    marks = checkpoints(steps)
    extra = [(k, h) for k, h in _EXTRA if any(k in r for r in rows)]
    head = ([f"coverage @{k}" for k in marks]
            + ["targets found", "false targets", "incursions", "collisions"]
            + [h for _, h in extra])
    out = ["| method | runs | " + " | ".join(head) + " |",
           "|---|---:|" + "---:|" * len(head)]
    total = next((r["targets_total"] for r in rows if r.get("targets_total")), None)
    for m in METHODS:
        mine = [r for r in rows if r["method"] == m.label]
        if not mine:
            continue
        cells = []
        for k in marks:
            mean, sd, lo = _stats([r[f"coverage@{k}"] for r in mine])
            cells.append(f"{100 * mean:.2f} ± {100 * sd:.2f} ({100 * lo:.2f})")
        for key in ("targets_found", "false_targets", "threat_incursions", "collisions"):
            mean, sd, lo = _stats([r[key] for r in mine])
            cells.append(f"{mean:.2f} ± {sd:.2f} ({lo:g})")
        for key, _ in extra:
            mean, sd, lo = _stats([r.get(key, math.nan) for r in mine])
            cells.append(f"{mean:.2f} ± {sd:.2f} ({lo:g})")
        out.append(f"| {m.label} | {len(mine)} | " + " | ".join(cells) + " |")
    for label, fig in (PAPER.items() if paper else ()):
        cells = []
        for k in marks:
            v = fig.get(f"coverage@{k}")
            cells.append("–" if v is None else f"{100 * v:.2f}")
        found = fig["targets_found"]
        cells += [f"{found}" + (f" of {total}" if total else ""), "–", "–", "–"]
        cells += ["–"] * len(extra)
        out.append(f"| {label} | 1 | " + " | ".join(cells) + " |")
    out.append("")
    out.append("Cells: mean ± sample standard deviation (minimum) over the runs; coverage in %."
               + (" The paper reports one run per case, coverage after 200 steps only."
                  if paper else ""))
    return "\n".join(out)


def bench_figure(path, rows: list[dict], title: str = ""):
    """Fig. 4 over seeds: each method's mean coverage curve, ± one standard deviation
    shaded, with the paper's two single-run figures marked at step 200."""
    from gcs_planner.report.plots import coverage_figure

    curves, spread = {}, {}
    for m in METHODS:
        mine = np.array([r["coverage_curve"] for r in rows if r["method"] == m.label])
        if mine.size:
            curves[m.label] = mine.mean(axis=0).tolist()
            spread[m.label] = (mine.std(axis=0, ddof=1) if len(mine) > 1
                               else np.zeros(mine.shape[1])).tolist()
    steps = len(next(iter(curves.values()))) - 1
    marks = {f"{label} ({100 * fig['coverage@200']:.2f} %)": (200, fig["coverage@200"])
             for label, fig in PAPER.items()} if steps >= 200 else {}
    return coverage_figure(path, curves, title=title, spread=spread, marks=marks)


def print_progress(n: int, total: int, row: dict) -> None:
    last = max((k for k in row if k.startswith("coverage@")), key=lambda k: int(k[9:]))
    bar = "#" * math.floor(30 * n / total)
    where = f"{row['mission'][:18]:<18} " if "mission" in row else ""
    sys.stderr.write(f"\r[{bar:<30}] {n}/{total}  {where}{row['method']:<18} seed "
                     f"{row['seed']:>3}: "
                     f"{100 * row[last]:.1f} %   ")
    if n == total:
        sys.stderr.write("\n")
    sys.stderr.flush()
