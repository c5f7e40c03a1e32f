"""The planner as a user runs it: over real UDP on loopback against the vehicle-sim process."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from gcs_planner.live.transport import open_link
from gcs_planner.offline.headless import simulate
from gcs_planner.offline.replay import read_log
from swarm_common.mission import dump_mission


@pytest.fixture()
def quick_mission(small_mission, tmp_path):
    m = dataclasses.replace(small_mission, steps=12)
    path = tmp_path / "quick.yaml"
    dump_mission(m, path)
    return m, path


def test_demo_flies_lands_and_leaves_its_files(quick_mission, tmp_path):
    m, path = quick_mission
    out = tmp_path / "demo"
    p = subprocess.run([sys.executable, "-m", "gcs_planner.cli", "demo", str(path),
                        "--speedup", "25", "--out", str(out), "--seed", "4"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    for name in ("mission.yaml", "mission.tlog", "summary.json", "paths.png",
                 "paths_coverage.png"):
        assert (out / name).exists(), name
        assert str(out / name) in p.stdout
    live = json.loads((out / "summary.json").read_text())
    headless = simulate(m, 4).summary
    for key in ("coverage_curve", "confirmed_cells", "decisions", "collisions"):
        assert live[key] == headless[key], key
    assert live["flight"]["flown_threat_incursions"] == 0
    tl = read_log(out / "mission.tlog")
    assert not tl.warnings
    for sysid, modes in tl.modes.items():
        assert modes[-1][2] is False, f"UAV {sysid} still armed at the end"
    # the simulator was stopped cleanly
    assert "Traceback" not in (out / "vehicle-sim.log").read_text()


def test_ctrl_c_sends_every_flying_vehicle_home_and_closes_the_log(quick_mission, tmp_path):
    m, path = quick_mission
    links = [open_link("udpin:127.0.0.1:0") for _ in m.uavs]
    ports = [link.local_port for link in links]
    for link in links:
        link.close()  # free the ports for the planner (a race is possible but harmless here)
    sim = subprocess.Popen([sys.executable, "-m", "vehicle_sim.cli", str(path), "--speedup",
                            "20"] + sum((["--out", f"udpout:127.0.0.1:{p}"] for p in ports), []),
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    tlog = tmp_path / "run.tlog"
    planner = subprocess.Popen(
        [sys.executable, "-m", "gcs_planner.cli", "run", str(path), "--speedup", "20",
         "--tlog", str(tlog), "--json", str(tmp_path / "run.json")]
        + sum((["--connect", f"udpin:127.0.0.1:{p}"] for p in ports), []),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline:
            time.sleep(0.5)
            # the log is created before its first packet: an empty one is not read yet
            if tlog.exists() and tlog.stat().st_size and any(
                    m.rule == 0 or m.rule == 1 for _, m in read_log(tlog).journal[:1]):
                break
        planner.send_signal(signal.SIGINT)
        out, err = planner.communicate(timeout=60)
    finally:
        if planner.poll() is None:
            planner.kill()
        sim.send_signal(signal.SIGINT)
        sim.wait(timeout=20)
    assert planner.returncode == 130, err[-2000:]
    assert "interrupted: sending every flying vehicle to RTL" in err
    assert "Traceback" not in err
    tl = read_log(tlog)
    assert not tl.warnings  # the log was closed on a whole record
    rtl_modes = [s for s, modes in tl.modes.items() if any(mode == "RTL" for _, mode, _ in modes)]
    assert sorted(rtl_modes) == [u.sysid for u in m.uavs]
    assert json.loads((tmp_path / "run.json").read_text())["steps"] == 12
    assert sim.returncode == 0


def test_unknown_system_and_garbage_on_a_live_link(quick_mission):
    """A stranger's heartbeat and junk datagrams on the planner's port: logged, ignored."""
    from swarm_common.dialect import mavlink, new_codec

    m, path = quick_mission
    ml = mavlink()
    listen = open_link("udpin:127.0.0.1:0")
    port = listen.local_port
    listen.close()
    planner = subprocess.Popen(
        [sys.executable, "-m", "gcs_planner.cli", "run", str(path), "--connect",
         f"udpin:127.0.0.1:{port}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        import socket

        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        stranger = new_codec(77, 1)
        hb = ml.MAVLink_heartbeat_message(ml.MAV_TYPE_QUADROTOR, ml.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                          0, 0, 3, 3).pack(stranger)
        first = planner.stderr.readline()  # "listening/connecting on": the port is bound
        for _ in range(5):
            s.sendto(os.urandom(100), ("127.0.0.1", port))
            s.sendto(hb[:7], ("127.0.0.1", port))  # a torn frame
            s.sendto(hb, ("127.0.0.1", port))
            time.sleep(0.2)
        s.close()
        time.sleep(1.0)
        planner.send_signal(signal.SIGINT)
        out, err = planner.communicate(timeout=30)
        err = first + err
    finally:
        if planner.poll() is None:
            planner.kill()
    assert "system 77 is not in the mission; it is never commanded" in err
    assert "ignoring" in err
    assert "Traceback" not in err
    assert planner.returncode == 130
