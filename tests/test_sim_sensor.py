"""The search sensor over MAVLink: the scan rule, the report contents, DIGICAM scans."""

from __future__ import annotations

from swarm_common.grid import GridFrame
from swarm_common.world import World, sensor_rng, threat_report
from vehicle_sim.testing import Lockstep, acks, small_mission

SEED = 7


def reports(ls: Lockstep, sysid: int) -> list[dict]:
    """SEARCH_THREAT / SEARCH_SCAN messages regrouped per scan_seq, in arrival order."""
    scans: dict[int, dict] = {}
    for m in ls.inbox[sysid]:
        kind = m.get_type()
        if kind not in ("SEARCH_SCAN", "SEARCH_THREAT"):
            continue
        s = scans.setdefault(m.scan_seq, {"seq": m.scan_seq, "threats": [], "parts": [],
                                          "order": []})
        if kind == "SEARCH_THREAT":
            if (m.threat_id, m.lat, m.lon, m.radius) in s["threats"]:
                continue  # a scan resent on request: the same report again
            s["threats"].append((m.threat_id, m.lat, m.lon, m.radius))
        else:
            if any(p.part == m.part for p in s["parts"]):
                continue
            s["parts"].append(m)
        s["order"].append(kind)
    out = []
    for s in scans.values():
        p0 = s["parts"][0]
        s["cell"] = (p0.cell_x, p0.cell_y)
        s["detections"] = sorted((p.det_dx[k], p.det_dy[k]) for p in s["parts"]
                                 for k in range(p.det_count))
        out.append(s)
    return out


def expected(mission, cells, sysid=1, seed=SEED):
    """The headless side: World.scan once per cell with the same per-vehicle stream."""
    grid = GridFrame(mission.grid, mission.origin)
    world = World(grid, mission.sensor, mission.truth)
    rng = sensor_rng(seed, sysid)
    out = []
    for c in cells:
        r = world.scan(c, rng)
        out.append((c, sorted((i - c[0], j - c[1]) for i, j in r.detections),
                    [(k, *threat_report(grid, mission.truth.threats[k])) for k in r.threats]))
    return out


def fly_path(ls: Lockstep, sysid: int, cells) -> None:
    v = ls.fleet.vehicles[sysid]
    for c in cells:
        n, e = v.frame.local_of_cell(c)
        ls.send(sysid, ls.gcs.goto_local(sysid, n, e, -20.0))
        assert ls.run_until(lambda: v.vehicle.settled, 120)
        ls.advance(2.0)  # hovering on the centre: no second scan


def test_scans_when_passing_cell_centres_match_the_headless_world_scan():
    mission = small_mission()
    ls = Lockstep(mission, seed=SEED)
    ls.fly_to_altitude(1)
    path = [(2, 0), (3, 1), (4, 1), (5, 1), (6, 2), (5, 1)]  # (6, 2) sees the threat
    fly_path(ls, 1, path)
    got = reports(ls, 1)
    want = expected(mission, [(1, 0)] + path)   # the launch scan, then one per pass
    assert [s["seq"] for s in got] == list(range(len(want)))
    assert [(s["cell"], s["detections"], s["threats"]) for s in got] == want
    assert any(s["threats"] for s in got)
    for s in got:
        # threats first, then the scan part(s)
        assert s["order"] == ["SEARCH_THREAT"] * len(s["threats"]) + ["SEARCH_SCAN"]
        p = s["parts"][0]
        assert p.radius == 100.0 and (p.part, p.parts) == (0, 1)


def test_no_scan_below_the_scan_altitude_or_outside_the_trigger_radius():
    mission = small_mission()
    ls = Lockstep(mission, seed=SEED)
    ls.fly_to_altitude(1, 15.0)             # below 90% of 20 m
    v = ls.fleet.vehicles[1]
    n, e = v.frame.local_of_xy(125.0, 25.0 + 10.0)  # 10 m off the centre of (2, 0)
    ls.send(1, ls.gcs.goto_local(1, n, e, -20.0))
    ls.run_until(lambda: v.vehicle.settled, 60)
    assert reports(ls, 1) == []
    # the trigger radius is a tenth of a cell: 5 m
    n, e = v.frame.local_of_xy(125.0, 25.0 + 4.9)
    ls.send(1, ls.gcs.goto_local(1, n, e, -20.0))
    ls.run_until(lambda: v.vehicle.settled, 60)
    assert [s["cell"] for s in reports(ls, 1)] == [(2, 0)]


def test_digicam_scans_the_current_cell_only_near_its_centre():
    m = small_mission()
    ls = Lockstep(m, seed=SEED)
    digicam = ls.gcs.m.MAV_CMD_DO_DIGICAM_CONTROL
    ls.advance(4.0)
    out = ls.send(1, ls.gcs.command(1, digicam, 0, 0, 0, 0, 1))
    assert [a.result for a in out if a.get_type() == "COMMAND_ACK"] == [1]  # on the ground
    ls.fly_to_altitude(1)
    out = ls.send(1, ls.gcs.command(1, digicam, 0, 0, 0, 0, 1))
    kinds = [x.get_type() for x in out]
    assert kinds[0] == "COMMAND_ACK" and out[0].result == 0 and kinds[1:] == ["SEARCH_SCAN"]
    assert (out[1].scan_seq, out[1].cell_x, out[1].cell_y) == (1, 1, 0)
    # param5 != 1 (no shot): accepted, no scan
    out = ls.send(1, ls.gcs.command(1, digicam, 0, 0, 0, 0, 0))
    assert [x.get_type() for x in out] == ["COMMAND_ACK"] and out[0].result == 0
    # between two centres: temporarily rejected
    v = ls.fleet.vehicles[1]
    n, e = v.frame.local_of_xy(100.0, 25.0)
    ls.send(1, ls.gcs.goto_local(1, n, e, -20.0))
    ls.run_until(lambda: v.vehicle.settled, 60)
    out = ls.send(1, ls.gcs.command(1, digicam, 0, 0, 0, 0, 1))
    assert [x.result for x in out if x.get_type() == "COMMAND_ACK"] == [1]
    want = expected(m, [(1, 0), (1, 0)])
    got = reports(ls, 1)
    assert [(s["cell"], s["detections"], s["threats"]) for s in got] == want


def test_many_detections_are_split_into_parts_of_forty():
    mission = small_mission(grid={"cols": 20, "rows": 20, "cell_size": 50.0},
                            sensor={"radius": 300.0, "p_detect": 0.95, "p_false": 0.5},
                            uavs=[{"sysid": 1, "cell": [10, 10]}])
    ls = Lockstep(mission, seed=SEED)
    ls.fly_to_altitude(1)
    got = reports(ls, 1)
    want = expected(mission, [(10, 10)])
    assert len(got) == 1 and len(want[0][1]) > 40
    parts = got[0]["parts"]
    assert [(p.part, p.parts) for p in parts] == [(k, len(parts)) for k in range(len(parts))]
    assert len(parts) == -(-len(want[0][1]) // 40)
    assert all(p.det_count == 40 for p in parts[:-1])
    assert got[0]["detections"] == want[0][1] and got[0]["threats"] == want[0][2]


def test_same_seed_same_reports_other_seed_other_reports():
    def run(seed):
        ls = Lockstep(small_mission(), seed=seed)
        ls.fly_to_altitude(1)
        fly_path(ls, 1, [(2, 1), (3, 2)])
        return [s["detections"] for s in reports(ls, 1)]
    a, b, c = run(3), run(3), run(4)
    assert a == b and a != c


def test_a_scan_asked_for_again_is_the_same_scan_not_a_new_draw():
    """DIGICAM_CONTROL with one command identity (param6) shoots once: asking again resends
    that scan; REQUEST_MESSAGE(SEARCH_SCAN, -1 or a scan_seq) resends a kept scan."""
    m = small_mission()
    ls = Lockstep(m, seed=SEED)
    ls.fly_to_altitude(1)   # the launch scan, seq 0
    digicam = ls.gcs.m.MAV_CMD_DO_DIGICAM_CONTROL
    request = ls.gcs.m.MAV_CMD_REQUEST_MESSAGE
    scan_id = ls.gcs.m.MAVLINK_MSG_ID_SEARCH_SCAN

    def scans(out):
        return [(x.scan_seq, x.cell_x, x.cell_y, x.det_count, list(x.det_dx), x.threats)
                for x in out if x.get_type() == "SEARCH_SCAN"]

    first = scans(ls.send(1, ls.gcs.command(1, digicam, 0, 0, 0, 0, 1, 7)))
    again = scans(ls.send(1, ls.gcs.command(1, digicam, 0, 0, 0, 0, 1, 7)))
    assert first == again and first[0][0] == 1
    new = scans(ls.send(1, ls.gcs.command(1, digicam, 0, 0, 0, 0, 1, 8)))
    assert new[0][0] == 2  # another identity: a new shot
    latest = scans(ls.send(1, ls.gcs.command(1, request, scan_id, -1)))
    assert latest == new
    launch = ls.send(1, ls.gcs.command(1, request, scan_id, 0))
    assert scans(launch)[0][0] == 0
    assert acks(ls.send(1, ls.gcs.command(1, request, scan_id, 999)), request) == [4]  # FAILED
    # the draws: exactly one per distinct shot, as the headless run makes them
    want = expected(m, [(1, 0)] * 3)
    got = reports(ls, 1)
    assert [(s["cell"], s["detections"], s["threats"]) for s in got] == want
    assert len(ls.fleet.vehicles[1].scans) == 3
