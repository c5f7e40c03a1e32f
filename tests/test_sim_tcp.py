"""vehicle-sim listening on TCP as SITL does, the planner connecting with `tcp:`, and
ArduCopter's GCS failsafe when the planner is killed (SIGKILL) mid-search."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

from sitl_scenarios import kill_planner_mid_search

from swarm_common.mission import load_mission

ROOT = Path(__file__).resolve().parent.parent


def start_sim(mission_path: Path, n: int, speedup: float = 10.0):
    """vehicle-sim with one TCP listener per vehicle on ephemeral ports; (process, urls)."""
    outs = [a for _ in range(n) for a in ("--out", "tcpin:127.0.0.1:0")]
    proc = subprocess.Popen([sys.executable, "-m", "vehicle_sim.cli", str(mission_path),
                             "--speedup", f"{speedup:g}", *outs], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    urls = {}
    deadline = time.monotonic() + 30
    while len(urls) < n and time.monotonic() < deadline:
        line = proc.stdout.readline()
        m = re.search(r"sysid (\d+) listens on tcpin:\S+ \(local 127.0.0.1:(\d+)", line)
        if m:
            urls[int(m.group(1))] = f"tcp:127.0.0.1:{m.group(2)}"
    assert len(urls) == n, "vehicle-sim did not say where it listens"
    return proc, urls


def test_planner_flies_vehicle_sim_over_tcp_and_sigkill_leaves_every_vehicle_in_rtl():
    mission_path = ROOT / "missions" / "sitl.yaml"
    mission = load_mission(mission_path)
    sim, urls = start_sim(mission_path, len(mission.uavs))
    planner = None
    try:
        connects = [a for s in sorted(urls) for a in ("--connect", urls[s])]
        planner = subprocess.Popen([sys.executable, "-m", "gcs_planner.cli", "run",
                                    str(mission_path), "--speedup", "10", *connects],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        # a second TCP client on each vehicle watches; it sends no heartbeat
        r = kill_planner_mid_search(planner, urls, mission.flight.altitude, settle_s=10.0)
    finally:
        if planner is not None and planner.poll() is None:
            planner.kill()
            planner.wait()
        sim.terminate()
        sim.wait(10)
    for s, v in r.items():
        assert v["fs_gcs_enable"] == 1.0, (s, v)  # set by the planner before arming
        assert 0 < v["rtl_after_s"] <= v["fs_gcs_timeout"] + 2.0, (s, v)
        assert v["alt_end"] < 1.0, (s, v)
