"""`gcs-planner demo`: the simulator as a separate process on loopback UDP, the planner against it.

It writes into the output folder, and prints where: the mission exactly as flown
(`mission.yaml`), the tlog of every packet (`mission.tlog`), the summary (`summary.json`) and
the figures (`paths.png`, `paths_coverage.png`). The planner listens on one ephemeral UDP
port per vehicle (`udpin:127.0.0.1:PORT`) and the simulator sends to them, as SITL instances
sending to a ground station would.

The simulator dies with the demo, however the demo ends: on Linux it is started with
PR_SET_PDEATHSIG (SIGTERM, which it handles as Ctrl-C), so a demo killed with SIGKILL leaves
no vehicle-sim behind; a normal end stops it with SIGINT first.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from gcs_planner.live.run import LiveResult, run_live
from gcs_planner.live.simulator import simulator_command
from gcs_planner.live.transport import open_link
from swarm_common.mission import Mission, dump_mission

__all__ = ["die_with_parent", "run_demo"]

PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent() -> Callable[[], None] | None:
    """A `preexec_fn` that makes the child get SIGTERM when this process dies (Linux's
    PR_SET_PDEATHSIG), or None where there is no such thing. prctl is looked up here, in
    the parent: between fork and exec the child only calls it and checks that its parent
    did not die first (then it would wait for a signal that never comes)."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    parent = os.getpid()

    def preexec() -> None:
        prctl(PR_SET_PDEATHSIG, ctypes.c_ulong(signal.SIGTERM), ctypes.c_ulong(0),
              ctypes.c_ulong(0), ctypes.c_ulong(0))
        if os.getppid() != parent:
            os._exit(1)

    return preexec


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
    sim = subprocess.Popen(cmd, stdout=sim_log, stderr=subprocess.STDOUT,
                           preexec_fn=die_with_parent())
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
