"""Every time-out in the planner counts the clock it means (issue 18, `protocol/clocks.py`):
start-up waits and flight progress the vehicle's own time (`time_boot_ms`) with a floor of
wall time, liveness the planner's clock with a floor of wall time. Driven here with three
fake clocks that disagree, as on a busy machine: the planner's clock at the 40x asked, the
vehicles' time running far slower."""

from __future__ import annotations

import dataclasses

from gcs_planner.live.protocol.clocks import Mark, waited
from gcs_planner.live.protocol.vehicle import State, VehicleLink
from gcs_planner.live.runtime import Runtime
from gcs_planner.live.search import CompletedScan
from gcs_planner.live.status import pace_note
from swarm_common.dialect import mavlink
from swarm_common.geo import LatLon

ML = mavlink()
ASKED = 40.0


def heartbeat():
    return ML.MAVLink_heartbeat_message(ML.MAV_TYPE_QUADROTOR, ML.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                        ML.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0,
                                        ML.MAV_STATE_STANDBY, 3)


def local(ms: int):
    return ML.MAVLink_local_position_ned_message(ms, 0, 0, 0, 0, 0, 0)


def test_the_rule_vehicle_time_when_known_and_a_floor_of_wall_time():
    m = Mark(planner=0.0, wall=0.0)
    assert not waited(m, 10.0, planner=400.0, wall=0.4, vehicle=None)  # under the floor
    assert waited(m, 10.0, planner=400.0, wall=0.6, vehicle=None)  # the planner's clock
    m = Mark(planner=0.0, wall=0.0)
    assert not waited(m, 10.0, planner=400.0, wall=10.0, vehicle=50.0)  # its stopwatch starts
    assert m.vehicle == 50.0
    assert not waited(m, 10.0, planner=800.0, wall=20.0, vehicle=59.0)
    assert waited(m, 10.0, planner=800.0, wall=20.0, vehicle=60.5)
    m = Mark(planner=0.0, wall=0.0, vehicle=5.0)
    assert not waited(m, 120.0, planner=200.0, wall=10.0, vehicle=200.0, floor=30.0)
    assert waited(m, 120.0, planner=200.0, wall=30.0, vehicle=200.0, floor=30.0)


def test_a_slow_vehicle_is_not_given_up_at_connecting(small_mission):
    """The issue's `giving up at connecting: no position and EKF origin after 120 s` after
    3.5 s of wall time at 40x: its 120 s count the vehicle's time, from when it is heard."""
    lines: list[str] = []
    link = VehicleLink(sysid=1, mission=small_mission, log=lines.append)
    link.tick(0.0, 0.0)
    link.tick(140.0, 3.5)  # nothing heard yet: 120 s of the planner's clock, 3.5 s of wall
    assert link.state is State.CONNECTING
    wall = 4.0
    while wall < 200.0:  # heard, and its time runs at 2x (it has no EKF origin yet)
        link.handle(heartbeat(), ASKED * wall, wall)
        link.handle(local(int(2000 * wall)), ASKED * wall, wall)
        link.tick(ASKED * wall, wall)
        if link.state is not State.CONNECTING:
            break
        wall += 0.5
    assert link.state is State.FAILED
    assert 60.0 <= wall <= 66.0  # 120 s of its own time after it was first heard at 4 s
    assert any("no position and EKF origin after 120 s of its time" in line for line in lines)


def test_a_vehicle_is_lost_after_seconds_of_wall_clock_silence_not_of_the_planners_clock(
        small_mission):
    link = VehicleLink(sysid=1, mission=small_mission, log=[].append)
    link.handle(heartbeat(), 0.0, 0.0)
    link.tick(100.0, 2.5)  # 100 s of the planner's clock at 40x: the machine was busy
    assert link.state is State.CONNECTING
    link.tick(130.0, 3.25)
    assert link.state is State.LOST


def test_a_round_waits_for_a_late_uav_in_its_own_time(small_mission):
    """Under load the issue saw `round 26: going on without UAV 1, 2, 3, 4, 7, 8, 9 after
    78 s` (of the planner's clock): decisions changed by a starved simulator."""
    mission = dataclasses.replace(small_mission, planner=dataclasses.replace(
        small_mission.planner, round_timeout_s=20.0, startup_timeout_s=10.0))
    lines: list[str] = []
    rt = Runtime(mission, 1, log=lines.append)
    rt.add_link(0, "test")
    search = rt.search
    search.out.trigger_scan = lambda sysid, identity=0: None
    search.out.request_scan = lambda sysid: True
    for slot in search.slots.values():
        slot.link.state = State.SEARCHING
        slot.link.origin = LatLon(mission.origin.lat, mission.origin.lon)
        slot.link.vtime = 10.0
    search.tick(0.0, 0.0)  # frames made, targets sent
    for sysid, slot in search.slots.items():
        n, e = slot.target_local
        far = 500.0 if sysid == 3 else 0.0  # UAV 3 is still on its way
        slot.link.local = (n + far, e, -mission.flight.altitude)
        if sysid != 3:
            search.scan_complete(sysid, CompletedScan(seq=0, cell=slot.target, radius=300.0,
                                                      detections=(), threats=()))
    wall = 0.0
    while search.round_step == 0 and wall < 200.0:
        wall += 0.5
        for slot in search.slots.values():
            slot.link.vtime = 10.0 + 0.5 * wall  # the simulator at 0.5x of the wall clock
        search.tick(ASKED * wall, wall)
        if wall == 59.5:  # 2,380 s of the planner's clock, 29.75 s of UAV 3's
            assert search.round_step == 0, "went on before UAV 3 had had its time"
    assert search.round_step == 1
    assert 60.0 < wall <= 61.0  # 30 s (round and start-up) of UAV 3's own time
    assert any("going on without UAV 3 after 30 s of their time" in line for line in lines)


def test_the_status_says_when_the_vehicles_fall_behind(small_mission):
    vehicles = {s: VehicleLink(sysid=s, mission=small_mission, log=[].append) for s in (1, 2)}
    for k in range(40):
        wall = 0.5 * k
        for s, v in vehicles.items():  # UAV 2 keeps up with 40x, UAV 1 runs at 14x
            v.handle(local(int(1000 * (14.0 if s == 1 else 40.0) * wall) + 1),
                     ASKED * wall, wall)
    assert pace_note(vehicles, wall, ASKED) == "vehicles at 14x of the 40x asked"
    assert pace_note(vehicles, wall, 14.0) == ""
    assert pace_note(vehicles, wall, None) == ""
    assert abs(vehicles[1].pace.overall() - 14.0) < 0.01
