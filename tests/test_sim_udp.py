"""`vehicle-sim` as a process on loopback UDP, driven by pymavlink as a plain ground station.

Every socket binds 127.0.0.1 on an ephemeral port; every process is stopped (SIGINT, and
killed if it does not exit) before the test ends.
"""

from __future__ import annotations

import math
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from pymavlink import mavutil

from vehicle_sim import cli
from vehicle_sim.testing import GroundStation

ROOT = Path(__file__).resolve().parent.parent
SPEEDUP = 20

MISSION = {
    "name": "udp",
    "grid": {"cols": 10, "rows": 10, "cell_size": 50.0},
    "sensor": {"radius": 100.0, "p_detect": 0.9, "p_false": 0.1},
    "uavs": [{"sysid": 1, "cell": [1, 0]}, {"sysid": 2, "cell": [6, 0]}],
    "flight": {"altitude": 10.0},
    # 20 s of EKF start-up is one wall second at 20x: time to see arming refused
    "vehicle": {"ekf_ready_s": 20.0},
    "truth": {"targets": [{"x": 120.0, "y": 80.0}], "threats": []},
}


@pytest.fixture
def mission_file(tmp_path: Path) -> Path:
    path = tmp_path / "udp.yaml"
    path.write_text(yaml.safe_dump(MISSION))
    return path


def start_sim(mission: Path, *args: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "vehicle_sim.cli", str(mission),
                             "--speedup", str(SPEEDUP), *args],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


def stop_sim(proc: subprocess.Popen, sig: int = signal.SIGINT) -> tuple[int, str, str]:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return proc.returncode, out, err


class Gcs:
    """pymavlink as the ground station: wait for messages from one system id."""

    def __init__(self) -> None:
        self.conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255,
                                               source_component=190)
        self.port = self.conn.port.getsockname()[1]
        self.texts: list[str] = []

    def wait(self, kind: str, sysid: int, pred=lambda m: True, timeout: float = 15.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT" and m.get_srcSystem() == sysid:
                self.texts.append(m.text)
            if m.get_type() == kind and m.get_srcSystem() == sysid and pred(m):
                return m
        raise AssertionError(f"no {kind} from {sysid} within {timeout} s")

    def command(self, sysid: int, command: int, *params: float) -> int:
        """COMMAND_LONG, retried once a second like a GCS; the ack's result."""
        p = list(params) + [0.0] * (7 - len(params))
        for _ in range(5):
            self.conn.mav.command_long_send(sysid, 1, command, 0, *p)
            try:
                ack = self.wait("COMMAND_ACK", sysid, lambda m: m.command == command, 1.0)
                return ack.result
            except AssertionError:
                continue
        raise AssertionError(f"command {command} to {sysid}: no COMMAND_ACK")

    def close(self) -> None:
        self.conn.close()


def test_a_whole_flight_over_udp_with_pymavlink(mission_file):
    m = mavutil.mavlink
    gcs = Gcs()
    proc = start_sim(mission_file, "--out", f"udpout:127.0.0.1:{gcs.port}")
    try:
        hb = gcs.wait("HEARTBEAT", 1)
        assert hb.type == m.MAV_TYPE_QUADROTOR and hb.autopilot == m.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert gcs.command(1, m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                           4) == m.MAV_RESULT_ACCEPTED
        gcs.wait("HEARTBEAT", 1, lambda h: h.custom_mode == 4)
        # before the EKF has a position: refused, with ArduPilot's PreArm text
        assert gcs.command(1, m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_FAILED
        assert any(t.startswith("PreArm: ") for t in gcs.texts)   # sent with the refusal
        gcs.wait("EKF_STATUS_REPORT", 1, lambda e: e.flags & m.EKF_POS_HORIZ_ABS)
        assert gcs.command(1, m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
        gcs.wait("HEARTBEAT", 1, lambda h: h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
        assert gcs.command(1, m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0,
                           10.0) == m.MAV_RESULT_ACCEPTED
        gp = gcs.wait("GLOBAL_POSITION_INT", 1, lambda g: g.relative_alt > 9900)
        assert gp.relative_alt == pytest.approx(10000, abs=100)
        target = (20.0, 10.0, -10.0)
        gcs.conn.mav.set_position_target_local_ned_send(
            0, 1, 1, m.MAV_FRAME_LOCAL_NED, 0b0000110111111000, *target, 0, 0, 0, 0, 0, 0, 0, 0)
        lp = gcs.wait("LOCAL_POSITION_NED", 1,
                      lambda p: math.dist((p.x, p.y, p.z), target) < 1.0)
        assert math.dist((lp.x, lp.y, lp.z), target) < 1.0
        assert gcs.command(1, m.MAV_CMD_NAV_RETURN_TO_LAUNCH) == m.MAV_RESULT_ACCEPTED
        gcs.wait("HEARTBEAT", 1, lambda h: h.custom_mode == 6)
        gcs.wait("HEARTBEAT", 1, lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED,
                 timeout=30.0)
        state = gcs.wait("EXTENDED_SYS_STATE", 1)
        assert state.landed_state == m.MAV_LANDED_STATE_ON_GROUND
        lp = gcs.wait("LOCAL_POSITION_NED", 1)
        assert math.dist((lp.x, lp.y, lp.z), (0, 0, 0)) < 1.0
        assert "Disarming motors" in gcs.texts
        # the other vehicle on the shared link heard everything and did nothing
        hb2 = gcs.wait("HEARTBEAT", 2)
        assert hb2.custom_mode == 0 and not hb2.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
    finally:
        rc, out, err = stop_sim(proc)
        gcs.close()
    assert rc == 0, err
    for sysid in (1, 2):
        assert re.search(rf"sysid {sysid} sends to udpout:127\.0\.0\.1:{gcs.port} "
                         r"\(local 127\.0\.0\.1:\d+, shared by all vehicles\)", out)
    assert "stopped after" in out


def _consecutive_ports() -> tuple[socket.socket, socket.socket]:
    for _ in range(50):
        a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        a.bind(("127.0.0.1", 0))
        port = a.getsockname()[1]
        b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            b.bind(("127.0.0.1", port + 1))
            return a, b
        except OSError:
            a.close()
            b.close()
    pytest.skip("no two consecutive free ports")


def _recv(sock: socket.socket, gcs: GroundStation, link, want, timeout: float = 10.0):
    sock.settimeout(0.2)
    end = time.monotonic() + timeout
    seen = []
    while time.monotonic() < end:
        try:
            data, addr = sock.recvfrom(65535)
        except TimeoutError:
            continue
        for msg in gcs.decode(link, [data]):
            seen.append(msg)
            if want(msg):
                return msg, addr, seen
    raise AssertionError("nothing matching arrived")


def test_default_layout_one_port_per_vehicle():
    a, b = _consecutive_ports()
    base = a.getsockname()[1]
    mission = ROOT / "missions" / "small.yaml"   # three UAVs: the third gets base + 2
    proc = start_sim(mission, "--port-base", str(base))
    gcs = GroundStation()
    try:
        hb1, _, seen1 = _recv(a, gcs, 1, lambda m: m.get_type() == "HEARTBEAT")
        hb2, addr2, seen2 = _recv(b, gcs, 2, lambda m: m.get_type() == "HEARTBEAT")
        assert {m.get_srcSystem() for m in seen1} == {1}
        assert {m.get_srcSystem() for m in seen2} == {2}
        b.sendto(gcs.set_mode(2, 4), addr2)          # replies go back on the same socket
        ack, _, _ = _recv(b, gcs, 2, lambda m: m.get_type() == "COMMAND_ACK")
        assert (ack.command, ack.result, ack.get_srcSystem()) == (176, 0, 2)
    finally:
        rc, out, err = stop_sim(proc, signal.SIGTERM)
        a.close()
        b.close()
    assert rc == 0, err
    for k in range(3):
        assert f"sysid {k + 1} sends to udpout:127.0.0.1:{base + k}" in out


def test_udpin_link_answers_once_spoken_to_and_survives_garbage(mission_file):
    proc = start_sim(mission_file, "--out", "udpin:127.0.0.1:0")
    gcs = GroundStation()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    try:
        line = proc.stdout.readline()
        port = int(re.search(r"local 127\.0\.0\.1:(\d+)", line).group(1))
        rng = np.random.default_rng(3)
        for _ in range(200):                      # garbage first: it must not matter
            sock.sendto(rng.bytes(int(rng.integers(1, 400))), ("127.0.0.1", port))
        sock.sendto(gcs.set_mode(1, 4)[:9], ("127.0.0.1", port))   # a truncated frame
        sock.sendto(gcs.heartbeat(), ("127.0.0.1", port))
        for _ in range(10):                       # retried as a GCS would
            sock.sendto(gcs.set_mode(2, 5), ("127.0.0.1", port))
            try:
                ack, _, _ = _recv(sock, gcs, "x", lambda m: m.get_type() == "COMMAND_ACK",
                                  timeout=1.0)
                break
            except AssertionError:
                continue
        else:
            raise AssertionError("no answer")
        assert (ack.get_srcSystem(), ack.command, ack.result) == (2, 176, 0)
        assert proc.poll() is None
    finally:
        rc, out, err = stop_sim(proc)
        sock.close()
    assert rc == 0, err
    assert "Traceback" not in err


def test_cli_usage_and_mission_errors_exit_2(tmp_path, capsys, mission_file):
    with pytest.raises(SystemExit) as e:
        cli.main(["--help"])
    assert e.value.code == 0 and "vehicle-sim missions/paper.yaml" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        cli.main([])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        cli.main([str(mission_file), "--port-base", "1", "--out", "udpout:127.0.0.1:9"])
    assert e.value.code == 2
    bad = tmp_path / "bad.yaml"
    bad.write_text("grid: {cols: 0, rows: 5, cell_size: 10}\n")
    assert cli.main([str(bad)]) == 2
    assert "bad.yaml: grid.cols: must be >= 1" in capsys.readouterr().err
    no_truth = tmp_path / "no_truth.yaml"
    data = dict(MISSION)
    del data["truth"]
    no_truth.write_text(yaml.safe_dump(data))
    assert cli.main([str(no_truth)]) == 2
    assert "truth" in capsys.readouterr().err
    assert cli.main([str(mission_file), "--out", "udpout:127.0.0.1:9", "--out",
                     "udpout:127.0.0.1:10", "--out", "udpout:127.0.0.1:11"]) == 2
    assert "once per vehicle" in capsys.readouterr().err
    assert cli.main([str(mission_file), "--out", "tcp:127.0.0.1:5760"]) == 2
    assert cli.main([str(mission_file), "--out", "udpout:127.0.0.1:notaport"]) == 2
    assert cli.main([str(mission_file), "--speedup", "0"]) == 2
