"""The runtime's dispatch: who is listened to, and what malformed input does (nothing bad)."""

from __future__ import annotations

import pytest

from gcs_planner.live.runtime import Runtime
from swarm_common.dialect import mavlink, new_codec

ML = mavlink()


@pytest.fixture()
def rt(small_mission):
    lines: list[str] = []
    runtime = Runtime(small_mission, 1, log=lines.append)
    runtime.add_link(0, "test")
    runtime.lines = lines
    return runtime


def packet(msg, sysid=1, compid=1):
    return msg.pack(new_codec(sysid, compid))


def heartbeat(kind=ML.MAV_TYPE_QUADROTOR):
    return ML.MAVLink_heartbeat_message(kind, ML.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 3, 3)


def scan(cell=(3, 0), seq=0, part=0, parts=1, dets=()):
    dx = [d[0] for d in dets] + [0] * (40 - len(dets))
    dy = [d[1] for d in dets] + [0] * (40 - len(dets))
    return ML.MAVLink_search_scan_message(0, seq, cell[0], cell[1], 0, 0, 300.0, part, parts,
                                          len(dets), dx, dy)


def test_the_planner_never_receives_the_truth(small_mission, rt):
    assert small_mission.truth is not None and rt.mission.truth is None


def test_a_stranger_is_logged_once_and_never_commanded(rt):
    for _ in range(3):
        rt.receive(0, packet(heartbeat(), sysid=42), 1.0)
    rt.tick(1.0)
    assert sum("system 42 is not in the mission" in line for line in rt.lines) == 1
    assert 42 not in rt.vehicle_link
    sent = [ML.MAVLink(None).parse_buffer(d) for _, d in rt.outgoing()]
    assert all(m.get_type() == "HEARTBEAT" for msgs in sent for m in msgs or [])


def test_another_ground_station_is_not_a_vehicle(rt):
    rt.receive(0, packet(heartbeat(ML.MAV_TYPE_GCS), sysid=1), 1.0)
    assert 1 not in rt.vehicle_link


def test_scans_from_a_payload_component_are_taken_and_parts_assembled(rt):
    rt.receive(0, packet(heartbeat()), 1.0)
    rt.receive(0, packet(scan(dets=[(1, 0)], part=0, parts=2), compid=100), 1.0)
    assert rt.search.slots[1].scan is None  # half a scan
    rt.receive(0, packet(scan(dets=[(0, 2)], part=1, parts=2), compid=100), 1.0)
    s = rt.search.slots[1].scan
    assert s is not None and sorted(s.detections) == [(3, 2), (4, 0)]


@pytest.mark.parametrize("bad", [scan(cell=(50, 0)), scan(parts=0), scan(part=3, parts=2),
                                 scan(dets=[(5, 5)]),
                                 ML.MAVLink_search_threat_message(0, 0, 1, 0, 0, -5.0)])
def test_malformed_reports_are_logged_not_raised(rt, bad):
    rt.receive(0, packet(heartbeat()), 1.0)
    rt.receive(0, packet(bad), 1.0)
    assert rt.search.slots[1].scan is None
    assert any("malformed" in line for line in rt.lines)


def test_junk_in_a_datagram_does_not_eat_the_next_one(rt):
    hb = packet(heartbeat())
    rt.receive(0, b"\xfd\x09\x00" + b"junk", 1.0)  # a torn frame start
    rt.receive(0, hb, 1.0)
    assert rt.vehicle_link.get(1) == 0
    assert any("torn packet" in line or "bad data" in line for line in rt.lines)


def test_a_gcs_heartbeat_goes_out_at_1_hz_on_every_link(rt):
    rt.add_link(1, "second")
    for k in range(31):
        rt.tick(100.0 + 0.1 * k)
    beats: dict[int, int] = {}
    for link, data in rt.outgoing():
        for msg in ML.MAVLink(None).parse_buffer(data) or []:
            if msg.get_type() == "HEARTBEAT":
                assert msg.type == ML.MAV_TYPE_GCS and msg.get_srcSystem() == 255
                beats[link] = beats.get(link, 0) + 1
    assert beats == {0: 4, 1: 4}  # at 100.0, 101.0, 102.0 and 103.0


def _commands(rt):
    out = []
    for link, data in rt.outgoing():
        for msg in ML.MAVLink(None).parse_buffer(data) or []:
            if msg.get_type() == "COMMAND_LONG":
                out.append((link, msg.target_component, msg.command))
    return out


def test_scan_triggers_go_to_the_component_and_link_that_reports_scans(rt):
    rt.add_link(1, "payload")
    rt.receive(0, packet(heartbeat()), 1.0)
    rt._trigger_scan(1)  # nothing heard from a payload: the autopilot (vehicle-sim scans)
    assert (0, 1, ML.MAV_CMD_DO_DIGICAM_CONTROL) in _commands(rt)
    rt.receive(1, packet(heartbeat(ML.MAV_TYPE_CAMERA), compid=100), 1.0)
    rt._trigger_scan(1)
    assert (1, 100, ML.MAV_CMD_DO_DIGICAM_CONTROL) in _commands(rt)
    assert rt._request_scan(1)  # a scan asked for again: of the payload, as of an autopilot
    assert _commands(rt) == [(1, 100, ML.MAV_CMD_REQUEST_MESSAGE)]
    assert rt.vehicle_link[1] == 0  # the camera's heartbeat does not move the vehicle
    rt.receive(0, packet(scan(), compid=154), 1.0)  # the scans come from another component
    rt._trigger_scan(1)
    assert _commands(rt) == [(0, 154, ML.MAV_CMD_DO_DIGICAM_CONTROL)]


def test_a_scan_that_never_comes_is_asked_for_a_bounded_number_of_times(small_mission):
    """A payload that answers ACCEPTED and brings nothing: the UAV decides without it."""
    import dataclasses

    from gcs_planner.live.protocol.vehicle import State
    from gcs_planner.live.search import CompletedScan
    from swarm_common.geo import LatLon

    mission = dataclasses.replace(small_mission, planner=dataclasses.replace(
        small_mission.planner, scan_retries=2))
    lines: list[str] = []
    rt = Runtime(mission, 1, log=lines.append)
    rt.add_link(0, "test")
    search = rt.search
    asked = []
    search.out.trigger_scan = lambda sysid, identity=0: asked.append(sysid)
    search.out.request_scan = lambda sysid: asked.append(sysid) or True  # "resend it"
    s = search.slots[1]
    for slot in search.slots.values():  # every UAV searching, at its cell (shared origin)
        slot.link.state = State.SEARCHING
        slot.link.origin = LatLon(mission.origin.lat, mission.origin.lon)
    search.tick(0.0)  # frames made, targets sent
    for slot in search.slots.values():
        n, e = slot.target_local
        slot.link.local = (n, e, -mission.flight.altitude)
        slot.link.last_heartbeat = 0.0
    for sysid in (2, 3):
        search.scan_complete(sysid, CompletedScan(seq=0, cell=search.slots[sysid].target,
                                                  radius=300.0, detections=(), threats=()))
    t = 0.0
    while search.round_step == 0 and t < 600.0:
        t += 0.5
        search.tick(t)
    assert search.round_step == 1, "the round never went on"
    assert asked == [1, 1]  # asked twice (resend, trigger), then no more
    assert any("deciding without it" in line for line in lines)
    assert s.step == 1 and search.slots[2].step == 1  # all decided in one round
    assert len(search.record.scans) == 2  # no scan was invented for UAV 1
