"""Standard ground stations drive vehicle-sim as they drive ArduCopter: MAVProxy (scripted on
its stdin), MAVSDK's native binding and MAVSDK's gRPC binding (with its bundled
mavsdk_server, inside a private network namespace since mavsdk_server listens on every
interface). Each test starts one simulated vehicle on an ephemeral loopback port, flies
GUIDED, arm, takeoff, goto, mission and fence upload and download, RTL or LAND, disarm, and
stops everything it started, within a bounded time."""

from __future__ import annotations

import dataclasses
import math
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from swarm_common.mission import dump_mission

BIN = Path(sys.executable).parent
HERE = Path(__file__).resolve().parent


def _free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.fixture()
def one_vehicle(small_mission, tmp_path):
    """A one-UAV mission file and a starter for vehicle-sim sending to a given port."""
    m = dataclasses.replace(small_mission, uavs=small_mission.uavs[:1])
    path = tmp_path / "one.yaml"
    dump_mission(m, path)
    procs = []

    def start(port: int, speedup: float = 5.0) -> subprocess.Popen:
        p = subprocess.Popen([sys.executable, "-m", "vehicle_sim.cli", str(path), "--speedup",
                              str(speedup), "--out", f"udpout:127.0.0.1:{port}"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.append(p)
        return p

    yield m, path, start
    for p in procs:
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


class _Console:
    """MAVProxy on a pipe: commands in, every output line collected by a thread."""

    def __init__(self, argv: list[str], cwd: Path):
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1, cwd=cwd)
        self.lines: list[str] = []
        self._seen = 0
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())

    def send(self, command: str) -> None:
        self._seen = len(self.lines)
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def expect(self, pattern: str, timeout: float = 30.0, since_send: bool = True) -> str:
        """The first line (since the last command) matching `pattern`; fails on time-out."""
        end = time.time() + timeout
        start = self._seen if since_send else 0
        while time.time() < end:
            for line in self.lines[start:]:
                if re.search(pattern, line):
                    return line
            time.sleep(0.05)
        raise AssertionError(f"MAVProxy: no {pattern!r} in {timeout:.0f} s; last lines:\n"
                             + "\n".join(self.lines[-40:]))

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def _wpl(rows) -> str:
    """QGC WPL 110 text: (seq, current, frame, command, p1, lat, lon, alt) per row."""
    out = ["QGC WPL 110"]
    for seq, cur, frame, cmd, p1, lat, lon, alt in rows:
        out.append(f"{seq}\t{cur}\t{frame}\t{cmd}\t{p1}\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t{alt}\t1")
    return "\n".join(out) + "\n"


def test_mavproxy_flies_lists_and_sees_no_loss(one_vehicle, tmp_path):
    from pymavlink import mavutil

    m, _, start = one_vehicle
    port = _free_udp_port()
    con = _Console([sys.executable, str(BIN / "mavproxy.py"), f"--master=udpin:127.0.0.1:{port}",
                    f"--state-basedir={tmp_path}",
                    "--default-modules=link,param,mode,arm,wp,fence,rally,cmdlong,misc,log"],
                   cwd=tmp_path)
    try:
        start(port)
        con.expect(r"Detected vehicle 1:1", 60, since_send=False)
        t_online = time.time()
        con.expect(r"GPS lock", 30, since_send=False)
        # MAVFTP is refused at once: every parameter comes by PARAM_REQUEST_LIST, well
        # before MAVProxy's 12 s FTP time-out
        con.expect(r"Received \d+ parameters", 30, since_send=False)
        assert time.time() - t_online < 10.0
        con.send("mode guided")
        con.expect(r"Mode GUIDED")
        con.send("arm throttle")
        con.expect(r"COMPONENT_ARM_DISARM: ACCEPTED")
        con.send("takeoff 20")
        con.expect(r"NAV_TAKEOFF: ACCEPTED")
        con.expect(r"height (1[5-9]|2[0-9])", 30)
        lat0, lon0 = m.origin.lat, m.origin.lon
        # where the vehicle is: from MAVProxy's own tlog, read so far
        mlog = mavutil.mavlink_connection(str(tmp_path / "mav.tlog"))
        pos = None
        while (msg := mlog.recv_match(type="GLOBAL_POSITION_INT")) is not None:
            if msg.lat:
                pos = msg
        assert pos is not None
        lat, lon = pos.lat * 1e-7 + 0.0006, pos.lon * 1e-7
        con.send(f"guided {lat:.7f} {lon:.7f} 25")
        con.expect(r"DO_REPOSITION: ACCEPTED")
        con.expect(r"height [23][0-9]", 60)
        end = time.time() + 60
        while True:   # there: MAVProxy's own view of the vehicle's position
            con.send("status GLOBAL_POSITION_INT")
            line = con.expect(r"GLOBAL_POSITION_INT \{", 10)
            got = re.search(r"lat : (-?\d+), lon : (-?\d+)", line)
            if got and abs(int(got[1]) * 1e-7 - lat) < 2e-6 \
                    and abs(int(got[2]) * 1e-7 - lon) < 2e-6:
                break
            assert time.time() < end, f"guided target not reached: {line}"
            time.sleep(0.5)
        wp = tmp_path / "wp.txt"
        wp.write_text(_wpl([(0, 1, 0, 16, 0, pos.lat * 1e-7, pos.lon * 1e-7, 584),
                            (1, 0, 3, 16, 0, lat, lon, 20), (2, 0, 3, 16, 0, lat, lon + 4e-4,
                                                             20)]))
        con.send(f"wp load {wp}")
        con.expect(r"MISSION_ACK: TYPE_MISSION: ACCEPTED")
        con.send("wp list")
        con.expect(r"Saved 3 waypoints")
        fence = tmp_path / "fence.txt"
        corners = [(lat0 - 0.02, lon0 - 0.02), (lat0 - 0.02, lon0 + 0.05),
                   (lat0 + 0.05, lon0 + 0.05), (lat0 + 0.05, lon0 - 0.02)]
        fence.write_text(_wpl([(k, 0, 0, 5001, 4, a, b, 0) for k, (a, b) in enumerate(corners)]
                              + [(4, 0, 0, 5004, 30, lat0 + 0.01, lon0 + 0.01, 0)]))
        con.send(f"fence load {fence}")
        con.expect(r"MISSION_ACK: TYPE_FENCE: ACCEPTED")
        con.send("fence list")
        con.expect(r"Saved 5 fence items")
        listed = [line for line in con.lines if re.match(r"500[14] 0 ", line)]
        assert [line.split()[0] for line in listed[-5:]] == ["5001"] * 4 + ["5004"]
        con.send("link")
        line = con.expect(r"link 1 OK \(")
        assert re.search(r" 0 lost, 0\.0% loss", line), line
        con.send("mode rtl")
        con.expect(r"Mode RTL")
        con.expect(r"Disarming motors", 120)
    finally:
        con.close()
    text = (tmp_path / "mav.parm").read_text()
    assert "FENCE_ACTION" in text and "WPNAV_SPEED" in text


def _wait(pred, timeout: float, what: str):
    end = time.time() + timeout
    while time.time() < end:
        value = pred()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"MAVSDK: {what} not within {timeout:.0f} s")


def test_mavsdk_native_binding(one_vehicle):
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.geofence import Geofence
    from mavsdk.plugins.mission_raw import MissionItem, MissionRaw
    from mavsdk.plugins.telemetry import Telemetry

    _, _, start = one_vehicle
    port = _free_udp_port()
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        from mavsdk import ConnectionResult

        assert sdk.add_any_connection(f"udpin://127.0.0.1:{port}") == ConnectionResult.SUCCESS
        start(port)
        system = sdk.first_autopilot(60.0)
        assert system is not None
        tel, act = Telemetry(system), Action(system)
        mission, gf = MissionRaw(system), Geofence(system)
        gps = _wait(lambda: tel.gps_info().fix_type >= 3 and tel.gps_info(), 30, "gps_info")
        assert gps.num_satellites >= 6
        home = _wait(lambda: not math.isnan(tel.home().latitude_deg) and tel.home(), 30,
                     "home")
        act.arm()
        act.set_takeoff_altitude(20.0)
        act.takeoff()
        _wait(lambda: tel.position().relative_altitude_m > 19.5, 60, "takeoff")
        p = tel.position()
        lat = p.latitude_deg + 0.0005
        act.goto_location(lat, p.longitude_deg, p.absolute_altitude_m, float("nan"))
        _wait(lambda: abs(tel.position().latitude_deg - lat) < 2e-6, 60, "goto_location")
        items = [MissionItem(seq=k, frame=6 if k else 0, command=16, current=int(k == 0),
                             autocontinue=1, x=int(round((lat + k * 1e-4) * 1e7)),
                             y=int(round(p.longitude_deg * 1e7)), z=20.0 if k else 584.0,
                             mission_type=0) for k in range(3)]
        mission.upload_mission(items)
        got = mission.download_mission()
        assert [(i.x, i.y, i.z) for i in got[1:]] == [(i.x, i.y, i.z) for i in items[1:]]
        assert (got[0].x, got[0].y) == (round(home.latitude_deg * 1e7),
                                        round(home.longitude_deg * 1e7))
        fence = [MissionItem(seq=k, frame=0, command=5001, current=0, autocontinue=1,
                             param1=4.0, x=int(round((p.latitude_deg + a) * 1e7)),
                             y=int(round((p.longitude_deg + b) * 1e7)), z=0.0, mission_type=1)
                 for k, (a, b) in enumerate([(-0.01, -0.01), (-0.01, 0.01), (0.01, 0.01),
                                             (0.01, -0.01)])]
        mission.upload_geofence(fence)
        got = mission.download_geofence()
        assert [(i.command, i.param1, i.x, i.y) for i in got] == [
            (i.command, i.param1, i.x, i.y) for i in fence]
        gf.clear_geofence()
        assert mission.download_geofence() == []
        act.return_to_launch()
        _wait(lambda: tel.flight_mode().name == "RETURN_TO_LAUNCH", 10, "RTL")
        _wait(lambda: tel.position().relative_altitude_m < 15.5, 60, "RTL descent")
        act.land()
        _wait(lambda: not tel.armed(), 120, "landed and disarmed")
    finally:
        sdk.destroy()


@pytest.mark.skipif(os.geteuid() != 0, reason="a private network namespace needs root "
                                                "(CI runs as root)")
def test_mavsdk_grpc_binding_in_a_private_namespace(small_mission, tmp_path):
    from gcs_planner.live.sitl import netns_argv

    m = dataclasses.replace(small_mission, uavs=small_mission.uavs[:1])
    path = tmp_path / "one.yaml"
    dump_mission(m, path)
    p = subprocess.run(netns_argv([sys.executable, str(HERE / "interop_mavsdk_grpc.py"),
                                   str(path)]), capture_output=True, text=True, timeout=240,
                       cwd=tmp_path)
    assert p.returncode == 0, (p.stdout + p.stderr)[-3000:]
    assert "all done" in p.stdout, p.stdout[-3000:]
