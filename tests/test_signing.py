"""MAVLink 2 signing end to end: the planner and vehicle-sim sign, refuse what is not signed
with the key (a stranger's LAND unsigned, with a wrong key, with a corrupt signature, or
replayed), count it, and provision a key with SETUP_SIGNING without logging it."""

from __future__ import annotations

import pytest

from gcs_planner import cli
from gcs_planner.live.protocol.vehicle import State
from gcs_planner.live.runtime import Runtime
from gcs_planner.offline.headless import simulate
from swarm_common import signing
from swarm_common.dialect import mavlink, new_codec
from swarm_loopback import EPOCH, run_lockstep

ML = mavlink()
KEY = bytes(range(32))


def _signed_codec(sysid: int, key: bytes, now: float):
    codec = new_codec(sysid, 190)
    signing.enable(codec, key, link_id=7, now=now)
    return codec


def _land(codec, target=1):
    return codec.command_long_encode(target, 1, ML.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0,
                                     0).pack(codec)


def test_signed_run_refuses_a_strangers_land_however_it_is_dressed(small_mission):
    """Planner and vehicles share the key. At 120 s a stranger sends UAV 1 a LAND unsigned,
    signed with a wrong key, with a corrupt signature, and a replay of one of the planner's
    own signed packets: all refused, counted; the mission flies the headless decisions."""
    captured: list[bytes] = []
    done = {"sent": False}

    def keep(t, data):
        if len(captured) < 50 and data[0] == 0xFD and data[2] & 1:  # our signed packets
            captured.append(data)

    def stranger(now, fleet):
        if done["sent"] or now - EPOCH < 120.0:
            return
        done["sent"] = True
        v = fleet.vehicles[1]
        v.receive(_land(new_codec(250, 190)), now)                        # unsigned
        v.receive(_land(_signed_codec(250, bytes(32 * [7]), now)), now)   # wrong key
        bad = bytearray(_land(_signed_codec(250, KEY, now)))
        bad[-1] ^= 0xFF                                                   # corrupt signature
        v.receive(bytes(bad), now)
        v.receive(captured[-1], now)                                      # replayed

    live = run_lockstep(small_mission, 1, signing_key=KEY, vehicle_key=KEY, stranger=stranger,
                        on_traffic=keep)
    assert done["sent"]
    v1 = live.fleet.vehicles[1]
    assert v1.refused_unsigned == 4
    assert live.runtime.completed
    assert live.record.paths() == simulate(small_mission, 1).record.paths()
    assert live.runtime.refused_packets == 0
    assert all(u in live.runtime.signed for u in (1, 2, 3))


def test_the_planner_drops_unsigned_packets_from_vehicles(small_mission):
    lines: list[str] = []
    rt = Runtime(small_mission, 1, log=lines.append, signing_key=KEY)
    rt.add_link(0, "radio")
    spoof = new_codec(1, 1)
    hb = spoof.heartbeat_encode(ML.MAV_TYPE_QUADROTOR, ML.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4,
                                3, 3).pack(spoof)
    for k in range(5):
        rt.receive(0, hb, 1.0 + k)
    wrong = _signed_codec(1, bytes(32 * [9]), EPOCH)
    rt.receive(0, wrong.heartbeat_encode(2, 3, 0, 4, 3, 3).pack(wrong), 7.0)
    assert rt.refused_packets == 6
    assert 1 not in rt.vehicle_where and rt.vehicles[1].last_heartbeat is None
    assert any("dropped a packet unsigned, badly signed or replayed" in line for line in lines)


def test_setup_signing_provisions_every_vehicle_and_never_logs_the_key(small_mission):
    packets: list[bytes] = []
    live = run_lockstep(small_mission, 2, signing_key=KEY, setup_signing=True,
                        on_traffic=lambda t, d: packets.append(d))
    assert live.runtime.completed
    assert all(v.signing_key == KEY for v in live.fleet.vehicles.values())
    assert not any(KEY in p for p in packets)
    types = {m.get_type() for p in packets for m in new_codec(9, 9).parse_buffer(p) or []}
    assert "SETUP_SIGNING" not in types
    # and once provisioned, an unsigned stranger is refused by the vehicle
    v = live.fleet.vehicles[3]
    before = v.refused_unsigned
    v.receive(_land(new_codec(250, 190), target=3), live.fleet.vehicles[3].time + 0.1)
    assert v.refused_unsigned == before + 1


def test_unsigned_vehicles_are_never_flown_by_a_signing_planner(small_mission):
    live = run_lockstep(small_mission, 1, signing_key=KEY, max_sim_seconds=30)
    assert all(v.state is State.CONNECTING for v in live.runtime.vehicles.values())
    assert live.runtime.refused_packets > 50


def test_key_files(tmp_path, capsys):
    hexkey = tmp_path / "hex.key"
    hexkey.write_text(KEY.hex() + "\n")
    assert signing.load_key(hexkey) == KEY
    phrase = tmp_path / "phrase.key"
    phrase.write_text("correct horse battery staple\n")
    import hashlib

    assert signing.load_key(phrase) == hashlib.sha256(b"correct horse battery staple").digest()
    empty = tmp_path / "empty.key"
    empty.write_text("\n")
    with pytest.raises(signing.SigningError, match="empty"):
        signing.load_key(empty)
    assert cli.main(["run", "missions/small.yaml", "--signing-key", str(empty)]) == 2
    assert cli.main(["run", "missions/small.yaml", "--setup-signing"]) == 2
    err = capsys.readouterr().err
    assert "empty" in err and "--setup-signing needs --signing-key" in err


def test_a_key_from_setup_signing_signs_from_a_minute_past_its_timestamp(small_mission):
    """As ArduPilot's load_signing_key (and SITL, tests/test_sitl.py): the vehicle's first
    signed packets carry the initial timestamp plus a minute, so nothing signed with the
    key before can be replayed to it."""
    from vehicle_sim.fleet import Fleet

    fleet = Fleet(small_mission, seed=1, start_time=EPOCH)
    v = fleet.vehicles[1]
    fleet.step(EPOCH + 2.0)
    v.outgoing()
    initial = signing.timestamp_of(EPOCH + 600.0)  # ahead of the vehicle's clock
    setup = ML.MAVLink_setup_signing_message(1, 0, list(KEY), initial)
    v.receive(setup.pack(new_codec(255, 190)), EPOCH + 2.0)
    fleet.step(EPOCH + 4.0)
    stamps = [int.from_bytes(p[-12:-6], "little") for p in v.outgoing() if p[2] & 1]
    assert stamps and initial + 60 * 100_000 <= min(stamps) < initial + 61 * 100_000


def test_the_vehicle_signs_no_further_behind_than_what_it_accepted(small_mission):
    """MAVLink's rule (and ArduPilot's): the timestamp sent next is the larger of the local
    one and the last accepted incoming one, so a ground station whose clock runs ahead
    never sees the vehicle's stream fall more than a minute behind its own."""
    from vehicle_sim.fleet import Fleet

    fleet = Fleet(small_mission, seed=1, start_time=EPOCH, signing_key=KEY)
    v = fleet.vehicles[1]
    fleet.step(EPOCH + 2.0)
    v.outgoing()
    ahead = _signed_codec(255, KEY, EPOCH + 3600.0)  # an hour ahead of the vehicle
    v.receive(ahead.heartbeat_encode(6, 8, 0, 0, 4, 3).pack(ahead), EPOCH + 2.0)
    fleet.step(EPOCH + 3.0)
    stamps = [int.from_bytes(p[-12:-6], "little") for p in v.outgoing() if p[2] & 1]
    assert stamps and min(stamps) >= signing.timestamp_of(EPOCH + 3600.0)


def test_the_key_goes_only_where_a_system_id_was_first_heard(small_mission):
    """--setup-signing: a second source claiming UAV 1 (a forger on the same link) gets no
    SETUP_SIGNING, and is reported; the first one keeps getting it until it signs."""
    lines: list[str] = []
    rt = Runtime(small_mission, 1, log=lines.append, signing_key=KEY, setup_signing=True)
    rt.add_link(0, "radio", datagram=True)
    codec = new_codec(1, 1)
    hb = codec.heartbeat_encode(ML.MAV_TYPE_QUADROTOR, ML.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4,
                                3, 3).pack(codec)
    vehicle, forger = ("127.0.0.1", 5001), ("127.0.0.1", 6666)

    def setups():
        out = rt.outgoing_addressed()
        return [dest for _, data, dest in out
                if any(m.get_type() == "SETUP_SIGNING"
                       for m in new_codec(9, 9).parse_buffer(data) or [])]

    rt.receive(0, hb, 1.0, vehicle)
    assert setups() == [vehicle]
    for k in range(3):
        rt.receive(0, hb, 2.0 + k, forger)
    assert setups() == []
    rt.receive(0, hb, 6.0, vehicle)
    assert setups() == [vehicle]
    assert any("second source" in line and "gets no key" in line for line in lines)
