"""ArduCopter behaviour in lockstep: heartbeat, modes, arming, takeoff, RTL, LAND, failsafe."""

from __future__ import annotations

import pytest

from vehicle_sim.testing import Lockstep, acks, small_mission
from vehicle_sim.vehicle import Mode

GUIDED, LOITER, RTL, LAND, STABILIZE = 4, 5, 6, 9, 0
ACCEPTED, TEMP_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4


def test_heartbeat_identifies_an_arducopter_quad_at_1hz(ls):
    ls.advance(10.0)
    hbs = ls.of_type(1, "HEARTBEAT")
    m = ls.gcs.m
    assert len(hbs) == 11  # t = 0, 1, ..., 10
    hb = hbs[-1]
    assert hb.type == m.MAV_TYPE_QUADROTOR and hb.autopilot == m.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.custom_mode == STABILIZE and hb.system_status == m.MAV_STATE_STANDBY
    assert hb.base_mode & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED


def test_ekf_status_and_home_arrive_when_the_ekf_is_ready(ls):
    m = ls.gcs.m
    ls.advance(2.0)
    early = ls.of_type(1, "EKF_STATUS_REPORT")[-1]
    assert not early.flags & m.EKF_POS_HORIZ_ABS
    assert not ls.of_type(1, "HOME_POSITION") and not ls.of_type(1, "LOCAL_POSITION_NED")
    ls.advance(2.0)
    late = ls.of_type(1, "EKF_STATUS_REPORT")[-1]
    assert late.flags & m.EKF_POS_HORIZ_ABS and late.flags & m.EKF_POS_HORIZ_REL
    home = ls.of_type(1, "HOME_POSITION")[0]
    origin = ls.of_type(1, "GPS_GLOBAL_ORIGIN")[0]
    v = ls.fleet.vehicles[1]
    assert (home.latitude, home.longitude) == (origin.latitude, origin.longitude)
    assert home.latitude == round(v.launch.lat * 1e7) and home.altitude == 584000
    assert "EKF3 IMU0 origin set" in ls.texts(1)
    status = ls.of_type(1, "SYS_STATUS")[-1]
    ready = m.MAV_SYS_STATUS_PREARM_CHECK | m.MAV_SYS_STATUS_SENSOR_GPS
    assert status.onboard_control_sensors_health & ready == ready
    # no fence, so never a breach (MAVProxy would announce one otherwise)
    assert status.onboard_control_sensors_health & m.MAV_SYS_STATUS_GEOFENCE
    assert not ls.of_type(1, "SYS_STATUS")[0].onboard_control_sensors_health & ready


def test_mode_change_by_command_and_by_set_mode(ls):
    m = ls.gcs.m
    ls.advance(1.0)
    assert ls.send(1, ls.gcs.set_mode(1, GUIDED))[-1].result == ACCEPTED
    count = len(ls.of_type(1, "HEARTBEAT"))
    ls.advance(0.1)
    hbs = ls.of_type(1, "HEARTBEAT")
    assert len(hbs) == count + 1 and hbs[-1].custom_mode == GUIDED  # sent on a mode change
    out = ls.send(1, ls.gcs.pack(ls.gcs.codec.set_mode_encode(
        1, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, LOITER)))
    assert [(a.command, a.result) for a in out if a.get_type() == "COMMAND_ACK"] == [
        (m.MAVLINK_MSG_ID_SET_MODE, ACCEPTED)]
    assert ls.fleet.vehicles[1].mode == Mode.LOITER
    # unknown mode number and a base mode without the custom-mode flag
    out = ls.send(1, ls.gcs.set_mode(1, 42))
    assert acks(out, m.MAV_CMD_DO_SET_MODE) == [FAILED] and "No such mode 42" in ls.texts(1)
    out = ls.send(1, ls.gcs.command(1, m.MAV_CMD_DO_SET_MODE, 0, GUIDED))
    assert acks(out, m.MAV_CMD_DO_SET_MODE) == [DENIED]


def test_arming_is_refused_until_the_ekf_is_ready(ls):
    m = ls.gcs.m
    ls.advance(1.5)
    ls.send(1, ls.gcs.set_mode(1, GUIDED))
    out = ls.send(1, ls.gcs.arm(1))
    assert acks(out, m.MAV_CMD_COMPONENT_ARM_DISARM) == [FAILED]
    texts = [x.text for x in out if x.get_type() == "STATUSTEXT"]
    assert texts and all(t.startswith("PreArm: ") for t in texts)
    ls.advance(2.0)
    out = ls.send(1, ls.gcs.arm(1))
    assert acks(out, m.MAV_CMD_COMPONENT_ARM_DISARM) == [ACCEPTED]
    assert "Arming motors" in ls.texts(1)
    ls.advance(1.0)
    hb = ls.of_type(1, "HEARTBEAT")[-1]
    assert hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED


def test_arming_refused_in_modes_that_cannot_arm(ls):
    ls.advance(4.0)
    ls.send(1, ls.gcs.set_mode(1, RTL))
    out = ls.send(1, ls.gcs.arm(1))
    assert acks(out, 400) == [FAILED] and "Arm: RTL mode not armable" in ls.texts(1)


def test_takeoff_needs_guided_armed_and_upwards(ls):
    ls.advance(4.0)
    assert acks(ls.send(1, ls.gcs.takeoff(1, 20)), 22) == [FAILED]        # disarmed
    ls.send(1, ls.gcs.set_mode(1, STABILIZE))
    ls.send(1, ls.gcs.arm(1))
    assert acks(ls.send(1, ls.gcs.takeoff(1, 20)), 22) == [FAILED]        # STABILIZE
    ls.send(1, ls.gcs.set_mode(1, GUIDED))
    assert acks(ls.send(1, ls.gcs.takeoff(1, 0)), 22) == [FAILED]         # not upwards
    assert acks(ls.send(1, ls.gcs.takeoff(1, 20)), 22) == [ACCEPTED]
    assert acks(ls.send(1, ls.gcs.takeoff(1, 30)), 22) == [FAILED]        # already flying
    v = ls.fleet.vehicles[1]
    assert ls.run_until(lambda: v.position_ned[2] == -20.0, 40)
    states = {s.landed_state for s in ls.of_type(1, "EXTENDED_SYS_STATE")}
    assert {1, 3} <= states          # ON_GROUND, then TAKEOFF
    ls.advance(2.0)
    assert ls.of_type(1, "EXTENDED_SYS_STATE")[-1].landed_state == 2   # IN_AIR
    assert ls.of_type(1, "HEARTBEAT")[-1].system_status == 4           # ACTIVE


def test_guided_target_reached_and_echoed(ls):
    ls.fly_to_altitude(1)
    v = ls.fleet.vehicles[1]
    ls.send(1, ls.gcs.goto_local(1, 60.0, -30.0, -25.0))
    assert ls.run_until(lambda: v.position_ned == (60.0, -30.0, -25.0), 60)
    ls.advance(1.0)
    pt = ls.of_type(1, "POSITION_TARGET_LOCAL_NED")[-1]
    assert (pt.x, pt.y, pt.z) == (60.0, -30.0, -25.0) and pt.coordinate_frame == 1
    lp = ls.of_type(1, "LOCAL_POSITION_NED")[-1]
    assert (lp.x, lp.y, lp.z) == pytest.approx((60.0, -30.0, -25.0))
    # LOCAL_OFFSET_NED: an offset from where the vehicle is, not rotated
    ls.send(1, ls.gcs.goto_local(1, 10.0, 0.0, 0.0, frame=7))
    assert ls.run_until(lambda: v.position_ned == pytest.approx((70.0, -30.0, -25.0)), 30)


def test_body_frame_offsets_turn_with_the_heading(ls):
    ls.fly_to_altitude(2)  # UAV 2 launches heading east
    v = ls.fleet.vehicles[2]
    n0, e0, d0 = v.position_ned
    ls.send(2, ls.gcs.goto_local(2, 20.0, 0.0, 0.0, frame=9))   # 20 m ahead
    assert ls.run_until(lambda: v.vehicle.settled, 30)
    assert v.position_ned == pytest.approx((n0, e0 + 20.0, d0), abs=1e-6)


def test_rtl_climbs_returns_lands_and_disarms(ls):
    ls.fly_to_altitude(1, 10.0)
    v = ls.fleet.vehicles[1]
    ls.send(1, ls.gcs.goto_local(1, 120.0, 80.0, -10.0))
    ls.run_until(lambda: v.position_ned == (120.0, 80.0, -10.0), 60)
    assert acks(ls.send(1, ls.gcs.command(1, 20)), 20) == [ACCEPTED]
    top = 0.0
    while v.armed and ls.now < 300:
        ls.advance(0.5)
        top = max(top, -v.position_ned[2])
    assert top == pytest.approx(15.0)          # RTL_ALT 15 m, higher than the 10 m flown
    assert not v.armed and v.vehicle.landed
    assert v.position_ned == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
    assert "Disarming motors" in ls.texts(1)
    assert ls.of_type(1, "HEARTBEAT")[-1].system_status == 3   # STANDBY


def test_land_descends_and_disarms_where_it_is(ls):
    ls.fly_to_altitude(1)
    v = ls.fleet.vehicles[1]
    ls.send(1, ls.gcs.goto_local(1, 30.0, 30.0, -20.0))
    ls.run_until(lambda: v.vehicle.settled, 60)
    assert acks(ls.send(1, ls.gcs.command(1, 21)), 21) == [ACCEPTED]
    t0 = ls.now
    assert ls.run_until(lambda: not v.armed, 120)
    n, e, d = v.position_ned
    assert (n, e, d) == pytest.approx((30.0, 30.0, 0.0))
    # 10 m at up to 2.5 m/s, the last 10 m at 0.5 m/s (slowing down from 2.5 m/s at
    # 1 m/s/s once below 10 m), and the land detector's second
    assert 10 / 2.5 + 8 / 0.5 + 1.0 < ls.now - t0 < 10 / 2.5 + 10 / 0.5 + 2.0


def test_disarm_refused_in_flight_unless_forced(ls):
    ls.fly_to_altitude(1)
    v = ls.fleet.vehicles[1]
    assert acks(ls.send(1, ls.gcs.arm(1, False)), 400) == [FAILED]
    assert v.armed
    assert acks(ls.send(1, ls.gcs.arm(1, False, force=True)), 400) == [ACCEPTED]
    assert ls.run_until(lambda: v.position_ned[2] == 0.0, 10)   # it falls


def test_auto_disarm_after_disarm_delay_when_not_taken_off(ls):
    ls.advance(4.0)
    ls.send(1, ls.gcs.set_mode(1, GUIDED))
    ls.send(1, ls.gcs.arm(1))
    v = ls.fleet.vehicles[1]
    ls.advance(9.5)
    assert v.armed
    ls.advance(1.0)
    assert not v.armed and "Disarming motors" in ls.texts(1)


def test_gcs_failsafe_makes_a_flying_vehicle_rtl(ls):
    ls.heartbeats = True
    out = ls.send(1, ls.gcs.param_set(1, "FS_GCS_ENABLE", 1))
    assert [m.param_value for m in out if m.get_type() == "PARAM_VALUE"] == [1]
    ls.fly_to_altitude(1)
    v = ls.fleet.vehicles[1]
    ls.advance(10.0)
    assert v.mode == Mode.GUIDED        # heartbeats keep it in GUIDED
    ls.heartbeats = False
    lost = ls.now
    assert ls.run_until(lambda: v.mode == Mode.RTL, 10)
    assert ls.now - lost == pytest.approx(5.0, abs=1.05)   # FS_GCS_TIMEOUT
    assert "GCS Failsafe" in ls.texts(1)
    ls.advance(1.0)
    assert ls.of_type(1, "HEARTBEAT")[-1].system_status == 5   # CRITICAL
    ls.heartbeats = True
    ls.advance(2.0)
    assert "GCS Failsafe Cleared" in ls.texts(1) and v.mode == Mode.RTL  # stays in RTL


def test_gcs_failsafe_disarms_a_vehicle_still_on_the_ground(ls):
    ls.send(1, ls.gcs.param_set(1, "FS_GCS_ENABLE", 1))
    ls.send(1, ls.gcs.heartbeat())
    ls.advance(3.5)
    ls.send(1, ls.gcs.set_mode(1, GUIDED))
    ls.send(1, ls.gcs.arm(1))
    v = ls.fleet.vehicles[1]
    assert v.armed
    ls.advance(2.0)
    assert not v.armed and "GCS Failsafe - Disarming" in ls.texts(1)
    out = ls.send(1, ls.gcs.arm(1))
    assert acks(out, 400) == [FAILED] and "PreArm: GCS failsafe on" in ls.texts(1)
    ls.send(1, ls.gcs.param_set(1, "ARMING_CHECK", 0, kind=6))   # only mandatory checks
    assert acks(ls.send(1, ls.gcs.arm(1)), 400) == [ACCEPTED]


def test_gcs_failsafe_ignores_heartbeats_from_other_systems(ls):
    ls.fly_to_altitude(1)
    ls.send(1, ls.gcs.param_set(1, "FS_GCS_ENABLE", 1))
    ls.send(1, ls.gcs.heartbeat())            # sysid 255 (SYSID_MYGCS) seen once
    v = ls.fleet.vehicles[1]
    from vehicle_sim.testing import GroundStation
    other = GroundStation(sysid=42)
    for _ in range(20):
        ls.send(1, other.heartbeat())
        ls.advance(0.5)
    assert v.mode == Mode.RTL


def test_kill_silences_a_vehicle_for_good(ls):
    ls.advance(3.0)
    v = ls.fleet.vehicles[2]
    v.kill()
    ls.send(2, ls.gcs.set_mode(2, GUIDED))
    before = len(ls.inbox[2])
    ls.advance(10.0)
    assert not v.alive and len(ls.inbox[2]) == before
    assert len(ls.of_type(1, "HEARTBEAT")) == 14       # the other one goes on


def test_entering_a_threat_is_recorded(ls):
    ls.fly_to_altitude(1)
    v = ls.fleet.vehicles[1]
    # threat at x=420, y=60 r=40: fly east along y = 25 through it
    n, e = v.frame.local_of_xy(470.0, 25.0)
    ls.send(1, ls.gcs.goto_local(1, n, e, -20.0))
    ls.run_until(lambda: v.vehicle.settled, 60)
    assert [i.threat for i in v.incursions] == [0]
    assert v.alive


def test_lethal_threat_destroys_the_vehicle():
    mission = small_mission()
    from dataclasses import replace
    ls = Lockstep(replace(mission, truth=replace(mission.truth, lethal=True)))
    ls.fly_to_altitude(1)
    v = ls.fleet.vehicles[1]
    n, e = v.frame.local_of_xy(470.0, 25.0)
    ls.send(1, ls.gcs.goto_local(1, n, e, -20.0))
    ls.advance(60.0)
    assert not v.alive and v.destroyed and len(v.incursions) == 1
    x, y = v.position_xy
    assert (x - 420.0) ** 2 + (y - 60.0) ** 2 < 40.0 ** 2
    count = len(ls.inbox[1])
    ls.advance(5.0)
    assert len(ls.inbox[1]) == count


def test_fleet_needs_the_truth():
    from dataclasses import replace

    from swarm_common.mission import MissionError
    from vehicle_sim.fleet import Fleet
    with pytest.raises(MissionError, match="truth"):
        Fleet(replace(small_mission(), truth=None))


def test_a_late_start_time_changes_nothing_but_the_clock():
    """Fleets may start at a Unix-like time (the planner's lockstep clock starts at 1.8e9)."""
    def flight(start):
        ls = Lockstep(small_mission(), seed=2, start_time=start)
        ls.fly_to_altitude(1)
        ls.send(1, ls.gcs.goto_local(1, 40.0, 60.0, -20.0))
        ls.advance(7.3)
        v = ls.fleet.vehicles[1]
        scans = [(s.seq, s.cell, round(s.time - start, 6)) for s in v.scans]
        boot_ms = [m.time_boot_ms for m in ls.of_type(1, "SEARCH_SCAN")]
        return v.position_ned, round(ls.now - start, 6), scans, boot_ms
    a, b = flight(0.0), flight(1.8e9)
    assert a[1:] == b[1:]
    assert a[0] == pytest.approx(b[0], abs=1e-6)
