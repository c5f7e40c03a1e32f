"""Scenarios against real ArduCopter SITL, run inside a private network namespace.

Each scenario is run by `tests/test_sitl.py` as a child process in its own `unshare -n`
(see `gcs_planner.live.sitl`), prints one JSON object with what it measured on its last line, and
stops every process it started. Run one by hand as root:

    python -m gcs_planner.live.sitl exec -- .venv/bin/python tests/sitl_scenarios.py boot
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pymavlink import mavutil

from gcs_planner.live.sitl import Sitl, SitlFleet, find_arducopter, in_netns
from swarm_common.mission import load_mission

ROOT = Path(__file__).resolve().parent.parent

HOME = (-35.363262, 149.165237, 584.0, 0.0)


def connect(url: str, timeout: float = 20.0):
    """A pymavlink connection that waits for SITL to accept."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            return mavutil.mavlink_connection(url, source_system=254, source_component=190)
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def read_param(conn, sysid: int, name: str, timeout: float = 10.0) -> float | None:
    deadline = time.monotonic() + timeout
    conn.mav.param_request_read_send(sysid, 1, name.encode(), -1)
    sent = time.monotonic()
    while time.monotonic() < deadline:
        msg = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if msg is not None and msg.param_id == name:
            return msg.param_value
        if time.monotonic() - sent > 1.0:
            conn.mav.param_request_read_send(sysid, 1, name.encode(), -1)
            sent = time.monotonic()
    return None


def scenario_boot() -> dict:
    """One SITL: it boots, answers as its system id, and takes extra parameters."""
    with tempfile.TemporaryDirectory() as d:
        sitl = Sitl.start(find_arducopter(), workdir=d, instance=2, sysid=7, home=HOME,
                          params={"FS_GCS_TIMEOUT": 7})
        try:
            sitl.wait_listening()
            conn = connect(sitl.url)
            hb = conn.wait_heartbeat(timeout=20)
            out = {"sysid": hb.get_srcSystem(), "autopilot": hb.autopilot,
                   "FS_GCS_TIMEOUT": read_param(conn, 7, "FS_GCS_TIMEOUT"),
                   "FS_GCS_ENABLE": read_param(conn, 7, "FS_GCS_ENABLE")}
            conn.close()
            return out
        finally:
            sitl.stop()


class Observer:
    """A second, passive ground-station link to each vehicle (system 254, no heartbeats, so
    it never counts for the GCS failsafe): mode, armed, altitude and the vehicle's own clock
    (time_boot_ms), which is what every wait below is measured in."""

    def __init__(self, urls: dict[int, str]):
        self.conns = {s: connect(u) for s, u in urls.items()}
        self.ms = dict.fromkeys(urls, 0)
        self.mode = dict.fromkeys(urls)
        self.armed = dict.fromkeys(urls, False)
        self.alt = dict.fromkeys(urls, 0.0)
        self.params: dict[tuple[int, str], float] = {}
        self.mode_at: dict[tuple[int, int], int] = {}  # (sysid, mode) -> first ms seen in it
        for s, c in self.conns.items():
            c.mav.command_long_send(s, 1, 511, 0, 33, 250000, 0, 0, 0, 0, 0)

    def poll(self) -> None:
        for s, c in self.conns.items():
            while True:
                m = c.recv_match(blocking=False)
                if m is None:
                    break
                if m.get_srcSystem() != s or m.get_srcComponent() != 1:
                    continue
                t = m.get_type()
                if hasattr(m, "time_boot_ms"):
                    self.ms[s] = max(self.ms[s], m.time_boot_ms)
                if t == "HEARTBEAT":
                    self.mode[s] = m.custom_mode
                    self.armed[s] = bool(m.base_mode & 128)
                    self.mode_at.setdefault((s, m.custom_mode), self.ms[s])
                elif t == "GLOBAL_POSITION_INT":
                    self.alt[s] = m.relative_alt / 1000.0
                elif t == "PARAM_VALUE":
                    self.params[(s, m.param_id)] = m.param_value

    def wait(self, cond, wall_timeout: float, what: str) -> None:
        deadline = time.monotonic() + wall_timeout
        while not cond():
            if time.monotonic() > deadline:
                raise TimeoutError(f"{what}: not after {wall_timeout:.0f} s; mode {self.mode} "
                                   f"armed {self.armed} alt {self.alt}")
            self.poll()
            time.sleep(0.01)

    def param(self, s: int, name: str) -> float:
        self.conns[s].mav.param_request_read_send(s, 1, name.encode(), -1)
        self.wait(lambda: (s, name) in self.params, 30, f"{name} of {s}")
        return self.params[(s, name)]

    def close(self) -> None:
        for c in self.conns.values():
            c.close()


def kill_planner_mid_search(planner, urls: dict[int, str], altitude: float,
                            settle_s: float = 15.0, wall_timeout: float = 150.0) -> dict:
    """Wait until every vehicle searches (armed, GUIDED, at altitude) for `settle_s` of its
    own time, SIGKILL the planner, and time each vehicle's switch to RTL and its landing."""
    obs = Observer(urls)
    try:
        sysids = sorted(urls)
        searching = {}

        def all_searching():
            for s in sysids:
                if s not in searching and obs.armed[s] and obs.mode[s] == 4 \
                        and obs.alt[s] > 0.9 * altitude:
                    searching[s] = obs.ms[s]
            return len(searching) == len(sysids) and all(
                obs.ms[s] - searching[s] > 1000 * settle_s for s in sysids)

        obs.wait(all_searching, wall_timeout, "every vehicle searching")
        fs = {s: (obs.param(s, "FS_GCS_ENABLE"), obs.param(s, "FS_GCS_TIMEOUT")) for s in sysids}
        assert planner.poll() is None, "the planner ended before it was killed"
        obs.poll()
        killed_ms = dict(obs.ms)
        planner.send_signal(signal.SIGKILL)
        planner.wait()
        obs.mode_at = {k: v for k, v in obs.mode_at.items() if v >= min(killed_ms.values())}
        obs.wait(lambda: all((s, 6) in obs.mode_at for s in sysids), wall_timeout, "RTL")
        obs.wait(lambda: not any(obs.armed.values()), wall_timeout, "landed and disarmed")
        return {str(s): {"fs_gcs_enable": fs[s][0], "fs_gcs_timeout": fs[s][1],
                         "rtl_after_s": (obs.mode_at[(s, 6)] - killed_ms[s]) / 1000.0,
                         "alt_end": obs.alt[s]} for s in sysids}
    finally:
        obs.close()


def scenario_sigkill() -> dict:
    """Three SITL with payloads, the planner killed with SIGKILL mid-search."""
    mission_path = ROOT / "missions" / "sitl.yaml"
    mission = load_mission(mission_path)
    with tempfile.TemporaryDirectory() as d:
        fleet = SitlFleet.start(mission_path, mission, find_arducopter(), d, speedup=10)
        planner = None
        try:
            connects = [a for u in fleet.gcs_urls for a in ("--connect", u)]
            planner = subprocess.Popen([sys.executable, "-m", "gcs_planner.cli", "run",
                                        str(mission_path), "--speedup", "10", *connects],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            urls = {s.sysid: s.url_serial1 for s in fleet.sitls}
            return kill_planner_mid_search(planner, urls, mission.flight.altitude)
        finally:
            if planner is not None and planner.poll() is None:
                planner.kill()
                planner.wait()
            fleet.stop()


def _acked(conn, command: int, timeout: float = 4.0) -> int | None:
    """Send COMMAND_LONG REQUEST_MESSAGE(AUTOPILOT_VERSION) and wait for its ack."""
    conn.mav.command_long_send(conn.target_system or 1, 1, command, 0, 148, 0, 0, 0, 0, 0, 0)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        msg = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
        if msg is not None and msg.command == command:
            return msg.result
    return None


def scenario_signing() -> dict:
    """SETUP_SIGNING on SERIAL0 gives SITL a key; on SERIAL1 it then signs its heartbeats,
    refuses an unsigned command and one signed with a wrong key, and answers one signed with
    the key (ArduPilot's rules, against which vehicle-sim is written)."""
    from swarm_common import signing

    key, wrong = bytes(range(32)), bytes(32 * [7])
    with tempfile.TemporaryDirectory() as d:
        sitl = Sitl.start(find_arducopter(), workdir=d, instance=0, sysid=1, home=HOME)
        try:
            sitl.wait_listening()
            conn0 = connect(sitl.url)
            conn0.wait_heartbeat(timeout=30)
            initial = signing.timestamp_of(time.time())
            conn0.mav.setup_signing_send(1, 1, list(key), initial)
            time.sleep(1.0)
            conn1 = connect(sitl.url_serial1)
            conn1.target_system = 1
            first = conn1.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
            unsigned = _acked(conn1, 512)
            signing.enable(conn1.mav, wrong, link_id=3, now=time.time())
            wrong_key = _acked(conn1, 512)
            signing.enable(conn1.mav, key, link_id=3, now=time.time())
            signed = _acked(conn1, 512)
            hb = conn1.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
            conn0.target_system = 1
            out = {"unsigned": unsigned, "wrong_key": wrong_key, "signed": signed,
                   "heartbeat_signed": bool(hb is not None and hb.get_signed()),
                   # the signature block of its first heartbeat on SERIAL1: link id, and the
                   # timestamp against SETUP_SIGNING's initial one, in seconds
                   "serial1_link_id": first.get_msgbuf()[-13] if first else None,
                   "timestamp_past_initial_s": (int.from_bytes(
                       first.get_msgbuf()[-12:-6], "little") - initial) / 1e5 if first else None,
                   # SERIAL0 is channel 0, ArduPilot's USB: unsigned still answered
                   "unsigned_on_serial0": _acked(conn0, 512)}
            conn0.close()
            conn1.close()
            return out
        finally:
            sitl.stop()


def _wait_for_line(path: Path, text: str, proc, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in path.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            raise RuntimeError(f"the planner exited {proc.returncode} before {text!r}: "
                               f"{path.read_text(errors='replace')[-3000:]}")
        time.sleep(0.05)
    raise TimeoutError(f"no {text!r} after {timeout:.0f} s: "
                       f"{path.read_text(errors='replace')[-3000:]}")


def _attack(conn, sysid: int) -> None:
    """What a stranger sends to take a flying copter: LAND (the command and the mode) and a
    forced DISARM, as the ground station's own system id."""
    ml = conn.mav
    ml.command_long_send(sysid, 1, mavutil.mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
    ml.command_long_send(sysid, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196,
                         0, 0, 0, 0, 0)
    ml.set_mode_send(sysid, mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 9)


def _forge_to_planner(port: int, count: int) -> int:
    """Unsigned packets as UAV 1 to the planner's port: a heartbeat saying it landed and
    disarmed (a take-over, if believed) and a scan full of detections (a false target)."""
    import socket

    from swarm_common.dialect import mavlink, new_codec

    ml = mavlink()
    ap, cam = new_codec(1, 1), new_codec(1, 100)
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        for k in range(count):
            hb = ml.MAVLink_heartbeat_message(ml.MAV_TYPE_QUADROTOR,
                                              ml.MAV_AUTOPILOT_ARDUPILOTMEGA, 1, 9, 3, 3)
            scan = ml.MAVLink_search_scan_message(0, 60000 + k, 5, 5, 0, 0, 100.0, 0, 1, 9,
                                                  [0, 1, -1, 0, 0, 1, 1, -1, -1] + [0] * 31,
                                                  [0, 0, 0, 1, -1, 1, -1, 1, -1] + [0] * 31, 0)
            for data in (hb.pack(ap), scan.pack(cam)):
                sock.sendto(data, ("127.0.0.1", port))
                sent += 1
            time.sleep(0.05)
    return sent


def scenario_signed_flight(workdir: str, speedup: str = "10") -> dict:
    """One SITL copter and its payload; the planner (--signing-key, --setup-signing) gives
    both the key with SETUP_SIGNING and flies the whole search signed. Once the copter
    searches, a stranger on SITL's SERIAL2 (a second telemetry radio) sends LAND, SET_MODE
    LAND and a forced DISARM unsigned, then signed with a wrong key, and watches the
    copter's heartbeats there (telemetry goes to every port); and forges unsigned packets as
    UAV 1 to the planner's port. `workdir` holds mission.yaml and signing.key; the planner
    writes signed.tlog and signed.json there."""
    from gcs_planner.live.sitl import sitl_ports
    from swarm_common import signing

    work = Path(workdir)
    mission_path = work / "mission.yaml"
    mission = load_mission(mission_path)
    sysid = mission.uavs[0].sysid
    wrong = bytes(32 * [7])
    fleet = SitlFleet.start(mission_path, mission, find_arducopter(), work / "fleet",
                            speedup=float(speedup))
    planner = stranger = None
    err_path, out_path = work / "planner.err", work / "planner.out"
    try:
        with open(err_path, "wb") as err, open(out_path, "wb") as out:
            planner = subprocess.Popen(
                [sys.executable, "-m", "gcs_planner.cli", "run", str(mission_path),
                 "--speedup", speedup, "--seed", "1", "--connect", fleet.gcs_urls[0],
                 "--signing-key", str(work / "signing.key"), "--setup-signing",
                 "--tlog", str(work / "signed.tlog"), "--json", str(work / "signed.json")],
                stdout=out, stderr=err, stdin=subprocess.DEVNULL)
        _wait_for_line(err_path, f"UAV {sysid}: climbing -> searching", planner, 150)
        stranger = mavutil.mavlink_connection(
            f"tcp:127.0.0.1:{sitl_ports(0)['serial2']}", source_system=255,
            source_component=190)
        _attack(stranger, sysid)                                   # unsigned
        signing.enable(stranger.mav, wrong, link_id=2, now=time.time())
        _attack(stranger, sysid)                                   # with a wrong key
        signing.disable(stranger.mav)  # to read SITL's signed telemetry without the key
        forged = _forge_to_planner(int(fleet.gcs_urls[0].rsplit(":", 1)[1]), 10)
        heartbeats, acks = [], []
        watch_until = time.monotonic() + 3.0                       # 30 s of SITL time at 10x
        while time.monotonic() < watch_until:
            m = stranger.recv_match(blocking=True, timeout=0.2)
            if m is None or m.get_srcSystem() != sysid or m.get_srcComponent() != 1:
                continue
            if m.get_type() == "HEARTBEAT":
                heartbeats.append((m.custom_mode, bool(m.base_mode & 128)))
            elif m.get_type() == "COMMAND_ACK":
                acks.append((m.command, m.result))
        # the control: on that same port a command signed with the key is answered
        signing.enable(stranger.mav, signing.load_key(work / "signing.key"), link_id=2,
                       now=time.time())
        stranger.target_system = sysid
        signed_ack = _acked(stranger, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE)
        planner.wait(240)
        result = {"rc": planner.returncode, "heartbeats_after": heartbeats,
                  "acks_to_stranger": acks, "forged": forged, "signed_ack": signed_ack,
                  "planner_out": out_path.read_text(errors="replace"),
                  "planner_err": err_path.read_text(errors="replace")[-4000:]}
    finally:
        if stranger is not None:
            stranger.close()
        if planner is not None and planner.poll() is None:
            planner.kill()
            planner.wait()
        fleet.stop()
    # what the payload refused and resent, printed when it stops
    result["payload_log"] = (work / "fleet" / "payload0.log").read_text(errors="replace")
    return result


SCENARIOS = {"boot": scenario_boot, "sigkill": scenario_sigkill, "signing": scenario_signing,
             "signed_flight": scenario_signed_flight}


def main(argv: list[str]) -> int:
    if not in_netns():
        print("run inside a private network namespace (see gcs_planner.live.sitl)", file=sys.stderr)
        return 2
    if find_arducopter() is None:
        print("no ArduCopter SITL binary", file=sys.stderr)
        return 2
    result = SCENARIOS[argv[0]](*argv[1:])
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
