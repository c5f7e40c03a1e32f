"""Bad input never stops the simulator and gets the answer (or silence) ArduCopter gives."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_sim.fleet import Fleet
from vehicle_sim.testing import GroundStation, Lockstep, small_mission
from vehicle_sim.vehicle import Mode

GUIDED, LOITER = 4, 5


def command_acks(msgs):
    return [(m.command, m.result) for m in msgs if m.get_type() == "COMMAND_ACK"]


def answered_eventually(ls: Lockstep, sysid: int, data: bytes, tries: int = 10) -> list:
    """Send like a GCS does after a lost packet: until an answer comes (a truncated frame
    may take the next frame with it, as on ArduPilot's stream parser)."""
    for _ in range(tries):
        out = ls.send(sysid, data)
        if command_acks(out):
            return out
    return []


def test_garbage_truncated_and_corrupt_frames_are_dropped(ls):
    ls.advance(4.0)
    rng = np.random.default_rng(5)
    good = ls.gcs.set_mode(1, GUIDED)
    for k in range(300):
        kind = k % 4
        if kind == 0:
            data = rng.bytes(int(rng.integers(1, 300)))
        elif kind == 1:
            data = good[: int(rng.integers(1, len(good)))]          # truncated
        elif kind == 2:
            raw = bytearray(good)
            raw[int(rng.integers(len(raw)))] ^= 0xFF                # CRC error
            data = bytes(raw)
        else:
            data = b"\xfd" + rng.bytes(int(rng.integers(0, 280)))   # looks like a start
        ls.send(1, data)
    v = ls.fleet.vehicles[1]
    assert v.alive and v.bad_packets > 0
    assert v.mode == Mode.STABILIZE   # none of the corrupted copies changed the mode
    out = answered_eventually(ls, 1, good)
    assert command_acks(out) == [(176, 0)] and v.mode == Mode.GUIDED
    ls.advance(2.0)
    assert ls.of_type(1, "HEARTBEAT")[-1].custom_mode == GUIDED


def test_commands_for_another_system_or_component_are_ignored(ls):
    ls.advance(4.0)
    assert ls.send(1, ls.gcs.set_mode(2, GUIDED)) == []           # for sysid 2, on 1's link
    assert ls.send(1, ls.gcs.command(1, 176, 1, GUIDED, component=50)) == []
    m = ls.gcs.m
    assert ls.send(1, ls.gcs.pack(ls.gcs.codec.set_mode_encode(
        2, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED))) == []
    assert ls.send(1, ls.gcs.param_set(2, "WPNAV_SPEED", 500)) == []
    assert ls.fleet.vehicles[1].mode == Mode.STABILIZE
    assert ls.fleet.vehicles[1].params["WPNAV_SPEED"] == 1500
    # broadcast (target 0) is for everyone
    assert command_acks(ls.send(1, ls.gcs.command(0, 176, 1, GUIDED, component=0))) == [
        (176, 0)]


def test_shared_link_only_the_addressed_vehicle_answers():
    fleet = Fleet(small_mission())
    gcs = GroundStation()
    fleet.step(4.0)
    fleet.outgoing()
    fleet.receive_shared(gcs.set_mode(2, GUIDED), 4.0)
    answers = {s: [m for m in gcs.decode(s, p) if m.get_type() == "COMMAND_ACK"]
               for s, p in fleet.outgoing().items()}
    assert [len(answers[1]), len(answers[2])] == [0, 1]
    assert fleet.vehicles[2].mode == Mode.GUIDED and fleet.vehicles[1].mode == Mode.STABILIZE
    # half a packet on the shared link, the rest later: each vehicle's parser keeps its place
    data = gcs.set_mode(1, LOITER)
    fleet.receive_shared(data[:7], 4.1)
    fleet.receive_shared(data[7:], 4.2)
    assert fleet.vehicles[1].mode == Mode.LOITER and fleet.vehicles[2].mode == Mode.GUIDED


def test_out_of_range_parameters_are_answered_with_the_old_value(ls):
    ls.advance(1.0)
    values = lambda out: [(m.param_id, m.param_value) for m in out  # noqa: E731
                          if m.get_type() == "PARAM_VALUE"]
    assert values(ls.send(1, ls.gcs.param_set(1, "WPNAV_SPEED", 5000))) == [
        ("WPNAV_SPEED", 1500.0)]
    assert values(ls.send(1, ls.gcs.param_set(1, "FS_GCS_TIMEOUT", 1.0))) == [
        ("FS_GCS_TIMEOUT", 5.0)]
    assert values(ls.send(1, ls.gcs.param_set(1, "FS_GCS_ENABLE", 9, kind=2))) == [
        ("FS_GCS_ENABLE", 0.0)]
    out = ls.send(1, ls.gcs.param_set(1, "SRCH_RADIUS", 50))
    assert values(out) == [("SRCH_RADIUS", 100.0)]
    assert "Param write denied (SRCH_RADIUS)" in ls.texts(1)
    assert ls.send(1, ls.gcs.param_set(1, "NO_SUCH_PARAM", 1)) == []
    assert ls.send(1, ls.gcs.param_set(1, "WPNAV_SPEED", float("nan"))) == []
    assert values(ls.send(1, ls.gcs.param_set(1, "WPNAV_SPEED", 500))) == [
        ("WPNAV_SPEED", 500.0)]


def _hovering(ls: Lockstep) -> tuple[float, float, float]:
    ls.fly_to_altitude(1)
    ls.advance(1.0)
    return ls.fleet.vehicles[1].position_ned


@pytest.mark.parametrize("frame", [0, 3, 4, 6, 12, 99])   # global, ENU, and nonsense frames
def test_targets_in_frames_arducopter_ignores_get_no_ack_and_no_motion(ls, frame):
    here = _hovering(ls)
    out = ls.send(1, ls.gcs.goto_local(1, 50.0, 50.0, -30.0, frame=frame))
    assert command_acks(out) == []
    ls.advance(10.0)
    assert ls.fleet.vehicles[1].position_ned == here


def test_position_bits_partly_ignored_means_no_position(ls):
    here = _hovering(ls)
    mask = 0b0000110111111100   # z ignored as well: ArduCopter then has no position
    ls.send(1, ls.gcs.goto_local(1, 50.0, 50.0, -30.0, type_mask=mask))
    ls.advance(10.0)
    assert ls.fleet.vehicles[1].position_ned == here


def test_targets_outside_guided_are_ignored(ls):
    here = _hovering(ls)
    ls.send(1, ls.gcs.set_mode(1, LOITER))
    ls.send(1, ls.gcs.goto_local(1, 50.0, 50.0, -30.0))
    ls.advance(10.0)
    assert ls.fleet.vehicles[1].position_ned == pytest.approx(here)


def test_an_unusable_target_stops_a_moving_vehicle_like_arducopter(ls):
    """`ModeGuided::init(true)`: the vehicle brakes to its stopping point and holds."""
    _hovering(ls)
    v = ls.fleet.vehicles[1]
    ls.send(1, ls.gcs.goto_local(1, 300.0, 0.0, -20.0))
    ls.advance(15.0)
    ls.send(1, ls.gcs.goto_local(1, 0.0, 0.0, -20.0, frame=0))
    ls.run_until(lambda: v.vehicle.settled, 30)
    n, e, d = v.position_ned
    assert 100.0 < n < 250.0 and v.vehicle.body.ground_speed == 0.0


def test_fuzzed_commands_always_get_an_ack_and_never_raise(ls):
    ls.fly_to_altitude(1)
    rng = np.random.default_rng(11)
    specials = [float("nan"), float("inf"), -1.0, 0.0, 1.0, 1e9, 21196.0, 2989.0]
    commands = [16, 17, 20, 21, 22, 176, 178, 203, 400, 410, 510, 511, 512, 520, 31000]
    for k in range(400):
        cmd = int(rng.choice(commands)) if k % 3 else int(rng.integers(0, 65536))
        params = [float(rng.choice(specials)) if rng.random() < 0.5
                  else float(rng.normal(0, 100)) for _ in range(7)]
        out = ls.send(1, ls.gcs.command(1, cmd, *params))
        assert [c for c, _ in command_acks(out)] == [cmd]
        ls.advance(0.1)
    assert ls.fleet.vehicles[1].alive
    unknown = ls.send(1, ls.gcs.command(1, 31000))
    assert command_acks(unknown) == [(31000, 3)]       # MAV_RESULT_UNSUPPORTED
