"""The search payload's core (sans-IO): forwarding, its heartbeat, scans, triggers, drops."""

from __future__ import annotations

import pytest

from swarm_common.dialect import mavlink, new_codec
from swarm_common.grid import GridFrame
from swarm_common.mission import MissionError
from vehicle_sim.payload import CAMERA_COMPID, Payload
from vehicle_sim.sensor import SearchSensor
from vehicle_sim.world import World, sensor_rng

ML = mavlink()


def ap(msg) -> bytes:
    """A packet from vehicle 1's autopilot."""
    return msg.pack(new_codec(1, 1))


def gcs(msg) -> bytes:
    return msg.pack(new_codec(255, 190))


def parse(packets):
    codec = ML.MAVLink(None)
    return [m for p in packets for m in codec.parse_buffer(p) or []]


def heartbeat(armed=True):
    return ML.MAVLink_heartbeat_message(2, 3, 128 if armed else 0, 4, 4, 3)


def position(grid, cell, alt, ms=1000, dx=0.0):
    ll = grid.latlon_of_xy(grid.center_xy(cell)[0] + dx, grid.center_xy(cell)[1])
    return ML.MAVLink_global_position_int_message(ms, round(ll.lat * 1e7), round(ll.lon * 1e7),
                                                  0, round(alt * 1000), 0, 0, 0, 0)


@pytest.fixture()
def pl(small_mission):
    p = Payload(small_mission, 1, seed=3)
    p.grid_ = GridFrame(small_mission.grid, small_mission.origin)
    return p


def test_every_frame_is_forwarded_byte_for_byte_and_console_text_dropped(pl):
    hb = ap(heartbeat())
    pl.from_autopilot(b"Init ArduCopter V4.8.0\n" + hb[:7])
    pl.from_autopilot(hb[7:])
    to_gcs, to_ap = pl.outgoing()
    assert to_gcs[0] == hb
    assert pl.junk_bytes > 0
    cmd = gcs(ML.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    pl.from_gcs(cmd)
    assert pl.outgoing() == ([], [cmd])


def test_it_heartbeats_as_a_camera_after_each_autopilot_heartbeat(pl):
    pl.from_autopilot(ap(heartbeat()))
    to_gcs, to_ap = pl.outgoing()
    own = [m for m in parse(to_gcs) if m.get_srcComponent() == CAMERA_COMPID]
    assert len(own) == 1 and own[0].type == ML.MAV_TYPE_CAMERA
    assert parse(to_ap)[0].type == ML.MAV_TYPE_CAMERA  # the autopilot learns the route too


def test_scans_are_the_built_in_sensors_draws(small_mission, pl):
    grid = pl.grid_
    home = small_mission.uavs[0].cell
    pl.from_autopilot(ap(heartbeat()))
    pl.from_autopilot(ap(position(grid, home, 5.0)))  # too low: no scan
    pl.from_autopilot(ap(position(grid, home, small_mission.flight.altitude)))
    to_gcs, _ = pl.outgoing()
    scans = [m for m in parse(to_gcs) if m.get_type() == "SEARCH_SCAN"]
    assert scans and all(m.get_srcComponent() == CAMERA_COMPID for m in scans)
    assert (scans[0].cell_x, scans[0].cell_y) == home
    world = World(grid, small_mission.sensor, small_mission.truth)
    ref = SearchSensor(small_mission, world, sensor_rng(3, 1)).take(home, 0.0).result
    dets = {(home[0] + m.det_dx[k], home[1] + m.det_dy[k]) for m in scans
            for k in range(m.det_count)}
    assert dets == set(ref.detections)
    pl.from_autopilot(ap(position(grid, home, small_mission.flight.altitude, ms=1500)))
    assert not [m for m in parse(pl.outgoing()[0]) if m.get_type() == "SEARCH_SCAN"]


def test_a_trigger_addressed_to_it_is_answered_and_not_forwarded(small_mission, pl):
    grid = pl.grid_
    home = small_mission.uavs[0].cell
    trigger = gcs(ML.MAVLink_command_long_message(1, CAMERA_COMPID, 203, 0, 0, 0, 0, 0, 1, 0, 0))
    pl.from_gcs(trigger)  # no position yet
    to_gcs, to_ap = pl.outgoing()
    assert to_ap == [] and parse(to_gcs)[0].result == ML.MAV_RESULT_TEMPORARILY_REJECTED
    pl.from_autopilot(ap(heartbeat()))
    pl.from_autopilot(ap(position(grid, home, small_mission.flight.altitude)))
    pl.outgoing()
    pl.from_gcs(trigger)
    kinds = [m.get_type() for m in parse(pl.outgoing()[0])]
    assert kinds[0] == "COMMAND_ACK" and "SEARCH_SCAN" in kinds
    assert pl.scans_taken == 2


def test_dropped_scans_are_taken_but_never_sent(small_mission):
    p = Payload(small_mission, 1, seed=3, drop=1.0)
    grid = GridFrame(small_mission.grid, small_mission.origin)
    p.from_autopilot(ap(heartbeat()))
    p.from_autopilot(ap(position(grid, small_mission.uavs[0].cell, 30.0)))
    assert p.scans_taken == 1 and p.scans_dropped == 1
    assert not [m for m in parse(p.outgoing()[0]) if m.get_type().startswith("SEARCH")]


def test_bad_configuration_is_refused(small_mission):
    with pytest.raises(MissionError, match="no UAV with system id 9"):
        Payload(small_mission, 9)
    with pytest.raises(MissionError, match="truth: missing"):
        Payload(small_mission.without_truth(), 1)
    with pytest.raises(MissionError, match="drop"):
        Payload(small_mission, 1, drop=2.0)
