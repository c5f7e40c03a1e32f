"""What limits the targets the sweep method confirms (issue 8's bar: 17 of 18).

Two measurements over seeded headless runs of a mission (default: the paper's):

1. Fusion: every scan of every UAV in the run, summed per cell at the end (net detections),
   against what the agents confirmed. If fusing all the looks taken gave many more cells at
   net +5, the sharing of observations between agents would be what loses targets.
2. Told the truth: the same agents, but a look at a cell is worth `target_weight` when the
   cell truly holds an unconfirmed target and nothing otherwise (in place of the belief
   read from their maps). What they confirm then bounds what any better belief could give
   this controller; the looks still have to be flown and still come out of the same noisy
   sensor.

    .venv/bin/python benchmarks/bench_target_limits.py --seeds 20
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import gcs_planner.methods.registry as registry  # noqa: E402
import gcs_planner.offline.headless as headless  # noqa: E402
import swarm_common.world as world_mod  # noqa: E402
from gcs_planner.methods.sweep import SweepAgent  # noqa: E402
from swarm_common.grid import GridFrame  # noqa: E402
from swarm_common.mission import load_mission  # noqa: E402


def _target_cells(mission) -> np.ndarray:
    """The cells that hold a target, as the simulated world has them."""
    grid = GridFrame(mission.grid, mission.origin)
    return world_mod.World(grid, mission.sensor, mission.truth, mission.events).has_target


@contextlib.contextmanager
def _scans_logged(log: list):
    """Every scan the simulated world makes, as (cells i, cells j, detected)."""
    original = world_mod.World.scan

    def scan(self, cell, rng, step=None):
        result = original(self, cell, rng, step)
        log.append((result.cells_i, result.cells_j, result.detected))
        return result

    world_mod.World.scan = scan
    try:
        yield
    finally:
        world_mod.World.scan = original


@contextlib.contextmanager
def _told_the_truth(truth: np.ndarray):
    """The sweep agents of headless runs value looks at true, unconfirmed targets only."""

    class TruthSweep(SweepAgent):
        def _values(self, i, j, step):
            cover, _ = super()._values(i, j, step)
            w = self._region()[i, j]
            target = np.where(self.tpm.confirmed[i, j] | ~truth[i, j], 0.0,
                              self.sweep.target_weight) * w
            return cover, target

    original = registry.SweepAgent
    registry.SweepAgent = TruthSweep
    try:
        yield
    finally:
        registry.SweepAgent = original


def fusion(mission, seeds) -> tuple[float, float, float]:
    """(targets the agents confirmed, targets at net +5 over all scans, false such cells),
    means over the seeds."""
    truth = _target_cells(mission)
    agents, fused, false = [], [], []
    for seed in seeds:
        log: list = []
        with _scans_logged(log):
            summary = headless.simulate(mission, seed, method="sweep").summary
        net = np.zeros(truth.shape, dtype=np.int64)
        for i, j, det in log:
            np.add.at(net, (i, j), np.where(det, 1, -1))
        agents.append(summary["targets_found"])
        fused.append(int((truth & (net >= 5)).sum()))
        false.append(int((~truth & (net >= 5)).sum()))
    return statistics.mean(agents), statistics.mean(fused), statistics.mean(false)


def told(mission, seeds) -> tuple[float, float, float]:
    """(coverage %, coverage at step 100 %, targets confirmed) with the truth, means."""
    truth = _target_cells(mission)
    cov, cov100, found = [], [], []
    with _told_the_truth(truth):
        for seed in seeds:
            s = headless.simulate(mission, seed, method="sweep").summary
            curve = s["coverage_curve"]
            cov.append(100 * s["coverage"])
            cov100.append(100 * curve[min(100, len(curve) - 1)])
            found.append(s["targets_found"])
    return statistics.mean(cov), statistics.mean(cov100), statistics.mean(found)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mission", default="missions/paper.yaml")
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args(argv)
    mission = load_mission(args.mission)
    seeds = range(1, args.seeds + 1)
    print(f"{mission.name}: {len(mission.truth.targets)} targets, seeds 1-{args.seeds}")
    a, f, x = fusion(mission, seeds)
    print(f"confirmed by the agents {a:.2f}; at net +5 over every scan of the run {f:.2f} "
          f"(and {x:.2f} empty cells)")
    for group in (0, 1):
        m = dataclasses.replace(mission, sweep=dataclasses.replace(mission.sweep,
                                                                   lane_group=group))
        c, c100, n = told(m, seeds)
        print(f"told the truth, lane_group {group}: coverage {c:.2f} % (step 100 "
              f"{c100:.2f} %), targets confirmed {n:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
