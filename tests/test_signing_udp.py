"""The documented signed set-up as a user runs it: `vehicle-sim MISSION --signing-key K` (a
vehicle that already has the key) and `gcs-planner run MISSION --signing-key K`, as two
processes over UDP on loopback (ephemeral ports; both processes always stopped).

Both sign with MAVLink's time now (10 us units since 2015, from the wall clock), so each
accepts the other's first packets as a new stream no more than a minute behind; before,
vehicle-sim signed with 2015 timestamps and the planner dropped every packet.
"""

from __future__ import annotations

import dataclasses
import json
import signal
import subprocess
import sys

from gcs_planner.live.transport import open_link
from gcs_planner.offline.headless import simulate
from swarm_common.mission import dump_mission


def test_vehicle_sim_and_run_with_one_key_fly_a_search_signed(small_mission, tmp_path):
    m = dataclasses.replace(small_mission, steps=6)
    path = tmp_path / "quick.yaml"
    dump_mission(m, path)
    key = tmp_path / "signing.key"
    key.write_text("the swarm's passphrase\n")
    links = [open_link("udpin:127.0.0.1:0") for _ in m.uavs]
    ports = [link.local_port for link in links]
    for link in links:
        link.close()  # free the ports for the planner (a race is possible but harmless here)
    common = ["--speedup", "10", "--seed", "1", "--signing-key", str(key)]
    sim = subprocess.Popen([sys.executable, "-m", "vehicle_sim.cli", str(path), *common]
                           + sum((["--out", f"udpout:127.0.0.1:{p}"] for p in ports), []),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    planner = None
    try:
        planner = subprocess.Popen(
            [sys.executable, "-m", "gcs_planner.cli", "run", str(path), *common, "--json",
             str(tmp_path / "run.json")]
            + sum((["--connect", f"udpin:127.0.0.1:{p}"] for p in ports), []),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        out, err = planner.communicate(timeout=300)
    finally:
        if planner is not None and planner.poll() is None:
            planner.kill()
            planner.communicate()
        sim.send_signal(signal.SIGINT)
        try:
            sim_out, sim_err = sim.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            sim.kill()
            sim_out, sim_err = sim.communicate()
    assert planner.returncode == 0, err[-3000:]
    for u in m.uavs:
        assert f"UAV {u.sysid}: signing with our key" in err
    assert "dropped a packet unsigned, badly signed or replayed" not in err
    assert "trust:" not in out  # nothing dropped for signing, no second source
    live = json.loads((tmp_path / "run.json").read_text())
    headless = simulate(m, 1).summary
    for field in ("decisions", "coverage_curve", "confirmed_cells"):
        assert live[field] == headless[field], field
    assert sim.returncode == 0 and "Traceback" not in sim_err
