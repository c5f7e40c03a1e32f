"""The whole protocol in one process, in lockstep: the MAVLink layer neither loses nor
changes a decision, and the field's troubles (lost vehicles, lossy links, garbage, strangers
on the link) are survived."""

from __future__ import annotations

import dataclasses

import pytest

from gcs_planner.live.protocol.vehicle import State
from gcs_planner.offline.headless import simulate
from swarm_common.mission import scaled
from swarm_loopback import run_lockstep

DECISION_KEYS = ("coverage", "coverage_curve", "targets_total", "targets_found",
                 "false_targets", "threat_incursions", "collisions", "min_separation_m",
                 "steps", "vehicles", "vehicles_lost", "seed", "case", "decisions",
                 "confirmed_cells", "mission")


def same_decisions(live, headless):
    assert live.record.paths() == headless.record.paths()
    for sysid, v in headless.record.vehicles.items():
        assert live.record.vehicles[sysid].rules == v.rules
    for key in DECISION_KEYS:
        assert live.summary[key] == headless.summary[key], key


@pytest.mark.parametrize("seed, case", [(1, 2), (2, 2), (3, 1)])
def test_lockstep_makes_the_headless_decisions(small_mission, seed, case):
    m = dataclasses.replace(small_mission, case=case)
    live = run_lockstep(m, seed)
    same_decisions(live, simulate(m, seed))
    assert all(v.state is State.DONE for v in live.runtime.vehicles.values())
    assert live.summary["flight"]["flown_threat_incursions"] == 0
    # each UAV landed back where it took off
    for v in live.fleet.vehicles.values():
        assert not v.armed
        assert v.position_ned[0] ** 2 + v.position_ned[1] ** 2 < 2.0 ** 2


def test_lockstep_on_the_scaled_paper_mission(paper_mission):
    m = dataclasses.replace(scaled(paper_mission, 0.1), steps=25)
    live = run_lockstep(m, 4)
    same_decisions(live, simulate(m, 4))
    assert live.summary["vehicles"] == 10


def test_one_shared_link_like_a_mesh_radio(small_mission):
    live = run_lockstep(small_mission, 5, shared=True)
    same_decisions(live, simulate(small_mission, 5))


def test_a_silent_vehicle_is_lost_and_the_others_carry_on(small_mission):
    live = run_lockstep(small_mission, 1, kill={2: 150.0})
    rt = live.runtime
    assert rt.vehicles[2].state is State.LOST
    assert any("UAV 2: lost" in line for line in live.log)
    assert live.summary["vehicles_lost"] == 1
    lost = live.record.vehicles[2]
    assert lost.lost_step is not None and 0 < lost.lost_step < small_mission.steps
    for sysid in (1, 3):
        assert rt.vehicles[sysid].state is State.DONE
        assert len(live.record.vehicles[sysid].path) == small_mission.steps + 1


@pytest.mark.parametrize("seed", [1, 2])
def test_ten_percent_packet_loss_changes_no_decision(small_mission, seed):
    """A lost datagram changes nothing: a scan asked for again is the same scan, resent (a
    lost SEARCH_THREAT too: SEARCH_SCAN counts them), so the decisions are the lossless
    run's, the headless run's, and the mission takes at most 1.5 times as long.

    Without the fence upload: the drops are one seeded draw per packet and move with any
    change in the traffic; with the upload's packets, seed 2 loses four heartbeats of one
    vehicle in a row, which rightly counts as a lost vehicle."""
    small_mission = dataclasses.replace(small_mission, planner=dataclasses.replace(
        small_mission.planner, upload_fence=False))
    live = run_lockstep(small_mission, seed, drop=0.10)
    lossless = run_lockstep(small_mission, seed)
    same_decisions(live, simulate(small_mission, seed))
    assert live.record.paths() == lossless.record.paths()
    assert all(v.state is State.DONE for v in live.runtime.vehicles.values())
    assert live.sim_seconds <= 1.5 * lossless.sim_seconds
    assert any("asking for one" in line for line in live.log)


def test_a_payload_losing_a_tenth_of_its_scan_datagrams_changes_no_decision(small_mission):
    """The vehicles as ArduCopters (no sensor of their own) with a search payload each, as
    `gcs-planner sitl` flies them. The payloads lose 10 % of their SEARCH_SCAN / SEARCH_THREAT
    datagrams (resends too): the planner asks the payload again, the payload resends the
    same scan, so no scan is drawn twice and the decisions are the lossless run's (and the
    headless run's). How much longer it takes, and at higher loss:
    benchmarks/bench_payload_loss.py (benchmarks/RESULTS.md)."""
    lossless = run_lockstep(small_mission, 1, payload_drop=0.0)
    live = run_lockstep(small_mission, 1, payload_drop=0.1)
    assert not any(v.scans for v in live.fleet.vehicles.values())  # the payloads scanned
    same_decisions(lossless, simulate(small_mission, 1))
    assert live.record.paths() == lossless.record.paths()
    for sysid, v in lossless.record.vehicles.items():
        assert live.record.vehicles[sysid].rules == v.rules
    # every scan drawn once, none anew
    assert {s: p.scans_taken for s, p in live.payloads.items()} == \
        {s: p.scans_taken for s, p in lossless.payloads.items()}
    assert all(p.reports_dropped > 0 and p.resends > 0 for p in live.payloads.values())
    assert all(v.state is State.DONE for v in live.runtime.vehicles.values())
    assert not any("deciding without it" in line for line in live.log)


def test_garbage_on_the_links_changes_nothing(small_mission):
    live = run_lockstep(small_mission, 3, garbage=0.05)
    same_decisions(live, simulate(small_mission, 3))
    assert any("ignoring" in line for line in live.log)


def test_different_launch_origins_fly_the_same_cells_as_one_shared_origin(small_mission):
    """Each vehicle's LOCAL_POSITION_NED starts at its own launch point by default; with
    vehicle.ekf_origin = mission they all share the mission origin. Same cells either way."""
    shared = dataclasses.replace(small_mission, vehicle=dataclasses.replace(
        small_mission.vehicle, ekf_origin="mission"))
    own = run_lockstep(small_mission, 6)
    common = run_lockstep(shared, 6)
    origins_own = {s: v.origin for s, v in own.runtime.vehicles.items()}
    origins_common = {s: v.origin for s, v in common.runtime.vehicles.items()}
    assert len(set(origins_own.values())) == 3 and len(set(origins_common.values())) == 1
    assert own.record.paths() == common.record.paths() == simulate(small_mission, 6).record.paths()
    # and the vehicles really were where the grid says, whatever their frame
    for live in (own, common):
        for sysid, v in live.fleet.vehicles.items():
            assert [s.cell for s in v.scans[: small_mission.steps + 1]] == \
                live.record.vehicles[sysid].path


def test_a_target_not_taken_up_is_sent_again_and_nothing_else_changes(small_mission):
    """The first three position targets for UAV 1 are lost on the way: the planner sees no
    echo and no motion, sends them again, and the mission is the headless one."""
    from swarm_common.dialect import mavlink

    ml = mavlink()
    parser = ml.MAVLink(None)
    dropped = []

    def intercept(link: int, data: bytes) -> bool:
        msg = parser.parse_buffer(data)[0]
        if (link == 0 and msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
                and len(dropped) < 3):
            dropped.append(msg)
            return False
        return True

    live = run_lockstep(small_mission, 2, intercept=intercept)
    assert len(dropped) == 3
    assert sum("UAV 1: target" in line and "sending again" in line for line in live.log) >= 1
    same_decisions(live, simulate(small_mission, 2))


def test_coverage_goal_ends_the_search_early_and_everyone_lands(small_mission):
    goal = dataclasses.replace(small_mission, planner=dataclasses.replace(
        small_mission.planner, coverage_goal=0.5))
    live = run_lockstep(goal, 1)
    assert any("coverage goal 50.0 % reached" in line for line in live.log)
    steps = {len(v.path) for v in live.record.vehicles.values()}
    assert max(steps) < small_mission.steps
    assert 0.5 <= live.summary["coverage"] < 0.7
    assert all(v.state is State.DONE for v in live.runtime.vehicles.values())


def test_geodetic_homes_take_the_launch_scan_where_the_vehicle_stands():
    """uavs[k].home off the cell centre: vehicle-sim starts each vehicle there, the launch
    scan is taken there after the climb (no flight to the centre first), and the search is
    the headless one."""
    from swarm_common.geo import LatLon, latlon_to_ne
    from swarm_common.mission import load_mission
    from tests.conftest import MISSIONS

    m = load_mission(MISSIONS / "sitl.yaml")
    assert all(u.home is not None for u in m.uavs)
    live = run_lockstep(m, 1)
    same_decisions(live, simulate(m, 1))
    for sysid, v in live.fleet.vehicles.items():
        u = next(u for u in m.uavs if u.sysid == sysid)
        home = LatLon(u.home.lat, u.home.lon)
        assert v.launch == LatLon(round(home.lat * 1e7) / 1e7, round(home.lon * 1e7) / 1e7)
        first = v.scans[0]
        assert first.cell == u.cell
        # taken at the launch point, more than a trigger radius from the cell centre
        centre = live.runtime.grid.latlon_of_cell(u.cell)
        assert sum(x * x for x in latlon_to_ne(centre, home)) ** 0.5 > m.trigger_radius
        assert not v.armed
        assert v.position_ned[0] ** 2 + v.position_ned[1] ** 2 < 2.0 ** 2  # landed at home
