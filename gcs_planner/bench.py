"""Monte-Carlo comparison: Case 1, Case 2 and two baselines on the same worlds.

Every method flies the same mission (same ground truth) for seeds 1..N; a seed fixes the
sensor noise and the tie-breaking, so method X and method Y at seed s see the same noise
stream per vehicle. Runs are independent, so they are spread over the machine's cores.
"""

from __future__ import annotations

import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from gcs_planner.headless import simulate
from swarm_common.mission import Mission

__all__ = ["METHODS", "PAPER", "bench_figure", "checkpoints", "markdown_table", "run_bench"]


@dataclass(frozen=True)
class Method:
    label: str
    method: str
    case: int


METHODS = (
    Method("ACOAPF Case 1", "acoapf", 1),
    Method("ACOAPF Case 2", "acoapf", 2),
    Method("Lawnmower", "lawnmower", 2),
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


def _one(args) -> dict:
    mission, m, seed = args
    s = simulate(mission, seed, case=m.case, method=m.method).summary
    row = {"method": m.label, "seed": seed}
    for k in checkpoints(mission.steps):
        row[f"coverage@{k}"] = s["coverage_curve"][k]
    for key in ("targets_found", "targets_total", "false_targets", "threat_incursions",
                "collisions", "min_separation_m"):
        row[key] = s[key]
    row["coverage_curve"] = s["coverage_curve"]
    return row


def run_bench(mission: Mission, seeds: int, *, workers: int | None = None,
              progress=None) -> list[dict]:
    """One row per (method, seed), in method then seed order."""
    jobs = [(mission, m, seed) for m in METHODS for seed in range(1, seeds + 1)]
    workers = workers or min(os.cpu_count() or 1, 4)
    rows: list[dict] = []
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


def _stats(values) -> tuple[float, float, float]:
    a = np.asarray(values, dtype=float)
    sd = float(a.std(ddof=1)) if a.size > 1 else 0.0
    return float(a.mean()), sd, float(a.min())


def markdown_table(rows: list[dict], steps: int) -> str:
    """Mean ± standard deviation (minimum) per method, and the paper's figures as rows."""
    marks = checkpoints(steps)
    head = ([f"coverage @{k}" for k in marks]
            + ["targets found", "false targets", "incursions", "collisions"])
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
        out.append(f"| {m.label} | {len(mine)} | " + " | ".join(cells) + " |")
    for label, fig in PAPER.items():
        cells = []
        for k in marks:
            v = fig.get(f"coverage@{k}")
            cells.append("–" if v is None else f"{100 * v:.2f}")
        found = fig["targets_found"]
        cells += [f"{found}" + (f" of {total}" if total else ""), "–", "–", "–"]
        out.append(f"| {label} | 1 | " + " | ".join(cells) + " |")
    out.append("")
    out.append("Cells: mean ± sample standard deviation (minimum) over the runs; coverage in %. "
               "The paper reports one run per case, coverage after 200 steps only.")
    return "\n".join(out)


def bench_figure(path, rows: list[dict], title: str = ""):
    """Fig. 4 over seeds: each method's mean coverage curve, ± one standard deviation
    shaded, with the paper's two single-run figures marked at step 200."""
    from gcs_planner.plots import coverage_figure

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
    sys.stderr.write(f"\r[{bar:<30}] {n}/{total}  {row['method']:<14} seed {row['seed']:>3}: "
                     f"{100 * row[last]:.1f} %   ")
    if n == total:
        sys.stderr.write("\n")
    sys.stderr.flush()
