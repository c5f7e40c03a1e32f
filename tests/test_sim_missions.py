"""The mission protocol (MISSION, FENCE, RALLY) in vehicle-sim, ArduCopter's fence, guided
gotos (DO_REPOSITION, MISSION_ITEM_INT current = 2) and the MAVFTP answer (lockstep)."""

from __future__ import annotations

import pytest

from swarm_common.geo import ne_to_latlon
from vehicle_sim.testing import Lockstep, acks, small_mission

MISSION, FENCE, RALLY = 0, 1, 2
NAV_WAYPOINT, INCL_POLY, EXCL_POLY, INCL_CIRCLE, EXCL_CIRCLE = 16, 5001, 5002, 5003, 5004


def _ll(ls, sysid, north, east):
    v = ls.fleet.vehicles[sysid]
    ll = ne_to_latlon(v.origin, north, east)
    return int(round(ll.lat * 1e7)), int(round(ll.lon * 1e7))


def _item(ls, seq, command, x, y, z=0.0, p1=0.0, mtype=MISSION, frame=6, current=0):
    return ls.gcs.pack(ls.gcs.codec.mission_item_int_encode(
        1, 1, seq, frame, command, current, 1, p1, 0, 0, 0, x, y, z, mtype))


def upload(ls, sysid, items, mtype):
    """Answer the vehicle's requests until its MISSION_ACK; the ack's result."""
    c = ls.gcs.codec
    out = ls.send(sysid, ls.gcs.pack(c.mission_count_encode(sysid, 1, len(items), mtype)))
    for _ in range(len(items) + 1):
        reqs = [m for m in out if m.get_type() in ("MISSION_REQUEST", "MISSION_REQUEST_INT")]
        ack = [m for m in out if m.get_type() == "MISSION_ACK"]
        if ack:
            assert ack[0].mission_type == mtype
            return ack[0].type
        assert len(reqs) == 1 and reqs[0].mission_type == mtype
        out = ls.send(sysid, items[reqs[0].seq])
    raise AssertionError("no MISSION_ACK")


def download(ls, sysid, mtype):
    c = ls.gcs.codec
    out = ls.send(sysid, ls.gcs.pack(c.mission_request_list_encode(sysid, 1, mtype)))
    (count,) = [m for m in out if m.get_type() == "MISSION_COUNT"]
    assert count.mission_type == mtype
    items = []
    for seq in range(count.count):
        out = ls.send(sysid, ls.gcs.pack(c.mission_request_int_encode(sysid, 1, seq, mtype)))
        (it,) = [m for m in out if m.get_type() == "MISSION_ITEM_INT"]
        assert it.seq == seq and it.mission_type == mtype
        items.append(it)
    return items


def fence_items(ls, sysid):
    """A 400 m square inclusion polygon around the launch point, one exclusion circle."""
    corners = [(-200, -200), (-200, 200), (200, 200), (200, -200)]
    items = [_item(ls, k, INCL_POLY, *_ll(ls, sysid, n, e), p1=4, mtype=FENCE, frame=0)
             for k, (n, e) in enumerate(corners)]
    items.append(_item(ls, 4, EXCL_CIRCLE, *_ll(ls, sysid, 100, 0), p1=30, mtype=FENCE,
                       frame=0))
    return items


@pytest.fixture()
def ready(ls):
    ls.advance(4.0)   # EKF ready, home set
    return ls


def test_empty_mission_counts_home_only(ready):
    items = download(ready, 1, MISSION)
    home = ready.of_type(1, "HOME_POSITION")[-1]
    assert [(i.seq, i.command, i.x, i.y) for i in items] == [
        (0, NAV_WAYPOINT, home.latitude, home.longitude)]
    assert download(ready, 1, FENCE) == [] and download(ready, 1, RALLY) == []


def test_mission_fence_and_rally_upload_download_and_clear(ready):
    ls = ready
    wps = [_item(ls, 0, NAV_WAYPOINT, 0, 0)] + [
        _item(ls, k, NAV_WAYPOINT, *_ll(ls, 1, 50.0 * k, 0), z=20.0) for k in (1, 2, 3)]
    assert upload(ls, 1, wps, MISSION) == 0
    got = download(ls, 1, MISSION)
    assert [(i.x, i.y, i.z, i.frame) for i in got[1:]] == [
        (*_ll(ls, 1, 50.0 * k, 0), 20.0, 3) for k in (1, 2, 3)]   # relative alt, as AP
    assert upload(ls, 1, fence_items(ls, 1), FENCE) == 0
    got = download(ls, 1, FENCE)
    assert [(i.command, i.param1) for i in got] == [(INCL_POLY, 4)] * 4 + [(EXCL_CIRCLE, 30)]
    assert not ls.fleet.vehicles[1].fence.empty
    rally = [_item(ls, 0, 5100, *_ll(ls, 1, 10, 10), z=15, mtype=RALLY, frame=3)]
    assert upload(ls, 1, rally, RALLY) == 0
    assert [(i.command, i.z) for i in download(ls, 1, RALLY)] == [(5100, 15.0)]
    # vehicle 2 kept its own (nothing)
    assert download(ls, 2, FENCE) == []
    c = ls.gcs.codec
    out = ls.send(1, ls.gcs.pack(c.mission_clear_all_encode(1, 1, FENCE)))
    assert [(m.type, m.mission_type) for m in out if m.get_type() == "MISSION_ACK"] == [(0, 1)]
    assert download(ls, 1, FENCE) == [] and len(download(ls, 1, MISSION)) == 4
    ls.send(1, ls.gcs.pack(c.mission_clear_all_encode(1, 1, 255)))       # ALL
    assert len(download(ls, 1, MISSION)) == 1 and download(ls, 1, RALLY) == []


def test_bad_uploads_are_refused_and_keep_what_was_stored(ready):
    ls = ready
    assert upload(ls, 1, fence_items(ls, 1), FENCE) == 0
    bad = fence_items(ls, 1)[:2]                 # a "4-vertex" polygon cut at 2
    assert upload(ls, 1, bad, FENCE) == 1        # MAV_MISSION_ERROR
    assert any("polygon of 4 vertices" in t for t in ls.texts(1))
    assert len(download(ls, 1, FENCE)) == 5
    assert upload(ls, 1, [_item(ls, 0, 9999, 0, 0, mtype=FENCE, frame=0)], FENCE) == 3
    assert upload(ls, 1, [_item(ls, 0, NAV_WAYPOINT, 0, 0), _item(
        ls, 1, NAV_WAYPOINT, 10, 10, frame=1)], MISSION) == 2       # UNSUPPORTED_FRAME
    c = ls.gcs.codec
    out = ls.send(1, ls.gcs.pack(c.mission_request_int_encode(1, 1, 9, FENCE)))
    assert [m.type for m in out if m.get_type() == "MISSION_ACK"] == [13]  # INVALID_SEQUENCE
    out = ls.send(1, _item(ls, 0, NAV_WAYPOINT, 0, 0))        # an item nobody asked for
    assert [m.type for m in out if m.get_type() == "MISSION_ACK"] == [1]
    # out of turn, then silence: re-requested, then cancelled
    out = ls.send(1, ls.gcs.pack(c.mission_count_encode(1, 1, 2, RALLY)))
    out = ls.send(1, _item(ls, 1, 5100, 10, 10, mtype=RALLY, frame=3))
    assert [m.type for m in out if m.get_type() == "MISSION_ACK"] == [13]  # INVALID_SEQUENCE
    start = len(ls.inbox[1])
    ls.advance(9.0)
    later = ls.inbox[1][start:]
    assert sum(m.get_type() == "MISSION_REQUEST" for m in later) >= 5
    assert [(m.type, m.mission_type) for m in later if m.get_type() == "MISSION_ACK"] == [
        (15, RALLY)]                                            # OPERATION_CANCELLED


def test_polygon_fence_breach_takes_fence_action(ls):
    ls.advance(4.0)
    assert upload(ls, 1, fence_items(ls, 1), FENCE) == 0
    v = ls.fleet.vehicles[1]
    ls.send(1, ls.gcs.param_set(1, "FENCE_ENABLE", 1, 2))
    ls.send(1, ls.gcs.param_set(1, "FENCE_TYPE", 4, 2))       # polygons only
    ls.fly_to_altitude(1)
    ls.send(1, ls.gcs.goto_local(1, *v.position_ned[:2], -20.0))
    n0, e0, _ = v.position_ned
    ls.send(1, ls.gcs.goto_local(1, n0 + 150.0, e0, -20.0))     # into the exclusion circle
    assert ls.run_until(lambda: v.mode == 6, 60.0)              # RTL
    assert "Polygon fence breached" in ls.texts(1)
    assert v.fence_breaches == 4
    sys_status = ls.of_type(1, "SYS_STATUS")[-1]
    ls.advance(1.0)
    assert not ls.of_type(1, "SYS_STATUS")[-1].onboard_control_sensors_health & 0x100000
    assert sys_status is not None


def test_brake_action_and_altitude_fence(ls):
    ls.advance(4.0)
    v = ls.fleet.vehicles[1]
    for name, value in (("FENCE_ENABLE", 1), ("FENCE_ACTION", 4), ("FENCE_ALT_MAX", 15)):
        ls.send(1, ls.gcs.param_set(1, name, value, 2 if name != "FENCE_ALT_MAX" else 9))
    ls.fly_to_altitude(1, 12.0)
    ls.send(1, ls.gcs.goto_local(1, *v.position_ned[:2], -25.0))
    assert ls.run_until(lambda: v.mode == 17, 30.0)             # BRAKE
    assert "Max alt fence breached" in ls.texts(1)


def test_reposition_and_guided_mission_item(ls):
    v = ls.fleet.vehicles[1]
    ls.fly_to_altitude(1)
    n0, e0, _ = v.position_ned
    lat, lon = _ll(ls, 1, n0 + 100.0, e0 + 50.0)
    c = ls.gcs.codec
    rep = ls.gcs.m.MAV_CMD_DO_REPOSITION
    amsl = ls.fleet.vehicles[1].ground_alt + 25.0
    out = ls.send(1, ls.gcs.pack(c.command_int_encode(1, 1, 0, rep, 0, 0, -1, 1, 0,
                                                      float("nan"), lat, lon, amsl)))
    assert acks(out, rep) == [0]
    assert ls.run_until(lambda: abs(v.position_ned[0] - n0 - 100) < 0.5
                        and abs(v.position_ned[2] + 25) < 0.5, 60.0)
    # MAVProxy's `guided LAT LON ALT`: MISSION_ITEM_INT with current = 2, relative altitude
    lat, lon = _ll(ls, 1, n0, e0)
    out = ls.send(1, _item(ls, 0, NAV_WAYPOINT, lat, lon, z=30.0, current=2))
    assert [(m.type, m.mission_type) for m in out if m.get_type() == "MISSION_ACK"] == [(0, 0)]
    assert ls.run_until(lambda: abs(v.position_ned[0] - n0) < 0.5
                        and abs(v.position_ned[2] + 30) < 0.5, 60.0)
    # outside GUIDED: refused (the flag asks for GUIDED: then it switches)
    ls.send(1, ls.gcs.set_mode(1, 5))
    out = ls.send(1, _item(ls, 0, NAV_WAYPOINT, lat, lon, z=30.0, current=2))
    assert [m.type for m in out if m.get_type() == "MISSION_ACK"] == [1]
    out = ls.send(1, ls.gcs.pack(c.command_int_encode(1, 1, 6, rep, 0, 0, -1, 0, 0, 0,
                                                      lat, lon, 30.0)))
    assert acks(out, rep) == [2] and v.mode == 5                # DENIED, still LOITER
    out = ls.send(1, ls.gcs.pack(c.command_int_encode(1, 1, 6, rep, 0, 0, -1, 1, 0, 0,
                                                      lat, lon, 30.0)))
    assert acks(out, rep) == [0] and v.mode == 4
    out = ls.send(1, ls.gcs.pack(c.command_int_encode(1, 1, 6, rep, 0, 0, -1, 1, 0, 0,
                                                      0, 0, 30.0)))
    assert acks(out, rep) == [2]                                # 0, 0: refused


def test_mavftp_is_refused_at_once():
    ls = Lockstep(small_mission())
    ls.advance(1.0)
    payload = [0] * 251
    payload[0], payload[3] = 7, 4            # seq 7, OpenFileRO
    path = b"@PARAM/param.pck"
    payload[4] = len(path)
    payload[12:12 + len(path)] = list(path)
    out = ls.send(1, ls.gcs.pack(ls.gcs.codec.file_transfer_protocol_encode(0, 1, 1, payload)))
    (ftp,) = [m for m in out if m.get_type() == "FILE_TRANSFER_PROTOCOL"]
    p = ftp.payload
    assert (p[0], p[3], p[4], p[5], p[12]) == (8, 129, 1, 4, 10)   # NAK FileNotFound
    assert ftp.target_system == 255
