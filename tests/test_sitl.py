"""Against ArduPilot's own ArduCopter SITL (../shared/sitl), each test in its own private
network namespace (`unshare -n`, as root). Skipped only when the binary is absent."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gcs_planner.live.sitl import find_arducopter, launch_home, netns_argv

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "tests" / "sitl_scenarios.py"

pytestmark = pytest.mark.skipif(
    find_arducopter() is None,
    reason="no ArduCopter SITL binary at ../shared/sitl/arducopter (or $ARDUCOPTER_SITL)")


def run_scenario(name: str, *args: str, timeout: float = 150.0) -> dict:
    """Run one scenario of tests/sitl_scenarios.py in a fresh namespace; its JSON result."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run(netns_argv([sys.executable, str(SCENARIOS), name, *args]),
                          capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)
    assert proc.returncode == 0, f"scenario {name} exited {proc.returncode}:\n" \
                                 f"{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_launcher_starts_one_sitl_with_its_sysid_and_extra_parameters():
    r = run_scenario("boot")
    assert r["sysid"] == 7
    assert r["autopilot"] == 3  # MAV_AUTOPILOT_ARDUPILOTMEGA
    assert r["FS_GCS_TIMEOUT"] == pytest.approx(7.0)
    assert r["FS_GCS_ENABLE"] == 0.0  # ArduCopter's default: the planner must set it


# ----------------------------------------------------------------------------- the fleet

def tlog_messages(path: Path) -> list:
    """Every message of a tlog, decoded with our dialect."""
    from pymavlink import mavutil

    from swarm_common.dialect import mavlink

    log = mavutil.mavlogfile(str(path), robust_parsing=True)
    log.first_byte = False  # keep our dialect's codec
    log.mav = mavlink().MAVLink(log, srcSystem=255, srcComponent=0)
    log.mav.robust_parsing = True
    out = []
    while True:
        msg = log.recv_msg()
        if msg is None:
            return out
        if msg.get_type() != "BAD_DATA":
            out.append(msg)


def check_flight(mission, msgs) -> dict:
    """What the done-means asks of a SITL flight, from its tlog alone."""
    from swarm_common.geo import LatLon, latlon_to_ne
    from swarm_common.grid import GridFrame

    grid = GridFrame(mission.grid, mission.origin)
    sysids = sorted(u.sysid for u in mission.uavs)
    track = {s: [] for s in sysids}  # (index in the log, lat, lon, relative alt)
    decisions = {s: [] for s in sysids}  # (index, to cell, rule)
    armed = {s: False for s in sysids}
    last_hb = {}
    for k, m in enumerate(msgs):
        src, t = m.get_srcSystem(), m.get_type()
        if t == "GLOBAL_POSITION_INT" and src in track and m.get_srcComponent() == 1 and m.lat:
            track[src].append((k, m.lat * 1e-7, m.lon * 1e-7, m.relative_alt / 1000.0))
        elif t == "SEARCH_DECISION" and src == 255:
            decisions[m.uav_sysid].append((k, (m.to_x, m.to_y), m.rule))
        elif t == "HEARTBEAT" and src in armed and m.get_srcComponent() == 1:
            armed[src] |= bool(m.base_mode & 128)
            last_hb[src] = m
    missed = []
    for s in sysids:
        ds = [d for d in decisions[s] if d[2] <= 3]  # decisions, not END / LOST entries
        for n, (k, cell, _) in enumerate(ds):
            end = ds[n + 1][0] if n + 1 < len(ds) else len(msgs)
            centre = grid.latlon_of_cell(cell)
            near = [math.hypot(*latlon_to_ne(centre, LatLon(lat, lon)))
                    for i, lat, lon, _ in track[s] if k < i < end]
            if not near or min(near) > 5.0:
                missed.append((s, n, cell, round(min(near), 1) if near else None))
    entries = 0
    for s in sysids:
        for _, lat, lon, _alt in track[s]:
            x, y = grid.xy_of_latlon(LatLon(lat, lon))
            entries += any(math.hypot(x - th.x, y - th.y) < th.radius
                           for th in mission.truth.threats)
    home_err = {}
    for s, u in zip(sysids, sorted(mission.uavs, key=lambda u: u.sysid), strict=True):
        _, lat, lon, alt = track[s][-1]
        hlat, hlon, _, _ = launch_home(mission, u)
        home_err[s] = (math.hypot(*latlon_to_ne(LatLon(hlat, hlon), LatLon(lat, lon))), alt)
    return {"armed": armed, "decisions": {s: len(d) for s, d in decisions.items()},
            "missed": missed, "threat_entries": entries, "home": home_err,
            "disarmed_at_end": {s: not (hb.base_mode & 128) for s, hb in last_hb.items()}}


def test_three_sitl_copters_fly_the_search_through_their_payloads(tmp_path):
    """`gcs-planner sitl`: three ArduCopter SITL at 10x at their geodetic homes (off their
    cells' centres), a payload each, the planner over UDP; the tlog shows the whole flight
    (armed, every decided cell flown within 5 m, home, disarmed, no threat entered), and the
    coverage is the headless run's."""
    from gcs_planner.offline.headless import simulate
    from swarm_common.mission import load_mission

    mission_path = ROOT / "missions" / "sitl.yaml"
    mission = load_mission(mission_path)
    tlog, summary = tmp_path / "sitl.tlog", tmp_path / "sitl.json"
    proc = subprocess.run(
        [sys.executable, "-m", "gcs_planner.cli", "sitl", str(mission_path), "--speedup", "10",
         "--seed", "1", "--tlog", str(tlog), "--json", str(summary), "--keep",
         str(tmp_path / "files")], capture_output=True, text=True, timeout=240, cwd=ROOT,
        env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert proc.returncode == 0, proc.stderr[-6000:]
    msgs = tlog_messages(tlog)
    homes = {m.get_srcSystem(): (m.latitude, m.longitude) for m in msgs
             if m.get_type() == "HOME_POSITION" and m.latitude}
    assert sorted(homes) == [1, 2, 3]  # each where its mission home says (uavs[k].home)
    for u in mission.uavs:
        lat, lon = homes[u.sysid]
        assert abs(lat * 1e-7 - u.home.lat) < 2e-7 and abs(lon * 1e-7 - u.home.lon) < 2e-7
    r = check_flight(mission, msgs)
    assert all(r["armed"].values()), r
    assert r["decisions"] == {1: 9, 2: 9, 3: 9}, r  # 8 decisions and the END entry each
    assert r["missed"] == [], r
    assert r["threat_entries"] == 0
    for s, (dist, alt) in r["home"].items():
        assert dist < 5.0 and alt < 1.0, (s, dist, alt)
    assert all(r["disarmed_at_end"].values()), r
    live = json.loads(summary.read_text())
    assert live["coverage"] == pytest.approx(simulate(mission, 1).summary["coverage"])


def test_sigkill_of_the_planner_sends_every_sitl_copter_home():
    """GCS failsafe: the planner set FS_GCS_ENABLE = 1 before arming; killed mid-search, every
    copter is in RTL within FS_GCS_TIMEOUT + 2 s of its own time, and lands."""
    r = run_scenario("sigkill")
    assert sorted(r) == ["1", "2", "3"]
    for s, v in r.items():
        assert v["fs_gcs_enable"] == 1.0, (s, v)
        assert 0 < v["rtl_after_s"] <= v["fs_gcs_timeout"] + 2.0, (s, v)
        assert v["alt_end"] < 1.0, (s, v)


def test_payloads_that_drop_scans_neither_stall_nor_crash_the_planner(tmp_path):
    """The payloads lose 70 % of their scan report datagrams (resends and triggered shots
    too): the planner asks again a bounded number of times (once, here), decides without
    the scan when none comes, and the mission ends with every copter home and disarmed."""
    import dataclasses

    from swarm_common.mission import dump_mission, load_mission

    mission = load_mission(ROOT / "missions" / "sitl.yaml")
    mission_path = tmp_path / "drop.yaml"  # one trigger per missing scan: a shorter test
    dump_mission(dataclasses.replace(mission, planner=dataclasses.replace(
        mission.planner, scan_retries=1)), mission_path)
    summary = tmp_path / "drop.json"
    proc = subprocess.run(
        [sys.executable, "-m", "gcs_planner.cli", "sitl", str(mission_path), "--speedup", "10",
         "--drop", "0.7", "--json", str(summary)], capture_output=True, text=True, timeout=300,
        cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert proc.returncode == 0, proc.stderr[-6000:]
    err = proc.stderr
    assert "asking for one" in err and "deciding without it" in err
    assert all(f"UAV {s}: returning -> done" in err for s in (1, 2, 3)), err[-3000:]
    assert "Traceback" not in err
    live = json.loads(summary.read_text())
    assert live["vehicles_lost"] == 0

def test_sitl_enforces_signing_as_vehicle_sim_does():
    """ArduCopter itself, given a key by SETUP_SIGNING: unsigned and wrong-key commands get
    no answer, a signed one is answered, and its own packets are signed."""
    r = run_scenario("signing")
    assert r["unsigned"] is None and r["wrong_key"] is None
    assert r["signed"] == 0  # MAV_RESULT_ACCEPTED
    assert r["heartbeat_signed"]
    # what vehicle-sim follows (docs/vehicle-sim.md, Signing) or documents as different:
    # signing from a minute past the initial timestamp; one link id per serial port; SERIAL0,
    # channel 0, taken for USB and never checked
    assert 60.0 <= r["timestamp_past_initial_s"] < 90.0, r
    assert r["serial1_link_id"] == 1
    assert r["unsigned_on_serial0"] == 0


def _signed(m) -> bool:
    buf = m.get_msgbuf()
    return buf[0] == 0xFD and bool(buf[2] & 1)


def test_a_whole_search_flown_signed_against_sitl_refuses_a_strangers_land(tmp_path):
    """MAVLink 2 signing end to end against ArduCopter itself: one SITL copter and its
    payload, `gcs-planner run --signing-key FILE --setup-signing`. The planner gives both
    the key with SETUP_SIGNING and flies the whole search signed (armed, every decided cell
    within 5 m, home, disarmed, the headless coverage); SITL and the payload sign everything
    from then on. Mid-search a stranger on SITL's SERIAL2 sends LAND, SET_MODE LAND and a
    forced DISARM unsigned and with a wrong key: SITL answers none and the copter flies on
    in GUIDED, armed (while a command signed with the key is answered there). Unsigned
    packets forged as UAV 1 to the planner's port (a landed, disarmed heartbeat, a scan of
    false detections) are dropped and counted."""
    import dataclasses

    from gcs_planner.offline.headless import simulate
    from swarm_common.mission import dump_mission, load_mission

    full = load_mission(ROOT / "missions" / "sitl.yaml")
    mission = dataclasses.replace(full, uavs=full.uavs[:1], steps=4)
    dump_mission(mission, tmp_path / "mission.yaml")
    mission = load_mission(tmp_path / "mission.yaml")
    (tmp_path / "signing.key").write_text(bytes(range(32)).hex() + "\n")
    r = run_scenario("signed_flight", str(tmp_path), timeout=300)
    assert r["rc"] == 0, r["planner_err"]
    # the stranger: nothing answered, the copter kept flying the search
    assert r["acks_to_stranger"] == []
    assert len(r["heartbeats_after"]) >= 2
    assert all(mode == 4 and armed for mode, armed in r["heartbeats_after"]), r
    assert r["signed_ack"] == 0  # the control: signed with the key, the same port answers
    # the forgeries to the planner: dropped and counted
    trust = [line for line in r["planner_out"].splitlines() if line.startswith("trust:")]
    assert trust and int(trust[0].split()[1]) >= r["forged"] == 20, r["planner_out"]
    assert "UAV 1: signing with our key" in r["planner_err"]
    msgs = tlog_messages(tmp_path / "signed.tlog")
    ours = [m for m in msgs if m.get_srcSystem() == 1]
    first = next(k for k, m in enumerate(ours) if _signed(m) and m.get_srcComponent() == 1)
    # unsigned after that: only the forged heartbeats (logged as heard, then dropped; the
    # forged scans are refused by the parser already, so not even logged)
    unsigned_after = [m for m in ours[first:] if not _signed(m)]
    assert [m.get_type() for m in unsigned_after] == ["HEARTBEAT"] * (r["forged"] // 2)
    assert all(m.custom_mode == 9 for m in unsigned_after)
    assert {m.get_srcComponent() for m in ours[first:] if _signed(m)} == {1, 100}
    assert all(_signed(m) for m in msgs if m.get_srcSystem() == 255)  # the planner signs
    r_flight = check_flight(mission, [m for m in msgs if m.get_srcSystem() != 1 or _signed(m)])
    assert r_flight["armed"] == {1: True}
    assert r_flight["decisions"] == {1: 5}, r_flight  # 4 decisions and the END entry
    assert r_flight["missed"] == [], r_flight
    dist, alt = r_flight["home"][1]
    assert dist < 5.0 and alt < 1.0
    assert r_flight["disarmed_at_end"] == {1: True}
    live = json.loads((tmp_path / "signed.json").read_text())
    assert live["coverage"] == pytest.approx(simulate(mission, 1).summary["coverage"])
