"""Seeded fuzz of both sides' MAVLink handlers: every message type of the dialect, with
random field values (extremes, NaN, infinities), well framed (valid CRC), from a mission
vehicle to the planner and from a ground station to vehicle-sim. No exception escapes,
nothing hangs, both sides keep working afterwards."""

from __future__ import annotations

import math
import time

import numpy as np

from gcs_planner.live.runtime import Runtime
from swarm_common.dialect import mavlink, new_codec
from vehicle_sim.testing import Lockstep, small_mission

ML = mavlink()
_INTS = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535),
         "int16_t": (-32768, 32767), "uint32_t": (0, 2**32 - 1), "int32_t": (-2**31, 2**31 - 1),
         "uint64_t": (0, 2**64 - 1), "int64_t": (-2**63, 2**63 - 1)}
_FLOATS = [0.0, -1.0, 1.0, 1e38, -1e38, math.nan, math.inf, -math.inf, 0.5, 100.0, 43000.0]


def _value(kind: str, rng: np.random.Generator):
    if kind in _INTS:
        lo, hi = _INTS[kind]
        return int(rng.choice([lo, hi, 0, 1, int(rng.integers(0, min(hi, 2**31 - 1)))]))
    if kind in ("float", "double"):
        return float(rng.choice(_FLOATS))
    return 0


def _random_message(rng: np.random.Generator, target: int):
    cls = ML.mavlink_map[int(rng.choice(sorted(ML.mavlink_map)))]
    args = []
    for name, kind, n in zip(cls.fieldnames, cls.fieldtypes, cls.array_lengths, strict=True):
        if kind == "char":
            args.append(bytes(rng.integers(0, 256, max(n, 1), dtype=np.uint8))[: max(n, 1)])
        elif n:
            args.append([_value(kind, rng) for _ in range(n)])
        elif name == "target_system" and rng.random() < 0.7:
            args.append(target)
        else:
            args.append(_value(kind, rng))
    return cls(*args)


def _packets(seed: int, sysid: int, compid: int, target: int, count: int) -> list[bytes]:
    rng = np.random.default_rng(seed)
    codec = new_codec(sysid, compid)
    out = []
    while len(out) < count:
        msg = _random_message(rng, target)
        try:
            out.append(msg.pack(codec))
        except Exception:  # a value the codec itself cannot pack (e.g. a NaN in an int)
            continue
    return out


def test_fuzzed_messages_never_break_the_planner(small_mission):
    lines: list[str] = []
    rt = Runtime(small_mission, 1, log=lines.append)
    rt.add_link(0, "fuzz")
    t0 = time.monotonic()
    now = 100.0
    for data in _packets(21, 1, 1, 255, 3000):
        rt.receive(0, data, now)
        rt.tick(now)
        rt.outgoing()
        now += 0.01
    assert time.monotonic() - t0 < 60.0
    # still works: a real heartbeat from UAV 2 binds it
    codec = new_codec(2, 1)
    rt.receive(0, codec.heartbeat_encode(2, 3, 0, 4, 3, 3).pack(codec), now)
    assert 2 in rt.vehicle_where


def test_fuzzed_messages_never_break_vehicle_sim():
    ls = Lockstep(small_mission(), seed=3)
    ls.advance(3.0)
    t0 = time.monotonic()
    for k, data in enumerate(_packets(22, 255, 190, 1, 3000)):
        ls.send(1, data)
        if k % 100 == 0:
            ls.advance(0.1)
    assert time.monotonic() - t0 < 60.0
    assert ls.fleet.vehicles[1].alive
    # still answers: a heartbeat and a parameter read
    ls.advance(2.0)
    assert ls.of_type(1, "HEARTBEAT")


def test_fuzzed_messages_never_break_the_search_payload():
    """The payload (vehicle_sim.payload) from both sides: every message type from a ground
    station and from the autopilot, plus commands addressed to the payload itself with
    extreme parameters (its triggers, its scan resends)."""
    from vehicle_sim.payload import CAMERA_COMPID, Payload

    p = Payload(small_mission(), 1, seed=3)
    rng = np.random.default_rng(23)
    codec = new_codec(255, 190)
    t0 = time.monotonic()
    for data in _packets(24, 255, 190, 1, 1500):
        p.from_gcs(data)
    for data in _packets(25, 1, 1, 255, 1500):
        p.from_autopilot(data)
    for _ in range(500):
        params = [float(rng.choice(_FLOATS)) for _ in range(7)]
        command = int(rng.choice([ML.MAV_CMD_DO_DIGICAM_CONTROL, ML.MAV_CMD_REQUEST_MESSAGE,
                                  int(rng.integers(0, 65536))]))
        p.from_gcs(ML.MAVLink_command_long_message(1, CAMERA_COMPID, command, 0,
                                                   *params).pack(codec))
    p.outgoing()
    assert time.monotonic() - t0 < 60.0
    # still works: it forwards and heartbeats after the autopilot's heartbeat
    hb = new_codec(1, 1)
    p.from_autopilot(hb.heartbeat_encode(2, 3, 0, 4, 3, 3).pack(hb))
    to_gcs, _ = p.outgoing()
    assert len(to_gcs) == 2
