"""Differential conformance: one scripted ground-station sequence against vehicle-sim and
against ArduCopter SITL, with what each did, measured in the vehicle's own time.

    sudo .venv/bin/python benchmarks/conformance.py [--speedup 10] [--json FILE]

Runs itself inside a private network namespace (`unshare -n`, so root), then, one after the
other on tcp:127.0.0.1:5760, `vehicle-sim missions/sitl.yaml --tcp` (UAV 1) and SITL
instance 0 (`gcs_planner.live.sitl`) at UAV 1's home, and on each: listens 5 s of vehicle time
before asking for anything, asks for GPS_GLOBAL_ORIGIN / HOME_POSITION every 2 s, streams,
GUIDED, arms every second until accepted, takes off to 20 m, a 30 m GUIDED leg north,
DO_DIGICAM_CONTROL to the autopilot, an unknown mode, then LAND, and times the descent and
the disarm. Prints a markdown table (docs/conformance.md holds the measured one).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pymavlink import mavutil  # noqa: E402

from gcs_planner.live.sitl import Sitl, find_arducopter, in_netns, launch_home, netns_argv  # noqa: E402
from swarm_common.mission import load_mission  # noqa: E402

MISSION = ROOT / "missions" / "sitl.yaml"
SPEEDUP = [10.0]


class Gcs:
    """A scripted ground station (system 255) on one TCP link, timing in vehicle ms."""

    def __init__(self, url: str):
        deadline = time.monotonic() + 30
        while True:
            try:
                self.c = mavutil.mavlink_connection(url, source_system=255, source_component=190)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        self.ms = 0
        self.first_ms = None
        self.types: dict[str, int] = {}  # message type -> first vehicle ms
        self.last: dict[str, object] = {}
        self.acks: list[tuple[int, int, int]] = []  # ms, command, result
        self.texts: list[tuple[int, str]] = []
        self.alts: list[tuple[int, float]] = []
        self.ne: list[tuple[int, float, float]] = []
        self._hb_wall = 0.0

    def pump(self, seconds_wall: float = 0.02) -> None:
        end = time.monotonic() + seconds_wall
        while True:
            if time.monotonic() - self._hb_wall > 0.1:  # GCS heartbeat, often enough at 10x
                self._hb_wall = time.monotonic()
                self.c.mav.heartbeat_send(6, 8, 0, 0, 4)
            m = self.c.recv_match(blocking=True, timeout=0.01)
            if m is not None and m.get_srcSystem() == 1 and m.get_srcComponent() == 1:
                t = m.get_type()
                if hasattr(m, "time_boot_ms"):
                    self.ms = max(self.ms, m.time_boot_ms)
                    if self.first_ms is None:
                        self.first_ms = m.time_boot_ms
                self.types.setdefault(t, self.ms)
                self.last[t] = m
                if t == "COMMAND_ACK":
                    self.acks.append((self.ms, m.command, m.result))
                elif t == "STATUSTEXT":
                    self.texts.append((self.ms, m.text))
                elif t == "GLOBAL_POSITION_INT":
                    self.alts.append((self.ms, m.relative_alt / 1000.0))
                elif t == "LOCAL_POSITION_NED":
                    self.ne.append((self.ms, m.x, m.y))
            if time.monotonic() >= end:
                return

    def until(self, cond, sim_s: float, every_s: float | None = None, action=None) -> bool:
        start = self.ms
        last = None
        wall_end = time.monotonic() + 300
        while self.ms - start < sim_s * 1000 and time.monotonic() < wall_end:
            if action is not None and (last is None or self.ms - last >= every_s * 1000):
                last = self.ms
                action()
            self.pump()
            if cond():
                return True
        return False

    def cmd(self, command: int, *p: float, comp: int = 1) -> None:
        p = tuple(p) + (0.0,) * (7 - len(p))
        self.c.mav.command_long_send(1, comp, command, 0, *p)

    def ack(self, command: int, after_ms: int) -> int | None:
        for ms, c, r in self.acks:
            if c == command and ms >= after_ms:
                return r
        return None

    @property
    def mode(self) -> int | None:
        hb = self.last.get("HEARTBEAT")
        return hb.custom_mode if hb is not None else None

    @property
    def armed(self) -> bool:
        hb = self.last.get("HEARTBEAT")
        return bool(hb and hb.base_mode & 128)


def rate(samples, lo: float, hi: float) -> float | None:
    """Mean vertical speed (m/s) between heights lo and hi."""
    inside = [(ms, a) for ms, a in samples if lo <= a <= hi]
    if len(inside) < 2 or inside[-1][0] == inside[0][0]:
        return None
    return abs(inside[-1][1] - inside[0][1]) / ((inside[-1][0] - inside[0][0]) / 1000.0)


def script(url: str) -> dict:
    g = Gcs(url)
    r: dict = {}
    wall_end = time.monotonic() + 5.0 / SPEEDUP[0]  # nothing asked for yet: wall clock
    while time.monotonic() < wall_end:
        g.pump()
    r["boot_types"] = sorted(g.types)
    ml = g.c.mav
    # the vehicle's clock (time_boot_ms) for every wait below: SYSTEM_TIME at 5 Hz (SITL
    # sends nothing with a time before it is asked)
    g.cmd(511, 2, 2e5)
    wall_end = time.monotonic() + 5.0
    while g.ms == 0 and time.monotonic() < wall_end:
        g.pump()
    g.until(lambda: "GPS_GLOBAL_ORIGIN" in g.types and "HOME_POSITION" in g.types, 120, 2.0,
            lambda: (g.cmd(512, 49), g.cmd(512, 242)))
    r["origin_s"] = g.types.get("GPS_GLOBAL_ORIGIN", 0) / 1000.0
    r["home_s"] = g.types.get("HOME_POSITION", 0) / 1000.0
    for msg_id, hz in ((33, 4), (32, 4), (245, 2), (85, 2), (1, 1)):
        g.cmd(511, msg_id, 1e6 / hz)
    t = g.ms
    g.cmd(176, 1, 4)
    g.until(lambda: g.mode == 4, 10)
    r["guided_ack"] = g.ack(176, t)
    r["guided_s"] = (g.ms - t) / 1000.0
    t = g.ms
    g.until(lambda: g.armed, 120, 1.0, lambda: g.cmd(400, 1))
    r["armed_at_s"] = g.ms / 1000.0
    r["arm_refusals"] = sorted({txt for ms, txt in g.texts if t <= ms and (
        txt.startswith(("Arm:", "PreArm:")))})
    t = g.ms
    g.cmd(22, 0, 0, 0, 0, 0, 0, 20)
    g.until(lambda: g.alts and g.alts[-1][1] > 19.0, 60)
    r["takeoff_ack"] = g.ack(22, t)
    r["climb_m_s"] = rate([a for a in g.alts if a[0] >= t], 3.0, 17.0)
    t = g.ms
    n0 = g.ne[-1][1] if g.ne else 0.0
    ml.set_position_target_local_ned_send(0, 1, 1, 1, 0x0DF8, n0 + 30.0, g.ne[-1][2], -20,
                                          0, 0, 0, 0, 0, 0, 0, 0)
    g.until(lambda: g.ne and abs(g.ne[-1][1] - (n0 + 30.0)) < 1.0, 60)
    leg = [(ms, n) for ms, n, _ in g.ne if ms >= t]
    r["target_ack"] = "none" if not [a for a in g.acks if a[1] == 84 and a[0] >= t] else "ack"
    echo = g.last.get("POSITION_TARGET_LOCAL_NED")
    r["target_echo"] = bool(echo and abs(echo.x - (n0 + 30.0)) < 0.5)
    r["leg_30m_s"] = (leg[-1][0] - leg[0][0]) / 1000.0 if leg else None
    speeds = [(b[1] - a[1]) / ((b[0] - a[0]) / 1000.0) for a, b in zip(leg, leg[1:],
                                                                       strict=False)
              if b[0] > a[0]]
    r["leg_max_speed_m_s"] = max(speeds) if speeds else None
    t = g.ms
    g.cmd(203, 0, 0, 0, 0, 1)
    g.until(lambda: g.ack(203, t) is not None, 5)
    r["digicam_ack"] = g.ack(203, t)
    t = g.ms
    g.cmd(176, 1, 99)
    g.until(lambda: g.ack(176, t) is not None, 5)
    r["bad_mode_ack"] = g.ack(176, t)
    t = g.ms
    g.cmd(176, 1, 9)
    g.until(lambda: not g.armed, 120)
    land = [a for a in g.alts if a[0] >= t]
    r["land_high_m_s"] = rate(land, 11.0, 18.0)
    r["land_low_m_s"] = rate(land, 1.0, 8.0)
    touch = next((ms for ms, a in land if a < 0.3), None)
    r["disarm_after_touchdown_s"] = (g.ms - touch) / 1000.0 if touch else None
    g.c.close()
    return r


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speedup", type=float, default=10.0)
    ap.add_argument("--json")
    args = ap.parse_args()
    if not in_netns():
        return subprocess.run(netns_argv([sys.executable, *sys.argv])).returncode
    SPEEDUP[0] = args.speedup
    mission = load_mission(MISSION)
    out = {}
    sim = subprocess.Popen([sys.executable, "-m", "vehicle_sim.cli", str(MISSION), "--tcp",
                            "--speedup", f"{args.speedup:g}"], stdout=subprocess.DEVNULL)
    try:
        out["vehicle-sim"] = script("tcp:127.0.0.1:5760")
    finally:
        sim.terminate()
        sim.wait()
    uav = min(mission.uavs, key=lambda u: u.sysid)
    with tempfile.TemporaryDirectory() as d:
        sitl = Sitl.start(find_arducopter(), workdir=d, instance=0, sysid=uav.sysid,
                          home=launch_home(mission, uav), speedup=args.speedup)
        try:
            sitl.wait_listening()
            out["SITL"] = script(sitl.url)
        finally:
            sitl.stop()
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    def fmt(v) -> str:
        if isinstance(v, float) and math.isfinite(v):
            return f"{v:.2f}"
        return ", ".join(v) if isinstance(v, list) else str(v)

    print("| measured | vehicle-sim | ArduCopter SITL |\n|---|---|---|")
    for k in out["SITL"]:
        print(f"| {k} | {fmt(out['vehicle-sim'].get(k))} | {fmt(out['SITL'].get(k))} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
