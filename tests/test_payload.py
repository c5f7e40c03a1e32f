"""The search payload's core (sans-IO): forwarding, its heartbeat, scans, triggers, drops."""

from __future__ import annotations

import pytest

from swarm_common.dialect import mavlink, new_codec
from swarm_common.grid import GridFrame
from swarm_common.mission import MissionError
from swarm_common.world import World, sensor_rng
from vehicle_sim.payload import CAMERA_COMPID, Payload
from vehicle_sim.sensor import SearchSensor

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
    assert p.scans_taken == 1 and p.reports_dropped >= 1
    assert not [m for m in parse(p.outgoing()[0]) if m.get_type().startswith("SEARCH")]


def _scan_reports(packets):
    """(scan_seq, cell, detections) of each SEARCH_SCAN, and the SEARCH_THREAT ids."""
    msgs = parse(packets)
    scans = [(m.scan_seq, (m.cell_x, m.cell_y),
              sorted(zip(m.det_dx[: m.det_count], m.det_dy[: m.det_count], strict=True)))
             for m in msgs if m.get_type() == "SEARCH_SCAN"]
    threats = [(m.scan_seq, m.threat_id) for m in msgs if m.get_type() == "SEARCH_THREAT"]
    return scans, threats


def _acks(packets):
    return [(m.command, m.result) for m in parse(packets) if m.get_type() == "COMMAND_ACK"]


def test_a_scan_asked_for_again_is_the_same_scan_resent(small_mission, pl):
    """REQUEST_MESSAGE(SEARCH_SCAN, -1 or a scan_seq) addressed to the payload resends that
    scan's reports (same scan_seq, same detections) without a new draw, as vehicle-sim's
    autopilot does; a scan it does not have is FAILED."""
    grid = pl.grid_
    home = small_mission.uavs[0].cell
    pl.from_autopilot(ap(heartbeat()))
    pl.from_autopilot(ap(position(grid, home, small_mission.flight.altitude)))
    first = _scan_reports(pl.outgoing()[0])
    assert first[0] and pl.scans_taken == 1

    def request(seq):
        pl.from_gcs(gcs(ML.MAVLink_command_long_message(
            1, CAMERA_COMPID, ML.MAV_CMD_REQUEST_MESSAGE, 0, ML.MAVLINK_MSG_ID_SEARCH_SCAN, seq,
            0, 0, 0, 0, 0)))
        to_gcs, to_ap = pl.outgoing()
        assert to_ap == []  # addressed to the payload: not forwarded
        return _acks(to_gcs), _scan_reports(to_gcs)

    for seq in (-1, 0):
        acks, again = request(seq)
        assert acks == [(ML.MAV_CMD_REQUEST_MESSAGE, ML.MAV_RESULT_ACCEPTED)]
        assert again == first
    assert request(7) == ([(ML.MAV_CMD_REQUEST_MESSAGE, ML.MAV_RESULT_FAILED)], ([], []))
    assert pl.scans_taken == 1 and pl.resends == 2


def test_a_shot_asked_for_again_with_its_identity_is_resent_not_taken_again(small_mission, pl):
    grid = pl.grid_
    home = small_mission.uavs[0].cell
    pl.from_autopilot(ap(heartbeat()))
    pl.from_autopilot(ap(position(grid, home, small_mission.flight.altitude)))
    pl.outgoing()

    def shoot(identity):
        pl.from_gcs(gcs(ML.MAVLink_command_long_message(
            1, CAMERA_COMPID, ML.MAV_CMD_DO_DIGICAM_CONTROL, 0, 0, 0, 0, 0, 1, identity, 0)))
        return _scan_reports(pl.outgoing()[0])

    shot = shoot(5)
    assert shot[0][0][0] == 1 and pl.scans_taken == 2  # scan_seq 1: a new shot
    assert shoot(5) == shot and pl.scans_taken == 2  # the same identity: the same scan
    assert shoot(6)[0][0][0] == 2 and pl.scans_taken == 3  # a new identity: a new shot
    assert shoot(0)[0][0][0] == 3  # no identity: a shot every time


def test_each_report_datagram_is_lost_on_its_own_and_resends_too(small_mission):
    p = Payload(small_mission, 1, seed=3, drop=0.5)
    grid = GridFrame(small_mission.grid, small_mission.origin)
    p.from_autopilot(ap(heartbeat()))
    p.from_autopilot(ap(position(grid, small_mission.uavs[0].cell, 30.0)))
    request = gcs(ML.MAVLink_command_long_message(
        1, CAMERA_COMPID, ML.MAV_CMD_REQUEST_MESSAGE, 0, ML.MAVLINK_MSG_ID_SEARCH_SCAN, -1, 0,
        0, 0, 0, 0))
    got = 0
    for _ in range(20):
        p.from_gcs(request)
        got += len(_scan_reports(p.outgoing()[0])[0])
    assert 0 < p.reports_dropped < 21 * len(p.kept_scans[0])
    assert 0 < got < 20 and p.scans_taken == 1


KEY = bytes(range(32))


def _signed(sysid, compid, key=KEY, now=1.8e9):
    from swarm_common import signing

    codec = new_codec(sysid, compid)
    signing.enable(codec, key, link_id=4, now=now)
    return codec


def test_with_a_key_it_signs_and_forwards_only_what_is_signed_with_it(small_mission):
    """On SITL's SERIAL0 (ArduPilot's USB channel, never checked) the payload is the gate:
    from the ground station's side only packets signed with the key get through to the
    autopilot or to itself; RADIO_STATUS passes unsigned, as ArduPilot lets it."""
    p = Payload(small_mission, 1, seed=3, signing_key=KEY, now=1.8e9)
    p.from_autopilot(ap(heartbeat()))
    own = p.outgoing()[0][-1]
    assert own[0] == 0xFD and own[2] & 1  # its heartbeat is signed
    land = ML.MAVLink_command_long_message(1, 1, ML.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0)
    p.from_gcs(land.pack(new_codec(250, 190)))                        # unsigned
    p.from_gcs(land.pack(_signed(250, 190, bytes(32 * [7]))))         # wrong key
    assert p.outgoing() == ([], []) and p.refused_unsigned == 2
    good = land.pack(_signed(255, 190))
    p.from_gcs(good)
    assert p.outgoing() == ([], [good])
    p.from_gcs(good)                                                  # replayed
    assert p.outgoing() == ([], []) and p.refused_unsigned == 3
    radio = ML.MAVLink_radio_status_message(200, 190, 100, 0, 0, 0, 0).pack(new_codec(51, 68))
    p.from_gcs(radio)
    assert p.outgoing() == ([], [radio])


def test_setup_signing_for_its_system_gives_it_the_key_and_goes_on_to_the_autopilot(
        small_mission, pl):
    setup = ML.MAVLink_setup_signing_message(1, 0, list(KEY), 180_000_000_000_000)
    data = setup.pack(_signed(255, 190))  # the planner signs it with the key it gives
    pl.from_gcs(data)
    assert pl.outgoing() == ([], [data]) and pl.signing_key == KEY
    pl.from_gcs(ML.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3).pack(new_codec(255, 190)))
    assert pl.outgoing() == ([], []) and pl.refused_unsigned == 1
    other = ML.MAVLink_setup_signing_message(2, 0, list(bytes(32 * [9])), 1)
    pl.from_gcs(other.pack(_signed(255, 190)))  # for another system: forwarded, not taken
    assert pl.signing_key == KEY


def test_bad_configuration_is_refused(small_mission):
    with pytest.raises(MissionError, match="no UAV with system id 9"):
        Payload(small_mission, 9)
    with pytest.raises(MissionError, match="truth: missing"):
        Payload(small_mission.without_truth(), 1)
    with pytest.raises(MissionError, match="drop"):
        Payload(small_mission, 1, drop=2.0)


def test_a_bad_key_file_is_refused_before_any_link_opens(tmp_path, capsys):
    from vehicle_sim.payload_link import main

    empty = tmp_path / "empty.key"
    empty.write_text("\n")
    assert main(["missions/small.yaml", "--sysid", "1", "--autopilot", "tcp:127.0.0.1:9",
                 "--gcs", "udpout:127.0.0.1:9", "--signing-key", str(empty)]) == 2
    assert "empty.key: the signing key file is empty" in capsys.readouterr().err
