"""Parameters, message intervals, data streams, message requests, COMMAND_INT, GLOBAL_INT."""

from __future__ import annotations

import pytest

from vehicle_sim.testing import Lockstep, acks

GUIDED = 4
GPI, LPN, HOME, ORIGIN, AUTOPILOT_VERSION = 33, 32, 242, 49, 148


def rate(ls: Lockstep, name: str, seconds: float = 10.0) -> float:
    start = len(ls.of_type(1, name))
    ls.advance(seconds)
    return (len(ls.of_type(1, name)) - start) / seconds


def test_param_list_and_read(ls):
    ls.advance(1.0)
    out = ls.send(1, ls.gcs.pack(ls.gcs.codec.param_request_list_encode(1, 1)))
    values = [m for m in out if m.get_type() == "PARAM_VALUE"]
    n = len(ls.fleet.vehicles[1].params)
    assert [m.param_index for m in values] == list(range(n))
    assert {m.param_count for m in values} == {n}
    by_name = {m.param_id: m for m in values}
    for name in ("SYSID_THISMAV", "WPNAV_SPEED", "FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "RTL_ALT",
                 "DISARM_DELAY", "SRCH_RADIUS"):
        assert name in by_name
    assert by_name["SYSID_THISMAV"].param_value == 1 and by_name["SYSID_THISMAV"].param_type == 4
    assert by_name["FS_GCS_ENABLE"].param_type == 2 and by_name["WPNAV_SPEED"].param_type == 9
    assert by_name["RTL_ALT"].param_value == 1500 and by_name["RTL_ALT"].param_type == 6
    out = ls.send(1, ls.gcs.param_read(1, "WPNAV_ACCEL"))
    assert [(m.param_id, m.param_value) for m in out] == [("WPNAV_ACCEL", 250.0)]
    out = ls.send(1, ls.gcs.pack(ls.gcs.codec.param_request_read_encode(1, 1, b"", 3)))
    assert [m.param_index for m in out] == [3]
    assert ls.send(1, ls.gcs.param_read(1, "NOPE")) == []


def test_wpnav_speed_changes_the_speed_flown(ls):
    ls.fly_to_altitude(1)
    ls.send(1, ls.gcs.param_set(1, "WPNAV_SPEED", 400))
    v = ls.fleet.vehicles[1]
    ls.send(1, ls.gcs.goto_local(1, 0.0, 300.0, -20.0))
    top = 0.0
    for _ in range(300):
        ls.advance(0.2)
        top = max(top, v.vehicle.body.ground_speed)
    assert top == pytest.approx(4.0)
    hud = ls.of_type(1, "VFR_HUD")
    assert max(h.groundspeed for h in hud) == pytest.approx(4.0)


def test_set_message_interval(ls):
    cmd = ls.gcs.m.MAV_CMD_SET_MESSAGE_INTERVAL
    ls.advance(4.0)
    assert rate(ls, "GLOBAL_POSITION_INT") == pytest.approx(2.0)
    assert acks(ls.send(1, ls.gcs.command(1, cmd, GPI, 100_000)), cmd) == [0]
    assert rate(ls, "GLOBAL_POSITION_INT") == pytest.approx(10.0, abs=0.2)
    assert acks(ls.send(1, ls.gcs.command(1, cmd, GPI, -1)), cmd) == [0]
    assert rate(ls, "GLOBAL_POSITION_INT") == 0
    assert acks(ls.send(1, ls.gcs.command(1, cmd, GPI, 0)), cmd) == [0]      # default again
    assert rate(ls, "GLOBAL_POSITION_INT") == pytest.approx(2.0, abs=0.2)
    assert acks(ls.send(1, ls.gcs.command(1, cmd, HOME, 1_000_000)), cmd) == [0]
    assert rate(ls, "HOME_POSITION") == pytest.approx(1.0, abs=0.2)
    assert acks(ls.send(1, ls.gcs.command(1, cmd, 9999, 1_000_000)), cmd) == [2]  # DENIED
    get = ls.gcs.m.MAV_CMD_GET_MESSAGE_INTERVAL
    out = ls.send(1, ls.gcs.command(1, get, HOME))
    assert [(m.message_id, m.interval_us) for m in out if m.get_type() == "MESSAGE_INTERVAL"] \
        == [(HOME, 1_000_000)] and acks(out, get) == [0]


def test_request_data_stream(ls):
    ls.advance(4.0)
    req = ls.gcs.codec.request_data_stream_encode
    ls.send(1, ls.gcs.pack(req(1, 1, 6, 5, 1)))           # POSITION at 5 Hz
    assert rate(ls, "LOCAL_POSITION_NED") == pytest.approx(5.0, abs=0.2)
    ls.send(1, ls.gcs.pack(req(1, 1, 0, 0, 0)))           # stop everything
    ls.advance(0.5)
    start = len(ls.inbox[1])
    ls.advance(5.0)
    assert {m.get_type() for m in ls.inbox[1][start:]} == {"HEARTBEAT"}


def test_request_message_is_acked_then_sent(ls):
    cmd = ls.gcs.m.MAV_CMD_REQUEST_MESSAGE
    ls.advance(1.0)
    out = ls.send(1, ls.gcs.command(1, cmd, HOME))
    assert [m.get_type() for m in out] == ["COMMAND_ACK"]    # accepted; no home yet
    ls.advance(3.0)
    out = ls.send(1, ls.gcs.command(1, cmd, ORIGIN))
    assert [m.get_type() for m in out] == ["COMMAND_ACK", "GPS_GLOBAL_ORIGIN"]
    out = ls.send(1, ls.gcs.command(1, cmd, AUTOPILOT_VERSION))
    assert out[1].get_type() == "AUTOPILOT_VERSION" and out[1].capabilities & 8  # COMMAND_INT
    out = ls.send(1, ls.gcs.command(1, cmd, 22, 0))         # PARAM_VALUE of index 0
    assert out[1].param_id == "SYSID_THISMAV"
    assert acks(ls.send(1, ls.gcs.command(1, cmd, 9999)), cmd) == [4]   # FAILED


def test_command_int_takeoff_and_global_targets(ls):
    m = ls.gcs.m
    ls.advance(4.0)
    ls.send(1, ls.gcs.set_mode(1, GUIDED))
    ls.send(1, ls.gcs.arm(1))
    ci = ls.gcs.codec.command_int_encode
    out = ls.send(1, ls.gcs.pack(ci(1, 1, m.MAV_FRAME_GLOBAL, m.MAV_CMD_NAV_TAKEOFF, 0, 0,
                                    0, 0, 0, 0, 0, 0, 20.0)))
    assert acks(out, 22) == [2]                                  # DENIED: wrong frame
    out = ls.send(1, ls.gcs.pack(ci(1, 1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                    m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 0, 20.0)))
    assert acks(out, 22) == [0]
    v = ls.fleet.vehicles[1]
    ls.run_until(lambda: v.position_ned[2] == -20.0, 60)
    from swarm_common.grid import GridFrame
    grid = GridFrame(ls.fleet.mission.grid, ls.fleet.mission.origin)
    ll = grid.latlon_of_cell((3, 3))
    ls.send(1, ls.gcs.pack(ls.gcs.codec.set_position_target_global_int_encode(
        0, 1, 1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b0000110111111000,
        round(ll.lat * 1e7), round(ll.lon * 1e7), 30.0, 0, 0, 0, 0, 0, 0, 0, 0)))
    assert ls.run_until(lambda: v.vehicle.settled, 60)
    assert v.position_xy == pytest.approx(grid.center_xy((3, 3)), abs=0.02)
    assert v.position_ned[2] == -30.0


def test_guided_velocity_target_times_out(ls):
    ls.fly_to_altitude(1)
    v = ls.fleet.vehicles[1]
    mask = 0b0000110111000111   # velocity only
    ls.send(1, ls.gcs.pack(ls.gcs.codec.set_position_target_local_ned_encode(
        0, 1, 1, 1, mask, 0, 0, 0, 3.0, 0.0, 0.0, 0, 0, 0, 0, 0)))
    ls.advance(2.5)
    assert v.vehicle.body.vn == pytest.approx(3.0)
    ls.advance(5.0)   # GUID_TIMEOUT 3 s without an update: it stops
    assert v.vehicle.body.vn == 0.0
    assert ls.of_type(1, "POSITION_TARGET_LOCAL_NED")[-1].type_mask & 7 == 7


def test_change_speed(ls):
    cmd = ls.gcs.m.MAV_CMD_DO_CHANGE_SPEED
    ls.fly_to_altitude(1)
    assert acks(ls.send(1, ls.gcs.command(1, cmd, 1, 0)), cmd) == [4]     # FAILED: speed 0
    assert acks(ls.send(1, ls.gcs.command(1, cmd, 1, 3.0)), cmd) == [0]
    v = ls.fleet.vehicles[1]
    ls.send(1, ls.gcs.goto_local(1, 200.0, 0.0, -20.0))
    ls.advance(30.0)
    assert v.vehicle.body.ground_speed == pytest.approx(3.0)
