"""The ground station driving 100 simulated vehicles over UDP: how fast can the clock run?

    .venv/bin/python benchmarks/bench_gcs_fleet.py [--speedups 2,5,10,15] [--seconds 40]

For each speedup, vehicle-sim runs as its own process (100 UAVs, one UDP link each, as 100
SITL instances would) and `gcs-planner run`'s loop drives them in this process for the given
wall time: connect, GUIDED, arm, take off, search. Printed per speedup: the decision rounds
completed and their mean length in vehicle seconds (a planner that keeps up makes the same
rounds per vehicle-second at any speedup), rounds that went on without a late vehicle,
vehicles lost, the planner's and the simulator's CPU use (fraction of one core). The
answer is the highest speedup with every vehicle searching, no late round, none lost, and
rounds no more than 10 % longer (in vehicle seconds) than at the lowest speedup tried: past
that, the planner's own delays show in the mission's pace.
"""

from __future__ import annotations

import argparse
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from gcs_planner.live.run import run_live  # noqa: E402
from gcs_planner.live.transport import open_link  # noqa: E402
from swarm_common.mission import dump_mission, mission_from_dict  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def fleet_mission(uavs: int = 100, steps: int = 400):
    """100 UAVs along the south edge of a 200 x 200 grid of 50 m cells (the paper's
    parameters in cell units: R = 3 cells, margins and ranges scaled the same way)."""
    return mission_from_dict({
        "name": "fleet-100",
        "grid": {"cols": 200, "rows": 200, "cell_size": 50.0},
        "sensor": {"radius": 150.0, "p_detect": 0.9, "p_false": 0.1},
        "uavs": {"count": uavs},
        "steps": steps,
        "flight": {"altitude": 30.0},
        "vehicle": {"speed": 15.0, "ekf_ready_s": 5.0},
        "acoapf": {"d_t": 150.0, "d_0": 25.0, "d_m": 150.0, "d_min": 25.0,
                   "comm_range": 1000.0},
        "planner": {"startup_timeout_s": 300.0},
        "truth": {"targets": [{"x": 1000.0 + 700.0 * k % 8000, "y": 2000.0 + 900.0 * k % 7000}
                              for k in range(30)],
                  "threats": [{"x": 3000.0, "y": 5000.0, "radius": 300.0},
                              {"x": 7000.0, "y": 3000.0, "radius": 400.0}]},
    }, "bench")


def cpu_of(pid: int) -> float:
    """User + system seconds of a child process, from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def one(speedup: float, seconds: float, workdir: Path) -> dict:
    mission = fleet_mission()
    path = workdir / "fleet.yaml"
    dump_mission(mission, path)
    links = [open_link("udpin:127.0.0.1:0") for _ in mission.uavs]
    cmd = [sys.executable, "-m", "vehicle_sim.cli", str(path), "--speedup", str(speedup)]
    for link in links:
        link.name = f"udpin:127.0.0.1:{link.local_port}"
        cmd += ["--out", f"udpout:127.0.0.1:{link.local_port}"]
    sim = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    lines: list[str] = []
    cpu0 = resource.getrusage(resource.RUSAGE_SELF)
    wall0 = time.time()
    try:
        result = run_live(mission, links, seed=1, speedup=speedup, max_seconds=seconds,
                          log=lines.append)
        wall = time.time() - wall0
        sim_cpu = cpu_of(sim.pid)
    finally:
        sim.send_signal(signal.SIGINT)
        try:
            sim.wait(timeout=20)
        except subprocess.TimeoutExpired:
            sim.kill()
        for link in links:
            link.close()
    cpu1 = resource.getrusage(resource.RUSAGE_SELF)
    rt = result.runtime
    planner_cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    started = [ln for ln in lines if "climbing -> searching" in ln]
    times = rt.search.round_times
    rounds = len(times)
    return {
        "speedup": speedup,
        "wall_s": wall,
        "vehicle_s": result.sim_seconds,
        "searching": len(started),
        "rounds": rounds,
        "round_s": (times[-1] - times[0]) / (rounds - 1) if rounds > 1 else float("nan"),
        "late_rounds": sum("going on without" in ln for ln in lines),
        "lost": sum(": lost (" in ln for ln in lines),
        "failed": sum("giving up" in ln for ln in lines),
        "planner_cpu": planner_cpu / wall,
        "sim_cpu": sim_cpu / wall,
        "decisions": sum(len(v.rules) for v in rt.record.vehicles.values()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speedups", default="2,5,10,15")
    parser.add_argument("--seconds", type=float, default=40.0)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for s in (float(x) for x in args.speedups.split(",")):
            print(f"speedup {s:g}: flying for {args.seconds:g} s ...", file=sys.stderr,
                  flush=True)
            rows.append(one(s, args.seconds, Path(tmp)))
    print("| speedup | wall s | vehicle s | UAVs searching | rounds | vehicle s per round "
          "| late rounds | lost | decisions | planner CPU | simulator CPU |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['speedup']:g} | {r['wall_s']:.0f} | {r['vehicle_s']:.0f} | "
              f"{r['searching']} | {r['rounds']} | {r['round_s']:.1f} | {r['late_rounds']} | "
              f"{r['lost']} | {r['decisions']} | {100 * r['planner_cpu']:.0f} % | "
              f"{100 * r['sim_cpu']:.0f} % |")
    base = rows[0]["round_s"]
    for r in rows:
        r["pace"] = r["round_s"] / base
    print("\nround length against the lowest speedup: "
          + ", ".join(f"{r['speedup']:g}x {r['pace']:.2f}" for r in rows))
    ok = [r["speedup"] for r in rows if r["late_rounds"] == 0 and r["lost"] == 0
          and r["failed"] == 0 and r["searching"] == 100 and r["pace"] <= 1.10]
    print(f"highest speedup kept up with (all 100 searching, no late round, none lost, "
          f"rounds within 10 %): {max(ok):g}x" if ok else "no speedup kept up")


if __name__ == "__main__":
    main()
