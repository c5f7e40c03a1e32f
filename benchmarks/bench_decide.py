"""Speed and memory of the ACOAPF agents: milliseconds per UAV decision step, bytes per agent.

A UAV decision step is everything one agent does per step: take its own scan and its
neighbours' (Eq. 6, searched map), the pheromone upkeep (Eq. 10-12) and the decision
(Eq. 7-8, 13-14, N_T, constraints). World scans and scoring are not counted.

    .venv/bin/python benchmarks/bench_decide.py [--steps N] [--large-steps N] [--method M ...]

Each case for the paper's ant (`acoapf`, Case 2) and for the default `sweep`, with the ratio.

Cases: the paper's 10 UAVs on 100 x 100 (200 steps), and 100 UAVs on 1000 x 1000 cells
(1 km cells, launched along the south edge; 200 steps unless told otherwise).
"""

from __future__ import annotations

import argparse
import dataclasses
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from gcs_planner.offline.headless import simulate  # noqa: E402
from swarm_common.mission import load_mission, mission_from_dict, mission_to_dict  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def large_mission(base, uavs: int, size: int):
    data = mission_to_dict(base)
    data["grid"] = {"cols": size, "rows": size, "cell_size": 1000.0}
    data["uavs"] = {"count": uavs}
    data["name"] = f"{uavs} UAVs on {size} x {size}"
    # the paper's targets and threats, tiled over the larger area
    reps = size // 100
    data["truth"]["targets"] = [
        {"x": t["x"] + 100000.0 * a, "y": t["y"] + 100000.0 * b}
        for a in range(reps) for b in range(reps) for t in data["truth"]["targets"]]
    data["truth"]["threats"] = [
        {"x": t["x"] + 100000.0 * a, "y": t["y"] + 100000.0 * b, "radius": t["radius"]}
        for a in range(reps) for b in range(reps) for t in data["truth"]["threats"]]
    return mission_from_dict(data, "bench")


def measure(mission, steps: int, seed: int = 1) -> dict:
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    wall0 = time.perf_counter()
    res = simulate(mission, seed, steps=steps, clock=time.perf_counter)
    wall = time.perf_counter() - wall0
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    per_agent = res.agents[0].nbytes()
    return {
        "case": mission.name,
        "uavs": len(mission.uavs),
        "cells": mission.grid.cols * mission.grid.rows,
        "steps": steps,
        "ms_per_uav_step": 1000.0 * res.agent_seconds / res.agent_steps,
        "agent_seconds": res.agent_seconds,
        "run_seconds": wall,
        "map_bytes_per_agent": per_agent,
        "rss_growth_mb": (rss1 - rss0) / 1024.0,
        "coverage": res.summary["coverage"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--large-steps", type=int, default=200)
    parser.add_argument("--method", action="append", choices=("acoapf", "sweep"),
                        help="method(s) to time (default: both)")
    args = parser.parse_args()
    base = load_mission(ROOT / "missions" / "paper.yaml")
    print("| method | case | UAV steps | ms per UAV step | agent memory | RSS growth | run time |")
    print("|---|---|---:|---:|---:|---:|---:|")
    per_method = {}
    for method in args.method or ["acoapf", "sweep"]:
        paper = dataclasses.replace(base, name="paper: 10 UAVs on 100 x 100", method=method,
                                    case=2)
        rows = [measure(paper, args.steps),
                measure(large_mission(paper, 100, 1000), args.large_steps)]
        per_method[method] = rows
        for r in rows:
            print(f"| {method} | {r['case']} | {r['uavs'] * r['steps']} | "
                  f"{r['ms_per_uav_step']:.3f} | {r['map_bytes_per_agent'] / 2**20:.2f} MiB | "
                  f"{r['rss_growth_mb']:.0f} MiB | {r['run_seconds']:.1f} s |", flush=True)
    print()
    for method, rows in per_method.items():
        ratio = rows[1]["ms_per_uav_step"] / rows[0]["ms_per_uav_step"]
        print(f"{method}: per-step cost, 1000 x 1000 against 100 x 100: {ratio:.2f}x for 100x "
              "the cells")
    if len(per_method) == 2:
        a, s = per_method["acoapf"], per_method["sweep"]
        print("sweep against acoapf, per UAV step: "
              + ", ".join(f"{s[k]['ms_per_uav_step'] / a[k]['ms_per_uav_step']:.2f}x"
                          for k in range(2)) + " (100 x 100, 1000 x 1000)")


if __name__ == "__main__":
    main()
