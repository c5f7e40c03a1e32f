"""What a lossy search payload costs: decisions and mission time against the lossless run.

    .venv/bin/python benchmarks/bench_payload_loss.py [--mission missions/small.yaml]
        [--seeds 5] [--drops 0.1,0.2,0.3]

Each run flies the mission in lockstep (`swarm_loopback.lockstep`, no sockets, simulated
time) with the vehicles as ArduCopters (no sensor of their own) and a search payload each
(`vehicle_sim.payload`, component 100), as `gcs-planner sitl` flies them. The payloads
lose the given fraction of their SEARCH_SCAN / SEARCH_THREAT datagrams, resends too; the
planner asks the payload again (REQUEST_MESSAGE SEARCH_SCAN, or the same shot identity)
and the payload resends the same scan. For each seed and drop it prints whether the
decisions (every UAV's cells and rules) equal the lossless run's, the simulated seconds of
both and their ratio, the scans drawn (equal: no scan drawn anew), the resends, and the
decisions taken without a scan (after `planner.scan_retries` asks).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from swarm_common.mission import load_mission  # noqa: E402
from swarm_loopback import run_lockstep  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def decisions(result) -> dict:
    return {s: (v.path, v.rules) for s, v in result.record.vehicles.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mission", default=str(ROOT / "missions" / "small.yaml"))
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--drops", default="0.1,0.2,0.3")
    args = p.parse_args(argv)
    mission = load_mission(args.mission)
    drops = [float(d) for d in args.drops.split(",")]
    print(f"{mission.name}: {len(mission.uavs)} UAVs, {mission.steps} steps, payload drops "
          f"{', '.join(f'{d:g}' for d in drops)}")
    print("| seed | drop | same decisions | lossless s | lossy s | ratio | scans drawn "
          "(lossless / lossy) | resends | decided without a scan |")
    print("|---:|---:|---|---:|---:|---:|---|---:|---:|")
    worst: dict[float, float] = {}
    for seed in range(1, args.seeds + 1):
        lossless = run_lockstep(mission, seed, payload_drop=0.0)
        drawn = sum(pl.scans_taken for pl in lossless.payloads.values())
        for drop in drops:
            live = run_lockstep(mission, seed, payload_drop=drop)
            ratio = live.sim_seconds / lossless.sim_seconds
            worst[drop] = max(worst.get(drop, 0.0), ratio)
            blind = sum("deciding without it" in line for line in live.log)
            print(f"| {seed} | {drop:g} | {decisions(live) == decisions(lossless)} | "
                  f"{lossless.sim_seconds:.0f} | {live.sim_seconds:.0f} | {ratio:.3f} | "
                  f"{drawn} / {sum(pl.scans_taken for pl in live.payloads.values())} | "
                  f"{sum(pl.resends for pl in live.payloads.values())} | {blind} |", flush=True)
    for drop, ratio in sorted(worst.items()):
        print(f"drop {drop:g}: at most {ratio:.3f} times the lossless mission's simulated time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
