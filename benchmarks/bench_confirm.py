"""What the confirmation threshold buys: targets found against false targets (Case 2).

    .venv/bin/python benchmarks/bench_confirm.py [--seeds 20]

The paper does not say when a cell counts as a target. With P_D = 0.9, P_F = 0.1 and a
prior of 0.5, each detection adds log 9 to the log-odds and each miss takes it off, so a
threshold is a number of detections more than misses. An empty cell reaches +n with odds
(P_F / P_D)^n however often it is looked at, and ten UAVs look at ~8,000 cells many times:
low thresholds confirm false alarms by the dozen.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from gcs_planner.offline.headless import simulate  # noqa: E402
from swarm_common.mission import load_mission  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
# thresholds just below (prior odds) x 9^n, i.e. "n more detections than misses"
NETS = (1, 2, 3, 4, 5, 6)


def threshold(net: int) -> float:
    odds = 9.0 ** net * 0.999
    return odds / (1.0 + odds)


def run(args):
    net, seed = args
    m = load_mission(ROOT / "missions" / "paper.yaml")
    m = dataclasses.replace(m, acoapf=dataclasses.replace(m.acoapf,
                                                          confirm_threshold=threshold(net)))
    s = simulate(m, seed).summary
    return net, s["targets_found"], s["false_targets"], s["coverage"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args()
    jobs = [(n, s) for n in NETS for s in range(1, args.seeds + 1)]
    with ProcessPoolExecutor() as pool:
        rows = list(pool.map(run, jobs))
    print("| detections more than misses | threshold | targets found (of 18) | false targets "
          "| coverage @200 |")
    print("|---:|---:|---:|---:|---:|")
    for n in NETS:
        mine = [r for r in rows if r[0] == n]
        found = np.array([r[1] for r in mine], float)
        false = np.array([r[2] for r in mine], float)
        cov = np.array([r[3] for r in mine], float)
        print(f"| +{n} | {threshold(n):.{max(2, math.ceil(n * 0.96) + 1)}f} | "
              f"{found.mean():.2f} ± {found.std(ddof=1):.2f} | "
              f"{false.mean():.2f} ± {false.std(ddof=1):.2f} | "
              f"{100 * cov.mean():.2f} % |")
    print(f"\n{args.seeds} seeds per row; mean ± sample standard deviation.")


if __name__ == "__main__":
    main()
