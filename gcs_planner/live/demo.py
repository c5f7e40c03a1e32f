"""`gcs-planner demo`: the simulator as a separate process on loopback UDP, the planner against it.

It writes into the output folder, and prints where: the mission exactly as flown
(`mission.yaml`), the tlog of every packet (`mission.tlog`), the summary (`summary.json`) and
the figures (`paths.png`, `paths_coverage.png`). The planner listens on one ephemeral UDP
port per vehicle (`udpin:127.0.0.1:PORT`) and the simulator sends to them, as SITL instances
sending to a ground station would.
"""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

from gcs_planner.live.run import LiveResult, run_live
from gcs_planner.live.simulator import simulator_command
from gcs_planner.live.transport import open_link
from swarm_common.mission import Mission, dump_mission

__all__ = ["run_demo"]


def run_demo(mission: Mission, *, out_dir: str | Path, seed: int, speedup: float,
             status=None, log=None, max_seconds: float | None = None,
             view=None) -> tuple[LiveResult, dict]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    mission_path = out / "mission.yaml"
    dump_mission(mission, mission_path)
    links = [open_link("udpin:127.0.0.1:0") for _ in mission.uavs]
    cmd = [*simulator_command(), str(mission_path), "--seed", str(seed), "--speedup", str(speedup)]
    for link in links:
        link.name = f"udpin:127.0.0.1:{link.local_port}"
        cmd += ["--out", f"udpout:127.0.0.1:{link.local_port}"]
    sim_log = open(out / "vehicle-sim.log", "w")
    sim = subprocess.Popen(cmd, stdout=sim_log, stderr=subprocess.STDOUT)
    try:
        result = run_live(mission, links, seed=seed, tlog=str(out / "mission.tlog"),
                          truth=mission.truth, speedup=speedup, status=status, log=log,
                          max_seconds=max_seconds, view=view)
    finally:
        if sim.poll() is None:
            sim.send_signal(signal.SIGINT)
            try:
                sim.wait(timeout=10)
            except subprocess.TimeoutExpired:
                sim.kill()
                sim.wait()
        sim_log.close()
        for link in links:
            link.close()
    files = {"mission": mission_path, "tlog": out / "mission.tlog",
             "simulator log": out / "vehicle-sim.log"}
    return result, files
